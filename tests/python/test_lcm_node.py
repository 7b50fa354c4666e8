"""Real-peer tests of `agrinav lcm` on udpm inside a private network namespace (`unshare -n`,
lo up, 224.0.0.0/4 routed to lo, `?ttl=0&recv_buf_size=4194304`): a Python publisher and
subscriber (PyPI lcm, Debian `lcm-gen -p` types from lcm-types/lcm), lcm-logger recording the
session and lcm-logplayer playing it back into a fresh agrinav."""

import json
import pathlib
import subprocess

import pytest

from conftest import BIN, ROOT

SESSION = pathlib.Path(__file__).with_name("lcm_session.py")
NETNS = "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec \"$@\""


def in_netns(*cmd):
    """Runs cmd inside a fresh network namespace holding only lo (never on the host's network)."""
    proc = subprocess.run(["unshare", "-n", "bash", "-c", NETNS, "netns", *map(str, cmd)],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"


@pytest.fixture(scope="module")
def session(tmp_path_factory, agrinav_bin):
    tmp = tmp_path_factory.mktemp("lcm")
    types = tmp / "types"
    types.mkdir()
    subprocess.run(["lcm-gen", "-p", "--ppath", str(types), *sorted(map(str, (ROOT / "lcm-types" / "lcm").glob("*.lcm")))],
                   check=True)
    log = tmp / "session.lcmlog"
    import sys

    py = sys.executable
    in_netns(py, SESSION, "live", "--agrinav", BIN, "--types", types, "--log", log, "--out", tmp / "live.json",
             "--record", tmp / "live.mcap")
    in_netns(py, SESSION, "replay", "--agrinav", BIN, "--types", types, "--log", log, "--out", tmp / "replay.json")
    live = json.loads((tmp / "live.json").read_text())
    replay = json.loads((tmp / "replay.json").read_text())
    return live, replay, log


def of(result, channel):
    return [e for e in result["events"] if e["channel"] == channel]


def test_agrinav_answers_python_scans_with_commands_python_decodes(session):
    live, _, _ = session
    cmds = of(live, "AGRINAV_CMD")
    obstacles = of(live, "AGRINAV_OBSTACLES")
    statuses = of(live, "AGRINAV_STATUS")
    # ~10 Hz over the 3 s of scans, plus the stale period.
    assert len(cmds) >= 25, len(cmds)
    during = [o for o in obstacles if live["t_start"] + 0.3 < o["t"] < live["t_scans_end"]]
    assert during, "no obstacle lists while scans flowed"
    # The obstacle 1.2 m ahead, slightly left, is found in every step that saw scans.
    for o in during:
        assert o["msg"]["scan_utime"] >= 1_700_000_000_000_000
        near = [ob for ob in o["msg"]["obstacles"] if 1.0 < ob[0] < 1.3 and 0.1 < ob[1] < 0.5]
        assert near, o["msg"]
    # Wheel speeds are consistent with the differential drive: left < right when turning left.
    for c in cmds:
        m = c["msg"]
        if m["w"] > 1e-6:
            assert m["lw"] < m["rw"], m
    last_status = statuses[-1]["msg"]
    assert last_status["scans_received"] == 30
    assert last_status["images_received"] > 60
    assert last_status["malformed_scans"] == 1 and last_status["malformed_images"] == 1


def test_stale_scans_stop_the_robot_and_sigterm_sends_a_final_zero(session):
    live, _, _ = session
    assert live["rc"] == 0, live["stderr"]
    stats = json.loads(live["stdout"].strip().splitlines()[-1])
    assert stats["stale_stops"] >= 5, stats
    cmds = of(live, "AGRINAV_CMD")
    stale = [c for c in cmds if live["t_scans_end"] + 0.7 < c["t"] < live["t_sigterm"]]
    assert len(stale) >= 3
    assert all(c["msg"]["v"] == 0 and c["msg"]["w"] == 0 and c["msg"]["mode"] == 2 for c in stale)
    final = [c for c in cmds if c["t"] >= live["t_sigterm"]]
    assert final and final[-1]["msg"]["v"] == 0 and final[-1]["msg"]["mode"] == 2
    reasons = [s["msg"]["mode_reason"] for s in of(live, "AGRINAV_STATUS")]
    assert reasons[-1] == "node: shutdown"


def test_malformed_messages_are_flagged_not_fatal(session):
    live, _, _ = session
    flagged = [s for s in of(live, "AGRINAV_STATUS") if s["msg"]["input_faults"] & 65536]
    assert flagged, "FAULT_MALFORMED_MESSAGE never reported"


def test_logplayer_replay_gives_the_same_outputs(session):
    live, replay, log = session
    assert log.stat().st_size > 0
    assert replay["rc"] == 0, replay["stderr"]

    def steady(result):
        # Steps from the 4th scan on whose scan was fresh (no SCAN_STALE / SCAN_MISSING fault).
        fresh = {s["msg"]["utime"] for s in of(result, "AGRINAV_STATUS") if s["msg"]["input_faults"] & (4 | 8) == 0}
        return [o["msg"]["obstacles"] for o in of(result, "AGRINAV_OBSTACLES")
                if o["msg"]["scan_utime"] >= 1_700_000_000_300_000 and o["msg"]["utime"] in fresh]

    live_obs, replay_obs = steady(live), steady(replay)
    assert live_obs and replay_obs
    # The same scan content gives the same obstacles, bit for bit, live and replayed.
    assert {json.dumps(o) for o in replay_obs} == {json.dumps(o) for o in live_obs}
    # And they are what the live session logged on AGRINAV_OBSTACLES.
    assert {json.dumps(o) for o in live_obs} <= {json.dumps(o) for o in replay["logged_obstacles"]}
    def last_cmd(result):
        fresh = {s["msg"]["utime"] for s in of(result, "AGRINAV_STATUS") if s["msg"]["input_faults"] & (4 | 8) == 0}
        return [c["msg"] for c in of(result, "AGRINAV_CMD") if c["msg"]["utime"] in fresh][-1]

    a, b = last_cmd(live), last_cmd(replay)
    # Commands: the same mode and speed. The yaw rate is not compared: the heading law runs on
    # the real time between steps (wall-clock jitter, live vs replayed), so it differs run to run.
    assert a["mode"] == b["mode"]
    assert a["v"] == pytest.approx(b["v"], abs=1e-9)


def test_a_recorded_live_session_replays_with_zero_differences(session):
    live, _, log = session
    rec = log.with_name("live.mcap")
    assert live["rc"] == 0, live["stderr"]
    steps = json.loads(live["stdout"])["steps"]
    assert f"recorded {steps} steps" in live["stderr"], live["stderr"]
    proc = subprocess.run([str(BIN), "replay", str(rec)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"replayed {steps} steps" in proc.stdout and ", 0 differ" in proc.stdout, proc.stdout
    assert f"compared {steps}," in proc.stdout, proc.stdout
