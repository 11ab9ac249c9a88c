"""The inclined-flow solver from Python gives the profile of `granflow incline`."""

import csv
import json

import numpy as np
import pytest

import granflow


@pytest.mark.parametrize("table", ["table-6.5", "table-6.6"])
def test_profile_and_summary_equal_the_cli(cli, root, tmp_path, table):
    cfg = root / "examples" / "incline" / f"{table}.toml"
    cli("incline", str(cfg), "--out", str(tmp_path))
    rows = list(csv.DictReader(open(tmp_path / "profile.csv")))
    summary = json.loads(open(tmp_path / "summary.json").read())
    r = granflow.incline(cfg)
    assert r.summary["converged"] and len(rows) == len(r.profile["Z"])
    for col in ("Z", "v_s", "u_hat", "T_hat", "F1", "sigma_z_Pa", "inertial_number"):
        assert [float(x[col]) for x in rows] == r.profile[col].tolist(), col
    assert [x["regime"] for x in rows] == list(r.profile["regime"])
    for k, v in summary.items():
        if k not in ("wall_seconds", "config"):
            assert r.summary[k] == v, k


def test_a_dict_config_with_overrides_equals_the_file_with_set(root):
    import tomllib  # Python 3.11+; the package itself needs no TOML reader

    path = root / "examples" / "incline" / "table-6.5.toml"
    as_dict = tomllib.loads(path.read_text())
    a = granflow.incline(path, set={"geometry.angle_deg": 24.0})
    as_dict["geometry"]["angle_deg"] = 24.0
    b = granflow.incline(as_dict)
    assert a.profile["u_hat"].tolist() == b.profile["u_hat"].tolist()
    assert abs(a.summary["angle_deg"] - 24.0) < 1e-12  # degrees → radians → degrees
    # A solved profile is a guess that converges at once.
    c = granflow.incline(path, set={"geometry.angle_deg": 24.0}, guess=a.profile)
    assert not c.summary["automatic_guess"] and c.summary["iterations"] <= 2
    assert np.allclose(c.profile["u_hat"], a.profile["u_hat"], rtol=1e-8)


def test_bad_configs_name_the_key(root):
    path = root / "examples" / "incline" / "table-6.5.toml"
    with pytest.raises(ValueError, match="angel_deg"):
        granflow.incline(path, set={"geometry.angel_deg": 24})
    with pytest.raises(ValueError, match="geometry.nodes"):
        granflow.incline(path, set={"geometry.nodes": 100000})
    with pytest.raises(ValueError, match="config dict: missing field `depth_ratio`"):
        granflow.incline({"geometry": {"angle_deg": 23}})
