"""`agrinav ros` against real ROS 1 peers: Debian's rosmaster, rospy (/usr/bin/python3), rostopic,
rosbag. The expected /cmd_vel values come from the controller itself, replaying the very inputs the
rospy peer published (`agrinav ros --replay-recording`, the step recording format)."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import time

import pytest

from conftest import BIN, ROOT, run_agrinav

PEER = pathlib.Path(__file__).with_name("ros_peer.py")
ROS_PY = "/usr/bin/python3"


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Procs:
    """Every process a test starts; all are stopped (SIGINT, then SIGKILL) at the end."""

    def __init__(self, env, tmp):
        self.env, self.tmp, self.procs = env, tmp, []

    def start(self, args, name):
        log = open(self.tmp / f"{name}.log", "w")
        p = subprocess.Popen([str(a) for a in args], env=self.env, stdout=log, stderr=subprocess.STDOUT,
                             start_new_session=True)
        self.procs.append((p, name))
        return p

    def run(self, args, name, timeout=90):
        p = self.start(args, name)
        try:
            rc = p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{name} did not finish within {timeout} s:\n{self.log(name)}")
        assert rc == 0, f"{name} failed ({rc}):\n{self.log(name)}"

    def log(self, name):
        return (self.tmp / f"{name}.log").read_text()

    def stop(self, p, timeout=10):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        return p.returncode

    def close(self):
        for p, _ in reversed(self.procs):
            self.stop(p, timeout=5)


@pytest.fixture
def ros(tmp_path):
    port = free_port()
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=str(tmp_path / "roshome"),
               ROS_LOG_DIR=str(tmp_path / "roslog"), PYTHONUNBUFFERED="1")
    env.pop("ROS_HOSTNAME", None)
    procs = Procs(env, tmp_path)
    procs.port = port
    procs.master = start_master(procs, port)
    yield procs
    procs.close()


def start_master(procs, port, name="master"):
    m = procs.start(["rosmaster", "--core", "-p", port], name)
    deadline = time.monotonic() + 15
    while True:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return m
        assert time.monotonic() < deadline, "rosmaster did not start"
        time.sleep(0.05)


def start_agrinav(ros, *extra, name="agrinav"):
    return ros.start([BIN, "ros", "--print-counters", *extra], name)


def stop_agrinav(ros, p, name="agrinav"):
    rc = ros.stop(p)
    assert rc == 0, f"agrinav ros exited {rc}:\n{ros.log(name)}"
    lines = [l for l in ros.log(name).splitlines() if l.startswith("{")]
    return json.loads(lines[-1])


def replay(rec):
    out = run_agrinav("ros", "--replay-recording", rec).stdout
    return [json.loads(l) for l in out.splitlines()]


def contains_run(haystack, needle):
    n = len(needle)
    return any(haystack[i:i + n] == needle for i in range(len(haystack) - n + 1))


def expected_cmds(rec):
    return [[s["linear_mps"], s["angular_radps"]] for s in replay(rec)]


@pytest.mark.parametrize("camera", ["raw", "compressed"])
def test_cmd_vel_equals_controller_outputs_for_the_same_inputs(ros, tmp_path, camera):
    extra = ["--image-topic", "/image_raw/compressed", "--compressed", "true"] if camera == "compressed" else []
    node = start_agrinav(ros, *extra)
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 25, "--camera", camera], "peer")
    counters = stop_agrinav(ros, node)
    got = json.loads(out.read_text())
    offline = replay(rec)
    want = [[s["linear_mps"], s["angular_radps"]] for s in offline]
    assert len(want) == 25
    assert contains_run(got["cmd_vel"], want), f"cmd_vel {got['cmd_vel']} lacks the controller's {want}"
    assert counters["scans"] == 25 and counters["steps"] == 25
    assert counters["frames"] == 25 and counters["bad_frames"] == 0
    # every controller output (mode, reason, obstacles, intervals, vision, faults) reported on
    # /agrinav/status equals the offline step on the same inputs
    live = [s["controller"] for s in got["status"] if "controller" in s]
    assert live == [s["outputs"] for s in offline]


def test_rosbag_of_a_run_plays_back_into_agrinav_with_the_same_outputs(ros, tmp_path):
    bag = tmp_path / "run.bag"
    node = start_agrinav(ros)
    # rosbag's recorder refuses to record (and drops its subscriptions, so the peer waits for it
    # in vain) when the disk has less than --min-space free, 1 GB by default: this bag is < 2 MB.
    # (`--` passes the option to the C++ recorder; Debian's `rosbag record` front end lacks it.)
    recorder = ros.start(["rosbag", "record", "-O", bag, "/scan", "/image_raw", "/cmd_vel", "--",
                          "--min-space", "20M"], "record")
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 20, "--subscribers", 2], "peer")
    ros.stop(recorder)
    stop_agrinav(ros, node)
    first = json.loads(out.read_text())
    offline = replay(rec)
    want = [[s["linear_mps"], s["angular_radps"]] for s in offline]
    assert contains_run(first["cmd_vel"], want)
    assert [s["controller"] for s in first["status"] if "controller" in s] == [s["outputs"] for s in offline]

    node2 = start_agrinav(ros, name="agrinav2")
    time.sleep(1.5)
    collector = ros.start([ROS_PY, PEER, "collect", "--out", tmp_path / "play.json", "--seconds", 9], "collect")
    time.sleep(1.5)
    # only the inputs: the recorded /cmd_vel stays in the bag
    # (-d: wait after advertising so that agrinav is connected before the first message)
    ros.run(["rosbag", "play", "-q", "-d", "1", bag, "--topics", "/scan", "/image_raw"], "play", timeout=60)
    assert collector.wait(timeout=30) == 0, ros.log("collect")
    counters = stop_agrinav(ros, node2, name="agrinav2")
    played = json.loads((tmp_path / "play.json").read_text())
    assert counters["scans"] == 20
    assert contains_run(played["cmd_vel"], want), f"playback gave {played['cmd_vel']}, the live run {want}"
    live = [s["controller"] for s in played["status"] if "controller" in s]
    assert live == [s["outputs"] for s in offline]


def test_eroded_track_mask_is_published_as_mono8_where_the_track_is(ros, tmp_path):
    node = start_agrinav(ros)
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 10, "--camera", "raw"], "peer")
    stop_agrinav(ros, node)
    masks = json.loads(out.read_text())["track_mask"]
    # one mask per step that had a new frame (every step here), stamped like the step's scan
    assert len(masks) == 10, len(masks)
    stamps = [s["time_us"] for s in json.loads(out.read_text())["status"] if "time_us" in s]
    assert [m["stamp_us"] for m in masks] == stamps[-10:]
    for i, m in enumerate(masks):
        assert (m["width"], m["height"], m["step"], m["len"]) == (160, 120, 160, 160 * 120)
        assert m["encoding"] == "mono8" and m["frame_id"] == "base_link"
        assert m["values"] == [0, 255]
        # the peer's green band spans columns [left, left + 40) of frame i (ros_peer.make_rgb)
        left = 160 // 2 - 160 // 8 + (i % 5) * 2
        cols = m["white_per_column"]
        inside = sum(cols[left:left + 40])
        outside = sum(cols) - inside
        assert outside == 0, (i, cols)
        # erosion eats the band's edges, not its middle: the centre columns are white top to bottom
        assert cols[left + 20] == 120 and cols[left + 19] == 120, (i, cols)
        assert inside >= 0.4 * 40 * 120, (i, inside)


def test_private_parameters_override_topics_and_controller_config(ros, tmp_path):
    def rosparam(*args):
        subprocess.run(["rosparam", *map(str, args)], env=ros.env, check=True, timeout=20)

    rosparam("set", "/agrinav/odom_topic", "/wheel/odom")
    rosparam("set", "/agrinav/controller/control/max_speed_mps", 0.05)
    rosparam("set", "/agrinav/controller/control/cruise_speed_mps", 0.04)
    # the command line says 0.5 m/s; the parameter server wins
    node = start_agrinav(ros, "--set", "control.max_speed_mps=0.5")
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 12, "--camera", "raw"], "peer")
    info = subprocess.run(["rostopic", "info", "/wheel/odom"], env=ros.env, capture_output=True, text=True,
                          timeout=20).stdout
    stop_agrinav(ros, node)
    assert "/agrinav" in info, info
    got = json.loads(out.read_text())["cmd_vel"]
    slow = run_agrinav("ros", "--replay-recording", rec, "--set", "control.max_speed_mps=0.05",
                       "--set", "control.cruise_speed_mps=0.04").stdout
    want = [[s["linear_mps"], s["angular_radps"]] for s in map(json.loads, slow.splitlines())]
    assert contains_run(got, want), f"cmd_vel {got} is not the 0.05 m/s controller's {want}"
    assert max(v for v, _ in want) > 0.0 and max(v for v, _ in got) <= 0.05
    # with the command line's 0.5 m/s the same inputs give other commands
    assert expected_cmds(rec) != want


def test_unknown_private_parameter_is_a_clear_error(ros):
    subprocess.run(["rosparam", "set", "/agrinav/scan_topc", "/x"], env=ros.env, check=True, timeout=20)
    p = subprocess.run([BIN, "ros", "--duration-s", "5"], env=ros.env, capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "unknown parameter ~scan_topc" in p.stderr, p.stderr


def test_bad_messages_are_counted_not_fatal_and_stale_scan_zeroes_cmd_vel(ros, tmp_path):
    node = start_agrinav(ros, "--scan-stale-ms", 300)
    ros.run([ROS_PY, PEER, "bad", "--count", 8], "bad")
    # the node is alive and still steps on good scans afterwards
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 10, "--camera", "none"], "peer")
    echo = subprocess.run(["rostopic", "echo", "-n", "3", "/cmd_vel"], env=ros.env, capture_output=True, text=True,
                          timeout=30)
    counters = stop_agrinav(ros, node)
    assert counters["bad_scans"] == 8 and counters["bad_frames"] == 8
    assert counters["scans"] == 10
    assert contains_run(json.loads(out.read_text())["cmd_vel"], expected_cmds(rec))
    # after the last scan the watchdog sends zero commands (rostopic echo, another real peer)
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout.count("x: 0.0") >= 3 and "linear" in echo.stdout
    assert counters["stale_zero_cmds"] > 0


def test_node_reconnects_after_the_master_restarts_and_stops_with_zero(ros, tmp_path):
    node = start_agrinav(ros)
    deadline = time.monotonic() + 20
    while "/agrinav" not in subprocess.run(["rosnode", "list"], env=ros.env, capture_output=True,
                                          text=True, timeout=20).stdout:
        assert time.monotonic() < deadline, ros.log("agrinav")
        time.sleep(0.2)
    ros.stop(ros.master)
    time.sleep(1.5)
    ros.master = start_master(ros, ros.port, name="master2")
    deadline = time.monotonic() + 30
    while True:
        info = subprocess.run(["rostopic", "info", "/scan"], env=ros.env, capture_output=True, text=True, timeout=20)
        if "/agrinav" in info.stdout:
            break
        assert time.monotonic() < deadline, f"agrinav did not re-register:\n{ros.log('agrinav')}"
        time.sleep(0.3)
    out, rec = tmp_path / "drive.json", tmp_path / "steps.rec"
    ros.run([ROS_PY, PEER, "drive", "--out", out, "--rec", rec, "--scans", 10, "--camera", "none"], "peer")
    assert contains_run(json.loads(out.read_text())["cmd_vel"], expected_cmds(rec))
    # stopping: a last zero /cmd_vel and a "shutdown" status reach a subscriber before unregistering
    collector = ros.start([ROS_PY, PEER, "collect", "--out", tmp_path / "end.json", "--seconds", 5], "collect")
    time.sleep(2.5)
    counters = stop_agrinav(ros, node)
    assert collector.wait(timeout=30) == 0, ros.log("collect")
    end = json.loads((tmp_path / "end.json").read_text())
    assert end["cmd_vel"][-1] == [0.0, 0.0]
    assert end["status"][-1]["mode"] == "shutdown"
    assert counters["reconnects"] >= 1 and counters["publish_errors"] == 0


def test_roslaunch_starts_the_node_with_its_arguments(ros, tmp_path):
    pkg = tmp_path / "pkgs" / "agrinav"
    (pkg / "launch").mkdir(parents=True)
    (pkg / "package.xml").write_text((ROOT / "bridge" / "package.xml").read_text())
    (pkg / "launch" / "agrinav.launch").write_text((ROOT / "bridge" / "launch" / "agrinav.launch").read_text())
    (pkg / "agrinav").symlink_to(BIN)
    ros.env["ROS_PACKAGE_PATH"] = str(tmp_path / "pkgs")
    launch = ros.start(["roslaunch", "agrinav", "agrinav.launch", "scan:=/front/scan", "cmd_vel:=/base/cmd_vel",
                        "compressed:=true", "image:=/cam/image_raw/compressed"], "roslaunch")
    deadline = time.monotonic() + 30
    while True:
        info = subprocess.run(["rostopic", "info", "/front/scan"], env=ros.env, capture_output=True, text=True,
                              timeout=20).stdout
        pubs = subprocess.run(["rostopic", "info", "/base/cmd_vel"], env=ros.env, capture_output=True, text=True,
                              timeout=20).stdout
        if "/agrinav" in info and "/agrinav" in pubs:
            break
        assert launch.poll() is None, ros.log("roslaunch")
        assert time.monotonic() < deadline, ros.log("roslaunch")
        time.sleep(0.3)
    cam = subprocess.run(["rostopic", "info", "/cam/image_raw/compressed"], env=ros.env, capture_output=True,
                         text=True, timeout=20).stdout
    assert "/agrinav" in cam
    assert ros.stop(launch, timeout=20) == 0, ros.log("roslaunch")
