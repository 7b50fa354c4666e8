"""`agrinav rplidar scan --publish lcm|ros` on the RPLIDAR emulator (a pseudo-terminal), received
by real peers: PyPI `lcm` (udpm inside `unshare -n`, lo only) decoding bot_core.planar_lidar_t,
and rospy (/usr/bin/python3, Debian's rosmaster) receiving sensor_msgs/LaserScan. Each published
scan equals the scan the CLI printed with --json.
"""

import json
import pathlib
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import BIN, ROOT
from test_lcm_node import in_netns
from test_ros_node import ROS_PY, ros  # noqa: F401  (the rosmaster fixture)

HERE = pathlib.Path(__file__).parent
EMULATOR = ROOT / "target" / "debug" / "rplidar-emulator"
N = 5


def f32(x):
    return np.asarray(x, dtype=np.float32)


def expected_lcm_ranges(line):
    lo, hi = line["range_min_m"], line["range_max_m"]
    return f32([0.0 if r is None or not (r > 0 and lo <= r <= hi) else r for r in line["ranges_m"]])


def test_published_lcm_scans_equal_the_printed_scans(tmp_path):
    types = tmp_path / "types"
    types.mkdir()
    subprocess.run(["lcm-gen", "-p", "--ppath", str(types), *sorted(map(str, (ROOT / "lcm-types" / "lcm").glob("*.lcm")))],
                   check=True)
    out = tmp_path / "session.json"
    in_netns(sys.executable, HERE / "rplidar_publish_session.py", "--agrinav", BIN, "--emulator", EMULATOR,
             "--types", types, "--count", N, "--out", out)
    r = json.loads(out.read_text())
    assert r["rc"] == 0, r["stderr"]
    assert len(r["printed"]) == N
    # udpm on lo inside the namespace loses nothing at this rate.
    assert len(r["lcm"]) == N
    for line, m in zip(r["printed"], r["lcm"]):
        assert m["utime"] == line["stamp_us"]
        assert np.float32(m["rad0"]) == np.float32(line["angle_min_rad"])
        assert np.float32(m["radstep"]) == np.float32(line["angle_increment_rad"])
        np.testing.assert_array_equal(f32(m["ranges"]), expected_lcm_ranges(line))
        np.testing.assert_array_equal(f32(m["intensities"]), f32(line["intensities"]))


ROS_LISTENER = r"""
import json, sys, rospy
from sensor_msgs.msg import LaserScan
n, out = int(sys.argv[1]), sys.argv[2]
got = []
rospy.init_node("scan_listener")
rospy.Subscriber("/scan", LaserScan, lambda m: got.append(
    {"seq": m.header.seq, "stamp_ns": m.header.stamp.to_nsec(), "frame_id": m.header.frame_id,
     "angle_min": m.angle_min, "angle_increment": m.angle_increment,
     "ranges": list(m.ranges), "intensities": list(m.intensities)}))
deadline = rospy.get_time() + 60
while len(got) < n and rospy.get_time() < deadline and not rospy.is_shutdown():
    rospy.sleep(0.02)
json.dump(got, open(out, "w"))
"""


def test_published_ros_scans_equal_the_printed_scans(ros, tmp_path):  # noqa: F811
    out = tmp_path / "scans.json"
    listener = ros.start([ROS_PY, "-c", ROS_LISTENER, N, out], "listener")
    # Wait until the master knows the listener (then it connects to a new publisher at once).
    deadline = time.monotonic() + 30
    while "/scan_listener" not in subprocess.run(["rostopic", "info", "/scan"], capture_output=True, text=True,
                                                 env=ros.env).stdout:
        assert time.monotonic() < deadline, ros.log("listener")
        time.sleep(0.2)
    emu = subprocess.Popen([str(EMULATOR)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        port = emu.stdout.readline().strip()
        proc = subprocess.run([str(BIN), "rplidar", "scan", "--port", port, "--count", str(N), "--json",
                               "--publish", "ros", "--publish-delay-ms", "1000"],
                              capture_output=True, text=True, timeout=120, env=ros.env)
    finally:
        emu.stdin.close()
        emu.wait(timeout=30)
    assert proc.returncode == 0, proc.stderr
    printed = [json.loads(l) for l in proc.stdout.splitlines()]
    assert len(printed) == N
    listener.wait(timeout=90)
    got = json.loads(out.read_text())
    # The subscriber was connected before the first scan: every scan arrives (TCPROS).
    assert [m["seq"] for m in got] == list(range(N)), ros.log("listener")
    for line, m in zip(printed, got):
        assert m["stamp_ns"] == line["stamp_us"] * 1000
        assert m["frame_id"] == "laser"
        assert np.float32(m["angle_min"]) == np.float32(line["angle_min_rad"])
        want = f32([np.inf if r is None else r for r in line["ranges_m"]])
        np.testing.assert_array_equal(f32(m["ranges"]), want)
        np.testing.assert_array_equal(f32(m["intensities"]), f32(line["intensities"]))
