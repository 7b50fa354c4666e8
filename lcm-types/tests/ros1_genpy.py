"""Peer side of lcm-types/tests/ros1_genpy.rs: Debian's genpy message classes (run with /usr/bin/python3).

Prints one JSON document: for every ROS type agrinav vendors, genpy's `_md5sum` and `_full_text`;
and for one sample of each type, the hex of genpy's `serialize` (the message body, no length prefix).
The Rust test builds the same samples with agrinav_lcm_types::ros1 and compares bytes.
Keep the sample values in step with `samples()` in ros1_genpy.rs.
"""

import io
import json
import math
import sys

import genpy
from geometry_msgs.msg import (
    Point,
    Pose,
    PoseWithCovariance,
    Quaternion,
    Twist,
    TwistWithCovariance,
    Vector3,
)
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan, RegionOfInterest
from std_msgs.msg import ColorRGBA, Header, String
from visualization_msgs.msg import Marker, MarkerArray

CLASSES = [
    Point, Pose, PoseWithCovariance, Quaternion, Twist, TwistWithCovariance, Vector3, Odometry,
    CameraInfo, CompressedImage, Image, LaserScan, RegionOfInterest, ColorRGBA, Header, String,
    Marker, MarkerArray,
]


def header(seq, frame):
    return Header(seq=seq, stamp=genpy.Time(1700000000, 123456789), frame_id=frame)


def samples():
    inf = float("inf")
    marker = Marker(
        header=header(3, "base_link"),
        ns="obstacles",
        id=42,
        type=Marker.CYLINDER,
        action=Marker.ADD,
        pose=Pose(position=Point(1.25, -0.5, 0.0), orientation=Quaternion(0.0, 0.0, 0.0, 1.0)),
        scale=Vector3(0.4, 0.4, 0.5),
        color=ColorRGBA(1.0, 0.5, 0.0, 0.75),
        lifetime=genpy.Duration(-1, 500),
        frame_locked=True,
        points=[Point(1.0, 2.0, 3.0), Point(-1.0, -2.0, -3.0)],
        colors=[ColorRGBA(0.0, 1.0, 0.0, 1.0)],
        text="Baum \u00fc\u00df",
        mesh_resource="",
        mesh_use_embedded_materials=False,
    )
    return {
        "sensor_msgs/LaserScan": LaserScan(
            header=header(7, "laser"),
            angle_min=-math.pi,
            angle_max=math.pi,
            angle_increment=2 * math.pi / 4,
            time_increment=0.0001,
            scan_time=0.1,
            range_min=0.2,
            range_max=30.0,
            ranges=[1.5, inf, 0.25, 12.0],
            intensities=[47.0, 0.0, 10.0, 3.5],
        ),
        "sensor_msgs/Image": Image(
            header=header(1, "camera"),
            height=2,
            width=3,
            encoding="rgb8",
            is_bigendian=0,
            step=9,
            data=bytes(range(18)),
        ),
        "sensor_msgs/CompressedImage": CompressedImage(
            header=header(2, "camera"), format="jpeg", data=bytes([0xFF, 0xD8, 0xFF, 0xE0, 0, 16, 0xFF, 0xD9])
        ),
        "sensor_msgs/CameraInfo": CameraInfo(
            header=header(4, "camera"),
            height=480,
            width=640,
            distortion_model="plumb_bob",
            D=[-0.25, 0.125, 0.001, -0.002, 0.0],
            K=[600.0, 0.0, 320.0, 0.0, 601.5, 240.0, 0.0, 0.0, 1.0],
            R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P=[600.0, 0.0, 320.0, 0.0, 0.0, 601.5, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x=1,
            binning_y=2,
            roi=RegionOfInterest(x_offset=10, y_offset=20, height=100, width=200, do_rectify=True),
        ),
        "geometry_msgs/Twist": Twist(linear=Vector3(0.5, 0.0, 0.0), angular=Vector3(0.0, 0.0, -0.25)),
        "nav_msgs/Odometry": Odometry(
            header=header(9, "odom"),
            child_frame_id="base_link",
            pose=PoseWithCovariance(
                pose=Pose(position=Point(3.0, 4.0, 0.0), orientation=Quaternion(0.0, 0.0, 0.6, 0.8)),
                covariance=[i * 0.5 for i in range(36)],
            ),
            twist=TwistWithCovariance(
                twist=Twist(linear=Vector3(0.3, 0.0, 0.0), angular=Vector3(0.0, 0.0, 0.1)),
                covariance=[-i * 0.25 for i in range(36)],
            ),
        ),
        "visualization_msgs/MarkerArray": MarkerArray(markers=[marker, Marker()]),
        "visualization_msgs/Marker": marker,
        "std_msgs/String": String(data='{"mode":"track"}'),
        "std_msgs/Header": header(11, "map"),
    }


def main():
    out = {"types": {}, "samples": {}}
    for cls in CLASSES:
        out["types"][cls._type] = {"md5": cls._md5sum, "full_text": cls._full_text}
    for name, msg in samples().items():
        buf = io.BytesIO()
        msg.serialize(buf)
        out["samples"][name] = buf.getvalue().hex()
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
