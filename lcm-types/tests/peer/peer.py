"""Python test peer for agrinav's generated LCM codecs: types from Debian `lcm-gen -p` on our
.lcm files, transported through PyPI `lcm` (memq://). Driven by lcm-types/tests/peer_python.rs.

    python peer.py TYPES_DIR sample PKG.TYPE      write the encoding of the sample value
    python peer.py TYPES_DIR reencode PKG.TYPE    decode stdin, re-encode to stdout

Both directions pass the bytes through a real lcm.LCM("memq://") publish/handle. The sample
values mirror tests/common/mod.rs field by field.
"""

import importlib
import sys

import lcm

sys.path.insert(0, sys.argv[1])

import agrinav  # noqa: E402
import bot_core  # noqa: E402
import lcmtest  # noqa: E402
import lcmtest.inner  # noqa: E402


def through_lcm(data):
    """Publishes `data` on memq:// and returns what the subscriber receives."""
    lc = lcm.LCM("memq://")
    got = []
    lc.subscribe("PEER", lambda _ch, d: got.append(d))
    lc.publish("PEER", data)
    assert lc.handle_timeout(1000) > 0, "memq message not delivered"
    return got[0]


def planar_lidar():
    m = bot_core.planar_lidar_t()
    m.utime = 1700000000123456
    m.nranges = 5
    m.ranges = [0.5 + 0.25 * i for i in range(5)]
    m.nintensities = 5
    m.intensities = [10.0 * i for i in range(5)]
    m.rad0 = -2.25
    m.radstep = 0.0078125
    return m


def image():
    m = bot_core.image_t()
    m.utime = 42
    m.width, m.height, m.row_stride = 4, 2, 12
    m.pixelformat = bot_core.image_t.PIXEL_FORMAT_RGB
    m.size = 24
    m.data = bytes((i * 7) & 0xFF for i in range(24))
    a = bot_core.image_metadata_t()
    a.key, a.n, a.value = "exposure", 2, b"\x01\x02"
    b = bot_core.image_metadata_t()
    b.key, b.n, b.value = "", 0, b""
    m.nmetadata, m.metadata = 2, [a, b]
    return m


def drive_command():
    m = agrinav.drive_command_t()
    m.utime = 123
    m.v_mps, m.omega_radps = 0.25, -0.5
    m.left_wheel_radps, m.right_wheel_radps = 1.5, 2.5
    m.left_wheel_rpm, m.right_wheel_rpm = 14.25, 23.875
    m.mode = agrinav.drive_command_t.MODE_AVOID
    return m


def status():
    m = agrinav.status_t()
    m.utime, m.mode, m.mode_reason = 9, 2, "scan stale: 0.5 s old"
    m.reason = agrinav.status_t.REASON_SCAN_STALE
    m.input_faults = agrinav.status_t.FAULT_SCAN_STALE | agrinav.status_t.FAULT_CAMERA_MISSING
    m.safety_flags = agrinav.status_t.SAFETY_STOP_SCAN_STALE
    m.track_found, m.lateral_offset_m, m.track_angle_rad = True, -0.125, 0.0625
    m.steps, m.scans_received, m.images_received = 1, 2, 3
    m.malformed_scans, m.malformed_images, m.stale_stops = 4, 5, 6
    return m


def obstacle_list():
    def ob(x, y, r, d, n):
        o = agrinav.obstacle_t()
        o.x_m, o.y_m, o.danger_radius_m, o.diameter_m, o.point_count = x, y, r, d, n
        return o

    m = agrinav.obstacle_list_t()
    m.utime, m.scan_utime, m.nobstacles = 77, 70, 2
    m.obstacles = [ob(1.0, -0.5, 0.375, 0.25, 12), ob(2.5, 0.75, 0.5, 0.5, 30)]
    return m


def primitives():
    m = lcmtest.primitives_t()
    m.i8, m.i16, m.i32, m.i64 = -5, -300, -70000, -5000000000
    m.b, m.f, m.d, m.s, m.flag = 250, 3.5, -1e-300, "h\u00e9llo", True
    return m


def arrays():
    m = lcmtest.arrays_t()
    m.n, m.m, m.k = 2, 3, 1
    m.fixed2 = [[(i * 3 + j + 1) / 8.0 for j in range(3)] for i in range(2)]
    m.var = [0.5, -0.5]
    m.mixed = [[1, -1], [2, -2]]
    m.mixed2 = [b"\x01\x02\x03", b"\x04\x05\x06"]
    m.vv = [[-1, -2, -3], [-4, -5, -6]]
    m.names = ["a", "", "xyz"]
    m.bits = [True]
    p0 = lcmtest.primitives_t()
    p0.s = ""
    m.prims = [p0, primitives()]
    md = bot_core.image_metadata_t()
    md.key, md.n, md.value = "k", 1, b"\x09"
    m.meta = [md]

    def pt(i, j):
        p = lcmtest.inner.point_t()
        p.xy, p.type = [float(i), float(j)], i * 2 + j
        return p

    m.pts = [[pt(i, j) for j in range(2)] for i in range(2)]
    m.a, m.b, m.c = 1, [2, 3, 4], 5
    return m


def tree():
    def node(label, kids):
        t = lcmtest.tree_t()
        t.label, t.nchildren, t.children = label, len(kids), kids
        return t

    return node("root", [node("a", [node("a1", [])]), node("b", [])])


def point():
    p = lcmtest.inner.point_t()
    p.xy, p.type = [-1.5, 2.0], 7
    return p


SAMPLES = {
    "bot_core.planar_lidar_t": planar_lidar,
    "bot_core.image_t": image,
    "agrinav.drive_command_t": drive_command,
    "agrinav.status_t": status,
    "agrinav.obstacle_list_t": obstacle_list,
    "lcmtest.primitives_t": primitives,
    "lcmtest.arrays_t": arrays,
    "lcmtest.tree_t": tree,
    "lcmtest.inner.point_t": point,
}


def lists_for_maps(value):
    """lcm-gen 1.3.1's Python output decodes boolean arrays as `map(bool, ...)`, a one-shot
    iterator under Python 3 that its own encoder cannot slice; turn those into lists."""
    if isinstance(value, map):
        return list(value)
    if isinstance(value, list):
        return [lists_for_maps(v) for v in value]
    for slot in getattr(value, "__slots__", ()):
        setattr(value, slot, lists_for_maps(getattr(value, slot)))
    return value


def type_class(dotted):
    pkg, name = dotted.rsplit(".", 1)
    return getattr(importlib.import_module(pkg), name)


def main():
    mode, dotted = sys.argv[2], sys.argv[3]
    if mode == "sample":
        data = through_lcm(SAMPLES[dotted]().encode())
    elif mode == "reencode":
        msg = type_class(dotted).decode(through_lcm(sys.stdin.buffer.read()))
        data = lists_for_maps(msg).encode()
    else:
        raise SystemExit(f"unknown mode {mode}")
    sys.stdout.buffer.write(data)


if __name__ == "__main__":
    main()
