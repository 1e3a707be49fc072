"""examples/python/train_heading.py --smoke: the CMA-ES heading trainer runs end to end, writes
its policy and learning curve, and the saved policy loads and drives one short episode."""

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("cma")
pytest.importorskip("gymnasium")
pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = ROOT / "examples" / "python" / "train_heading.py"


def load_script():
    spec = importlib.util.spec_from_file_location("train_heading", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_smoke_training_writes_a_policy_that_runs(tmp_path):
    out = tmp_path / "policy"
    p = subprocess.run(
        [sys.executable, str(SCRIPT), "--smoke", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert (out / "policy.json").is_file()
    assert (out / "learning_curve.csv").is_file()
    assert (out / "learning_curve.png").is_file()

    rows = list(csv.DictReader(open(out / "learning_curve.csv")))
    assert [int(r["generation"]) for r in rows] == [1, 2]
    assert {"best", "best_so_far", "mean", "wall_s"} <= set(rows[0])

    d = json.loads((out / "policy.json").read_text())
    assert d["env"]["id"] == "caudal/TadpoleHeading-v0"

    th = load_script()
    policy, meta = th.load_policy(out / "policy.json")
    env = th.make_env(45.0, 2.0, meta["env"]["control_hz"])
    ret, steps = th.run_episode(policy, env, record=True)
    assert len(steps) == 40
    assert all(-25.0 <= s["bias_deg"] <= 25.0 for s in steps)
    assert ret == pytest.approx(sum(s["reward"] for s in steps))
