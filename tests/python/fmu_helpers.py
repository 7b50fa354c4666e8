"""Helpers for the FMU tests: a deterministic input sequence, its encoding as an agrinav step
recording (layout documented in agrinav_controller::step::recording), and a parser for the
canonical output lines `agrinav step` prints (floats as the hex of their IEEE-754 bits)."""

import math
import struct

import numpy as np

H = 0.1  # communication step (s): the controller's default period
RANGE_MIN = 0.05  # the FMU's scan.range_min start value
RANGE_MAX = 30.0  # the FMU's scan.range_max start value
FORMAT_RGB8 = 1


def make_steps(n_steps, beams, width=64, height=48, seed=7):
    """Inputs for `n_steps` steps: a scan with one round obstacle approaching from ahead and a
    wall to the right (float32 ranges), an RGB frame with a green band (every other step) and
    odometry. Times are exact multiples of 100 ms."""
    rng = np.random.default_rng(seed)
    inc = 2.0 * math.pi / beams
    amin = -math.pi
    steps = []
    for k in range(n_steps):
        ox, oy, r = 2.5 - 0.05 * k, 0.1, 0.2
        ranges = np.zeros(beams, dtype=np.float32)
        for i in range(beams):
            a = amin + i * inc
            dx, dy = math.cos(a), math.sin(a)
            best = 0.0
            b = -(ox * dx + oy * dy)
            c = ox * ox + oy * oy - r * r
            disc = b * b - c
            if disc >= 0 and -b - math.sqrt(disc) > 0:
                best = -b - math.sqrt(disc)
            if best == 0.0 and dy < -0.2:  # wall at y = -1.2 m
                best = -1.2 / dy
            ranges[i] = best if best < RANGE_MAX else 0.0
        ranges += rng.normal(0.0, 0.002, beams).astype(np.float32) * (ranges > 0)
        frame = None
        if k % 2 == 0:
            img = np.zeros((height, width, 3), dtype=np.uint8)
            img[..., 0] = 120
            img[..., 2] = 90
            c0 = width // 2 - 6 + (k % 5)
            img[:, c0 : c0 + 12, 1] = 200
            img[:, c0 : c0 + 12, 0] = 30
            frame = np.ascontiguousarray(img)
        steps.append(
            {
                "time_us": k * 100_000,
                "t": k * H,
                "ranges": ranges,
                "angle_min": amin,
                "angle_increment": inc,
                "frame": frame,
                "odometry": (0.1 + 0.01 * k, 0.02 * math.sin(k)),
            }
        )
    return steps


def encode_recording(steps):
    """The steps as an agrinav step recording (scan stamp = frame stamp = step time)."""
    out = bytearray(b"AGRINAVR" + struct.pack("<I", 1))
    for s in steps:
        present = 1 | 4 | (2 if s["frame"] is not None else 0)
        out += struct.pack("<qB", s["time_us"], present)
        r = s["ranges"]
        out += struct.pack("<qddffI", s["time_us"], s["angle_min"], s["angle_increment"], RANGE_MIN, RANGE_MAX, len(r))
        out += r.astype("<f4").tobytes()
        out += struct.pack("<I", 0)
        out += struct.pack("<Bddd", 0, 0.0, 0.0, 0.0)  # no pose: the config's calibrated one
        if s["frame"] is not None:
            f = s["frame"]
            h, w, _ = f.shape
            data = f.tobytes()
            out += struct.pack("<qIIIII", s["time_us"], w, h, w * 3, FORMAT_RGB8, len(data))
            out += data
        out += struct.pack("<dd", *s["odometry"])
    return bytes(out)


def _hex(tok):
    return struct.unpack("<d", struct.pack("<Q", int(tok, 16)))[0]


def parse_canonical(text):
    """Parses `agrinav step` output lines into dicts of floats/ints (see Outputs::write_canonical_line)."""
    rows = []
    for line in text.splitlines():
        toks = line.split()
        d = {}
        for t in toks[:5]:
            k, v = t.split("=")
            d[k] = int(v, 16) if k in ("faults", "safety") else int(v)
        vals = [_hex(t) for t in toks[5:11]]
        d["v"], d["omega"], d["wheel.left"], d["wheel.right"], d["wheel.left_rpm"], d["wheel.right_rpm"] = vals
        i = 11
        d["direction"] = None if toks[i] == "-" else _hex(toks[i])
        i += 1
        n_obs = int(toks[i].split("=")[1])
        i += 1
        d["obstacles"] = []
        for _ in range(n_obs):
            x, y, r, dia = (_hex(t) for t in toks[i : i + 4])
            d["obstacles"].append((x, y, r))
            i += 5
        n_int = int(toks[i].split("=")[1])
        i += 1 + 2 * n_int
        assert toks[i].startswith("vis="), line
        d["vis_valid"] = int(toks[i].split("=")[1])
        d["track_found"], d["geometry_valid"], d["track_pixels"] = (int(t) for t in toks[i + 1 : i + 4])
        i += 4
        (d["pc_left"], d["pc_right"], d["hue"], d["v_vis"], d["theta_vis"], d["lateral_offset"],
         d["track_angle"]) = (_hex(t) for t in toks[i : i + 7])
        rows.append(d)
    return rows


def osmp_halves(address):
    """Splits a 64-bit address into the two signed 32-bit Integers of OSMP's base.lo/base.hi."""
    lo = address & 0xFFFFFFFF
    hi = (address >> 32) & 0xFFFFFFFF
    signed = lambda x: x - (1 << 32) if x >= (1 << 31) else x  # noqa: E731
    return signed(lo), signed(hi)


def fmutool_check(fmu, version):
    """Runs `fmutool -input FMU -check` (fmu-manipulation-toolbox) and asserts it finds the FMU
    compliant with no semantic error."""
    import pathlib
    import subprocess
    import sys

    proc = subprocess.run(
        [str(pathlib.Path(sys.executable).parent / "fmutool"), "-input", str(fmu), "-check"],
        capture_output=True, text=True, timeout=300,
    )
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert f"compliant with FMI-{version}.0" in text, text
    assert "No semantic error" in text, text
    return text


def libcosim_connect_by_name(ex, idx, variables, pairs):
    """Connects, in libcosim execution `ex`, every output of `src` to the same-named input of
    `dst` for each (src, dst) in `pairs` (Real, Integer, Boolean); returns the link count.

    libcosimpy 0.0.6's `connect_integer_variables` calls a wrapper it never defined
    (AttributeError `_CosimExecution__connect_integer_variables`); the wrapper it did define for
    libcosimc's `cosim_execution_connect_integer_variables` is `__connect_int_variables`."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType

    connect_int = ex._CosimExecution__connect_int_variables
    connect = {
        CosimVariableType.REAL.value: ex.connect_real_variables,
        CosimVariableType.BOOLEAN.value: ex.connect_boolean_variables,
        CosimVariableType.INTEGER.value: lambda a, va, b, vb: connect_int(ex._CosimExecution__ptr, a, va, b, vb),
    }
    out, inp = CosimVariableCausality.OUTPUT.value, CosimVariableCausality.INPUT.value
    links = 0
    for src, dst in pairs:
        for name, v in variables[src].items():
            w = variables[dst].get(name)
            if v.causality == out and w is not None and w.causality == inp:
                assert connect[v.type](idx[src], v.reference, idx[dst], w.reference) == 0, name
                links += 1
    return links
