"""agrinav's RPLIDAR driver against Slamtec's own SDK, both reading the same emulated S2.

The peer is Slamtec's C++ RPLIDAR SDK as compiled into `pyrplidarsdk` (PyPI): its serial
channel, protocol codec, dense-capsule unpacker and scan holder. Both drivers open a pty served
by `target/debug/rplidar-emulator` (the device emulator of tests/src/rplidar_emulator.rs), which
streams identical 10 Hz turns of a synthetic room, so any complete rotation of one driver must
equal any complete rotation of the other.

1. The SDK's nodes (valid points after grabScanDataHq) equal agrinav's (`--nodes`).
2. rplidar_ros's LaserScan, computed here from the SDK's nodes by a line-by-line transcription of
   rplidar_ros `src/node.cpp` (angle compensation, publish_scan) in float32, equals agrinav's
   `--json` scan bit for bit.
3. With garbage injected before one capsule of every turn, agrinav's `--sdk-resync` mode loses
   exactly what the SDK loses, and the default (robust) mode loses nothing.
"""

import contextlib
import json
import math
import subprocess
import time

import numpy as np
import pyrplidarsdk

from conftest import ROOT, run_agrinav

EMULATOR = ROOT / "target" / "debug" / "rplidar-emulator"


@contextlib.contextmanager
def emulator(*args):
    assert EMULATOR.exists(), f"{EMULATOR} missing: cargo build --workspace --bins"
    proc = subprocess.Popen([str(EMULATOR), *map(str, args)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/"), path
        yield path
    finally:
        proc.stdin.close()
        proc.wait(timeout=30)


def sdk_rotations(path, count):
    """Valid nodes of `count` rotations from the SDK, as (q14, dist_q2, quality) arrays."""
    drv = pyrplidarsdk.RplidarDriver(port=path, baudrate=1000000)
    assert drv.connect(), "SDK connect"
    try:
        assert drv.start_scan(), "SDK start_scan"
        out = []
        deadline = time.monotonic() + 30
        while len(out) < count + 2 and time.monotonic() < deadline:
            scan = drv.get_scan_data()
            if scan is None:
                continue
            angles, ranges, qualities = (np.asarray(v, dtype=np.float64) for v in scan)
            # Back to the SDK's integer units: q14 = deg·16384/90, dist_q2 = mm·4.
            q14 = np.rint(np.degrees(angles) * 16384.0 / 90.0).astype(np.int64)
            dist_q2 = np.rint(ranges * 4000.0).astype(np.int64)
            out.append((q14, dist_q2, qualities.astype(np.int64)))
        drv.stop_scan()
    finally:
        drv.disconnect()
    assert len(out) >= count + 2, f"SDK gave {len(out)} scans"
    return out[2:]  # the first grabbed scans may predate the steady state


def agrinav_rotations(path, count, *extra):
    proc = run_agrinav("rplidar", "scan", "--port", path, "--count", count + 1, "--nodes", *extra)
    rots = []
    for line in proc.stdout.splitlines()[1:]:
        nodes = np.asarray(json.loads(line)["nodes"], dtype=np.int64).reshape(-1, 4)
        valid = nodes[nodes[:, 1] != 0]
        valid = valid[np.argsort(valid[:, 0], kind="stable")]
        rots.append((valid[:, 0], valid[:, 1], valid[:, 2]))
    assert len(rots) == count
    return rots


def assert_same_nodes(a, b):
    assert len(a[0]) == len(b[0]), f"{len(a[0])} vs {len(b[0])} valid nodes"
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])


def test_sdk_and_agrinav_decode_the_same_nodes():
    with emulator() as path:
        sdk = sdk_rotations(path, 2)
    with emulator() as path:
        ours = agrinav_rotations(path, 2)
    # 80 dense capsules per turn, 40 samples each, minus the 10° door with no return.
    assert 3000 < len(sdk[0][0]) < 3200
    for s in sdk:
        for o in ours:
            assert_same_nodes(s, o)


def rplidar_ros_scan(q14, dist_q2, quality, us_per_sample=31.25, scan_frequency=10.0, max_distance=30.0):
    """rplidar_ros src/node.cpp (angle_compensate=true, inverted=false) in its float arithmetic."""
    f = np.float32
    points_per_circle = int(f(f(1000 * 1000) / f(us_per_sample)) / f(scan_frequency))
    mult = f(points_per_circle / 360.0 + 1)
    if mult < 1:
        mult = f(1.0)
    count = int(f(360) * mult)
    bins_d = np.zeros(count, dtype=np.int64)
    bins_q = np.zeros(count, dtype=np.int64)
    offset = 0
    for a, d, q in zip(q14, dist_q2, quality):
        if d == 0:
            continue
        angle = f(f(f(int(a)) * f(90.0)) / f(16384.0))  # getAngle
        value = int(f(angle * mult))
        if value - offset < 0:
            offset = value
        j = 0
        while f(j) < mult:
            idx = min(value - offset + j, count - 1)
            bins_d[idx] = d
            bins_q[idx] = q
            j += 1
    # publish_scan(angle_min = DEG2RAD(0.0f), angle_max = DEG2RAD(360.0f)): reversed.
    angle_max_in = f(360.0 * math.pi / 180.0)
    angle_min_in = f(0.0)
    angle_min = f(math.pi - float(angle_max_in))
    angle_max = f(math.pi - float(angle_min_in))
    increment = f((float(angle_max) - float(angle_min)) / float(count - 1))
    ranges = np.empty(count, dtype=np.float32)
    intensities = np.empty(count, dtype=np.float32)
    for i in range(count):
        v = f(f(f(int(bins_d[i])) / f(4.0)) / f(1000))
        ranges[count - 1 - i] = np.inf if v == 0 else v
        intensities[count - 1 - i] = f(int(bins_q[i]) >> 2)
    return angle_min, increment, f(max_distance), ranges, intensities


def test_agrinav_scan_is_rplidar_ros_laserscan_of_the_sdk_nodes():
    with emulator() as path:
        q14, dist_q2, quality = sdk_rotations(path, 1)[0]
    angle_min, increment, range_max, ranges, intensities = rplidar_ros_scan(q14, dist_q2, quality)
    with emulator() as path:
        proc = run_agrinav("rplidar", "scan", "--port", path, "--count", 3, "--json")
    for line in proc.stdout.splitlines()[1:]:
        v = json.loads(line)
        assert np.float32(v["angle_min_rad"]) == angle_min
        assert np.float32(v["angle_increment_rad"]) == increment
        assert np.float32(v["range_max_m"]) == range_max
        assert np.float32(v["range_min_m"]) == np.float32(0.15)
        ours = np.asarray([np.inf if r is None else r for r in v["ranges_m"]], dtype=np.float32)
        assert len(ours) == len(ranges) == 3560
        np.testing.assert_array_equal(ours, ranges)
        np.testing.assert_array_equal(np.asarray(v["intensities"], dtype=np.float32), intensities)


def test_garbage_costs_what_the_sdk_loses_in_sdk_mode_and_nothing_in_robust_mode():
    with emulator("--garbage-every", 80) as path:
        sdk = sdk_rotations(path, 2)
    with emulator("--garbage-every", 80) as path:
        ours_sdk_mode = agrinav_rotations(path, 2, "--sdk-resync")
    with emulator("--garbage-every", 80) as path:
        ours_robust = agrinav_rotations(path, 2)
    with emulator() as path:
        clean = sdk_rotations(path, 1)[0]
    for s in sdk:
        # The SDK drops the capsule before the garbage: 40 samples per turn.
        assert len(s[0]) < len(clean[0])
        for o in ours_sdk_mode:
            assert_same_nodes(s, o)
    for o in ours_robust:
        assert_same_nodes(clean, o)
