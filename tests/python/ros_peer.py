"""rospy peer for agrinav's ROS 1 tests and benchmark. Run with /usr/bin/python3 (Debian's ROS modules).

    ros_peer.py drive --out OUT.json --rec STEPS.rec [--scans N] [--camera raw|compressed|none]
        Publishes N synthetic scans (rplidar_ros conventions) on /scan at 10 Hz, each preceded by a
        camera frame, collects /cmd_vel and /agrinav/status, and writes the step recording
        (controller/src/step/recording.rs, v1) of exactly those inputs, so that
        `agrinav ros --replay-recording STEPS.rec` gives the outputs the node must have produced.
    ros_peer.py collect --out OUT.json --seconds S
        Only collects /cmd_vel and /agrinav/status (e.g. while `rosbag play` publishes).
    ros_peer.py bad --count N
        Publishes N std_msgs/String on /scan and N malformed Image on /image_raw (bad messages).
    ros_peer.py bench --out OUT.json --seconds S [--relay]
        Publishes /scan at 10 Hz and a 640x480 rgb8 camera at 30 fps; measures /scan publish to
        /cmd_vel receipt latency. With --relay it also runs a rospy /scan -> /cmd_vel relay
        (the transport baseline) instead of expecting agrinav.
"""

import argparse
import json
import math
import struct
import sys
import threading
import time

import rospy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import CompressedImage, Image, LaserScan
from std_msgs.msg import String

BEAMS = 360
F32 = struct.Struct("<f")


def f32(x):
    """The value a float32 field carries."""
    return F32.unpack(F32.pack(x))[0]


def make_scan(i, stamp):
    """A scan with a post ahead that comes closer step by step and one on the left."""
    inc = 2 * math.pi / BEAMS
    ranges = []
    for b in range(BEAMS):
        a = -math.pi + b * inc
        r = float("inf")
        ahead = 2.5 - 0.05 * i
        if abs(a) < math.radians(4):
            r = ahead / max(math.cos(a), 0.5)
        elif abs(a - 1.2) < math.radians(6):
            r = 1.1
        ranges.append(r)
    msg = LaserScan()
    msg.header.seq = i
    msg.header.stamp = stamp
    msg.header.frame_id = "laser"
    msg.angle_min = -math.pi
    msg.angle_max = math.pi - inc
    msg.angle_increment = inc
    msg.time_increment = 0.0
    msg.scan_time = 0.1
    msg.range_min = 0.15
    msg.range_max = 12.0
    msg.ranges = ranges
    msg.intensities = [47.0 if math.isfinite(r) else 0.0 for r in ranges]
    return msg


def make_rgb(i, w, h):
    """A green track (a vertical band that drifts) on brown soil, rgb8."""
    soil, track = bytes([120, 90, 60]), bytes([40, 170, 60])
    rows = []
    left = w // 2 - w // 8 + (i % 5) * 2
    right = left + w // 4
    row = soil * left + track * (right - left) + soil * (w - right)
    rows = row * h
    return rows


def make_image(i, stamp, w=160, h=120):
    msg = Image()
    msg.header.seq = i
    msg.header.stamp = stamp
    msg.header.frame_id = "camera"
    msg.width, msg.height = w, h
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = 3 * w
    msg.data = make_rgb(i, w, h)
    return msg


def png_rgb(w, h, data):
    """A minimal PNG (stdlib zlib) of rgb8 pixels."""
    import zlib

    raw = b"".join(b"\x00" + data[y * 3 * w:(y + 1) * 3 * w] for y in range(h))

    def chunk(kind, body):
        c = struct.pack(">I", len(body)) + kind + body
        return c + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def stamp_us(stamp):
    return stamp.secs * 1_000_000 + stamp.nsecs // 1000


def rec_scan(msg):
    """Scan record; the node passes no pose (the controller uses its calibrated [lidar] pose)."""
    out = struct.pack("<qddffI", stamp_us(msg.header.stamp), f32(msg.angle_min), f32(msg.angle_increment),
                      msg.range_min, msg.range_max, len(msg.ranges))
    out += struct.pack(f"<{len(msg.ranges)}f", *msg.ranges)
    out += struct.pack("<I", len(msg.intensities)) + struct.pack(f"<{len(msg.intensities)}f", *msg.intensities)
    return out + struct.pack("<Bddd", 0, 0.0, 0.0, 0.0)


def rec_frame(stamp, w, h, data):
    return struct.pack("<qIIIII", stamp_us(stamp), w, h, 3 * w, 1, len(data)) + data


class Collector:
    def __init__(self):
        self.cmd, self.status, self.mask, self.lock = [], [], [], threading.Lock()
        rospy.Subscriber("/cmd_vel", Twist, self.on_cmd, queue_size=1000)
        rospy.Subscriber("/agrinav/status", String, self.on_status, queue_size=1000)
        rospy.Subscriber("/agrinav/track_mask", Image, self.on_mask, queue_size=1000)

    def on_cmd(self, m):
        with self.lock:
            self.cmd.append([m.linear.x, m.angular.z])

    def on_status(self, m):
        with self.lock:
            self.status.append(json.loads(m.data))

    def on_mask(self, m):
        """A summary of the track mask: size, encoding, pixel values, white pixels per column."""
        d = bytes(m.data)
        w = m.width
        cols = [d[x::w].count(255) for x in range(w)] if w else []
        with self.lock:
            self.mask.append({"width": m.width, "height": m.height, "encoding": m.encoding, "step": m.step,
                              "len": len(d), "values": sorted(set(d)), "white_per_column": cols,
                              "stamp_us": stamp_us(m.header.stamp), "frame_id": m.header.frame_id})

    def dump(self, path):
        with self.lock:
            json.dump({"cmd_vel": self.cmd, "status": self.status, "track_mask": self.mask}, open(path, "w"))


def wait_for(pred, timeout_s, what):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            sys.exit(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.02)


def drive(a):
    col = Collector()
    scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=100)
    cam_topic = "/image_raw/compressed" if a.camera == "compressed" else "/image_raw"
    cam_pub = None
    if a.camera != "none":
        cam_pub = rospy.Publisher(cam_topic, CompressedImage if a.camera == "compressed" else Image, queue_size=100)
    n = a.subscribers
    wait_for(lambda: scan_pub.get_num_connections() >= n, 20, f"{n} subscribers of /scan")
    if cam_pub is not None:
        wait_for(lambda: cam_pub.get_num_connections() >= n, 20, f"{n} subscribers of the camera")
    wait_for(lambda: col.cmd, 20, "agrinav to publish /cmd_vel")  # our subscription is connected
    rec = bytearray(b"AGRINAVR" + struct.pack("<I", 1))
    t0 = rospy.Time(1_700_000_000, 0)
    for i in range(a.scans):
        stamp = t0 + rospy.Duration(0, i * 100_000_000)
        present = 1
        frame = b""
        if cam_pub is not None:
            img = make_image(i, stamp - rospy.Duration(0, 20_000_000))
            if a.camera == "compressed":
                c = CompressedImage(header=img.header, format="rgb8; png compressed rgb8",
                                    data=png_rgb(img.width, img.height, img.data))
                cam_pub.publish(c)
            else:
                cam_pub.publish(img)
            frame = rec_frame(img.header.stamp, img.width, img.height, img.data)
            present |= 2
            time.sleep(0.03)
        scan = make_scan(i, stamp)
        scan_pub.publish(scan)
        rec += struct.pack("<qB", stamp_us(stamp), present) + rec_scan(scan) + frame
        time.sleep(a.period_s)
    time.sleep(1.0)
    col.dump(a.out)
    open(a.rec, "wb").write(bytes(rec))


def collect(a):
    col = Collector()
    time.sleep(a.seconds)
    col.dump(a.out)


def bad(a):
    s = rospy.Publisher("/scan", String, queue_size=100)
    im = rospy.Publisher("/image_raw", Image, queue_size=100)
    wait_for(lambda: s.get_num_connections() > 0 and im.get_num_connections() > 0, 20, "agrinav to subscribe")
    for i in range(a.count):
        s.publish(String(data="not a scan %d" % i))
        m = Image(width=100, height=100, encoding="rgb8", step=300, data=b"\x01\x02")  # too short
        im.publish(m)
        time.sleep(0.05)
    time.sleep(0.5)


def bench(a):
    lat, pending, lock = [], {}, threading.Lock()
    seq = [0]

    def on_cmd(_m):
        now = time.perf_counter()
        with lock:
            if pending:
                k = min(pending)
                lat.append(now - pending.pop(k))

    rospy.Subscriber("/cmd_vel", Twist, on_cmd, queue_size=100, tcp_nodelay=True)
    scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=10, tcp_nodelay=True)
    cam_pub = rospy.Publisher("/image_raw", Image, queue_size=10, tcp_nodelay=True)
    if a.relay:
        relay_pub = rospy.Publisher("/cmd_vel", Twist, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber("/scan", LaserScan, lambda m: relay_pub.publish(Twist()), queue_size=10, tcp_nodelay=True)
    wait_for(lambda: scan_pub.get_num_connections() > 0, 20, "a /scan subscriber")
    time.sleep(1.0)
    w, h = 640, 480
    frame = make_rgb(0, w, h)
    stop = time.monotonic() + a.seconds

    def camera():
        i = 0
        while time.monotonic() < stop and not rospy.is_shutdown():
            img = Image(width=w, height=h, encoding="rgb8", step=3 * w, data=frame)
            img.header.stamp = rospy.Time.now()
            cam_pub.publish(img)
            i += 1
            time.sleep(max(0.0, 1 / 30 - 0.002))

    cam = threading.Thread(target=camera, daemon=True)
    cam.start()
    scans = 0
    while time.monotonic() < stop:
        m = make_scan(scans % 40, rospy.Time.now())
        with lock:
            pending[seq[0]] = time.perf_counter()
            seq[0] += 1
        scan_pub.publish(m)
        scans += 1
        time.sleep(0.1)
    cam.join()
    time.sleep(0.5)
    json.dump({"latency_s": lat, "scans": scans}, open(a.out, "w"))


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("drive")
    d.add_argument("--out", required=True)
    d.add_argument("--rec", required=True)
    d.add_argument("--scans", type=int, default=30)
    d.add_argument("--period-s", type=float, default=0.1)
    d.add_argument("--camera", choices=["raw", "compressed", "none"], default="raw")
    d.add_argument("--subscribers", type=int, default=1, help="wait for this many subscribers (agrinav, rosbag)")
    c = sub.add_parser("collect")
    c.add_argument("--out", required=True)
    c.add_argument("--seconds", type=float, required=True)
    b = sub.add_parser("bad")
    b.add_argument("--count", type=int, default=10)
    be = sub.add_parser("bench")
    be.add_argument("--out", required=True)
    be.add_argument("--seconds", type=float, default=20)
    be.add_argument("--relay", action="store_true")
    a = p.parse_args()
    rospy.init_node("agrinav_test_peer", anonymous=True, disable_signals=True)
    {"drive": drive, "collect": collect, "bad": bad, "bench": bench}[a.cmd](a)
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
