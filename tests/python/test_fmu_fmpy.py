"""agrinav.fmu in third-party FMI tools: FMPy's validator and simulator (FMI 2.0), FMPy's
low-level FMU3Slave (FMI 3.0 arrays and Binary), and fmu-manipulation-toolbox's checker. The
reference outputs come from `agrinav step` (the direct Rust Controller::step) on the same inputs."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from conftest import run_agrinav
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from fmu_helpers import H, encode_recording, fmutool_check, make_steps, osmp_halves, parse_canonical

BEAMS = 720
K = 8
N_STEPS = 24


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu")
    out = {}
    for v in (2, 3):
        path = d / f"agrinav{v}.fmu"
        run_agrinav("fmu", "build", "--fmi", v, "--beams", BEAMS, "--obstacles", K, "--out", path)
        out[v] = path
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    steps = make_steps(N_STEPS, BEAMS)
    rec = tmp_path_factory.mktemp("rec") / "steps.bin"
    rec.write_bytes(encode_recording(steps))
    rows = parse_canonical(run_agrinav("step", rec).stdout)
    assert len(rows) == N_STEPS
    return steps, rows


@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validate_reports_no_problems(fmus, version):
    problems = validate_fmu(str(fmus[version]))
    assert problems == [], problems
    proc = subprocess.run(
        [str(pathlib.Path(sys.executable).parent / "fmpy"), "validate", str(fmus[version])],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0 and "No problems found" in proc.stdout, proc.stdout + proc.stderr
    md = read_model_description(str(fmus[version]))
    assert md.fmiVersion == f"{version}.0"
    assert md.coSimulation.modelIdentifier == "agrinav"
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    # Every output declares its (empty) dependencies: no direct feedthrough.
    assert all(u.dependencies == [] for u in md.outputs)
    assert len(md.outputs) == len(outputs)


@pytest.mark.parametrize("version", [2, 3])
def test_fmutool_check_finds_no_semantic_error(fmus, version):
    text = fmutool_check(fmus[version], version)
    assert "ERROR" not in text.upper().replace("NO SEMANTIC ERROR", ""), text


def _compare(k, got, want):
    for name in ("v", "omega", "wheel.left", "wheel.right", "wheel.left_rpm", "wheel.right_rpm"):
        assert got[name] == want[name], (k, name, got[name], want[name])
    assert got["mode"] == want["mode"], k
    assert got["reason"] == want["reason"], k
    assert got["faults"] == want["faults"], k
    assert got["safety"] == want["safety"], k
    assert got["obstacles.count"] == len(want["obstacles"]), k
    for j, (x, y, r) in enumerate(want["obstacles"][:K]):
        assert got["obstacle"][j] == (x, y, r), (k, j)
    assert got["lidar.direction_valid"] == (want["direction"] is not None), k
    if want["direction"] is not None:
        assert got["lidar.direction"] == want["direction"], k
    assert got["vision.valid"] == bool(want["vis_valid"]), k
    assert got["vision.track_found"] == bool(want["track_found"]), k
    assert got["vision.geometry_valid"] == bool(want["geometry_valid"]), k
    assert got["vision.pc_left"] == want["pc_left"] and got["vision.pc_right"] == want["pc_right"], k
    assert got["vision.lateral_offset"] == want["lateral_offset"], k


def test_fmpy_simulate_fmu2_matches_direct_step(fmus, reference):
    steps, want = reference
    names = ["scan.valid", "scan.angle_min", "scan.angle_increment", "odometry.valid", "odometry.v",
             "odometry.yaw_rate", "camera.base.lo", "camera.base.hi", "camera.size", "camera.width",
             "camera.height", "camera.stride", "camera.format"]
    dtype = [("time", np.float64)]
    for n in names:
        kind = np.bool_ if n.endswith("valid") else (np.int32 if n.startswith("camera") else np.float64)
        dtype.append((n, kind))
    dtype += [(f"scan.range[{i}]", np.float64) for i in range(BEAMS)]
    sig = np.zeros(len(steps), dtype=dtype)
    keep = []  # frame buffers must stay alive (and unmoved) while the FMU reads them by address
    for k, s in enumerate(steps):
        row = sig[k]
        row["time"] = s["t"]
        row["scan.valid"] = True
        row["scan.angle_min"] = s["angle_min"]
        row["scan.angle_increment"] = s["angle_increment"]
        row["odometry.valid"] = True
        row["odometry.v"], row["odometry.yaw_rate"] = s["odometry"]
        for i in range(BEAMS):
            row[f"scan.range[{i}]"] = float(s["ranges"][i])
        f = s["frame"]
        if f is not None:
            keep.append(f)
            lo, hi = osmp_halves(f.ctypes.data)
            row["camera.base.lo"], row["camera.base.hi"] = lo, hi
            row["camera.size"] = f.nbytes
            row["camera.height"], row["camera.width"] = f.shape[0], f.shape[1]
            row["camera.stride"] = f.shape[1] * 3
            row["camera.format"] = 1
    outputs = ["v", "omega", "wheel.left", "wheel.right", "wheel.left_rpm", "wheel.right_rpm", "mode",
               "reason", "faults", "safety", "obstacles.count", "lidar.direction_valid", "lidar.direction",
               "vision.valid", "vision.track_found", "vision.geometry_valid", "vision.pc_left",
               "vision.pc_right", "vision.lateral_offset"]
    outputs += [f"obstacle[{j}].{c}" for j in range(K) for c in ("x", "y", "radius")]
    res = simulate_fmu(
        str(fmus[2]), start_time=0.0, stop_time=N_STEPS * H, step_size=H, output_interval=H,
        input=sig, output=outputs, fmi_type="CoSimulation", validate=True,
    )
    assert len(res) == N_STEPS + 1
    # Row k+1 holds what the step at t_k computed (CS outputs are available after doStep).
    for k in range(N_STEPS):
        r = res[k + 1]
        got = {n: r[n].item() for n in outputs}
        got["obstacle"] = [(got[f"obstacle[{j}].x"], got[f"obstacle[{j}].y"], got[f"obstacle[{j}].radius"]) for j in range(K)]
        _compare(k, got, want[k])
    del keep


def test_fmpy_fmu3slave_arrays_and_binary_match_direct_step(fmus, reference, tmp_path):
    steps, want = reference
    from fmpy import extract

    path = str(fmus[3])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(path, unzipdir=str(tmp_path / "u3"))
    logs = []
    slave = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="agrinav", instanceName="c3")
    slave.instantiate(logMessage=lambda env, status, cat, msg: logs.append(msg))
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    for k, s in enumerate(steps):
        slave.setBoolean([vr["scan.valid"], vr["odometry.valid"]], [True, True])
        slave.setFloat64([vr["scan.range"]], [float(x) for x in s["ranges"]])
        slave.setFloat64([vr["scan.angle_min"], vr["scan.angle_increment"], vr["odometry.v"], vr["odometry.yaw_rate"]],
                         [s["angle_min"], s["angle_increment"], *s["odometry"]])
        f = s["frame"]
        if f is not None:
            slave.setInt32([vr["camera.width"], vr["camera.height"], vr["camera.stride"], vr["camera.format"]],
                           [f.shape[1], f.shape[0], f.shape[1] * 3, 1])
            slave.setBinary([vr["camera.frame"]], [f.tobytes()])
        else:
            slave.setBinary([vr["camera.frame"]], [b""])
        slave.doStep(s["t"], H)
        got = dict(zip(["v", "omega", "wheel.left", "wheel.right", "wheel.left_rpm", "wheel.right_rpm",
                        "lidar.direction", "vision.lateral_offset", "vision.pc_left", "vision.pc_right"],
                       slave.getFloat64([vr[n] for n in ["v", "omega", "wheel.left", "wheel.right", "wheel.left_rpm",
                                                         "wheel.right_rpm", "lidar.direction", "vision.lateral_offset",
                                                         "vision.pc_left", "vision.pc_right"]])))
        ints = slave.getInt32([vr[n] for n in ["mode", "reason", "faults", "safety", "obstacles.count"]])
        for n, x in zip(["mode", "reason", "faults", "safety", "obstacles.count"], ints):
            got[n] = x
        b = slave.getBoolean([vr["lidar.direction_valid"], vr["vision.valid"], vr["vision.track_found"],
                              vr["vision.geometry_valid"]])
        (got["lidar.direction_valid"], got["vision.valid"], got["vision.track_found"],
         got["vision.geometry_valid"]) = (bool(x) for x in b)
        xs = slave.getFloat64([vr["obstacle.x"], vr["obstacle.y"], vr["obstacle.radius"]], nValues=3 * K)
        got["obstacle"] = list(zip(xs[:K], xs[K:2 * K], xs[2 * K:]))
        _compare(k, got, want[k])
    # the Binary input reads back byte for byte
    last = steps[-2]["frame"] if steps[-1]["frame"] is None else steps[-1]["frame"]
    slave.setBinary([vr["camera.frame"]], [last.tobytes()])
    assert slave.getBinary([vr["camera.frame"]])[0] == last.tobytes()
    slave.terminate()
    slave.freeInstance()


def test_fmu2_refuses_misuse_through_fmpy_with_logged_errors(fmus, tmp_path):
    from fmpy import calloc, extract, free
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    path = str(fmus[2])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(path, unzipdir=str(tmp_path / "u2"))
    logs = []

    def logger(env, name, status, category, message):
        logs.append(message.decode())

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier="agrinav", instanceName="c2")
    s.instantiate(callbacks=cb)
    with pytest.raises(FMICallException):
        s.doStep(0.0, H)
    assert "not allowed in state `instantiated`" in logs[-1]
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.getReal([10_000_000])
    assert "unknown value reference 10000000" in logs[-1]
    with pytest.raises(FMICallException):
        s.setReal([vr["v"]], [1.0])
    assert "cannot be set" in logs[-1]
    s.setString([vr["config.toml"]], ["[no_such_section]\nx = 1\n"])
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "config.toml" in logs[-1] and "no_such_section" in logs[-1], logs[-1]
    s.setString([vr["config.toml"]], [""])
    s.exitInitializationMode()
    with pytest.raises(FMICallException):
        s.doStep(0.0, -H)
    assert "step size" in logs[-1]
    with pytest.raises(FMICallException):
        s.doStep(1.0, H)
    assert "differs from the FMU's time" in logs[-1]
    s.doStep(0.0, H)
    # FMU state: save after one step, step on, restore, and the next step repeats exactly
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    s.setBoolean([vr["odometry.valid"]], [True])
    s.setReal([vr["odometry.v"]], [0.2])
    s.doStep(H, H)
    after = s.getReal([vr["v"], vr["omega"]])
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    # the state holds the inputs of its time too: set this step's inputs again
    s.setBoolean([vr["odometry.valid"]], [True])
    s.setReal([vr["odometry.v"]], [0.2])
    s.doStep(H, H)
    assert s.getReal([vr["v"], vr["omega"]]) == after
    s.freeFMUstate(state)
    s.freeFMUstate(restored)
    s.terminate()
    s.freeInstance()
