"""The ring shear cell from Python gives the run of `granflow dem ring-shear`, bit for bit,
with spheres and with the thesis's angular clumps."""

import csv
import json
import math

import pytest

import granflow

# A tiny cell (d = 5 mm, R_i = 2 d, R_o = 4 d, 250 particles, short phases), as the Rust tests'.
TINY = """
[cell]
diameter = 0.005
inner_radius = 0.01
outer_radius = 0.02
height = 0.048
particles = 250

[control]
sigma_z = 20000.0

[shear]
angular_velocity = 40.0
increments = 2
increment_steps = 150
min_shear_time = 0.004
max_shear_time = 0.004
min_average_time = 0.002

[procedure]
growth_stages = 5
growth_steps = 60
consolidation_steps = 2500

[measure]
sample_every = 5
record_samples = 4
"""

ANGULAR = TINY + """
[clumps]
template = "thesis-angular"
fraction = 0.5
seed = 3
"""


@pytest.mark.parametrize("text", [TINY, ANGULAR], ids=["spheres", "angular"])
def test_summary_and_profiles_equal_the_cli(cli, tmp_path, text):
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(text)
    cli("dem", "ring-shear", str(cfg), "--out", str(tmp_path / "out"), "--quiet")
    expected = json.loads((tmp_path / "out" / "summary.json").read_text())
    r = granflow.ring_shear(cfg, progress=False)
    for k, v in expected.items():
        if not k.startswith("wall_seconds") and k not in ("config", "threads"):
            assert r.summary[k] == v or (isinstance(v, float) and math.isnan(v) and math.isnan(r.summary[k])), k
    assert r.summary["clumps"] == (125 if "clumps" in text else 0)
    for name, profile in [("profiles.csv", r.vertical_profile), ("profiles_radial.csv", r.radial_profile)]:
        rows = list(csv.DictReader(open(tmp_path / "out" / name)))
        assert len(rows) == len(next(iter(profile.values()))), name
        for col, values in profile.items():
            if col in rows[0]:
                for row, x in zip(rows, values):
                    assert (row[col] in ("", "NaN", "nan") and math.isnan(x)) or float(row[col]) == x, (name, col)
    assert len(r.timeseries["time"]) == len(r.timeseries["phase"]) > 0


def test_a_bad_clumps_section_names_the_field(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(TINY + "\n[clumps]\nfraction = 2.0\n")
    with pytest.raises(ValueError, match="clumps.fraction"):
        granflow.ring_shear(cfg, progress=False)
