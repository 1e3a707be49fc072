"""`caudal.sweep`: locally it writes the CLI's results; on a two-node Ray cluster (loopback,
one CPU per node) it writes the same rows, and a killed Ray sweep resumes with nothing lost
or duplicated."""

import csv
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import caudal

ROOT = Path(__file__).resolve().parents[3]


def study(tmp, duration_s=6.0, amplitudes=(20.0, 30.0, 40.0)):
    p = tmp / "study.toml"
    p.write_text(
        f"""robot = "{ROOT / 'robots' / 'tadpole-n3.toml'}"
[set]
duration_s = {duration_s}
frequency_hz = 2.0
[[parameter]]
name = "amplitude_deg"
values = [{", ".join(str(a) for a in amplitudes)}]
[[parameter]]
name = "phase_lag_deg"
values = [30.0, 60.0]
"""
    )
    return p


def rows(path):
    """results.csv as {case: row without the wall time}."""
    with open(path) as f:
        return {r["case"]: {k: v for k, v in r.items() if not k.startswith("wall")} for r in csv.DictReader(f)}


def cli():
    exe = ROOT / "target" / "release" / "caudal"
    return str(exe) if exe.exists() else shutil.which("caudal")


def test_a_local_sweep_writes_the_cli_results(tmp_path):
    s = study(tmp_path)
    df = caudal.sweep(s, out=tmp_path / "py", progress=False)
    assert list(df["case"]) == list(range(6))
    assert list(df.columns) == caudal.Study.load(s).columns
    assert (tmp_path / "py" / "results.parquet").exists()
    exe = cli()
    if exe is None:
        pytest.skip("no caudal binary")
    subprocess.run([exe, "sweep", str(s), "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    assert rows(tmp_path / "py" / "results.csv") == rows(tmp_path / "cli" / "results.csv")


def test_a_bad_executor_or_shard_names_the_field(tmp_path):
    s = study(tmp_path)
    with pytest.raises(caudal.InputError, match="executor"):
        caudal.sweep(s, executor="dask")
    with pytest.raises(caudal.InputError, match="shard"):
        caudal.sweep(s, shard=(2, 2), progress=False)


def test_a_progress_callable_counts_to_the_total(tmp_path):
    seen = []
    caudal.sweep(study(tmp_path), progress=lambda d, n: seen.append((d, n)))
    assert seen[-1] == (6, 6)


# --- Ray -------------------------------------------------------------------------------------

ray = pytest.importorskip("ray")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """Two Ray nodes on loopback, one CPU each, with a token of their own."""
    home = tmp_path_factory.mktemp("ray")
    bindir = Path(sys.executable).parent
    exe = str(bindir / "ray") if (bindir / "ray").exists() else "ray"
    env = dict(os.environ, RAY_AUTH_TOKEN_PATH=str(home / "auth_token"), RAY_USAGE_STATS_ENABLED="0")
    (home / "auth_token").write_text(os.urandom(32).hex())
    port = free_port()
    addr = f"127.0.0.1:{port}"
    head = [exe, "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}", "--num-cpus=1", "--include-dashboard=false"]
    subprocess.run(head, check=True, env=env, capture_output=True, timeout=300)
    try:
        subprocess.run([exe, "start", f"--address={addr}", "--num-cpus=1"], check=True, env=env, capture_output=True, timeout=300)
        yield addr, env
    finally:
        subprocess.run([exe, "stop", "--force"], env=env, capture_output=True, timeout=300)


def run_ray_sweep(s, out, addr, env, extra=""):
    code = f"""
import caudal, ray
ray.init(address={addr!r}, log_to_driver=False)
assert len([n for n in ray.nodes() if n["Alive"]]) == 2, ray.nodes()
caudal.sweep({str(s)!r}, out={str(out)!r}, executor="ray", progress=False{extra})
"""
    return subprocess.Popen([sys.executable, "-c", code], env=env)


def test_a_ray_sweep_on_two_nodes_writes_the_local_rows(tmp_path, cluster):
    addr, env = cluster
    s = study(tmp_path)
    caudal.sweep(s, out=tmp_path / "local", progress=False)
    p = run_ray_sweep(s, tmp_path / "ray", addr, env, ", chunk_size=1")
    assert p.wait(timeout=600) == 0
    assert rows(tmp_path / "ray" / "results.csv") == rows(tmp_path / "local" / "results.csv")
    assert (tmp_path / "ray" / "results.parquet").exists()


def test_a_killed_ray_sweep_resumes_with_nothing_lost_or_duplicated(tmp_path, cluster):
    addr, env = cluster
    s = study(tmp_path, duration_s=30.0, amplitudes=(15.0, 20.0, 25.0, 30.0, 35.0, 40.0))
    out = tmp_path / "ray"
    p = run_ray_sweep(s, out, addr, env, ", chunk_size=1")
    csv_path = out / "results.csv"
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:
        if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 4:  # header + 3 rows
            break
        time.sleep(0.02)
    killed = p.poll() is None
    if killed:
        p.send_signal(signal.SIGKILL)
        p.wait()
    before = len(rows(csv_path))
    q = run_ray_sweep(s, out, addr, env)
    assert q.wait(timeout=600) == 0
    with open(csv_path) as f:
        cases = [r["case"] for r in csv.DictReader(f)]
    assert sorted(cases, key=int) == [str(k) for k in range(12)], "every case once"
    caudal.sweep(s, out=tmp_path / "local", progress=False)
    assert rows(csv_path) == rows(tmp_path / "local" / "results.csv")
    assert not killed or before < 12, "the kill landed mid-sweep"
