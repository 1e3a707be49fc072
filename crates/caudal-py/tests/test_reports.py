"""`caudal.optimize`, `caudal.identify` and `caudal.analyze` give the CLI's `--json` objects
(apart from wall times) and their tables as DataFrames; bad input raises InputError."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

import caudal

ROOT = Path(__file__).resolve().parents[3]


def cli():
    exe = ROOT / "target" / "release" / "caudal"
    return str(exe) if exe.exists() else shutil.which("caudal")


def cli_json(*args):
    exe = cli()
    if exe is None:
        pytest.skip("no caudal binary")
    out = subprocess.run([exe, *map(str, args), "--json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def no_wall(v):
    if isinstance(v, dict):
        return {k: no_wall(x) for k, x in v.items() if not k.startswith("wall")}
    if isinstance(v, list):
        return [no_wall(x) for x in v]
    return v


def test_analyze_gives_the_cli_object_and_one_row_per_run():
    pool = ROOT / "data" / "examples" / "pool"
    a = caudal.analyze(pool)
    assert no_wall(a.summary) == no_wall(cli_json("analyze", pool.resolve()))
    runs = a.runs
    assert len(runs) == len(a.summary["runs"]) > 1
    assert list(runs.columns)[0] == "run"
    with pytest.raises(caudal.InputError, match="mass_kg"):
        caudal.analyze(pool, mass_kg=-1)
    with pytest.raises(caudal.InputError, match="no such file"):
        caudal.analyze(ROOT / "no-such-recording.csv")


def test_identify_gives_the_cli_object_and_its_surface(tmp_path):
    f = ROOT / "studies" / "identify-fin-quick.toml"
    r = caudal.identify(f, out=tmp_path / "id")
    assert no_wall(r.summary) == no_wall(cli_json("identify", f.resolve()))
    s = r.surface
    assert len(s) == 30 * 20
    best = s.loc[s["mean_rmse_m"].idxmin()]
    assert best["fin.drag_coefficient"] == pytest.approx(r.best["fin.drag_coefficient"])
    assert len(r.fits) == len(r.summary["cases"])
    assert (tmp_path / "id" / "result.json").exists()
    with pytest.raises(caudal.InputError, match="method"):
        caudal.identify(f, method="annealing")


def test_optimize_gives_the_cli_object(tmp_path):
    study = tmp_path / "opt.toml"
    study.write_text(
        f"""name = "small-optimum"
robot = "{ROOT / 'robots' / 'tadpole-n3.toml'}"
[set]
duration_s = 6.0
frequency_hz = 2.0
[[parameter]]
name = "amplitude_deg"
values = [20.0, 30.0, 40.0]
[[parameter]]
name = "phase_lag_deg"
values = [30.0, 60.0, 90.0]
[optimize]
c1 = 0.5
c2 = 0.5
"""
    )
    o = caudal.optimize(study, out=tmp_path / "py")
    assert no_wall(o.summary) == no_wall(cli_json("optimize", study, "--out", tmp_path / "cli"))
    assert set(o.best) == {"amplitude_deg", "phase_lag_deg"}
    assert {"speed_m_s", "mean_power_w"} <= set(o.pareto.columns)
    assert (tmp_path / "py" / "pareto.csv").exists()
    with pytest.raises(caudal.InputError, match="optimize"):
        caudal.optimize(ROOT / "studies" / "tadpole-n3-sweep.toml")
