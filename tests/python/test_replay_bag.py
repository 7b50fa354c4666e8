"""`agrinav replay` of ROS 1 bags written by Debian's `rosbag` Python API (/usr/bin/python3):
one controller step per recorded LaserScan, camera frames (raw Image and CompressedImage/JPEG
from OpenCV) and odometry taken as recorded, the recorded /cmd_vel compared with the replayed
commands (checked here against the replayed commands decoded by `mcap-ros1-support`), the
replay written with --out replays bit for bit, and a cut-off bag replays its readable prefix
and reports the damage.
"""

import json
import subprocess

import cv2
import numpy as np
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory

from conftest import ROOT, run_agrinav

ROS_PY = "/usr/bin/python3"
WRITER = ROOT / "tests" / "python" / "bag_writer.py"
N = 30


def write_bag(path, *extra):
    subprocess.run([ROS_PY, str(WRITER), str(path), "--scans", str(N), *map(str, extra)], check=True, timeout=120)


def decoded(mcap_path, topic):
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [msg for _, _, _, msg in reader.iter_decoded_messages(topics=[topic])]


def test_a_rosbag_replays_one_step_per_scan_and_compares_cmd_vel(tmp_path):
    bag = tmp_path / "run.bag"
    write_bag(bag, "--cmd-v", 0.1)
    out = tmp_path / "replayed.mcap"
    report = json.loads(run_agrinav("replay", bag, "--json", "--out", out).stdout)
    assert report["damage"] is None
    assert (report["steps"], report["scans"], report["frames"], report["odometry"]) == (N, N, N, N)
    assert report["span_us"] == (N - 1) * 100_000
    assert report["commands"] == N and report["comparison"]["compared"] == N
    # The comparison is with what the bag recorded (v = 0.1, w = 0): recompute it from the
    # replayed commands.
    cmds = decoded(out, "/cmd_vel")
    assert len(cmds) == N
    dv = np.abs(np.array([c.linear.x for c in cmds]) - 0.1)
    dw = np.abs(np.array([c.angular.z for c in cmds]))
    c = report["comparison"]
    assert c["max_abs_dv_mps"] == dv.max() and c["max_abs_domega_radps"] == dw.max()
    assert np.isclose(c["mean_abs_dv_mps"], dv.mean(), rtol=0, atol=1e-12)
    assert c["differing"] == int(((dv != 0) | (dw != 0)).sum())
    # The recorded scans and frames went in unchanged.
    scans = decoded(out, "/scan")
    assert len(scans) == N and len(scans[0].ranges) == 720
    assert sorted(set(np.round(scans[0].ranges, 3))) == [1.2, 6.0]
    images = decoded(out, "/camera/image_raw")
    assert len(images) == N and (images[0].width, images[0].height, images[0].encoding) == (160, 120, "rgb8")
    # The obstacle 1.2 m away is found.
    markers = decoded(out, "/agrinav/obstacles")
    assert any(len(m.markers) > 1 for m in markers)
    # The replay is itself a run recording that replays with zero differences.
    proc = run_agrinav("replay", out)
    assert f"compared {N}, 0 differ" in proc.stdout, proc.stdout


def test_compressed_images_on_the_compressed_topic_are_decoded(tmp_path):
    h, w = 120, 160
    img = np.full((h, w, 3), (90, 120, 150), dtype=np.uint8)  # BGR for OpenCV
    img[:, w // 2 - 16 : w // 2 + 16] = (40, 110, 30)
    ok, jpeg = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert ok
    (tmp_path / "f.jpg").write_bytes(jpeg.tobytes())
    bag = tmp_path / "jpeg.bag"
    write_bag(bag, "--jpeg", tmp_path / "f.jpg")
    out = tmp_path / "replayed.mcap"
    report = json.loads(run_agrinav("replay", bag, "--json", "--out", out).stdout)
    assert report["frames"] == N and report["rejected"] == 0, report
    frame = decoded(out, "/camera/image_raw")[0]
    assert (frame.width, frame.height) == (w, h)
    pixels = np.frombuffer(frame.data, dtype=np.uint8).reshape(h, w, -1)[:, :, :3]
    theirs = cv2.cvtColor(cv2.imdecode(jpeg, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    if frame.encoding == "bgr8":
        pixels = pixels[:, :, ::-1]
    assert np.abs(pixels.astype(int) - theirs.astype(int)).mean() < 2.0


def test_a_truncated_bag_replays_its_readable_prefix(tmp_path):
    bag = tmp_path / "run.bag"
    write_bag(bag)
    data = bag.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) * 6 // 10])
    report = json.loads(run_agrinav("replay", cut, "--json").stdout)
    assert 0 < report["steps"] < N, report
    assert "truncated" in report["damage"], report
    # The human-readable report says so too, and the exit status is still success.
    proc = run_agrinav("replay", cut)
    assert "file damaged" in proc.stdout and "readable prefix" in proc.stdout, proc.stdout
