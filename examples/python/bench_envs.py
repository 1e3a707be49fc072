"""Environment steps per second per core at a 20 Hz control rate (issue 16), beside the cost
of the engine alone over the same control periods, for every caudal/ Gymnasium environment.

    python examples/python/bench_envs.py [--seconds 5] [--json]

One process, one thread (one core). Prints a markdown table (or one JSON object).
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import caudal

IDS = ["caudal/TadpoleCruise-v0", "caudal/TadpoleHeading-v0", "caudal/StiffnessFish-v0"]
ROBOT = {"caudal/TadpoleCruise-v0": "tadpole-n3", "caudal/TadpoleHeading-v0": "tadpole-n3", "caudal/StiffnessFish-v0": "stiffness-fish"}


def env_rate(env_id, seconds):
    env = gym.make(env_id)
    env.action_space.seed(0)
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        n += 1
        if term or trunc:
            env.reset()
    return n / (time.perf_counter() - t0)


def engine_rate(robot, seconds, dt=0.05):
    sim = caudal.Robot.bundled(robot).simulator()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        sim.advance(dt)
        n += 1
    return n / (time.perf_counter() - t0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rows = []
    for i in IDS:
        e = env_rate(i, a.seconds)
        g = engine_rate(ROBOT[i], a.seconds)
        rows.append({"env": i, "env_steps_per_s": e, "engine_steps_per_s": g, "realtime_factor": e * 0.05, "overhead_us_per_step": 1e6 * (1 / e - 1 / g)})
    if a.json:
        print(json.dumps({"control_hz": 20, "rows": rows}))
        return
    print("| environment | env steps/s (1 core) | engine alone, steps/s | × real time | env overhead, µs/step |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| `{r['env']}` | {r['env_steps_per_s']:.0f} | {r['engine_steps_per_s']:.0f} | {r['realtime_factor']:.0f} | {r['overhead_us_per_step']:.0f} |")


if __name__ == "__main__":
    main()
