"""The plane-shear cell from Python gives the run of `granflow dem plane-shear`, bit for bit."""

import csv
import json

import numpy as np
import pytest

import granflow

# A tiny cell (5d × 5d, 231 spheres, short set-up and shearing), as in the CLI's own tests.
TINY = """
[cell]
diameter = 0.04
cells_x = 5
cells_y = 5
particles = 231

[control]
sigma_z = 984.0

[shear]
bottom_velocity = 6.0
increments = 2
increment_steps = 500
min_shear_time = 0.02
min_average_time = 0.01
max_shear_time = 0.02

[procedure]
growth_stages = 10
growth_steps = 100
consolidation_steps = 1000
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("ps")
    (d / "tiny.toml").write_text(TINY)
    return d / "tiny.toml"


def test_summary_timeseries_and_profiles_equal_the_cli(cli, tiny, tmp_path):
    cli("dem", "plane-shear", str(tiny), "--out", str(tmp_path / "out"), "--quiet")
    expected = json.loads((tmp_path / "out" / "summary.json").read_text())
    r = granflow.plane_shear(tiny, progress=False)
    for k, v in expected.items():
        if not k.startswith("wall_seconds"):
            assert r.summary[k] == v, k
    rows = list(csv.DictReader(open(tmp_path / "out" / "timeseries.csv")))
    assert len(rows) == len(r.timeseries["time"])
    for col in ("time", "void_ratio", "friction_coefficient"):
        if col in rows[0]:
            assert [float(x[col]) for x in rows] == r.timeseries[col].tolist(), col
    prof = list(csv.DictReader(open(tmp_path / "out" / "profiles.csv")))
    assert [float(x["solid_fraction"]) for x in prof] == r.profiles["solid_fraction"].tolist()


def test_a_checkpointed_run_resumed_equals_one_run(tiny, tmp_path):
    one = granflow.plane_shear(tiny, progress=False)
    ck = tmp_path / "ck.bin"
    cell = granflow.PlaneShearCell(tiny.read_text(), "toml", str(tiny), [], 1)
    cell.advance(1500)
    cell.save_checkpoint(str(ck))
    del cell
    resumed = granflow.plane_shear(tiny, progress=False, checkpoint=ck, resume=True)
    for k, v in one.summary.items():
        if k != "wall_seconds":
            assert resumed.summary[k] == v, k
    assert np.array_equal(resumed.timeseries["time"], one.timeseries["time"])


def test_two_threads_give_the_same_numbers(tiny):
    a = granflow.plane_shear(tiny, progress=False, threads=1)
    b = granflow.plane_shear(tiny, progress=False, threads=2)
    for k, v in a.summary.items():
        if k not in ("wall_seconds", "threads"):
            assert b.summary[k] == v, k


def test_bad_configs_name_the_key(tiny):
    with pytest.raises(ValueError, match="bottom_velocty"):
        granflow.plane_shear(tiny, set={"shear.bottom_velocty": 5}, progress=False)
    with pytest.raises(ValueError, match="procedure.time_step"):
        granflow.plane_shear(tiny, set={"procedure.time_step": 1e-3}, progress=False)
    with pytest.raises(ValueError, match="threads"):
        granflow.plane_shear(tiny, threads=100000, progress=False)
    with pytest.raises(RuntimeError, match="checkpoint|truncated|magic|checksum"):
        bad = tiny.parent / "bad.bin"
        bad.write_bytes(b"not a checkpoint")
        granflow.PlaneShearCell.from_checkpoint(str(bad), 1)


def test_frames_when_pandas_is_installed(tiny):
    pd = pytest.importorskip("pandas")
    r = granflow.plane_shear(tiny, progress=False)
    ts = r.timeseries_frame()
    assert isinstance(ts, pd.DataFrame) and list(ts["time"]) == r.timeseries["time"].tolist()
    assert len(r.profiles_frame()) == len(r.profiles["z"])
