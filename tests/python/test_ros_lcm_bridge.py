"""`agrinav bridge` between real peers on both buses, inside a private network namespace: Debian
rosmaster + a rospy peer (/usr/bin/python3) on 127.0.0.1, PyPI lcm with `lcm-gen -p` types on
udpm. Checks the documented field mapping (bridge/src/ros1/lcm_map.rs) field by field, that
nothing is bridged back (no loops), that malformed messages are counted, that the bridge
registers again after rosmaster restarts, and a clean SIGINT exit."""

import json
import math
import pathlib
import struct
import subprocess
import sys

import pytest

from conftest import BIN, ROOT
from test_lcm_node import in_netns

SESSION = pathlib.Path(__file__).with_name("bridge_session.py")
PIXEL_FORMAT_RGB, PIXEL_FORMAT_GRAY, PIXEL_FORMAT_MJPEG = 859981650, 1497715271, 1196444237


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


@pytest.fixture(scope="module")
def session(tmp_path_factory, agrinav_bin):
    tmp = tmp_path_factory.mktemp("bridge")
    types = tmp / "types"
    types.mkdir()
    subprocess.run(["lcm-gen", "-p", "--ppath", str(types),
                    *sorted(map(str, (ROOT / "lcm-types" / "lcm").glob("*.lcm")))], check=True)
    out = tmp / "session.json"
    in_netns(sys.executable, SESSION, "--agrinav", BIN, "--types", types, "--tmp", tmp, "--out", out)
    r = json.loads(out.read_text())
    assert r["peer_rc"] == 0, r["peer_log"]
    return r


def test_rospy_scans_arrive_on_lcm_as_planar_lidar_with_the_documented_mapping(session):
    lidar = [m for m in session["lcm"]["LIDAR"] if m["utime"] != session["sent"]["scan"]["utime"]]
    # exactly the five rospy scans: none twice, none of our own LCM scan bridged back
    assert len(lidar) == 5, session["bridge_log"]
    inc = 2 * math.pi / 16
    for i, m in enumerate(lidar):
        assert m["utime"] == (1_700_000_100 + i) * 1_000_000 + (250_000_000 + i * 1000) // 1000
        assert m["rad0"] == f32(-math.pi) and m["radstep"] == f32(inc)
        ordinary = [f32(0.5 + 0.25 * k + i) for k in range(12)]
        # +inf (no return), below range_min, above range_max and NaN all become 0 (libbot's no return)
        assert m["ranges"] == [0.0, 0.0, 0.0, 0.0] + ordinary
        assert m["intensities"] == [float(k + i) for k in range(16)]


def test_rospy_images_arrive_on_lcm_as_image_t(session):
    own = {session["sent"]["gray"]["utime"], session["sent"]["mjpeg"]["utime"]}
    cams = [m for m in session["lcm"]["CAMERA"] if m["utime"] not in own]
    raw = [m for m in cams if m["pixelformat"] == PIXEL_FORMAT_RGB]
    jpg = [m for m in cams if m["pixelformat"] == PIXEL_FORMAT_MJPEG]
    assert len(raw) == 3 and len(jpg) == 3 and len(cams) == 6, session["bridge_log"]
    for i, m in enumerate(raw):
        assert m["utime"] == (1_700_000_200 + i) * 1_000_000
        assert (m["width"], m["height"], m["row_stride"], m["size"]) == (8, 4, 24, 96)
        assert m["data"] == [(x * 7 + i) % 256 for x in range(96)]
    for i, m in enumerate(jpg):
        assert m["utime"] == (1_700_000_300 + i) * 1_000_000
        # JPEG bytes cross unchanged; size from the JPEG header
        assert m["data"] == session["sent"]["peer_jpeg"]
        assert (m["width"], m["height"], m["row_stride"]) == (16, 8, 0)


def test_lcm_drive_commands_arrive_as_cmd_vel_twists(session):
    got = session["ros"]["cmd_vel"]
    assert got == [[v, w, 0.0, 0.0, 0.0, 0.0] for v, w in session["sent"]["cmds"]]


def test_lcm_scan_and_images_arrive_on_ros(session):
    ros, sent = session["ros"], session["sent"]
    assert len(ros["scan"]) == 1, ros["scan"]
    s = ros["scan"][0]
    assert s["stamp_us"] == sent["scan"]["utime"] and s["frame_id"] == "laser"
    assert s["angle_min"] == -1.5 and s["angle_increment"] == 0.5
    assert s["angle_max"] == -1.5 + 6 * 0.5
    assert (s["range_min"], s["range_max"]) == (f32(0.05), 30.0)
    # 0 and negative ranges (no return on LCM) become +inf (no return on ROS)
    assert s["ranges"] == [math.inf, 1.0, 2.5, math.inf, 4.0, math.inf, 6.5]
    assert len(ros["image_raw"]) == 1 and len(ros["compressed"]) == 1
    g = ros["image_raw"][0]
    assert (g["width"], g["height"], g["step"], g["encoding"]) == (4, 3, 4, "mono8")
    assert g["data"] == sent["gray"]["data"] and g["stamp_us"] == sent["gray"]["utime"]
    assert g["frame_id"] == "camera"
    c = ros["compressed"][0]
    assert c["format"] == "jpeg" and c["data"] == sent["mjpeg"]["data"]


def test_bridge_registers_again_after_the_master_restarts(session):
    assert session["peer2_rc"] == 0, session["peer_log"]
    assert session["counters"]["reconnects"] >= 1, session["bridge_log"]
    got = session["ros_after_restart"]["cmd_vel"]
    assert got == [[v, w, 0.0, 0.0, 0.0, 0.0] for v, w in session["sent"]["cmds_after_restart"]]


def test_malformed_messages_are_counted_loops_are_cut_and_sigint_exits_cleanly(session):
    c = session["counters"]
    assert session["bridge_rc"] == 0, session["bridge_log"]
    assert session["bridge_stop_s"] < 5
    assert (c["bad_lcm_scans"], c["bad_lcm_images"], c["bad_lcm_cmds"]) == (1, 1, 1), c
    assert c["bad_ros_images"] == 1 and c["bad_ros_scans"] == 0, c
    assert (c["scans_to_lcm"], c["images_to_lcm"]) == (5, 6), c
    assert (c["scans_to_ros"], c["images_to_ros"], c["cmds_to_ros"]) == (1, 2, 6), c
    # every message published on LCM came back to the bridge's own LCM subscription and was dropped
    assert c["echoes_dropped"] >= 11, c
    assert c["publish_errors"] == 0 and c["callback_panics"] == 0, c
