"""Models from Python give the numbers of `granflow state`, `framework` and `relevance`."""

import csv
import json
import math

import numpy as np
import pytest

import granflow

PAIRS = [
    ("stress-coefficient", "table-6.3", 0.8, 1.0),
    ("stress-coefficient", "table-6.3", 0.66, 0.0247),
    ("savage1982", "table-6.1", 0.9, 2.5),
    ("louge2003", "table-6.1", 0.7, 0.443),
    ("savage1998", "table-6.2", 0.75, 1.0),
    ("mu-i", "jop-2006", 0.7, 1.0),
]


@pytest.mark.parametrize("kind,preset,e,gd", PAIRS)
def test_state_equals_the_cli_json(cli, kind, preset, e, gd):
    expected = json.loads(
        cli("state", "--model", kind, "--preset", preset, "--void-ratio", str(e), "--shear-velocity", str(gd), "--json")
    )
    got = granflow.Model(kind, preset).state(e, gd)
    assert got == expected


def test_overrides_equal_the_cli_set(cli):
    expected = json.loads(
        cli(
            "state", "--model", "stress-coefficient", "--preset", "table-6.3", "--void-ratio", "0.8",
            "--shear-velocity", "1", "--set", "beta1.m2=300", "--set", "critical_state.friction=0.4",
            "--density", "2500", "--diameter", "0.005", "--json",
        )
    )
    m = granflow.Model(
        "stress-coefficient", "table-6.3", density=2500, diameter=0.005,
        params={"beta1.m2": 300}, critical_state={"friction": 0.4},
    )
    assert m.state(0.8, 1.0) == expected


def test_states_broadcast_and_agree_with_state_one_by_one():
    m = granflow.Model("stress-coefficient", "table-6.3")
    e = np.linspace(0.55, 1.3, 16)[:, None]
    gd = np.array([0.0247, 1.0, 10.0])
    s = m.states(e, gd)
    assert s["sigma_z"].shape == (16, 3) and s["regime"].shape == (16, 3)
    for i in range(16):
        for j in range(3):
            if s["valid"][i, j]:
                one = m.state(e[i, 0], gd[j])
                assert s["sigma_z"][i, j] == one["sigma_z"]
                assert s["mu"][i, j] == one["mu"]
                assert s["regime"][i, j] == one["regime"]
            else:
                assert math.isnan(s["sigma_z"][i, j]) and s["note"][i, j]
                with pytest.raises(ValueError):
                    m.state(e[i, 0], gd[j])
    # e = 0.55 is below e_m of Table 6.3: invalid, said so, not raised.
    assert not s["valid"][0].any()


def test_framework_equals_the_cli_csv(cli, tmp_path):
    out = tmp_path / "fw"
    cli(
        "framework", "--model", "stress-coefficient,savage1982", "--preset", "table-6.3",
        "--void-ratio", "0.60:0.80:0.05", "--shear-velocity", "0.0247,1,10", "--out", str(out),
    )
    rows = list(csv.DictReader(open(out / "framework.csv")))
    grid = granflow.framework(
        "stress-coefficient,savage1982", "table-6.3", [0.60, 0.65, 0.70, 0.75, 0.80], [0.0247, 1, 10]
    )
    checked = 0
    for r in rows:
        g = grid[r["model"]]
        j = [0.0247, 1.0, 10.0].index(float(r["gd"]))
        i = int(round((float(r["e"]) - 0.60) / 0.05))
        for col in ("sigma_z", "tau_xz", "mu", "T", "I"):
            if r[col] == "":
                assert math.isnan(g[col][j, i])
            else:
                assert float(r[col]) == g[col][j, i], (r, col)
                checked += 1
    assert checked > 50


def test_inverses_equal_the_cli(cli):
    m = granflow.Model("stress-coefficient", "table-6.3")
    expected = json.loads(
        cli("state", "--model", "stress-coefficient", "--preset", "table-6.3", "--sigma-z", "50000",
            "--shear-velocity", "1", "--json")
    )
    got = m.void_ratio_at_stress(5e4, 1.0)
    assert got["e"] == expected["e"] and got["sigma_z"] == expected["sigma_z"]
    assert abs(got["sigma_z"] - 5e4) < 1e-6 * 5e4
    back = m.shear_velocity_at_stress(got["e"], 5e4)
    assert abs(back["gd"] - 1.0) < 1e-6


def test_avalanche_equals_the_cli_relevance(cli):
    expected = json.loads(
        cli("relevance", "--model", "savage1982", "--preset", "table-6.1", "--diameter", "0.01",
            "--velocity", "5", "--json")
    )[0]
    got = granflow.Model("savage1982", "table-6.1", diameter=0.01).avalanche(5.0)
    for k, v in got.items():
        assert expected[k] == v, k


def test_bad_input_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="savage2099"):
        granflow.Model("savage2099", "table-6.1")
    with pytest.raises(ValueError, match="table-9"):
        granflow.Model("savage1982", "table-9")
    with pytest.raises(ValueError, match="fricton"):
        granflow.Model("stress-coefficient", "table-6.3", critical_state={"fricton": 0.4})
    with pytest.raises(ValueError, match="density"):
        granflow.Model("savage1982", "table-6.1", density=-1)
    with pytest.raises(ValueError, match="void_ratio"):
        granflow.Model("savage1982", "table-6.1").state(0.3, 1.0)
    with pytest.raises(ValueError, match="None"):
        granflow.Model("savage1982", "table-6.1", restitution=None)


def test_version_is_the_cli_version(cli):
    assert cli("--version").split()[-1] == granflow.__version__
