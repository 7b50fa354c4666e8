"""The controller's C ABI from Python ctypes: a step sequence generated here with numpy is
replayed through libagrinav_controller.so and through the Rust path (`agrinav step`), and the
outputs must agree bit for bit. Also checks the ABI's error reporting as a Python host sees it."""

import ctypes as C
import math
import struct

import numpy as np

from conftest import BIN, ROOT, run_agrinav

LIB = ROOT / "target" / "debug" / "libagrinav_controller.so"


class Pose(C.Structure):
    _fields_ = [("x_m", C.c_double), ("y_m", C.c_double), ("yaw_rad", C.c_double)]


class Scan(C.Structure):
    _fields_ = [
        ("stamp_us", C.c_int64),
        ("angle_min_rad", C.c_double),
        ("angle_increment_rad", C.c_double),
        ("range_min_m", C.c_float),
        ("range_max_m", C.c_float),
        ("ranges_m", C.POINTER(C.c_float)),
        ("ranges_len", C.c_size_t),
        ("intensities", C.POINTER(C.c_float)),
        ("intensities_len", C.c_size_t),
        ("has_sensor_pose", C.c_uint32),
        ("sensor_pose", Pose),
    ]


class Frame(C.Structure):
    _fields_ = [
        ("stamp_us", C.c_int64),
        ("width", C.c_uint32),
        ("height", C.c_uint32),
        ("stride_bytes", C.c_size_t),
        ("pixel_format", C.c_uint32),
        ("data", C.POINTER(C.c_uint8)),
        ("data_len", C.c_size_t),
    ]


class Odometry(C.Structure):
    _fields_ = [("v_mps", C.c_double), ("yaw_rate_radps", C.c_double)]


class Inputs(C.Structure):
    _fields_ = [
        ("time_us", C.c_int64),
        ("scan", C.POINTER(Scan)),
        ("frame", C.POINTER(Frame)),
        ("odometry", C.POINTER(Odometry)),
    ]


class Obstacle(C.Structure):
    _fields_ = [
        ("x_m", C.c_double),
        ("y_m", C.c_double),
        ("danger_radius_m", C.c_double),
        ("diameter_m", C.c_double),
        ("point_count", C.c_uint32),
    ]


class Interval(C.Structure):
    _fields_ = [("start_rad", C.c_double), ("end_rad", C.c_double)]


class Vision(C.Structure):
    _fields_ = [
        ("track_pixels", C.c_uint64),
        ("pc_left", C.c_double),
        ("pc_right", C.c_double),
        ("hue_threshold", C.c_double),
        ("v_vis_mps", C.c_double),
        ("theta_vis_deg", C.c_double),
        ("lateral_offset_m", C.c_double),
        ("track_angle_rad", C.c_double),
        ("valid", C.c_uint32),
        ("track_found", C.c_uint32),
        ("geometry_valid", C.c_uint32),
    ]


class Outputs(C.Structure):
    _fields_ = [
        ("time_us", C.c_int64),
        ("v_mps", C.c_double),
        ("omega_radps", C.c_double),
        ("wheel_left_radps", C.c_double),
        ("wheel_right_radps", C.c_double),
        ("wheel_left_rpm", C.c_double),
        ("wheel_right_rpm", C.c_double),
        ("lidar_direction_rad", C.c_double),
        ("mode", C.c_uint32),
        ("reason", C.c_uint32),
        ("faults", C.c_uint32),
        ("safety", C.c_uint32),
        ("has_lidar_direction", C.c_uint32),
        ("obstacle_count", C.c_uint32),
        ("interval_count", C.c_uint32),
        ("vision", Vision),
    ]


def load():
    assert LIB.exists(), f"{LIB} missing: scripts/test.sh builds it (cargo build --workspace)"
    lib = C.CDLL(str(LIB))
    lib.agrinav_version.restype = C.c_char_p
    lib.agrinav_abi_version.restype = C.c_uint32
    lib.agrinav_status_message.restype = C.c_char_p
    lib.agrinav_status_message.argtypes = [C.c_int32]
    lib.agrinav_create.restype = C.c_int32
    lib.agrinav_create.argtypes = [C.c_char_p, C.POINTER(C.c_void_p), C.c_char_p, C.c_size_t]
    lib.agrinav_step.restype = C.c_int32
    lib.agrinav_step.argtypes = [C.c_void_p, C.POINTER(Inputs), C.POINTER(Outputs)]
    for name, item in (("agrinav_obstacles", Obstacle), ("agrinav_intervals", Interval)):
        f = getattr(lib, name)
        f.restype = C.c_int32
        f.argtypes = [C.c_void_p, C.POINTER(item), C.c_size_t, C.POINTER(C.c_size_t)]
    lib.agrinav_destroy.restype = C.c_int32
    lib.agrinav_destroy.argtypes = [C.c_void_p]
    return lib


def make_steps(n=120, beams=360, w=64, h=48):
    """Scans of a wall 2 m to the left and an obstacle closing in; frames with a red track."""
    rng = np.random.default_rng(1234)
    angles = -math.pi + np.arange(beams) * (2 * math.pi / beams)
    steps = []
    for k in range(n):
        t = k * 100_000
        step = {"time_us": t, "scan": None, "frame": None, "odometry": (0.2, 0.01 * math.sin(k))}
        if k % 5 != 4 and not 60 <= k < 66:
            ranges = np.full(beams, np.inf, dtype=np.float32)
            wall = np.sin(angles) > 0.05
            ranges[wall] = (2.0 / np.sin(angles[wall])).astype(np.float32)
            cx, cy, r = 2.5 - 0.02 * k, 0.0, 0.12
            b = -(np.cos(angles) * cx + np.sin(angles) * cy)
            disc = b * b - (cx * cx + cy * cy - r * r)
            hit = disc >= 0
            d = -b[hit] - np.sqrt(disc[hit])
            ranges[hit] = np.minimum(ranges[hit], np.where(d > 0, d, np.inf)).astype(np.float32)
            ranges += rng.normal(0, 0.003, beams).astype(np.float32)
            ranges[ranges > 30] = np.inf
            step["scan"] = (t - 10_000, float(angles[0]), 2 * math.pi / beams, ranges.astype("<f4"))
        if k % 2 == 0:
            img = np.empty((h, w, 3), dtype=np.uint8)
            img[:] = (70, 130, 55)
            c = int(w / 2 + 6 * math.sin(k / 10))
            img[:, max(c - 8, 0) : c + 8] = (190, 50, 40)
            img = np.clip(img.astype(np.int16) + rng.integers(-10, 10, img.shape), 0, 255)
            step["frame"] = (t - 20_000, w, h, img.astype(np.uint8).tobytes())
        steps.append(step)
    return steps


def encode(steps):
    out = bytearray(b"AGRINAVR" + struct.pack("<I", 1))
    for s in steps:
        present = (s["scan"] is not None) | (s["frame"] is not None) << 1 | 4
        out += struct.pack("<qB", s["time_us"], present)
        if s["scan"] is not None:
            stamp, a0, inc, ranges = s["scan"]
            out += struct.pack("<qddffI", stamp, a0, inc, 0.15, 30.0, len(ranges))
            # every third scan leaves the pose to the config ([lidar] pose_*)
            has_pose = int(k_of(s) % 3 != 0)
            out += ranges.tobytes() + struct.pack("<IB", 0, has_pose) + struct.pack("<ddd", 0.1, 0.0, 0.0)
        if s["frame"] is not None:
            stamp, w, h, data = s["frame"]
            out += struct.pack("<qIIIII", stamp, w, h, 3 * w, 1, len(data)) + data
        out += struct.pack("<dd", *s["odometry"])
    return bytes(out)


def k_of(step):
    return step["time_us"] // 100_000


def hexd(v):
    return " %016x" % struct.unpack("<Q", struct.pack("<d", v))[0]


def canonical(o, obs, iv):
    line = "t=%d mode=%d reason=%d faults=%x safety=%x" % (o.time_us, o.mode, o.reason, o.faults, o.safety)
    for v in (o.v_mps, o.omega_radps, o.wheel_left_radps, o.wheel_right_radps, o.wheel_left_rpm, o.wheel_right_rpm):
        line += hexd(v)
    line += hexd(o.lidar_direction_rad) if o.has_lidar_direction else " -"
    line += " obs=%d" % len(obs)
    for b in obs:
        line += hexd(b.x_m) + hexd(b.y_m) + hexd(b.danger_radius_m) + hexd(b.diameter_m) + " %d" % b.point_count
    line += " int=%d" % len(iv)
    for i in iv:
        line += hexd(i.start_rad) + hexd(i.end_rad)
    v = o.vision
    line += " vis=%d %d %d %d" % (v.valid, v.track_found, v.geometry_valid, v.track_pixels)
    for x in (v.pc_left, v.pc_right, v.hue_threshold, v.v_vis_mps, v.theta_vis_deg, v.lateral_offset_m, v.track_angle_rad):
        line += hexd(x)
    return line + "\n"


def create(lib, text):
    h = C.c_void_p()
    err = C.create_string_buffer(512)
    st = lib.agrinav_create(text.encode(), C.byref(h), err, len(err))
    return st, h, err.value.decode()


def test_ctypes_replay_matches_rust_bit_for_bit(tmp_path):
    lib = load()
    assert lib.agrinav_abi_version() == 1
    assert lib.agrinav_version().decode() == run_agrinav("--version").stdout.split()[-1]
    steps = make_steps()
    rec = tmp_path / "steps.bin"
    rec.write_bytes(encode(steps))
    cfg = "[arbiter]\navoid_distance_m = 0.6\n"
    (tmp_path / "agrinav.toml").write_text(cfg)

    st, h, err = create(lib, cfg)
    assert st == 0, err
    keep = []
    lines = []
    obs = (Obstacle * 64)()
    iv = (Interval * 64)()
    for s in steps:
        inp = Inputs(time_us=s["time_us"])
        if s["scan"] is not None:
            stamp, a0, inc, ranges = s["scan"]
            buf = np.ascontiguousarray(ranges, dtype=np.float32)
            keep.append(buf)
            scan = Scan(stamp, a0, inc, 0.15, 30.0, buf.ctypes.data_as(C.POINTER(C.c_float)), len(buf),
                        None, 0, int(k_of(s) % 3 != 0), Pose(0.1, 0.0, 0.0))
            keep.append(scan)
            inp.scan = C.pointer(scan)
        if s["frame"] is not None:
            stamp, w, hh, data = s["frame"]
            px = (C.c_uint8 * len(data)).from_buffer_copy(data)
            frame = Frame(stamp, w, hh, 3 * w, 1, C.cast(px, C.POINTER(C.c_uint8)), len(data))
            keep += [px, frame]
            inp.frame = C.pointer(frame)
        odo = Odometry(*s["odometry"])
        keep.append(odo)
        inp.odometry = C.pointer(odo)
        out = Outputs()
        assert lib.agrinav_step(h, C.byref(inp), C.byref(out)) == 0
        no, ni = C.c_size_t(), C.c_size_t()
        assert lib.agrinav_obstacles(h, obs, len(obs), C.byref(no)) == 0
        assert lib.agrinav_intervals(h, iv, len(iv), C.byref(ni)) == 0
        lines.append(canonical(out, obs[: no.value], iv[: ni.value]))
    assert lib.agrinav_destroy(h) == 0

    rust = run_agrinav("step", rec, "--config", tmp_path / "agrinav.toml").stdout
    assert len(lines) == len(steps)
    assert "".join(lines) == rust
    # the sequence exercises more than one mode and fault
    modes = {int(l.split()[1].split("=")[1]) for l in lines}
    faults = {l.split()[3] for l in lines}
    assert len(faults) > 1, faults
    assert {0, 1} <= modes, modes  # track following and LiDAR avoidance both happen


def test_ctypes_sees_status_codes_and_config_errors():
    lib = load()
    st, h, err = create(lib, "[step]\nperiod_s = 0\n")
    assert st == 5
    assert err == "config: `step.period_s` must be finite and > 0, got 0"
    assert lib.agrinav_status_message(st).decode() == "the configuration was rejected"
    st, h, err = create(lib, "")
    assert st == 0
    out = Outputs()
    assert lib.agrinav_step(h, None, C.byref(out)) == 1  # NULL inputs
    scan = Scan(0, 0.0, 0.01, 0.1, 30.0, None, 10, None, 0, 0, Pose())
    inp = Inputs(time_us=0, scan=C.pointer(scan))
    assert lib.agrinav_step(h, C.byref(inp), C.byref(out)) == 1  # NULL ranges with 10 beams
    ranges = (C.c_float * 10)()
    scan.ranges_m = ranges
    scan.intensities = ranges
    scan.intensities_len = 9
    assert lib.agrinav_step(h, C.byref(inp), C.byref(out)) == 2  # mismatched lengths
    scan.intensities_len = 0
    scan.intensities = None
    assert lib.agrinav_step(h, C.byref(inp), C.byref(out)) == 0
    # a well-formed scan without returns is not a fault; no camera frame yet is
    assert out.faults & (1 << 1) == 0 and out.faults & (1 << 6) != 0
    assert out.mode in (1, 2)  # LiDAR carries on alone (avoid), or stops
    assert lib.agrinav_destroy(h) == 0
