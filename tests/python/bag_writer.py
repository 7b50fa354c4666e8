"""Writes a ROS 1 bag with Debian's `rosbag` Python API (run with /usr/bin/python3): LaserScans
on /scan at 10 Hz (one 0.4 rad wide obstacle 1.2 m away, open field at 6 m elsewhere), camera
frames (raw rgb8 Images, or CompressedImages from a given JPEG), a recorded /cmd_vel 20 ms after
each scan and /odom.

    bag_writer.py OUT.bag --scans N [--jpeg FILE] [--cmd-v V] [--no-odom]

Times are exact integers of nanoseconds: scan i at T0 + i * 100 ms, its frame 5 ms before.
"""

import argparse
import math

import rosbag
import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CompressedImage, Image, LaserScan

N_BEAMS = 720
T0_S = 1_700_000_000


def scan(i, t):
    m = LaserScan()
    m.header.seq = i
    m.header.stamp = t
    m.header.frame_id = "laser"
    m.angle_min = -math.pi
    m.angle_increment = 2 * math.pi / N_BEAMS
    m.angle_max = m.angle_min + m.angle_increment * (N_BEAMS - 1)
    m.range_min, m.range_max = 0.15, 30.0
    m.ranges = [1.2 if 0.05 <= m.angle_min + k * m.angle_increment <= 0.45 else 6.0 for k in range(N_BEAMS)]
    return m


def image(t, w=160, h=120):
    m = Image()
    m.header.stamp = t
    m.header.frame_id = "camera"
    m.width, m.height, m.encoding, m.step = w, h, "rgb8", 3 * w
    row = b"".join(bytes((30, 110, 40)) if abs(x - w // 2) < w // 10 else bytes((150, 120, 90)) for x in range(w))
    m.data = row * h
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--scans", type=int, default=30)
    ap.add_argument("--jpeg")
    ap.add_argument("--cmd-v", type=float, default=0.1)
    ap.add_argument("--no-odom", action="store_true")
    a = ap.parse_args()
    jpeg = open(a.jpeg, "rb").read() if a.jpeg else None
    with rosbag.Bag(a.out, "w") as bag:
        for i in range(a.scans):
            t = rospy.Time(T0_S + i // 10, (i % 10) * 100_000_000)
            if jpeg is None:
                bag.write("/camera/image_raw", image(t), t - rospy.Duration(0, 5_000_000))
            else:
                c = CompressedImage()
                c.header.stamp, c.format, c.data = t, "jpeg", jpeg
                bag.write("/camera/image_raw/compressed", c, t - rospy.Duration(0, 5_000_000))
            if not a.no_odom:
                o = Odometry()
                o.header.stamp = t
                o.twist.twist.linear.x = a.cmd_v
                bag.write("/odom", o, t - rospy.Duration(0, 2_000_000))
            bag.write("/scan", scan(i, t), t)
            cmd = Twist()
            cmd.linear.x = a.cmd_v
            bag.write("/cmd_vel", cmd, t + rospy.Duration(0, 20_000_000))


if __name__ == "__main__":
    main()
