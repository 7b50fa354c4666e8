"""The co-simulation plant as an FMU (agrinav_plant.fmu) in third-party FMI tools: FMPy's
validator and fmu-manipulation-toolbox's checker find no problems (FMI 2.0 and 3.0), and
libcosim (libcosimpy, the Open Simulation Platform's master) runs the plant FMU and the controller
FMU connected as a system and reproduces the verdict of the direct `agrinav sim` path on the
short `six-obstacles` run: the robot avoids the tubes without touching one and reaches the goal.

libcosim's master differs from ours (Jacobi coupling: the plant drives with the command of the
step before, and its time is integer nanoseconds), so the trajectory is not the direct path's to
the bit; the verdict must be the same."""

import math
import tomllib

import pytest
from conftest import run_agrinav, run_json
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from fmu_helpers import fmutool_check, libcosim_connect_by_name
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

SHORT = [
    "six-obstacles", "--speed", "0.5", "--no-plots", "--quiet",
    "--set", "camera.width_px=160", "--set", "camera.height_px=120",
    "--set", "track.points=[[0.0,0.0],[5.8,0.0]]",
]


@pytest.fixture(scope="module")
def plant_fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("plant")
    out = {}
    for v in (2, 3):
        path = d / f"agrinav_plant{v}.fmu"
        run_agrinav("fmu", "build", "--plant", "--fmi", v, "--beams", 360, "--out", path)
        out[v] = path
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validate_plant_fmu_reports_no_problems(plant_fmus, version):
    problems = validate_fmu(str(plant_fmus[version]))
    assert problems == [], problems
    md = read_model_description(str(plant_fmus[version]))
    assert md.fmiVersion == f"{version}.0"
    assert md.coSimulation.modelIdentifier == "agrinav_plant"
    names = {v.name for v in md.modelVariables}
    # The ports the controller FMU reads, by the same names.
    scan = {"scan.range[0]", "scan.range[359]"} if version == 2 else {"scan.range"}
    frame = {"camera.base.lo", "camera.base.hi", "camera.size"} if version == 2 else {"camera.frame"}
    assert scan | frame | {"scan.valid", "odometry.v", "wheel.left", "wheel.right", "scenario", "seed"} <= names
    assert all(u.dependencies == [] for u in md.outputs)


@pytest.mark.parametrize("version", [2, 3])
def test_fmutool_check_plant_fmu_finds_no_semantic_error(plant_fmus, version):
    fmutool_check(plant_fmus[version], version)


def _goal(scenario):
    """Goal point of a straight two-point track (as Scenario::goal_station_m computes it)."""
    (x0, y0), (x1, y1) = scenario["track"]["points"]
    assert y0 == y1 == 0.0 and x1 > x0, "the test's track is a straight line along x"
    length = x1 - x0
    st = scenario["goal"]["station_m"]
    return x0 + (min(st, length) if st > 0 else max(length + st, 0.0)), scenario["goal"]["max_offset_m"]


def test_libcosim_runs_plant_and_controller_fmus_to_the_direct_verdict(tmp_path):
    direct = run_json("sim", *SHORT, "--json", "--out", tmp_path / "direct")["runs"][0]
    assert direct["completed"] is True and direct["collided"] is False, direct
    # `agrinav sim --fmu` packages both FMUs and writes the system (start values included).
    run_agrinav("sim", *SHORT, "--fmu", "--out", tmp_path / "fmu")
    d = tmp_path / "fmu" / "fmu"
    system = tomllib.loads((d / "six-obstacles_0.50mps.system.toml").read_text())
    h_ns = round(system["step_s"] * 1e9)
    ex = CosimExecution.from_step_size(step_size=h_ns)
    idx, variables = {}, {}
    for f in system["fmu"]:
        idx[f["name"]] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(d / f["path"]), instance_name=f["name"]))
        assert idx[f["name"]] >= 0, f["name"]
        variables[f["name"]] = {v.name.decode(): v for v in ex.slave_variables(idx[f["name"]])}
        for name, value in f.get("start", {}).items():
            v = variables[f["name"]][name]
            setter = {
                CosimVariableType.REAL.value: ex.real_initial_value,
                CosimVariableType.INTEGER.value: ex.integer_initial_value,
                CosimVariableType.BOOLEAN.value: ex.boolean_initial_value,
                CosimVariableType.STRING.value: ex.string_initial_value,
            }[v.type]
            assert setter(idx[f["name"]], v.reference, value), name
    links = libcosim_connect_by_name(ex, idx, variables, [("plant", "controller"), ("controller", "plant")])
    # 3200 ranges, scan.valid, angle_min, angle_increment, odometry (3), OSMP frame (3) and its
    # geometry (4); wheel.left and wheel.right back.
    assert links == 3200 + 3 + 3 + 3 + 4 + 2
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    scenario = tomllib.loads(next(f for f in system["fmu"] if f["name"] == "plant")["start"]["scenario"])
    goal_x, max_offset = _goal(scenario)
    p, c = idx["plant"], idx["controller"]
    refs = [variables["plant"][n].reference for n in ("truth.x", "truth.y", "truth.clearance")]
    mode_ref = variables["controller"]["mode"].reference
    n_max = round(scenario["duration_s"] / scenario["period_s"])
    completed, min_clearance, modes = False, math.inf, set()
    for _ in range(n_max):
        assert ex.step()
        x, y, clearance = obs.last_real_values(p, refs)
        min_clearance = min(min_clearance, clearance)
        modes.add(obs.last_integer_values(c, [mode_ref])[0])
        if x >= goal_x and abs(y) <= max_offset:
            completed = True
            break
    assert completed, f"libcosim run did not reach x >= {goal_x} (last x {x}, y {y})"
    assert min_clearance > 0.0, f"libcosim run touched an obstacle (min clearance {min_clearance})"
    # It met the tubes: the controller avoided (mode 1) on the way, as in the direct run.
    assert 1 in modes and direct["mode_time_s"].get("avoid", 0) > 0, (modes, direct["mode_time_s"])
