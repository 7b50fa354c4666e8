"""`agrinav config` against Python's own TOML parser (tomllib): the default document is valid
TOML with every section, round-trips through `--check`, and bad values name their field."""

import tomllib

from conftest import run_agrinav


def test_print_default_is_valid_toml_and_round_trips(tmp_path):
    text = run_agrinav("config", "--print-default").stdout
    doc = tomllib.loads(text)
    for section in ("lidar", "cluster", "planner", "control", "vision", "arbiter", "safety", "step"):
        assert section in doc, section
    assert doc["step"]["period_s"] == 0.1
    assert doc["safety"]["stop_distance_m"] == 0.2
    assert doc["arbiter"]["release_distance_m"] >= doc["arbiter"]["avoid_distance_m"]
    path = tmp_path / "agrinav.toml"
    path.write_text(text)
    assert run_agrinav("config", "--check", path).stdout == text


def test_bad_values_and_keys_name_the_field(tmp_path):
    p = run_agrinav("config", "--print-default", "--set", "step.period_s=0", check=False)
    assert p.returncode == 2
    assert p.stderr == "agrinav: error: config: `step.period_s` must be finite and > 0, got 0\n"
    p = run_agrinav("config", "--print-default", "--set", "safety.stop_distanse_m=1", check=False)
    assert p.returncode == 2
    assert "unknown key `safety.stop_distanse_m`" in p.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[arbiter]\nreacquire_step = 3\n")
    p = run_agrinav("config", "--check", bad, check=False)
    assert p.returncode == 2
    assert "unknown field `reacquire_step`" in p.stderr
