"""`agrinav sim --record` read back by the Python `mcap` + `mcap-ros1-support` packages (the
readers Foxglove's tooling is built on): every step's LaserScan, camera Image, Twist and obstacle
MarkerArray decode with their ros1msg schemas, and agree with the controller outputs recorded as
JSON on /agrinav/outputs and with the step count the CLI reported.
"""

import json

import numpy as np
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory

from conftest import run_agrinav

DELETEALL, CYLINDER = 3, 3


def test_sim_recording_decodes_with_mcap_ros1(tmp_path):
    rec = tmp_path / "six.mcap"
    proc = run_agrinav(
        "sim", "six-obstacles", "--speed", "0.25", "--set", "duration_s=2", "--no-plots",
        "--out", tmp_path / "out", "--record", rec, check=False,
    )
    assert proc.returncode in (0, 1), proc.stderr
    assert "recorded 20 steps" in proc.stderr, proc.stderr
    with open(rec, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros1"
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values() if c.schema_id}
        assert schemas["/scan"] == "sensor_msgs/LaserScan"
        assert schemas["/camera/image_raw"] == "sensor_msgs/Image"
        assert schemas["/cmd_vel"] == "geometry_msgs/Twist"
        assert schemas["/agrinav/obstacles"] == "visualization_msgs/MarkerArray"
        decoded = {}
        for schema, channel, message, msg in reader.iter_decoded_messages(
            topics=["/scan", "/camera/image_raw", "/cmd_vel", "/agrinav/obstacles"]
        ):
            decoded.setdefault(channel.topic, []).append((message.log_time, msg))
        outputs = [
            (m.log_time, json.loads(m.data)) for _, _, m in reader.iter_messages(topics=["/agrinav/outputs"])
        ]
    assert len(outputs) == 20
    for topic in ("/scan", "/camera/image_raw", "/cmd_vel", "/agrinav/obstacles"):
        assert len(decoded[topic]) == 20, topic
    for (t, img) in decoded["/camera/image_raw"]:
        assert img.encoding == "rgb8"
        assert img.step == img.width * 3
        assert len(img.data) == img.step * img.height
        # A rendered scene, not a blank buffer.
        assert np.frombuffer(img.data, dtype=np.uint8).std() > 5
    for (t, scan) in decoded["/scan"]:
        ranges = np.asarray(scan.ranges, dtype=np.float32)
        assert scan.angle_increment > 0 and len(ranges) > 100
        assert np.isfinite(ranges).any()
    seen_obstacles = 0
    for (t_out, out), (t_cmd, cmd), (t_mk, markers) in zip(
        outputs, decoded["/cmd_vel"], decoded["/agrinav/obstacles"]
    ):
        assert t_out == t_cmd == t_mk
        assert cmd.linear.x == out["v_mps"]
        assert cmd.angular.z == out["omega_radps"]
        assert markers.markers[0].action == DELETEALL
        cylinders = markers.markers[1:]
        assert len(cylinders) == len(out["obstacles"])
        for m, o in zip(cylinders, out["obstacles"]):
            assert m.type == CYLINDER and m.header.frame_id == "base_link"
            assert (m.pose.position.x, m.pose.position.y) == (o["x_m"], o["y_m"])
            assert m.scale.x == 2 * o["danger_radius_m"]
        seen_obstacles += len(cylinders)
    # The first tube is in LiDAR range: the run reports it.
    assert seen_obstacles > 0
