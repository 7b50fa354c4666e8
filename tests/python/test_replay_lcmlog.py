"""`agrinav replay` of LCM event logs written by PyPI `lcm`'s EventLog (types from Debian
`lcm-gen -p`): one step per bot_core scan, camera frames as recorded, the recorded AGRINAV_CMD
compared; the same scans and frames in an LCM log and in a ROS bag (Debian `rosbag`) give
bit-identical replayed commands; a cut-off log replays its readable prefix and reports it.
"""

import json
import subprocess
import sys

import lcm
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory

from conftest import ROOT, run_agrinav

N = 30
T0_US = 1_700_000_000_000_000


@pytest.fixture(scope="module")
def types(tmp_path_factory):
    d = tmp_path_factory.mktemp("lcmtypes")
    subprocess.run(["lcm-gen", "-p", "--ppath", str(d), *sorted(map(str, (ROOT / "lcm-types" / "lcm").glob("*.lcm")))],
                   check=True)
    sys.path.insert(0, str(d))
    import agrinav
    import bot_core
    import lcm_session

    return agrinav, bot_core, lcm_session


def write_log(path, types, cmd_v=0.1):
    agrinav, bot_core, session = types
    rgb = session.image_msgs(bot_core, 160, 120)[0]
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i in range(N):
        t = T0_US + i * 100_000
        log.write_event(t - 5_000, "CAMERA", rgb.encode())
        log.write_event(t, "LIDAR", session.scan_msg(bot_core, i).encode())
        cmd = agrinav.drive_command_t()
        cmd.utime, cmd.v_mps = t, cmd_v
        log.write_event(t + 20_000, "AGRINAV_CMD", cmd.encode())
    log.close()


def cmd_vel(mcap_path):
    with open(mcap_path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [(m.linear.x, m.angular.z) for _, _, _, m in reader.iter_decoded_messages(topics=["/cmd_vel"])]


def test_an_lcm_log_replays_one_step_per_scan_and_compares_agrinav_cmd(tmp_path, types):
    log = tmp_path / "run.lcmlog"
    write_log(log, types)
    out = tmp_path / "replayed.mcap"
    report = json.loads(run_agrinav("replay", log, "--json", "--out", out, "--range-min-m", 0.15).stdout)
    assert report["damage"] is None and report["rejected"] == 0, report
    assert (report["steps"], report["scans"], report["frames"]) == (N, N, N)
    assert report["span_us"] == (N - 1) * 100_000
    assert report["commands"] == N and report["comparison"]["compared"] == N
    cmds = np.array(cmd_vel(out))
    assert len(cmds) == N
    dv = np.abs(cmds[:, 0] - 0.1)
    assert report["comparison"]["max_abs_dv_mps"] == dv.max()
    assert report["comparison"]["max_abs_domega_radps"] == np.abs(cmds[:, 1]).max()
    proc = run_agrinav("replay", out)
    assert f"compared {N}, 0 differ" in proc.stdout, proc.stdout

    # The same scene recorded by ROS: the same controller commands, bit for bit.
    bag = tmp_path / "run.bag"
    subprocess.run(["/usr/bin/python3", str(ROOT / "tests/python/bag_writer.py"), str(bag), "--scans", str(N),
                    "--no-odom"], check=True, timeout=120)
    out_bag = tmp_path / "bag.mcap"
    run_agrinav("replay", bag, "--json", "--out", out_bag)
    assert cmd_vel(out_bag) == cmd_vel(out)


def test_a_truncated_lcm_log_replays_its_readable_prefix(tmp_path, types):
    log = tmp_path / "run.lcmlog"
    write_log(log, types)
    data = log.read_bytes()
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[: len(data) // 2 + 7])
    report = json.loads(run_agrinav("replay", cut, "--json").stdout)
    assert 0 < report["steps"] < N, report
    assert "truncated" in report["damage"], report
    # A corrupt sync word mid-file: the events before it are replayed.
    bad = bytearray(data)
    at = len(data) // 3
    at = bytes(bad).index(bytes.fromhex("eda1da01"), at)
    bad[at : at + 4] = b"\0\0\0\0"
    corrupt = tmp_path / "corrupt.lcmlog"
    corrupt.write_bytes(bytes(bad))
    report = json.loads(run_agrinav("replay", corrupt, "--json").stdout)
    assert 0 < report["steps"] < N and "sync" in report["damage"], report
