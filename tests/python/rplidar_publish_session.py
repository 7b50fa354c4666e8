"""Run INSIDE a private network namespace (see test_rplidar_publish.py): the RPLIDAR emulator on
a pseudo-terminal, `agrinav rplidar scan --publish lcm` on it, and a PyPI `lcm` subscriber that
decodes the bot_core.planar_lidar_t scans (Debian `lcm-gen -p` types).

    rplidar_publish_session.py --agrinav BIN --emulator EMU --types DIR --count N --out JSON
"""

import argparse
import json
import select
import subprocess
import sys
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"


def main():
    ap = argparse.ArgumentParser()
    for name in ("--agrinav", "--emulator", "--types", "--out"):
        ap.add_argument(name, required=True)
    ap.add_argument("--count", type=int, default=5)
    a = ap.parse_args()
    sys.path.insert(0, a.types)
    import bot_core

    got = []
    lc = lcm.LCM(URL)
    lc.subscribe("LIDAR", lambda ch, data: got.append(bot_core.planar_lidar_t.decode(data)))
    emu = subprocess.Popen([a.emulator], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    port = emu.stdout.readline().strip()
    # stdout to a file: the JSON scans would fill a pipe that is only read at the end.
    printed = open(a.out + ".stdout", "w+")
    proc = subprocess.Popen([a.agrinav, "rplidar", "scan", "--port", port, "--count", str(a.count), "--json",
                             "--publish", "lcm", "--lcm-url", URL], stdout=printed, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()
    _, err = proc.communicate(timeout=30)
    printed.seek(0)
    out = printed.read()
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()
    emu.stdin.close()
    emu.wait(timeout=30)
    result = {
        "rc": proc.returncode,
        "stderr": err[-4000:],
        "printed": [json.loads(l) for l in out.splitlines()],
        "lcm": [{"utime": m.utime, "rad0": m.rad0, "radstep": m.radstep, "ranges": list(m.ranges),
                 "intensities": list(m.intensities)} for m in got],
    }
    with open(a.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
