"""agrinav's own FMI master (`agrinav fmu run`) driving an FMU it did not make: a plant built
with pythonfmu (its binary needs libpython loaded with RTLD_GLOBAL), wired by name to the
controller FMU, both ways."""

import csv
import math
import pathlib
import subprocess
import sys

import pytest
from conftest import run_agrinav

HERE = pathlib.Path(__file__).resolve().parent
SCAN_MISSING = 1 << 3
CAMERA_MISSING = 1 << 6


def _read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("plant")
    pythonfmu = pathlib.Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(pythonfmu), "build", "-f", str(HERE / "fmu_plant" / "AgriPlant.py"), "-d", str(d)],
                   check=True, capture_output=True, timeout=300)
    fmu = d / "AgriPlant.fmu"
    assert fmu.exists()
    return fmu


def _system(tmp_path, plant, controller, connections, stop_s=3.0):
    conn = "\n".join(f'[[connection]]\nfrom = "{a}"\nto = "{b}"' for a, b in connections)
    text = f"""
step_s = 0.1
stop_s = {stop_s}
[[fmu]]
name = "plant"
path = "{plant}"
[[fmu]]
name = "controller"
path = "{controller}"
{conn}
[record]
signals = ["plant.x", "plant.y", "plant.theta", "controller.v", "controller.omega", "controller.faults",
           "controller.mode", "controller.obstacles.count"]
"""
    p = tmp_path / "system.toml"
    p.write_text(text)
    return p


def test_master_runs_pythonfmu_plant_with_controller_fmu(tmp_path, plant_fmu):
    ctrl = tmp_path / "agrinav.fmu"
    run_agrinav("fmu", "build", "--fmi", 2, "--beams", 90, "--out", ctrl)
    sys_file = _system(tmp_path, plant_fmu, ctrl, [("plant.*", "controller.*"), ("controller.*", "plant.*")])
    out = tmp_path / "run.csv"
    proc = run_agrinav("fmu", "run", sys_file, "--out", out)
    rec = _read_csv(out)
    n = len(rec["time"])
    assert n == 31
    h = 0.1
    # The plant integrates exactly the command the controller produced (Jacobi coupling: the
    # command recorded at t_k drives the plant's step from t_k).
    for k in range(n - 1):
        x, y, th, v, w = (rec[c][k] for c in ("plant.x", "plant.y", "plant.theta", "controller.v", "controller.omega"))
        assert rec["plant.x"][k + 1] == pytest.approx(x + v * math.cos(th) * h, abs=1e-12)
        assert rec["plant.y"][k + 1] == pytest.approx(y + v * math.sin(th) * h, abs=1e-12)
        assert rec["plant.theta"][k + 1] == pytest.approx(th + w * h, abs=1e-12)
    # The controller received the plant's scans: after its first step no "scan missing" fault,
    # while the camera (not wired) is reported missing.
    for k in range(1, n):
        faults = int(rec["controller.faults"][k])
        assert faults & SCAN_MISSING == 0, (k, faults)
        assert faults & CAMERA_MISSING, (k, faults)
    assert "real-time factor" in proc.stderr
    assert "status 3" not in proc.stderr and "status 4" not in proc.stderr, proc.stderr


def test_master_without_scan_wiring_reports_scan_missing(tmp_path, plant_fmu):
    ctrl = tmp_path / "agrinav.fmu"
    run_agrinav("fmu", "build", "--fmi", 2, "--beams", 90, "--out", ctrl)
    sys_file = _system(tmp_path, plant_fmu, ctrl, [("controller.v", "plant.v")], stop_s=0.5)
    out = tmp_path / "run.csv"
    run_agrinav("fmu", "run", sys_file, "--out", out)
    rec = _read_csv(out)
    assert all(int(f) & SCAN_MISSING for f in rec["controller.faults"][1:])


def test_master_reports_bad_system_files_clearly(tmp_path, plant_fmu):
    ctrl = tmp_path / "agrinav.fmu"
    run_agrinav("fmu", "build", "--fmi", 3, "--beams", 90, "--out", ctrl)
    # an FMI 3 array cannot feed 90 FMI 2 scalars of another length
    sys_file = _system(tmp_path, plant_fmu, ctrl, [("plant.scan.range[0]", "controller.scan.range")])
    proc = run_agrinav("fmu", "run", sys_file, check=False)
    assert proc.returncode != 0
    assert "cannot feed" in proc.stderr, proc.stderr
    sys_file = _system(tmp_path, plant_fmu, ctrl, [("plant.nope", "controller.v")])
    proc = run_agrinav("fmu", "run", sys_file, check=False)
    assert proc.returncode != 0 and "no variable `nope`" in proc.stderr, proc.stderr
    (tmp_path / "broken.fmu").write_bytes(b"not a zip")
    sys_file = _system(tmp_path, plant_fmu, tmp_path / "broken.fmu", [])
    proc = run_agrinav("fmu", "run", sys_file, check=False)
    assert proc.returncode != 0 and "not a readable FMU archive" in proc.stderr, proc.stderr


@pytest.mark.parametrize("version", [2, 3])
def test_master_open_loop_matches_direct_step(tmp_path, version):
    """The master drives the controller FMU (FMI 2 scalars / FMI 3 array) with a fixed scan as
    start values; its recorded commands equal `agrinav step` on the same inputs, bit for bit."""
    from fmu_helpers import encode_recording, make_steps, parse_canonical

    beams = 180
    ctrl = tmp_path / "agrinav.fmu"
    run_agrinav("fmu", "build", "--fmi", version, "--beams", beams, "--out", ctrl)
    base = make_steps(1, beams)[0]
    n_steps = 12
    steps = []
    for k in range(n_steps):
        s = dict(base)
        s["time_us"], s["t"], s["frame"], s["odometry"] = k * 100_000, k * 0.1, None, (0.0, 0.0)
        steps.append(s)
    rec = tmp_path / "steps.bin"
    rec.write_bytes(encode_recording(steps))
    want = parse_canonical(run_agrinav("step", rec).stdout)
    ranges = [float(x) for x in base["ranges"]]
    if version == 2:
        start = "\n".join(f'"scan.range[{i}]" = {r!r}' for i, r in enumerate(ranges))
    else:
        start = f'"scan.range" = {ranges!r}'
    text = f"""
step_s = 0.1
stop_s = {n_steps * 0.1}
[[fmu]]
name = "c"
path = "{ctrl}"
[fmu.start]
"scan.valid" = true
"odometry.valid" = true
"scan.angle_min" = {base["angle_min"]!r}
"scan.angle_increment" = {base["angle_increment"]!r}
{start}
[record]
signals = ["c.v", "c.omega", "c.wheel.left", "c.wheel.right", "c.mode", "c.reason", "c.faults", "c.obstacles.count"]
"""
    sys_file = tmp_path / "open.toml"
    sys_file.write_text(text)
    out = tmp_path / "open.csv"
    run_agrinav("fmu", "run", sys_file, "--out", out)
    got = _read_csv(out)
    assert len(got["time"]) == n_steps + 1
    for k in range(n_steps):
        w = want[k]
        for col, key in [("c.v", "v"), ("c.omega", "omega"), ("c.wheel.left", "wheel.left"), ("c.wheel.right", "wheel.right")]:
            assert got[col][k + 1] == w[key], (k, col)
        assert int(got["c.mode"][k + 1]) == w["mode"] and int(got["c.reason"][k + 1]) == w["reason"], k
        assert int(got["c.faults"][k + 1]) == w["faults"], k
        assert int(got["c.obstacles.count"][k + 1]) == len(w["obstacles"]), k
