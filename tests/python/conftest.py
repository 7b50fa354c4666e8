"""Shared fixtures for agrinav's real-peer tests (run by scripts/test.sh inside .venv)."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("AGRINAV_ROOT", pathlib.Path(__file__).resolve().parents[2]))
BIN = pathlib.Path(os.environ.get("AGRINAV_BIN", ROOT / "target" / "debug" / "agrinav"))


@pytest.fixture(scope="session")
def agrinav_bin() -> pathlib.Path:
    assert BIN.exists(), f"{BIN} missing: build with `cargo build --bins` (scripts/test.sh does)"
    return BIN


def run_agrinav(*args, check=True, input=None):
    """Runs the agrinav CLI, returning the CompletedProcess (stdout/stderr as text)."""
    proc = subprocess.run(
        [str(BIN), *map(str, args)], capture_output=True, text=True, input=input, timeout=300
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"agrinav {' '.join(map(str, args))} failed ({proc.returncode}):\n{proc.stderr}")
    return proc


def run_json(*args):
    """Runs the agrinav CLI and parses its stdout as one JSON document."""
    return json.loads(run_agrinav(*args).stdout)
