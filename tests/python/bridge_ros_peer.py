"""rospy side of the `agrinav bridge` test. Run with /usr/bin/python3 (Debian's ROS modules).

    bridge_ros_peer.py --out OUT.json --ready READY --jpeg FILE.jpg --seconds S [--listen-only]

Publishes 5 LaserScans on /scan, 3 rgb8 Images on /image_raw, 3 JPEG CompressedImages on
/image_raw/compressed and one malformed Image (data too short), all with frame_id "peer";
records what arrives on /cmd_vel, /scan, /image_raw and /image_raw/compressed from others. Writes
READY once the bridge is connected, so the LCM side can start publishing.
"""

import argparse
import json
import math
import threading
import time

import rospy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CompressedImage, Image, LaserScan

N_SCANS, N_RAW, N_JPEG = 5, 3, 3
BEAMS = 16


def scan(i):
    m = LaserScan()
    m.header.seq = i
    m.header.stamp = rospy.Time(1_700_000_100 + i, 250_000_000 + i * 1000)
    m.header.frame_id = "peer"
    inc = 2 * math.pi / BEAMS
    m.angle_min, m.angle_max, m.angle_increment = -math.pi, math.pi - inc, inc
    m.scan_time, m.range_min, m.range_max = 0.1, 0.15, 12.0
    # no return (+inf), too near, too far, NaN, and ordinary ranges
    m.ranges = [float("inf"), 0.1, 13.0, float("nan")] + [0.5 + 0.25 * k + i for k in range(BEAMS - 4)]
    m.intensities = [float(k + i) for k in range(BEAMS)]
    return m


def raw(i, w=8, h=4):
    m = Image()
    m.header.stamp = rospy.Time(1_700_000_200 + i, 0)
    m.header.frame_id = "peer"
    m.width, m.height, m.encoding, m.step = w, h, "rgb8", 3 * w
    m.data = bytes((x * 7 + i) % 256 for x in range(3 * w * h))
    return m


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--out", required=True)
    p.add_argument("--ready", required=True)
    p.add_argument("--jpeg", required=True)
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--listen-only", action="store_true", help="publish nothing, only record")
    a = p.parse_args()
    rospy.init_node("bridge_peer", anonymous=True, disable_signals=True)
    got = {"cmd_vel": [], "scan": [], "image_raw": [], "compressed": []}
    lock = threading.Lock()

    def keep(key, conv):
        def cb(m):
            if getattr(getattr(m, "header", None), "frame_id", "") == "peer":
                return  # our own publication
            with lock:
                got[key].append(conv(m))
        return cb

    def hdr(m):
        return {"stamp_us": m.header.stamp.secs * 1_000_000 + m.header.stamp.nsecs // 1000,
                "frame_id": m.header.frame_id}

    subs = [
        rospy.Subscriber("/cmd_vel", Twist, keep("cmd_vel", lambda m: [m.linear.x, m.angular.z, m.linear.y,
                                                                         m.linear.z, m.angular.x, m.angular.y])),
        rospy.Subscriber("/scan", LaserScan, keep("scan", lambda m: dict(
            hdr(m), angle_min=m.angle_min, angle_max=m.angle_max, angle_increment=m.angle_increment,
            range_min=m.range_min, range_max=m.range_max, ranges=list(m.ranges), intensities=list(m.intensities)))),
        rospy.Subscriber("/image_raw", Image, keep("image_raw", lambda m: dict(
            hdr(m), width=m.width, height=m.height, encoding=m.encoding, step=m.step, data=list(m.data)))),
        rospy.Subscriber("/image_raw/compressed", CompressedImage, keep("compressed", lambda m: dict(
            hdr(m), format=m.format, data=list(m.data)))),
    ]
    scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=100)
    raw_pub = rospy.Publisher("/image_raw", Image, queue_size=100)
    jpg_pub = rospy.Publisher("/image_raw/compressed", CompressedImage, queue_size=100)
    t0 = time.monotonic()
    pubs = [] if a.listen_only else [scan_pub, raw_pub, jpg_pub]
    while not (all(p.get_num_connections() >= 1 for p in pubs) and subs[0].get_num_connections() >= 1):
        if time.monotonic() - t0 > 20:
            raise SystemExit("timed out waiting for the bridge to connect")
        time.sleep(0.05)
    time.sleep(0.5)
    open(a.ready, "w").write("ready")
    jpeg = open(a.jpeg, "rb").read()
    for i in range(0 if a.listen_only else N_SCANS):
        scan_pub.publish(scan(i))
        time.sleep(0.05)
    for i in range(0 if a.listen_only else N_RAW):
        raw_pub.publish(raw(i))
        time.sleep(0.05)
    if not a.listen_only:
        bad = raw(9)
        bad.data = bad.data[:5]
        raw_pub.publish(bad)
    for i in range(0 if a.listen_only else N_JPEG):
        c = CompressedImage(format="jpeg", data=jpeg)
        c.header.stamp = rospy.Time(1_700_000_300 + i, 0)
        c.header.frame_id = "peer"
        jpg_pub.publish(c)
        time.sleep(0.05)
    while time.monotonic() - t0 < a.seconds:
        time.sleep(0.05)
    with lock:
        json.dump(got, open(a.out, "w"))
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
