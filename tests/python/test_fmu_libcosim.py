"""libcosim (libcosimpy, the Open Simulation Platform's master) runs our FMI 2.0 controller FMU
wired to a pythonfmu plant, and gives the same trajectory as agrinav's own master on the same
system: two independent FMI masters, one result."""

import csv
import pathlib
import subprocess
import sys

import pytest

from conftest import run_agrinav
from fmu_helpers import libcosim_connect_by_name
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

HERE = pathlib.Path(__file__).resolve().parent
N_STEPS = 30
H = 0.1
SIGNALS = [("plant", "x"), ("plant", "y"), ("plant", "theta"), ("controller", "v"), ("controller", "omega")]


def test_libcosim_and_agrinav_master_agree_on_plant_and_controller(tmp_path):
    subprocess.run([str(pathlib.Path(sys.executable).parent / "pythonfmu"), "build", "-f",
                    str(HERE / "fmu_plant" / "AgriPlant.py"), "-d", str(tmp_path)],
                   check=True, capture_output=True, timeout=300)
    plant = tmp_path / "AgriPlant.fmu"
    ctrl = tmp_path / "agrinav.fmu"
    run_agrinav("fmu", "build", "--fmi", 2, "--beams", 90, "--out", ctrl)

    # libcosim: connect every plant output to the same-named controller input and back.
    ex = CosimExecution.from_step_size(step_size=int(H * 1e9))
    idx = {}
    for name, path in (("plant", plant), ("controller", ctrl)):
        idx[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
        assert idx[name] >= 0, name
    variables = {n: {v.name.decode(): v for v in ex.slave_variables(i)} for n, i in idx.items()}
    links = libcosim_connect_by_name(ex, idx, variables, [("plant", "controller"), ("controller", "plant")])
    assert links == 90 + 4 + 2  # ranges, scan.valid, odometry (3), v, omega
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    lib = []
    for _ in range(N_STEPS):
        assert ex.step()
        lib.append([obs.last_real_values(idx[s], [variables[s][n].reference])[0] for s, n in SIGNALS])

    # agrinav's master on the same system.
    sys_file = tmp_path / "system.toml"
    sys_file.write_text(f"""
step_s = {H}
stop_s = {N_STEPS * H}
[[fmu]]
name = "plant"
path = "{plant}"
[[fmu]]
name = "controller"
path = "{ctrl}"
[[connection]]
from = "plant.*"
to = "controller.*"
[[connection]]
from = "controller.*"
to = "plant.*"
[record]
signals = [{", ".join(f'"{s}.{n}"' for s, n in SIGNALS)}]
""")
    out = tmp_path / "ours.csv"
    run_agrinav("fmu", "run", sys_file, "--out", out)
    with open(out, newline="") as f:
        ours = [[float(r[f"{s}.{n}"]) for s, n in SIGNALS] for r in csv.DictReader(f)]
    assert len(ours) == N_STEPS + 1
    # libcosim samples after each step; our row k+1 is the state after step k.
    # libcosim keeps time as integer nanoseconds and hands the plant step sizes converted from
    # them, so a plant that integrates with h sees the last bit differ (0.015 vs
    # 0.015000000000000003 seen here); the masters must agree to that, not to the bit.
    for k in range(N_STEPS):
        assert lib[k] == pytest.approx(ours[k + 1], rel=1e-9, abs=1e-12), (k, lib[k], ours[k + 1])
