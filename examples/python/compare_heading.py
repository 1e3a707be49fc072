"""Compare the learned heading policy (train_heading.py) with constant-bias turning on a 90° turn.

The constant-bias controller is ``caudal simulate robots/tadpole-n3.toml --bias-deg B``: the
bias B held for the whole run (the script checks that the env with a constant action gives
the same heading as ``Robot.simulate(bias_deg=B)``). Compared: the learned policy, the best
constant bias of a grid (shortest time to the target) and 10° (the console's turn step and
issue 12's check bias; the thesis reports no turning bias), each signed toward the target.

Run from the project root after training::

    python examples/python/compare_heading.py --policy out/heading-policy/policy.json

Metrics (heading ψ = the head's yaw relative to the start; ψ̄ = ψ averaged over one tail beat,
centred, which removes the head's ±3.6° sway at 1.7 Hz):

- ``t_turn_s``: first time ψ̄ is within 5° of the target (``t_turn_instant_s``: the same for ψ).
- ``overshoot_deg``: the largest ψ̄ − target over the run (degrees past the target in the
  turn's direction, 0 if never past). A constant bias never holds: it circles, so its
  overshoot is where the run's end leaves it and grows with the run.
- ``hold_rms_deg``: RMS of target − ψ̄ over the last ``--hold-s`` seconds.
- ``power_w``: mean actuator power over the run; ``speed_m_s``: mean speed along the heading
  (``power_turn_w``, ``speed_turn_m_s``: the same until ``t_turn_s``).

Writes ``compare.json``, ``compare.md`` and ``compare.png`` to ``--out`` (default: the
policy's folder).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from train_heading import load_policy, make_env, run_episode, constant_bias_policy  # noqa: E402

TOL_DEG = 5.0


def beat_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over n samples (shorter windows at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(len(x))
    lo = np.clip(i - n // 2, 0, len(x))
    hi = np.clip(i - n // 2 + n, 0, len(x))
    return (c[hi] - c[lo]) / (hi - lo)


def metrics(rows, target_deg: float, control_hz: float, beat_hz: float, hold_s: float) -> dict:
    t = np.array([r["t_s"] for r in rows])
    err = np.array([r["heading_error_deg"] for r in rows])
    s = math.copysign(1.0, target_deg)
    psi = target_deg - err  # heading relative to the start (unwrapped enough for ≤ 180° turns)
    psi = np.degrees(np.unwrap(np.radians(psi)))
    psib = beat_mean(psi, max(1, round(control_hz / beat_hz)))
    eb = target_deg - psib

    def first(mask):
        return float(t[np.argmax(mask)]) if mask.any() else None

    hold = t >= t[-1] - hold_s
    past = s * (psib - target_deg)
    t_turn = first(np.abs(eb) <= TOL_DEG)
    turn = t <= (t_turn if t_turn is not None else t[-1])
    power = np.array([r["power_w"] for r in rows])
    speed = np.array([r["speed_m_s"] for r in rows])
    return {
        "t_turn_s": t_turn,
        "t_turn_instant_s": first(np.abs(err) <= TOL_DEG),
        "overshoot_deg": float(max(0.0, past.max())),
        "overshoot_instant_deg": float(max(0.0, (s * (psi - target_deg)).max())),
        "wrong_way_deg": float(max(0.0, -(s * psib).min())),
        "hold_rms_deg": float(np.sqrt(np.mean(eb[hold] ** 2))),
        "final_error_deg": float(eb[-1]),
        "power_w": float(power.mean()),
        "speed_m_s": float(speed.mean()),
        "power_turn_w": float(power[turn].mean()),
        "speed_turn_m_s": float(speed[turn].mean()),
        "return": float(sum(r["reward"] for r in rows)),
        "_t": t,
        "_psi": psi,
        "_psib": psib,
        "_bias": np.array([r["bias_deg"] for r in rows]),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policy", type=Path, default=Path("out/heading-policy/policy.json"))
    ap.add_argument("--target-deg", type=float, default=90.0)
    ap.add_argument("--duration-s", type=float, default=90.0)
    ap.add_argument("--hold-s", type=float, default=30.0, help="window at the end for hold_rms_deg, s")
    ap.add_argument("--biases", type=float, nargs="+", default=[5, 10, 15, 17.5, 20, 22.5, 25], help="constant biases tried, deg")
    ap.add_argument("--reference-bias", type=float, default=10.0, help="constant bias always reported, deg")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    out = args.out or args.policy.parent
    out.mkdir(parents=True, exist_ok=True)

    import caudal

    policy, pj = load_policy(args.policy)
    hz = float(pj["env"]["control_hz"])
    robot = caudal.Robot.bundled("tadpole-n3")
    beat_hz = 1.7  # robots/tadpole-n3.toml gait.frequency_hz
    env = make_env(args.target_deg, args.duration_s, hz)
    s = math.copysign(1.0, args.target_deg)

    def run(pol):
        _, rows = run_episode(pol, env, record=True)
        return metrics(rows, args.target_deg, hz, beat_hz, args.hold_s)

    consts = {b: run(constant_bias_policy(s * b)) for b in sorted(set(args.biases) | {args.reference_bias})}
    reach = {b: m for b, m in consts.items() if m["t_turn_s"] is not None}
    best_b = min(reach, key=lambda b: reach[b]["t_turn_s"]) if reach else max(consts, key=lambda b: consts[b]["return"])

    # The env's constant action is `caudal simulate --bias-deg B` (same engine, same start).
    sim = robot.simulate(bias_deg=s * best_b, duration_s=args.duration_s).timeseries
    m = consts[best_b]
    check = float(np.max(np.abs(np.interp(m["_t"], sim["t_s"], sim["head_yaw_deg"]) - m["_psi"])))

    runs = {"learned policy": run(policy), f"constant bias {s * best_b:+g}° (best)": m}
    if args.reference_bias != best_b:
        runs[f"constant bias {s * args.reference_bias:+g}°"] = consts[args.reference_bias]

    public = lambda d: {k: (round(v, 6) if isinstance(v, float) else v) for k, v in d.items() if not k.startswith("_")}  # noqa: E731
    result = {
        "target_deg": args.target_deg,
        "duration_s": args.duration_s,
        "tolerance_deg": TOL_DEG,
        "beat_hz": beat_hz,
        "hold_window_s": args.hold_s,
        "policy": str(args.policy),
        "best_constant_bias_deg": best_b,
        "constant_vs_cli_max_heading_diff_deg": round(check, 6),
        "controllers": {k: public(v) for k, v in runs.items()},
        "constant_bias_grid": {f"{b:g}": public(v) for b, v in consts.items()},
    }
    (out / "compare.json").write_text(json.dumps(result, indent=2) + "\n")
    md = markdown(runs, args)
    (out / "compare.md").write_text(md)
    plot(runs, args, out / "compare.png")
    print(md, flush=True)
    print(f"constant bias vs `caudal simulate --bias-deg {s * best_b:g}`: max heading difference {check:.3f}°")
    return 0


def markdown(runs, args) -> str:
    f = lambda v, p=1: "—" if v is None else f"{v:.{p}f}"  # noqa: E731
    lines = [
        f"| controller ({args.target_deg:g}° turn, {args.duration_s:g} s) | time to ±{TOL_DEG:g}° (s) | overshoot (°) | "
        f"hold RMS, last {args.hold_s:g} s (°) | wrong-way dip (°) | mean power, run / turn (W) | "
        "mean speed, run / turn (m/s) | return |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, m in runs.items():
        circ = not name.startswith("learned")
        over = f(m["overshoot_deg"]) + (f" at {args.duration_s:g} s, circling" if circ and m["overshoot_deg"] > TOL_DEG else "")
        lines.append(
            f"| {name} | {f(m['t_turn_s'])} | {over} | {f(m['hold_rms_deg'])} | {f(m['wrong_way_deg'])} | "
            f"{f(m['power_w'], 3)} / {f(m['power_turn_w'], 3)} | {f(m['speed_m_s'], 3)} / {f(m['speed_turn_m_s'], 3)} | "
            f"{f(m['return'], 1)} |"
        )
    return "\n".join(lines) + "\n"


def plot(runs, args, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7.0, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    T = args.target_deg
    ax.axhspan(T - TOL_DEG, T + TOL_DEG, color="0.85", label=f"target ±{TOL_DEG:g}°")
    for (name, m), c in zip(runs.items(), ["C0", "C1", "C2", "C3"]):
        ax.plot(m["_t"], m["_psi"], color=c, lw=0.5, alpha=0.45)
        ax.plot(m["_t"], m["_psib"], color=c, lw=1.6, label=name)
        bx.plot(m["_t"], m["_bias"], color=c, lw=1.0)
    ax.set_ylabel("heading (°)")
    ax.set_title(f"Tail N3, {T:g}° turn: heading (thin: instantaneous, thick: beat mean)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    bx.set_ylabel("bias command (°)")
    bx.set_xlabel("time (s)")
    bx.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
