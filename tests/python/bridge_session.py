"""One `agrinav bridge` session with real peers on both buses, run INSIDE a private network
namespace (the test starts it with `unshare -n`, lo up, 224.0.0.0/4 routed to lo):

    bridge_session.py --agrinav BIN --types DIR --tmp DIR --out JSON

ROS: Debian rosmaster on 127.0.0.1 and a rospy peer (bridge_ros_peer.py, /usr/bin/python3).
LCM: PyPI lcm on udpm with `lcm-gen -p` types. The session publishes drive commands, one scan,
one GRAY and one MJPEG image and a malformed message per channel on LCM while the rospy peer
publishes scans and images on ROS; everything seen on LCM is recorded. Then rosmaster restarts,
the bridge must register again and a second peer receives two more commands; the bridge gets
SIGINT.
"""

import argparse
import io
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
PEER = pathlib.Path(__file__).with_name("bridge_ros_peer.py")
CMDS = [(0.1, -0.05), (0.2, 0.0), (0.3, 0.25), (0.0, 0.0)]
CMDS_AFTER_RESTART = [(0.11, 0.22), (0.33, -0.44)]


def wait_port(port, timeout=15):
    t0 = time.monotonic()
    while True:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        if time.monotonic() - t0 > timeout:
            raise SystemExit("rosmaster did not start")
        time.sleep(0.05)


def wait_file(path, timeout, what, procs):
    t0 = time.monotonic()
    while not pathlib.Path(path).exists():
        for p, name in procs:
            if p.poll() is not None:
                raise SystemExit(f"{name} exited ({p.returncode}) while waiting for {what}")
        if time.monotonic() - t0 > timeout:
            raise SystemExit(f"timed out waiting for {what}")
        time.sleep(0.05)


def jpeg_bytes(w=16, h=8):
    from PIL import Image

    img = Image.frombytes("RGB", (w, h), bytes((x * 5) % 256 for x in range(3 * w * h)))
    buf = io.BytesIO()
    img.save(buf, format="JPEG", quality=90)
    return buf.getvalue()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--agrinav", required=True)
    ap.add_argument("--types", required=True)
    ap.add_argument("--tmp", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    sys.path.insert(0, a.types)
    import agrinav
    import bot_core

    tmp = pathlib.Path(a.tmp)
    env = dict(os.environ, ROS_MASTER_URI="http://127.0.0.1:11311", ROS_IP="127.0.0.1",
               ROS_HOME=str(tmp / "roshome"), ROS_LOG_DIR=str(tmp / "roslog"), PYTHONUNBUFFERED="1")
    env.pop("ROS_HOSTNAME", None)
    logs = {n: open(tmp / f"{n}.log", "w") for n in ("master", "peer", "bridge_err")}
    procs = []
    lcm_seen, lock = [], threading.Lock()
    lc = lcm.LCM(URL)

    def on_msg(channel, data):
        with lock:
            lcm_seen.append((channel, data))

    for ch in ("LIDAR", "CAMERA"):
        lc.subscribe(ch, on_msg)
    stop = threading.Event()

    def loop():
        while not stop.is_set():
            lc.handle_timeout(50)

    threading.Thread(target=loop, daemon=True).start()
    jpg_path = tmp / "peer.jpg"
    jpg_path.write_bytes(jpeg_bytes())
    result = {}
    try:
        master = subprocess.Popen(["rosmaster", "--core", "-p", "11311"], env=env, stdout=logs["master"],
                                  stderr=subprocess.STDOUT)
        procs.append((master, "rosmaster"))
        wait_port(11311)
        bridge = subprocess.Popen([a.agrinav, "bridge", "--lcm-url", URL], env=env, stdout=subprocess.PIPE,
                                  stderr=logs["bridge_err"], text=True)
        procs.append((bridge, "agrinav bridge"))
        ready = tmp / "ready"
        peer = subprocess.Popen(["/usr/bin/python3", PEER, "--out", tmp / "peer.json", "--ready", ready,
                                 "--jpeg", jpg_path, "--seconds", "8"], env=env, stdout=logs["peer"],
                                stderr=subprocess.STDOUT)
        procs.append((peer, "rospy peer"))
        wait_file(ready, 30, "the rospy peer to see the bridge", procs)
        pub = lcm.LCM(URL)
        sent = {"cmds": CMDS}
        for v, w in CMDS:
            c = agrinav.drive_command_t()
            c.utime, c.v_mps, c.omega_radps, c.mode = 1, v, w, agrinav.drive_command_t.MODE_TRACK
            pub.publish("AGRINAV_CMD", c.encode())
            time.sleep(0.05)
        s = bot_core.planar_lidar_t()
        s.utime, s.rad0, s.radstep = 1_700_000_400_123_456, -1.5, 0.5
        s.ranges = [0.0, 1.0, 2.5, -1.0, 4.0, 0.0, 6.5]
        s.nranges = len(s.ranges)
        s.intensities, s.nintensities = [], 0
        pub.publish("LIDAR", s.encode())
        sent["scan"] = {"utime": s.utime, "rad0": s.rad0, "radstep": s.radstep, "ranges": s.ranges}
        time.sleep(0.05)
        g = bot_core.image_t()
        g.utime, g.width, g.height, g.row_stride = 1_700_000_500_000_000, 4, 3, 4
        g.pixelformat = bot_core.image_t.PIXEL_FORMAT_GRAY
        g.data = bytes(range(10, 22))
        g.size, g.nmetadata, g.metadata = len(g.data), 0, []
        pub.publish("CAMERA", g.encode())
        sent["gray"] = {"utime": g.utime, "data": list(g.data)}
        time.sleep(0.05)
        j = bot_core.image_t()
        jpg = jpeg_bytes(24, 12)
        j.utime, j.width, j.height, j.row_stride = 1_700_000_600_000_000, 24, 12, 0
        j.pixelformat = bot_core.image_t.PIXEL_FORMAT_MJPEG
        j.data, j.size, j.nmetadata, j.metadata = jpg, len(jpg), 0, []
        pub.publish("CAMERA", j.encode())
        sent["mjpeg"] = {"utime": j.utime, "data": list(jpg)}
        for ch in ("LIDAR", "CAMERA", "AGRINAV_CMD"):
            pub.publish(ch, b"\x00\x01garbage")
        sent["peer_jpeg"] = list(jpg_path.read_bytes())
        peer.wait(timeout=40)
        result["peer_rc"] = peer.returncode
        # The master restarts: the bridge must register again, and commands flow to a new peer.
        master.send_signal(signal.SIGINT)
        master.wait(timeout=10)
        procs.remove((master, "rosmaster"))
        time.sleep(1.5)
        master = subprocess.Popen(["rosmaster", "--core", "-p", "11311"], env=env, stdout=logs["master"],
                                  stderr=subprocess.STDOUT)
        procs.append((master, "rosmaster (restarted)"))
        wait_port(11311)
        t0 = time.monotonic()
        while "/agrinav_bridge" not in subprocess.run(["rostopic", "info", "/cmd_vel"], env=env, capture_output=True,
                                                       text=True, timeout=20).stdout:
            if time.monotonic() - t0 > 30:
                raise SystemExit("the bridge did not register again with the restarted master")
            time.sleep(0.3)
        ready2 = tmp / "ready2"
        peer2 = subprocess.Popen(["/usr/bin/python3", PEER, "--out", tmp / "peer2.json", "--ready", ready2,
                                  "--jpeg", jpg_path, "--seconds", "5", "--listen-only"], env=env,
                                 stdout=logs["peer"], stderr=subprocess.STDOUT)
        procs.append((peer2, "rospy peer 2"))
        wait_file(ready2, 30, "the second rospy peer to see the bridge",
                  [(peer2, "rospy peer 2"), (bridge, "agrinav bridge"), (master, "rosmaster (restarted)")])
        for v, w in CMDS_AFTER_RESTART:
            c = agrinav.drive_command_t()
            c.utime, c.v_mps, c.omega_radps, c.mode = 2, v, w, agrinav.drive_command_t.MODE_TRACK
            pub.publish("AGRINAV_CMD", c.encode())
            time.sleep(0.05)
        sent["cmds_after_restart"] = CMDS_AFTER_RESTART
        peer2.wait(timeout=40)
        result["peer2_rc"] = peer2.returncode
        result["ros_after_restart"] = json.loads((tmp / "peer2.json").read_text())
        time.sleep(0.5)
        t_sig = time.monotonic()
        bridge.send_signal(signal.SIGINT)
        out, _ = bridge.communicate(timeout=10)
        result.update(bridge_rc=bridge.returncode, bridge_stop_s=time.monotonic() - t_sig,
                      counters=json.loads(out.strip().splitlines()[-1]) if out.strip() else None)
        result["sent"] = sent
        result["ros"] = json.loads((tmp / "peer.json").read_text()) if (tmp / "peer.json").exists() else None
    finally:
        stop.set()
        for p, _ in reversed(procs):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=5)
    lidar, camera = [], []
    with lock:
        for ch, data in lcm_seen:
            if ch == "LIDAR":
                try:
                    m = bot_core.planar_lidar_t.decode(data)
                except ValueError:
                    continue
                lidar.append({"utime": m.utime, "rad0": m.rad0, "radstep": m.radstep, "ranges": list(m.ranges),
                              "intensities": list(m.intensities), "nranges": m.nranges})
            else:
                try:
                    m = bot_core.image_t.decode(data)
                except ValueError:
                    continue
                camera.append({"utime": m.utime, "width": m.width, "height": m.height, "row_stride": m.row_stride,
                               "pixelformat": m.pixelformat, "size": m.size, "data": list(m.data)})
    result["lcm"] = {"LIDAR": lidar, "CAMERA": camera}
    result["bridge_log"] = (tmp / "bridge_err.log").read_text()[-4000:]
    result["peer_log"] = (tmp / "peer.log").read_text()[-4000:]
    with open(a.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
