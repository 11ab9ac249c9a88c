"""Campaign points from Python: the points and configs `granflow campaign` runs."""

import json
import os
import pathlib

import pytest

import granflow

QUICK = "examples/campaigns/quick.toml"


@pytest.fixture(scope="module")
def quick(root):
    return granflow.campaign_points(root / QUICK)


def test_quick_campaign_has_four_crossed_points(quick):
    assert [p["name"] for p in quick] == ["p0000", "p0001", "p0002", "p0003"]
    assert [p["index"] for p in quick] == [0, 1, 2, 3]
    settings = [(p["settings"]["control.sigma_z"], p["settings"]["shear.bottom_velocity"]) for p in quick]
    assert settings == [(984.0, 3.0), (984.0, 6.0), (2000.0, 3.0), (2000.0, 6.0)]
    assert all(list(p["settings"]) == ["control.sigma_z", "shear.bottom_velocity"] for p in quick)
    for p, (sigma_z, velocity) in zip(quick, settings):
        assert p["series"] is None and p["starts_from"] is None and p["cell"] == "plane-shear"
        c = p["config"]
        assert c["cell"]["particles"] == 231 and c["cell"]["cells_x"] == 5
        assert c["control"] == {"mode": "stress", "sigma_z": sigma_z}
        assert c["shear"]["bottom_velocity"] == velocity and c["shear"]["increments"] == 2


def test_a_point_config_builds_the_plane_shear_cell(quick):
    p = quick[3]
    cell = granflow.PlaneShearCell(json.dumps(p["config"]), "json", p["name"], [], 1)
    phase, step, total, _ = cell.progress()
    assert step == 0 and total > 0 and not cell.finished


def test_text_and_dict_give_the_same_points(root, quick):
    text = (root / QUICK).read_text()
    assert granflow.campaign_points(text) == quick
    as_dict = {
        "campaign": {"cell": "plane-shear"},
        "base": quick[0]["config"],
        "axis": [
            {"key": "control.sigma_z", "values": [984.0, 2000.0]},
            {"key": "shear.bottom_velocity", "values": [3.0, 6.0]},
        ],
    }
    assert granflow.campaign_points(as_dict) == quick


def test_base_config_is_read_relative_to_the_campaign_or_base_dir(root, tmp_path):
    path = root / "examples/campaigns/stepped-case-C.toml"
    points = granflow.campaign_points(path)
    assert [p["settings"]["shear.bottom_velocity"] for p in points] == [6.29, 5.0, 4.0]
    assert [p["starts_from"] for p in points] == [None, 0, 1]
    for p in points:
        c = p["config"]
        # examples/dem/table-3.2-C.toml, then [base], then the axis value.
        assert c["cell"]["diameter"] == 0.04 and c["control"]["sigma_z"] == 984.0
        assert c["shear"]["min_shear_time"] == 2.0 and c["shear"]["min_average_time"] == 2.0
        assert c["shear"]["bottom_velocity"] == p["settings"]["shear.bottom_velocity"]
    text = path.read_text()
    # As text, the base config is relative to base_dir (or the current directory).
    assert granflow.campaign_points(text, base_dir=path.parent) == points
    cwd = os.getcwd()
    try:
        os.chdir(path.parent)
        assert granflow.campaign_points(text) == points
    finally:
        os.chdir(cwd)
    with pytest.raises(ValueError, match="campaign.base_config"):
        granflow.campaign_points(text, base_dir=tmp_path)


def test_series_are_named(root):
    points = granflow.campaign_points(root / "examples/campaigns/thesis-framework.toml")
    series = {p["series"] for p in points}
    assert {"critical-state", "stress-1kPa"} <= series
    stepped = [p for p in points if p["series"] == "stress-1kPa"]
    assert stepped[0]["starts_from"] is None and stepped[1]["starts_from"] == stepped[0]["index"]


@pytest.mark.parametrize(
    "text,field",
    [
        ('[campaign]\ncell = "plane-shear"\n', "axis"),
        ('[campaign]\ncell = "ring"\n[[axis]]\nkey = "control.sigma_z"\nvalues = [1.0]\n', "cell"),
        ('[campaign]\ncell = "plane-shear"\ncolour = 1\n[[axis]]\nkey = "a"\nvalues = [1]\n', "colour"),
        ('[campaign]\ncell = "plane-shear"\n[[axis]]\nkey = "control.sigma_z"\n', "values"),
        ('[campaign]\ncell = "plane-shear"\n[[axis]]\nkey = "cell.colour"\nvalues = [1]\n', "colour"),
        (
            '[campaign]\ncell = "plane-shear"\n[[axis]]\nkey = "shear.bottom_velocity"\n'
            "range = { from = 1.0, to = 2.0, count = 0 }\n",
            "range.count",
        ),
    ],
)
def test_bad_campaigns_name_the_key(text, field):
    with pytest.raises(ValueError, match=field):
        granflow.campaign_points(text)


def test_a_bad_point_config_names_the_point_and_key(root):
    text = (root / QUICK).read_text().replace("values = [984.0, 2000.0]", "values = [984.0, -5.0]")
    with pytest.raises(ValueError, match="point p0002: .*sigma_z"):
        granflow.campaign_points(text)


def test_bad_campaign_arguments():
    with pytest.raises(ValueError, match="campaign"):
        granflow.campaign_points(42)
    with pytest.raises(FileNotFoundError):
        granflow.campaign_points("no-such-campaign.toml")
