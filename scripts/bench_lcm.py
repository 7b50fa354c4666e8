"""Benchmark of `agrinav lcm` on loopback udpm: scan-in to command-out latency (median, p99) at
the RPLIDAR S2 rate (10 Hz, 3200 beams) with a 30 fps 640x480 RGB camera stream running, and
dropped scans. In the same run, a Python echo peer (PyPI lcm: subscribe LIDAR, publish a
fingerprint-sized reply) gives the transport's own round trip for comparison.

Run it through scripts/bench_lcm.sh, which enters a private network namespace first; never run
this on the host's network.

    python scripts/bench_lcm.py --agrinav target/release/agrinav --types DIR [--seconds 30]
"""

import argparse
import json
import math
import statistics
import subprocess
import sys
import threading
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
BEAMS = 3200  # RPLIDAR S2: 32 kS/s at 10 Hz


def echo_peer():
    """Subscribes to LIDAR and answers each scan with its utime on ECHO (transport baseline)."""
    code = (
        "import lcm,struct,sys\n"
        f"lc=lcm.LCM({URL!r})\n"
        "def on(ch,d):\n"
        "    lc.publish('ECHO', d[8:16])\n"
        "lc.subscribe('LIDAR',on)\n"
        "while True: lc.handle()\n"
    )
    return subprocess.Popen([sys.executable, "-c", code])


def pctl(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(math.ceil(q * len(xs))) - 1)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--agrinav", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args()
    sys.path.insert(0, args.types)
    import agrinav
    import bot_core

    node = subprocess.Popen([args.agrinav, "lcm", "--url", URL], stdout=subprocess.PIPE, text=True)
    echo = echo_peer()
    time.sleep(1.0)

    lc = lcm.LCM(URL)
    lock = threading.Lock()
    cmd_at = {}  # node utime -> receive time of its command
    step_scan = {}  # node utime -> scan utime it used
    echo_at = {}  # scan utime -> receive time of the echo
    statuses = []

    def on_cmd(_ch, d):
        t = time.perf_counter()
        m = agrinav.drive_command_t.decode(d)
        with lock:
            cmd_at[m.utime] = t

    def on_obs(_ch, d):
        m = agrinav.obstacle_list_t.decode(d)
        with lock:
            step_scan[m.utime] = m.scan_utime

    def on_echo(_ch, d):
        t = time.perf_counter()
        with lock:
            echo_at[int.from_bytes(d, "big", signed=True)] = t

    def on_status(_ch, d):
        statuses.append(agrinav.status_t.decode(d))

    lc.subscribe("AGRINAV_CMD", on_cmd)
    lc.subscribe("AGRINAV_OBSTACLES", on_obs)
    lc.subscribe("AGRINAV_STATUS", on_status)
    lc.subscribe("ECHO", on_echo)
    stop = False

    def loop():
        while not stop:
            lc.handle_timeout(20)

    th = threading.Thread(target=loop, daemon=True)
    th.start()

    scan = bot_core.planar_lidar_t()
    scan.rad0, scan.radstep = -math.pi, 2 * math.pi / BEAMS
    scan.nranges = BEAMS
    scan.ranges = [1.2 if 0.05 <= scan.rad0 + k * scan.radstep <= 0.45 else 6.0 for k in range(BEAMS)]
    scan.nintensities, scan.intensities = 0, []
    img = bot_core.image_t()
    img.width, img.height, img.row_stride = 640, 480, 640 * 3
    img.pixelformat = bot_core.image_t.PIXEL_FORMAT_RGB
    img.data = bytes((i * 7) & 0xFF for i in range(640 * 480 * 3))
    img.size, img.nmetadata, img.metadata = len(img.data), 0, []
    img_bytes = img.encode()

    pub = lcm.LCM(URL)
    sent = {}
    t0 = time.perf_counter()
    next_scan, next_img, i, n_img = t0, t0, 0, 0
    while time.perf_counter() - t0 < args.seconds:
        now = time.perf_counter()
        if now >= next_scan:
            scan.utime = 1_700_000_000_000_000 + i
            data = scan.encode()
            sent[scan.utime] = time.perf_counter()
            pub.publish("LIDAR", data)
            i += 1
            next_scan += 0.1
        elif now >= next_img:
            pub.publish("CAMERA", img_bytes)
            n_img += 1
            next_img += 1 / 30
        else:
            time.sleep(min(next_scan, next_img) - now if min(next_scan, next_img) > now else 0)
    time.sleep(0.5)
    stop = True
    th.join(timeout=2)
    node.terminate()
    node.wait(timeout=10)
    echo.kill()

    with lock:
        first_cmd = {}
        for u, s in sorted(step_scan.items()):
            if s in sent and s not in first_cmd and u in cmd_at:
                first_cmd[s] = cmd_at[u]
        lat = [(first_cmd[s] - sent[s]) * 1e3 for s in first_cmd]
        elat = [(echo_at[s] - sent[s]) * 1e3 for s in sent if s in echo_at]
    last = statuses[-1] if statuses else None
    out = {
        "scans_sent": len(sent),
        "images_sent": n_img,
        "scans_answered": len(first_cmd),
        "dropped_scans": len(sent) - len(first_cmd),
        "node_scans_received": last.scans_received if last else 0,
        "node_images_received": last.images_received if last else 0,
        "node_malformed": (last.malformed_scans + last.malformed_images) if last else 0,
        "agrinav_latency_ms": {"median": statistics.median(lat), "p99": pctl(lat, 0.99), "max": max(lat)} if lat else None,
        "python_echo_latency_ms": {"median": statistics.median(elat), "p99": pctl(elat, 0.99), "max": max(elat)} if elat else None,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
