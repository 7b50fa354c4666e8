"""One real-peer LCM session with agrinav, run INSIDE a private network namespace (the pytest
tests start it with `unshare -n` after bringing lo up and routing 224.0.0.0/4 to it).

    lcm_session.py live   --agrinav BIN --types DIR --log LOG --out JSON
    lcm_session.py replay --agrinav BIN --types DIR --log LOG --out JSON

live:   lcm-logger records everything; a Python publisher (PyPI lcm, Debian `lcm-gen -p` types)
        sends bot_core scans at 10 Hz and camera frames (RGB, BGR, GRAY, MJPEG) at ~30 fps plus
        one malformed message per channel; a Python subscriber decodes agrinav's command, status
        and obstacles; then scans stop (agrinav must stop the robot) and agrinav gets SIGTERM
        (it must publish a final zero command and exit 0).
replay: lcm-logplayer plays the scan and camera channels of LOG into a fresh agrinav; the
        subscriber records its outputs.
"""

import argparse
import io
import json
import math
import signal
import subprocess
import sys
import threading
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
N_BEAMS = 720


def scan_msg(bot_core, i):
    m = bot_core.planar_lidar_t()
    m.utime = 1_700_000_000_000_000 + i * 100_000
    m.rad0 = -math.pi
    m.radstep = 2 * math.pi / N_BEAMS
    ranges = []
    for k in range(N_BEAMS):
        a = m.rad0 + k * m.radstep
        # One 0.5 m wide obstacle 1.2 m ahead, slightly left; open field (6 m) elsewhere.
        ranges.append(1.2 if 0.05 <= a <= 0.45 else 6.0)
    m.nranges, m.ranges = N_BEAMS, ranges
    m.nintensities, m.intensities = 0, []
    return m


def frame_pixels(w, h):
    """A brownish ground with a dark green guide strip in the middle (RGB rows)."""
    rows = []
    for y in range(h):
        row = bytearray()
        for x in range(w):
            if abs(x - w // 2) < w // 10:
                row += bytes((30, 110, 40))
            else:
                row += bytes((150, 120, 90))
        rows.append(bytes(row))
    return rows


def image_msgs(bot_core, w, h):
    from PIL import Image

    rgb_rows = frame_pixels(w, h)
    rgb = b"".join(rgb_rows)
    out = []
    fmt = bot_core.image_t
    m = bot_core.image_t()
    m.width, m.height, m.row_stride, m.pixelformat = w, h, 3 * w, fmt.PIXEL_FORMAT_RGB
    m.size, m.data, m.nmetadata, m.metadata = len(rgb), rgb, 0, []
    out.append(m)
    bgr = bytes(b for i in range(0, len(rgb), 3) for b in (rgb[i + 2], rgb[i + 1], rgb[i]))
    m = bot_core.image_t()
    m.width, m.height, m.row_stride, m.pixelformat = w, h, 3 * w, fmt.PIXEL_FORMAT_BGR
    m.size, m.data, m.nmetadata, m.metadata = len(bgr), bgr, 0, []
    out.append(m)
    img = Image.frombytes("RGB", (w, h), rgb)
    gray = img.convert("L").tobytes()
    m = bot_core.image_t()
    m.width, m.height, m.row_stride, m.pixelformat = w, h, w, fmt.PIXEL_FORMAT_GRAY
    m.size, m.data, m.nmetadata, m.metadata = len(gray), gray, 0, []
    out.append(m)
    buf = io.BytesIO()
    img.save(buf, format="JPEG", quality=90)
    jpg = buf.getvalue()
    m = bot_core.image_t()
    m.width, m.height, m.row_stride, m.pixelformat = w, h, 0, fmt.PIXEL_FORMAT_MJPEG
    m.size, m.data, m.nmetadata, m.metadata = len(jpg), jpg, 0, []
    out.append(m)
    return out


class Subscriber:
    """Collects agrinav's outputs, decoded with lcm-gen -p types, with receive times."""

    def __init__(self, agrinav):
        self.lc = lcm.LCM(URL)
        self.agrinav = agrinav
        self.events = []
        self.lock = threading.Lock()
        self.stop = False
        for ch in ("AGRINAV_CMD", "AGRINAV_STATUS", "AGRINAV_OBSTACLES"):
            self.lc.subscribe(ch, self.on_msg)
        self.thread = threading.Thread(target=self.loop, daemon=True)
        self.thread.start()

    def on_msg(self, channel, data):
        t = time.monotonic()
        a = self.agrinav
        if channel == "AGRINAV_CMD":
            m = a.drive_command_t.decode(data)
            rec = {"v": m.v_mps, "w": m.omega_radps, "mode": m.mode, "utime": m.utime,
                   "lw": m.left_wheel_radps, "rw": m.right_wheel_radps,
                   "lrpm": m.left_wheel_rpm, "rrpm": m.right_wheel_rpm}
        elif channel == "AGRINAV_STATUS":
            m = a.status_t.decode(data)
            rec = {k: getattr(m, k) for k in m.__slots__}
        else:
            m = a.obstacle_list_t.decode(data)
            rec = {"utime": m.utime, "scan_utime": m.scan_utime,
                   "obstacles": [[o.x_m, o.y_m, o.danger_radius_m, o.diameter_m, o.point_count] for o in m.obstacles]}
        with self.lock:
            self.events.append({"t": t, "channel": channel, "msg": rec})

    def loop(self):
        while not self.stop:
            self.lc.handle_timeout(50)

    def close(self):
        self.stop = True
        self.thread.join(timeout=2)


def start_agrinav(binary, *extra):
    proc = subprocess.Popen([binary, "lcm", "--url", URL, *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(0.5)
    assert proc.poll() is None, proc.stderr.read()
    return proc


def stop_agrinav(proc, sub):
    t_sig = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=10)
    time.sleep(0.3)
    return {"rc": proc.returncode, "stdout": out, "stderr": err[-4000:], "t_sigterm": t_sig}


def live(args, bot_core, agrinav):
    logger = subprocess.Popen(["lcm-logger", f"--lcm-url={URL}", "-f", "-q", args.log])
    time.sleep(0.3)
    proc = start_agrinav(args.agrinav, *(["--record", args.record] if args.record else []))
    sub = Subscriber(agrinav)
    pub = lcm.LCM(URL)
    images = image_msgs(bot_core, 160, 120)
    t_start = time.monotonic()
    n_scans = 30
    scans_sent = []
    next_scan = t_start
    next_img, img_i = t_start, 0
    i = 0
    while i < n_scans:
        now = time.monotonic()
        if now >= next_scan:
            pub.publish("LIDAR", scan_msg(bot_core, i).encode())
            scans_sent.append(now)
            i += 1
            next_scan += 0.1
            if i == 10:
                pub.publish("LIDAR", b"\x00garbage")
                pub.publish("CAMERA", b"\x01garbage")
        if now >= next_img:
            pub.publish("CAMERA", images[img_i % len(images)].encode())
            img_i += 1
            next_img += 1 / 30
        time.sleep(0.002)
    t_scans_end = time.monotonic()
    time.sleep(1.2)  # no scans: agrinav must stop the robot
    result = stop_agrinav(proc, sub)
    sub.close()
    logger.send_signal(signal.SIGINT)
    logger.wait(timeout=10)
    result.update({"events": sub.events, "t_start": t_start, "t_scans_end": t_scans_end,
                   "scans_sent": scans_sent, "images_sent": img_i})
    return result


def replay(args, agrinav):
    proc = start_agrinav(args.agrinav)
    sub = Subscriber(agrinav)
    t_start = time.monotonic()
    subprocess.run(["lcm-logplayer", "-l", URL, "-e", "^(LIDAR|CAMERA)$", args.log], check=True, timeout=60,
                   stdout=subprocess.DEVNULL)
    t_scans_end = time.monotonic()
    time.sleep(1.2)
    result = stop_agrinav(proc, sub)
    sub.close()
    # The outputs the live session logged, for comparison.
    logged = []
    for ev in lcm.EventLog(args.log, "r"):
        if ev.channel == "AGRINAV_OBSTACLES":
            m = agrinav.obstacle_list_t.decode(ev.data)
            logged.append([[o.x_m, o.y_m, o.danger_radius_m, o.diameter_m, o.point_count] for o in m.obstacles])
    result.update({"events": sub.events, "t_start": t_start, "t_scans_end": t_scans_end, "logged_obstacles": logged})
    return result


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["live", "replay"])
    ap.add_argument("--agrinav", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--log", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--record", help="live: agrinav lcm --record FILE.mcap")
    args = ap.parse_args()
    sys.path.insert(0, args.types)
    import agrinav
    import bot_core

    result = live(args, bot_core, agrinav) if args.mode == "live" else replay(args, agrinav)
    with open(args.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
