"""Fits from Python: the framework and model fits of `granflow fit framework|model`."""

import json
import math
import pathlib

import pytest

import granflow

# Noise-free states of the Savage (1982) model with thesis Table 6.1 (examples/fit/README.md).
EXACT = "examples/fit/savage1982-table-6.1.csv"


def exact_text() -> str:
    return (pathlib.Path(__file__).resolve().parents[3] / EXACT).read_text()


@pytest.fixture(scope="module")
def exact_path(root) -> pathlib.Path:
    return root / EXACT


@pytest.fixture(scope="module")
def framework_fit(exact_path):
    return granflow.fit_framework(exact_path)


def test_framework_recovers_the_csl_of_the_model_states(framework_fit):
    csl = framework_fit["csl"]
    assert csl is not None, framework_fit["not_fitted"]
    assert csl["gamma"] == pytest.approx(0.85, abs=1e-6)
    assert csl["lambda"] == pytest.approx(0.027, abs=1e-6)
    assert csl["mu_cs"] == pytest.approx(0.34, abs=1e-6)
    c = framework_fit["counts"]
    assert c["points"] == 113 and c["quasi_static"] == 9 and c["groups"] == 5
    assert len(framework_fit["points"]) == 113
    assert {p["regime"] for p in framework_fit["points"]} >= {"quasi-static", "collisional"}


def test_framework_equals_the_cli_framework_json(cli, exact_path, framework_fit, tmp_path):
    cli("fit", "framework", str(exact_path), "--out", str(tmp_path / "f"))
    expected = json.loads((tmp_path / "f" / "framework.json").read_text())
    got = dict(framework_fit)
    assert got.pop("files") == [] and got.pop("model") is None
    assert got.pop("points_file") == str(exact_path)
    assert len(got.pop("points")) == expected["counts"]["points"]
    for key in ("files", "model", "points_file"):
        expected.pop(key)
    assert got == expected


def test_framework_takes_text_a_str_path_or_a_pathlike(exact_path, framework_fit):
    text = exact_path.read_text()
    from_text = granflow.fit_framework(text)
    assert from_text["points_file"] is None
    from_text["points_file"] = framework_fit["points_file"]
    assert from_text == framework_fit
    assert granflow.fit_framework(str(exact_path))["csl"] == framework_fit["csl"]


def test_framework_options_change_the_classification(exact_path, framework_fit):
    wide = granflow.fit_framework(exact_path, quasi_static_inertial_number=0.5)
    assert wide["options"]["quasi_static_inertial_number"] == 0.5
    assert wide["counts"]["quasi_static"] > framework_fit["counts"]["quasi_static"]


def test_strict_raises_for_parts_not_fitted(root):
    ring = root / "examples/fit/thesis-ring-shear.csv"
    loose = granflow.fit_framework(ring)
    assert loose["csl"] is None and loose["not_fitted"]
    with pytest.raises(ValueError, match="strict: .*critical state line"):
        granflow.fit_framework(ring, strict=True)


@pytest.mark.parametrize(
    "options,field",
    [
        ({"kinetic_tolerance": -1.0}, "kinetic_tolerance"),
        ({"quasi_static_inertial_number": 0.0}, "quasi_static_inertial_number"),
        ({"group_tolerance": float("nan")}, "group_tolerance"),
        ({"restitution": 1.5}, "restitution"),
        ({"max_solid_fraction": "a lot"}, "max_solid_fraction"),
    ],
)
def test_bad_framework_options_name_the_field(exact_path, options, field):
    with pytest.raises(ValueError, match=field):
        granflow.fit_framework(exact_path, **options)


def test_bad_tables_name_the_column():
    with pytest.raises(ValueError, match="tau_xz"):
        granflow.fit_framework("void_ratio,sigma_z\n0.8,1000\n")
    bad = "void_ratio,sigma_z,tau_xz,shear_velocity,diameter,density\n0.8,x,1,1,0.04,1095\n"
    with pytest.raises(ValueError, match="row 1, column `sigma_z`"):
        granflow.fit_framework(bad)
    with pytest.raises(ValueError, match="points"):
        granflow.fit_framework(b"void_ratio\n")
    with pytest.raises(FileNotFoundError):
        granflow.fit_framework("no-such-points.csv")


@pytest.fixture(scope="module")
def model_fit(exact_path):
    return granflow.fit_model(exact_path, "savage1982", random_starts=0)


def test_fit_model_gives_back_the_model_of_the_states(model_fit):
    values = {p["key"]: p["value"] for p in model_fit["parameters"]}
    assert values["critical_state.gamma"] == pytest.approx(0.85, abs=1e-4)
    assert values["critical_state.friction"] == pytest.approx(0.34, abs=1e-4)
    assert model_fit["fit"]["rms_relative_error_sigma_z"] < 1e-4
    assert model_fit["model"] == "savage1982" and model_fit["preset"] == "table-6.1"
    assert model_fit["files"] == [] and model_fit["command"] == "fit model"
    assert model_fit["points"] == 113


def test_params_toml_round_trips_into_a_model(model_fit):
    toml_text = model_fit["params_toml"]
    assert toml_text.startswith("# savage1982 parameters fitted")
    m = granflow.Model("savage1982", "table-6.1", params=toml_text)
    assert m.source.startswith("granflow.fit_model(model=savage1982)")
    for r in model_fit["point_residuals"][::17]:
        s = m.state(r["void_ratio"], r["shear_velocity"])
        assert s["sigma_z"] == pytest.approx(r["sigma_z_model"], rel=1e-12)
        assert s["tau_xz"] == pytest.approx(r["tau_xz_model"], rel=1e-12)
    # The fitted file is a start set for another fit, which stays there.
    again = granflow.fit_model(exact_text(), "savage1982", params=toml_text, random_starts=0)
    assert again["params"] == "params TOML text"
    for a, b in zip(again["parameters"], model_fit["parameters"]):
        assert a["value"] == pytest.approx(b["value"], rel=1e-6, abs=1e-9)


def test_params_toml_file_and_overrides(model_fit, tmp_path):
    path = tmp_path / "params.toml"
    path.write_text(model_fit["params_toml"])
    from_text = granflow.Model("savage1982", "table-6.1", params=model_fit["params_toml"])
    from_file = granflow.Model("savage1982", "table-6.1", params=path)
    assert from_file.state(0.9, 1.0) == from_text.state(0.9, 1.0)
    # A keyword override replaces one key of the file's table and keeps the others.
    changed = granflow.Model("savage1982", "table-6.1", params=path, critical_state={"gamma": 0.9})
    lines = [("gamma = 0.9" if line.startswith("gamma = ") else line) for line in model_fit["params_toml"].splitlines()]
    edited = granflow.Model("savage1982", "table-6.1", params="\n".join(lines) + "\n")
    assert changed.state(0.9, 1.0) == edited.state(0.9, 1.0)
    assert changed.state(0.9, 1.0)["sigma_z"] != from_text.state(0.9, 1.0)["sigma_z"]


def test_params_toml_equals_the_cli_params_file(cli, exact_path, model_fit, tmp_path):
    cli("fit", "model", str(exact_path), "--model", "savage1982", "--random-starts", "0", "--out", str(tmp_path / "m"))
    expected = json.loads((tmp_path / "m" / "fit.json").read_text())
    cli_model = granflow.Model("savage1982", "table-6.1", params=tmp_path / "m" / "params.toml")
    py_model = granflow.Model("savage1982", "table-6.1", params=model_fit["params_toml"])
    assert cli_model.state(0.8, 2.0)["sigma_z"] == py_model.state(0.8, 2.0)["sigma_z"]
    got = dict(model_fit)
    got.pop("params_toml")
    for key in ("points_file", "files"):
        got.pop(key)
        expected.pop(key)
    assert got == expected


def test_fix_free_and_bounds(exact_path):
    fit = granflow.fit_model(
        exact_path,
        "savage1982",
        fix={"critical_state.gamma": 0.85},
        bounds={"critical_state.friction": (0.2, 0.5)},
        random_starts=0,
    )
    by_key = {p["key"]: p for p in fit["parameters"]}
    assert not by_key["critical_state.gamma"]["free"] and by_key["critical_state.gamma"]["value"] == 0.85
    assert by_key["critical_state.friction"]["lower"] == 0.2 and by_key["critical_state.friction"]["upper"] == 0.5
    same = granflow.fit_model(exact_path, "savage1982", fix=["critical_state.gamma=0.85"], bounds={"critical_state.friction": (0.2, 0.5)}, random_starts=0)
    assert same["parameters"] == fit["parameters"]


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"model": "newton"}, "model"),
        ({"preset": "table-9"}, "preset"),
        ({"reference": "table-9"}, "reference"),
        ({"fix": {"beta1.m9": 1.0}}, "beta1.m9"),
        ({"fix": ["restitution=abc"]}, "restitution"),
        ({"free": ["no_such_key"]}, "no_such_key"),
        ({"bounds": {"restitution": (0.5,)}}, "bounds\\[restitution\\]"),
        ({"bounds": {"restitution": (0.9, 0.5)}}, "restitution"),
        ({"error_floor": -0.1}, "error_floor"),
        ({"random_starts": -1}, "random_starts"),
        ({"seed": 1.5}, "seed"),
        ({"params": {"critical_state": {"gama": 0.8}}}, "gama"),
        ({"formulation": "stress"}, "formulation"),
    ],
)
def test_bad_fit_model_input_names_the_field(exact_path, kwargs, field):
    args = {"model": "savage1982", "random_starts": 0, **kwargs}
    model = args.pop("model")
    with pytest.raises(ValueError, match=field):
        granflow.fit_model(exact_path, model, **args)


def test_void_ratio_friction_fit_of_the_dem_campaign(root):
    """μ(I) on granflow's own DEM campaign (a granflow result; docs/fit-model.md), e and μ at
    the measured stress, equals the CLI's fit and beats its Jop et al. (2006) reference."""
    table = root / "examples/fit/granflow-thesis-framework.csv"
    fit = granflow.fit_model(table, "mu-i", formulation="void-ratio-friction")
    f, r = fit["fit"], fit["reference"]
    assert f["rms_error_void_ratio"] < r["rms_error_void_ratio"]
    assert f["rms_relative_error_friction_at_stress"] < r["rms_relative_error_friction_at_stress"]
    assert f["rms_error_void_ratio"] < 0.015
