"""Python peer for agrinav's LCM event-log code (PyPI lcm's EventLog, Debian lcm-gen -p types).

    eventlog_peer.py dump LOG                 JSON list of {eventnum, timestamp, channel, data hex}
    eventlog_peer.py write LOG                writes the fixed events below with lcm.EventLog
    eventlog_peer.py publish-scans URL TYPES N  publishes N bot_core.planar_lidar_t on LIDAR
"""

import json
import sys
import time

import lcm

EVENTS = [(1_000_000, "RAW", bytes(range(4, 16))), (2_000_000, "LIDAR", b""), (3_500_000, "X" * 63, b"\xff" * 300)]


def dump(path):
    log = lcm.EventLog(path, "r")
    out = []
    for ev in log:
        out.append({"eventnum": ev.eventnum, "timestamp": ev.timestamp, "channel": ev.channel, "data": ev.data.hex()})
    print(json.dumps(out))


def write(path):
    log = lcm.EventLog(path, "w", overwrite=True)
    for ts, ch, data in EVENTS:
        log.write_event(ts, ch, data)
    log.close()


def publish_scans(url, types, n):
    sys.path.insert(0, types)
    import bot_core

    lc = lcm.LCM(url)
    for i in range(n):
        m = bot_core.planar_lidar_t()
        m.utime = 1_700_000_000_000_000 + i
        m.nranges = 1081
        m.ranges = [1.0 + 0.001 * k for k in range(1081)]
        m.nintensities = 0
        m.intensities = []
        m.rad0, m.radstep = -2.356194, 0.004363323
        lc.publish("LIDAR", m.encode())
        time.sleep(0.02)


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "dump":
        dump(sys.argv[2])
    elif cmd == "write":
        write(sys.argv[2])
    elif cmd == "publish-scans":
        publish_scans(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        raise SystemExit(f"unknown command {cmd}")
