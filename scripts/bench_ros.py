#!/usr/bin/python3
"""ROS 1 latency benchmark: /scan publish -> /cmd_vel receipt through a real rosmaster, with a
640x480 rgb8 camera stream at 30 fps on /image_raw, for `agrinav ros` and, in the same run, for a
rospy relay node (/scan -> empty Twist, the transport baseline). Also CPU seconds per second of the
agrinav process (utime+stime from /proc).

    cargo build --release --bin agrinav
    /usr/bin/python3 scripts/bench_ros.py [--bin target/release/agrinav] [--seconds 20]

Prints a JSON summary and a Markdown table row set for BENCHMARKS.md.
"""

import argparse
import json
import os
import pathlib
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PEER = ROOT / "tests" / "python" / "ros_peer.py"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cpu_s(pid):
    f = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


def stop(p):
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)


def summary(lat_s):
    ms = sorted(x * 1000 for x in lat_s)
    if not ms:
        return {"n": 0}
    p99 = ms[min(len(ms) - 1, int(round(0.99 * (len(ms) - 1))))]
    return {"n": len(ms), "median_ms": statistics.median(ms), "p99_ms": p99, "max_ms": ms[-1]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=str(ROOT / "target" / "release" / "agrinav"))
    ap.add_argument("--seconds", type=float, default=20)
    a = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="agrinav-bench-ros-"))
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOME=str(tmp / "roshome"), ROS_LOG_DIR=str(tmp / "roslog"))
    procs = []

    def start(args, name):
        p = subprocess.Popen([str(x) for x in args], env=env, stdout=open(tmp / f"{name}.log", "w"),
                             stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p

    try:
        start(["rosmaster", "--core", "-p", port], "master")
        time.sleep(1.0)
        results = {}
        node = start([a.bin, "ros", "--print-counters"], "agrinav")
        time.sleep(1.5)
        c0, t0 = cpu_s(node.pid), time.monotonic()
        subprocess.run(["/usr/bin/python3", PEER, "bench", "--out", tmp / "agrinav.json", "--seconds", str(a.seconds)],
                       env=env, check=True, timeout=a.seconds + 60)
        cpu = (cpu_s(node.pid) - c0) / (time.monotonic() - t0)
        stop(node)
        d = json.load(open(tmp / "agrinav.json"))
        results["agrinav"] = dict(summary(d["latency_s"]), scans=d["scans"], cpu_s_per_s=cpu)
        subprocess.run(["/usr/bin/python3", PEER, "bench", "--relay", "--out", tmp / "relay.json", "--seconds",
                        str(a.seconds)], env=env, check=True, timeout=a.seconds + 60)
        d = json.load(open(tmp / "relay.json"))
        results["rospy_relay"] = dict(summary(d["latency_s"]), scans=d["scans"])
    finally:
        for p in reversed(procs):
            stop(p)
    print(json.dumps(results, indent=2))
    for k, r in results.items():
        cpu = f"{r['cpu_s_per_s']:.3f}" if "cpu_s_per_s" in r else "-"
        print(f"| {k} | {r.get('n')} | {r.get('median_ms', 0):.2f} | {r.get('p99_ms', 0):.2f} | "
              f"{r.get('max_ms', 0):.2f} | {cpu} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
