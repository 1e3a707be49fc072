"""Train a small heading controller for ``caudal/TadpoleHeading-v0`` with CMA-ES (issue 16).

The policy is ``bias = 25° · tanh(w · f + b)`` over the features
``f = (sin e, cos e, yaw rate, commanded bias)`` (5 weights), or with ``--hidden H`` a
one-hidden-layer tanh MLP over the same features. Each candidate is scored on fixed
episodes (targets +90°, -90°, +45°, -45°, ... relative to the start heading; the engine is
deterministic), fitness = mean episode return. CPU only; ``--workers`` processes.

Run from the project root (the venv with caudal, gymnasium, cma, matplotlib)::

    python examples/python/train_heading.py                 # about 4 minutes on 2 cores
    python examples/python/train_heading.py --smoke --out /tmp/h   # a few seconds (CI)

Writes to ``--out`` (default ``out/heading-policy``): ``policy.json`` (weights and the env
settings), ``learning_curve.csv`` (generation, evaluations, best, best so far, mean
fitness, wall time) and ``learning_curve.png``. Given ``--seed`` the run is deterministic
(except the wall-time column).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

ENV_ID = "caudal/TadpoleHeading-v0"
FEATURES = ["sin_err", "cos_err", "yaw_rate_rad_s", "commanded_bias"]
#: Training targets (deg, relative to the start heading); ``--episodes N`` takes the first N.
TARGETS_DEG = [90.0, -90.0, 45.0, -45.0, 67.5, -67.5, 30.0, -30.0]


def features(obs: np.ndarray) -> np.ndarray:
    """The policy's inputs from the env's observation (sin e, cos e, yaw rate, ..., bias)."""
    return np.array([obs[0], obs[1], obs[2], obs[-1]], dtype=np.float64)


class Policy:
    """``a = tanh(W2 · tanh(W1 f + b1) + b2)`` (``hidden > 0``) or ``a = tanh(w · f + b)``;
    the env maps ``a ∈ [-1, 1]`` onto bias -25…25°."""

    def __init__(self, params: Sequence[float], hidden: int = 0):
        self.hidden = int(hidden)
        self.params = np.asarray(params, dtype=np.float64)
        n = len(FEATURES)
        if self.params.size != self.size(hidden):
            raise ValueError(f"{self.params.size} parameters, expected {self.size(hidden)}")
        p = self.params
        if self.hidden == 0:
            self.w, self.b = p[:n], p[n]
        else:
            h = self.hidden
            self.W1 = p[: h * n].reshape(h, n)
            self.b1 = p[h * n : h * n + h]
            self.w2 = p[h * n + h : h * n + 2 * h]
            self.b2 = p[-1]

    @staticmethod
    def size(hidden: int = 0) -> int:
        n = len(FEATURES)
        return n + 1 if hidden == 0 else hidden * n + hidden + hidden + 1

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        f = features(obs)
        if self.hidden == 0:
            z = float(self.w @ f + self.b)
        else:
            z = float(self.w2 @ np.tanh(self.W1 @ f + self.b1) + self.b2)
        return np.array([math.tanh(z)], dtype=np.float32)


def make_env(target_deg: float, episode_s: float, control_hz: float = 20.0):
    import gymnasium as gym

    import caudal  # noqa: F401  (registers the environments)

    return gym.make(ENV_ID, target_heading_deg=target_deg, episode_s=episode_s, control_hz=control_hz).unwrapped


def run_episode(policy, env, seed: int = 0, record: bool = False):
    """One episode; returns the return, or (return, rows) with ``record``."""
    obs, _ = env.reset(seed=seed)
    total, rows, done = 0.0, [], False
    while not done:
        a = policy(obs)
        obs, r, term, trunc, info = env.step(a)
        total += r
        done = term or trunc
        if record:
            rows.append({**info, "bias_deg": 25.0 * float(np.clip(a[0], -1, 1)), "reward": r})
    return (total, rows) if record else total


def load_policy(path) -> "tuple[Policy, dict]":
    """The policy saved by this script and its JSON (env settings under ``"env"``)."""
    d = json.loads(Path(path).read_text())
    return Policy(d["params"], d.get("hidden", 0)), d


# Worker state: one env per (target, episode length), built once per process.
_ENVS: Dict[tuple, object] = {}


def _evaluate(task) -> float:
    params, hidden, target, episode_s = task
    key = (target, episode_s)
    if key not in _ENVS:
        _ENVS[key] = make_env(target, episode_s)
    return run_episode(Policy(params, hidden), _ENVS[key])


def constant_bias_policy(bias_deg: float):
    """A constant bias toward the target's side (the sign follows the target)."""

    def policy(obs, _a=np.array([bias_deg / 25.0], dtype=np.float32)):
        return _a

    return policy


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--generations", type=int, default=80)
    ap.add_argument("--popsize", type=int, default=12)
    ap.add_argument("--episodes", type=int, default=4, help=f"training episodes per candidate, targets {TARGETS_DEG[:4]}…")
    ap.add_argument("--episode-s", type=float, default=60.0, help="episode length, s")
    ap.add_argument("--hidden", type=int, default=0, help="hidden units (0: linear-tanh policy)")
    ap.add_argument("--sigma0", type=float, default=1.0)
    ap.add_argument("--bound", type=float, default=5.0, help="|parameter| ≤ bound (0: unbounded)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--out", type=Path, default=Path("out/heading-policy"))
    ap.add_argument("--smoke", action="store_true", help="tiny run for CI: 2 generations, popsize 4, 2 episodes of 5 s")
    args = ap.parse_args(argv)
    if args.smoke:
        args.generations, args.popsize, args.episodes, args.episode_s = 2, 4, 2, 5.0
    if not 1 <= args.episodes <= len(TARGETS_DEG):
        ap.error(f"--episodes must be 1..{len(TARGETS_DEG)}")

    import cma

    targets = TARGETS_DEG[: args.episodes]
    n = Policy.size(args.hidden)
    # cma treats seed 0 as "random": shift by one so every --seed is deterministic.
    opts = {"popsize": args.popsize, "seed": args.seed + 1, "verbose": -9}
    if args.bound > 0:
        opts["bounds"] = [-args.bound, args.bound]
    es = cma.CMAEvolutionStrategy(np.zeros(n), args.sigma0, opts)
    args.out.mkdir(parents=True, exist_ok=True)

    # Fork keeps the workers cheap to start; each builds its envs on first use.
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    pool = ctx.Pool(args.workers) if args.workers > 1 else None
    mapper = pool.map if pool else map

    def fitness(cands) -> List[float]:
        tasks = [(list(c), args.hidden, t, args.episode_s) for c in cands for t in targets]
        rets = np.array(list(mapper(_evaluate, tasks))).reshape(len(cands), len(targets))
        return list(rets.mean(axis=1))

    # Reference: the best constant bias of the CLI (20°, signed toward the target).
    ref = float(np.mean([run_episode(constant_bias_policy(math.copysign(20.0, t)), make_env(t, args.episode_s)) for t in targets]))

    t0 = time.perf_counter()
    curve, best_f, best_x = [], -math.inf, np.zeros(n)
    for g in range(1, args.generations + 1):
        xs = es.ask()
        fs = fitness(xs)
        es.tell(xs, [-f for f in fs])  # cma minimises
        i = int(np.argmax(fs))
        if fs[i] > best_f:
            best_f, best_x = fs[i], np.array(xs[i])
        curve.append(
            {
                "generation": g,
                "evaluations": g * args.popsize,
                "best": round(fs[i], 6),
                "best_so_far": round(best_f, 6),
                "mean": round(float(np.mean(fs)), 6),
                "wall_s": round(time.perf_counter() - t0, 3),
            }
        )
        print(f"gen {g:3d}  best {fs[i]:9.3f}  best so far {best_f:9.3f}  mean {np.mean(fs):9.3f}  {curve[-1]['wall_s']:7.1f} s", flush=True)
    wall = time.perf_counter() - t0
    if pool:
        pool.close()
        pool.join()

    policy = {
        "kind": "tanh-linear" if args.hidden == 0 else "tanh-mlp",
        "hidden": args.hidden,
        "features": FEATURES,
        "params": [float(v) for v in best_x],
        "action": "a = tanh(w . f + b), bias_deg = 25 a" if args.hidden == 0 else "a = tanh(w2 . tanh(W1 f + b1) + b2), bias_deg = 25 a",
        "env": {"id": ENV_ID, "control_hz": 20.0, "episode_s": args.episode_s, "action_bounds_deg": [-25.0, 25.0]},
        "training": {
            "algorithm": f"CMA-ES (cma {cma.__version__})",
            "targets_deg": targets,
            "generations": args.generations,
            "popsize": args.popsize,
            "sigma0": args.sigma0,
            "bound": args.bound,
            "seed": args.seed,
            "workers": args.workers,
            "fitness": "mean episode return over the targets",
            "best_fitness": best_f,
            "constant_bias_20deg_fitness": ref,
            "wall_s": round(wall, 2),
        },
    }
    (args.out / "policy.json").write_text(json.dumps(policy, indent=2) + "\n")
    with open(args.out / "learning_curve.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(curve[0]))
        w.writeheader()
        w.writerows(curve)
    plot_curve(curve, ref, args.out / "learning_curve.png", args)
    print(f"best fitness {best_f:.3f} (constant 20° bias: {ref:.3f}); {wall:.1f} s; wrote {args.out}")
    return 0


def plot_curve(curve, ref: float, path: Path, args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = [r["generation"] for r in curve]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(g, [r["best_so_far"] for r in curve], label="best so far")
    ax.plot(g, [r["best"] for r in curve], ".", ms=3, alpha=0.6, label="best of generation")
    ax.plot(g, [r["mean"] for r in curve], label="generation mean", alpha=0.8)
    ax.axhline(ref, color="k", ls="--", lw=1, label="constant bias 20° (toward target)")
    lo = min(min(r["best"] for r in curve), ref)
    hi = max(max(r["best_so_far"] for r in curve), ref)
    ax.set_ylim(lo - 0.3 * (hi - lo + 1e-9), hi + 0.15 * (hi - lo + 1e-9))
    ax.set_xlabel("generation")
    ax.set_ylabel("mean episode return")
    tg = ", ".join(f"{t:+g}°" for t in TARGETS_DEG[: args.episodes])
    ax.set_title(f"CMA-ES on TadpoleHeading-v0: popsize {args.popsize}, {args.episode_s:g} s episodes to {tg}", fontsize=9)
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
