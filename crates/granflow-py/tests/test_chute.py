"""The inclined chute from Python gives the run of `granflow dem chute`, bit for bit."""

import csv
import json
import math

import pytest

import granflow

SMALL = """
[cell]
diameter = 0.004
length = 5.0
width = 3.0
height = 30.0
particles = 120

[flow]
angle_deg = 30.0

[procedure]
growth_stages = 4
growth_steps = 200
settle_time = 0.05

[measure]
sample_every = 10
record_samples = 20
min_flow_time = 0.05
min_average_time = 0.02
max_flow_time = 0.1
"""


def test_summary_and_profile_equal_the_cli(cli, tmp_path):
    cfg = tmp_path / "small.toml"
    cfg.write_text(SMALL)
    cli("dem", "chute", str(cfg), "--out", str(tmp_path / "out"), "--quiet")
    expected = json.loads((tmp_path / "out" / "summary.json").read_text())
    r = granflow.chute(cfg, progress=False)
    for k, v in expected.items():
        if k not in ("wall_seconds", "config"):
            assert r.summary[k] == v, k
    rows = list(csv.DictReader(open(tmp_path / "out" / "profile.csv")))
    assert len(rows) == len(r.profile["Z"])
    assert set(rows[0]) == set(r.profile)
    for col in rows[0]:
        for row, x in zip(rows, r.profile[col]):
            assert (row[col] == "" and math.isnan(x)) or float(row[col]) == x, col


def test_a_dict_config_and_bad_keys(tmp_path):
    import tomllib

    d = tomllib.loads(SMALL)
    d["flow"]["angle_deg"] = 5.0
    d["measure"]["stopped_velocity"] = 0.05
    d["measure"]["min_flow_time"] = 0.02
    r = granflow.chute(d, progress=False)
    assert r.summary["outcome"] == "stopped" and not r.summary["steady_state_found"]
    with pytest.raises(ValueError, match="angle_deg"):
        granflow.chute(d, set={"flow.angle_deg": 80}, progress=False)
