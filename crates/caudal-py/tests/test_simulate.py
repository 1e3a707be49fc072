"""Tests of the Python package `caudal` (issue 16): the summary equals the CLI's JSON, bad
input raises InputError naming the field, the GIL is released, the time series has columns."""

import json
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

import caudal

ROOT = Path(__file__).resolve().parents[3]
TADPOLE = ROOT / "robots" / "tadpole-n3.toml"
CASE = dict(amplitude_deg=30, frequency_hz=2, phase_lag_deg=30, duration_s=20)
FLAGS = ["--amplitude-deg", "30", "--frequency-hz", "2", "--phase-lag-deg", "30", "--duration-s", "20"]


def cli():
    """The release binary if it was built, else `caudal` on PATH, else None."""
    exe = ROOT / "target" / "release" / "caudal"
    if exe.exists():
        return str(exe)
    return shutil.which("caudal")


@pytest.fixture(scope="module")
def robot():
    return caudal.Robot.load(TADPOLE)


@pytest.fixture(scope="module")
def result(robot):
    return robot.simulate(**CASE)


def strip_wall(s):
    s = dict(s)
    s.pop("wall_time_s")
    return s


def test_summary_equals_cli_json(result):
    exe = cli()
    if exe is None:
        pytest.skip("no caudal binary (cargo build --release -p caudal-cli)")
    out = subprocess.run(
        [exe, "simulate", str(TADPOLE), *FLAGS, "--json"], check=True, capture_output=True, text=True
    )
    expected = json.loads(out.stdout)
    assert set(result.summary) == set(expected)
    assert abs(result.summary["speed_m_s"] - expected["speed_m_s"]) <= 1e-9
    got = strip_wall(result.summary)
    exp = strip_wall(expected)
    # inputs.robot_file is the path as given: the CLI got the same absolute path.
    assert got == exp


def test_summary_is_reproducible(robot, result):
    again = robot.simulate(**CASE)
    assert strip_wall(again.summary) == strip_wall(result.summary)
    for key in ["speed_m_s", "mean_power_w", "cot", "solver", "inputs", "warnings", "wall_time_s"]:
        assert key in result.summary
    assert result.summary["inputs"]["amplitude_deg"] == 30
    assert result.summary["speed_m_s"] > 0


def test_input_error_names_field_and_range(robot):
    with pytest.raises(caudal.InputError) as e:
        robot.simulate(duration_s=-1)
    assert "--duration-s" in str(e.value)
    assert "1e6" in str(e.value) or "1000000" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(caudal.InputError, match="--samples-per-cycle"):
        robot.simulate(samples_per_cycle=2)
    with pytest.raises(caudal.InputError, match="--gait"):
        robot.simulate(gait="sine")


def test_load_missing_file_is_input_error(tmp_path):
    with pytest.raises(caudal.InputError):
        caudal.Robot.load(tmp_path / "nope.toml")


def test_timeseries_columns(result):
    ts = result.timeseries
    cols = list(ts.keys()) if isinstance(ts, dict) else list(ts.columns)
    for c in ["t_s", "head_x_m", "head_y_m", "head_yaw_deg", "forward_speed_m_s", "power_w", "work_j"]:
        assert c in cols
    assert any(c.endswith("_angle_deg") for c in cols)
    t = ts["t_s"]
    assert len(t) > 10
    assert abs(float(t[len(t) - 1]) - result.summary["inputs"]["duration_s"]) < 1e-12


def test_timeseries_without_pandas_is_dict_of_arrays(result, monkeypatch):
    import sys

    import numpy as np

    monkeypatch.setitem(sys.modules, "pandas", None)
    r = caudal.SimulationResult(result.summary, result._columns)
    ts = r.timeseries
    assert isinstance(ts, dict)
    assert isinstance(ts["t_s"], np.ndarray) and ts["t_s"].dtype == np.float64


def test_threads_overlap_gil_released(robot):
    """Two simulations on two threads overlap in time, and a third Python thread keeps
    running meanwhile: the engine runs without the GIL."""
    spans = {}
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    def run(i):
        t0 = time.perf_counter()
        robot.simulate(frequency_hz=2, duration_s=300)
        spans[i] = (t0, time.perf_counter())

    ticker = threading.Thread(target=tick)
    ticker.start()
    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    stop.set()
    ticker.join()
    (a0, a1), (b0, b1) = spans[0], spans[1]
    lo, hi = max(a0, b0), min(a1, b1)
    assert hi > lo, spans
    # Held GIL: no Python thread could tick while the engine runs.
    during = sum(1 for t in ticks if lo <= t <= hi)
    assert during >= 5, (during, spans)


def test_help_has_units():
    doc = caudal.Robot.simulate.__doc__
    assert "Hz" in doc and "degrees" in doc


def test_timeseries_shares_the_engine_buffers(result):
    """Zero-copy: the DataFrame's columns are the arrays the engine filled, handed over."""
    np = pytest.importorskip("numpy")
    pytest.importorskip("pandas")
    ts = result.timeseries
    name, arr = result._columns[0]
    assert np.shares_memory(ts[name].to_numpy(), arr)
