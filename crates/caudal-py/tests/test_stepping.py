"""`robot.simulator()`: issue 7's stepping from Python. Stepping in control steps ends where
one simulation does, steering turns the robot, bad commands name their field, and the GIL is
released while the engine steps."""

import math
import threading
import time

import pytest

import caudal


@pytest.fixture(scope="module")
def tadpole():
    return caudal.Robot.bundled("tadpole-n3")


def test_bundled_robot_is_the_repository_file(tadpole):
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    f = caudal.Robot.load(root / "robots" / "tadpole-n3.toml")
    a = tadpole.simulate(duration_s=4).summary
    b = f.simulate(duration_s=4).summary
    assert a["speed_m_s"] == b["speed_m_s"]
    with pytest.raises(caudal.InputError, match="tadpole-n3"):
        caudal.Robot.bundled("no-such-robot")


def test_stepping_ends_where_one_simulation_does(tadpole):
    sim = tadpole.simulator(amplitude_deg=30, frequency_hz=2)
    for _ in range(160):
        sim.advance(0.05)
    s = sim.state()
    assert s["t_s"] == pytest.approx(8.0, abs=1e-12)
    one = tadpole.simulate(amplitude_deg=30, frequency_hz=2, duration_s=8).timeseries
    x_end, x0 = float(one["head_x_m"].iloc[-1]), float(one["head_x_m"].iloc[0])
    assert abs(s["x_m"] - x_end) < 2e-3 * abs(x_end - x0)
    assert len(s["joint_angle_rad"]) == len(sim.joints) == len(s["servo_current_a"])


def test_a_bias_set_between_steps_turns_the_robot_and_its_mirror_turns_back(tadpole):
    def yaw(b):
        sim = tadpole.simulator()
        sim.advance(2.0)
        sim.set(bias_deg=b)
        sim.advance(6.0)
        return sim.state()["yaw_rad"]

    z, p, m = yaw(0), yaw(15), yaw(-15)
    assert abs(p - z) > 0.05
    assert abs((p - z) + (m - z)) < 0.02 * abs(p - z)


def test_reset_replays_the_same_swim_bit_for_bit(tadpole):
    sim = tadpole.simulator()
    sim.advance(3.0)
    a = sim.state()
    sim.reset()
    assert sim.time_s == 0.0
    sim.advance(3.0)
    assert sim.state() == a


def test_bad_commands_name_the_field(tadpole):
    sim = tadpole.simulator()
    with pytest.raises(caudal.InputError, match="free_length_m"):
        sim.set(free_length_m=0.01)
    with pytest.raises(caudal.InputError, match="bias_deg"):
        sim.set(bias_deg=math.nan)
    with pytest.raises(caudal.InputError, match="dt"):
        sim.advance(-1.0)
    with pytest.raises(caudal.InputError, match="joint"):
        sim.set(joint_targets_deg=[0.0])  # the CPG takes no joint targets
    assert issubclass(caudal.InputError, ValueError)


def test_direct_joint_targets_move_the_joints(tadpole):
    sim = tadpole.simulator(gait="direct")
    n = len(sim.joints)
    sim.set(joint_targets_deg=[0.0] * (n - 1) + [20.0])
    sim.advance(2.0)
    ang = sim.state()["joint_angle_rad"]
    assert ang[-1] == pytest.approx(math.radians(20.0), abs=math.radians(2.0))


def test_the_stiffness_fish_slider_moves_between_strokes():
    fish = caudal.Robot.bundled("stiffness-fish")
    sim = fish.simulator()
    lo, hi = sim.free_length_range_m
    p = sim.period_s
    sim.advance(1.25 * p)
    sim.set(free_length_m=hi)
    sim.advance(0.5 * p)
    assert sim.state()["free_length_m"] != hi  # still in the stroke
    sim.advance(0.5 * p)
    s = sim.state()
    assert s["free_length_m"] == hi
    assert s["t_s"] == pytest.approx(2.25 * p, abs=1e-9)
    assert len(s["servo_current_a"]) == 2  # two servos of the five-bar
    with pytest.raises(caudal.InputError, match="free_length_m"):
        sim.set(free_length_m=hi * 2)


def test_advance_releases_the_gil(tadpole):
    sims = [tadpole.simulator() for _ in range(2)]
    spans = []

    def run(sim):
        t0 = time.perf_counter()
        for _ in range(20):
            sim.advance(1.0)
        spans.append((t0, time.perf_counter()))

    ticks = [0]
    stop = threading.Event()

    def python_thread():
        while not stop.is_set():
            ticks[0] += 1

    py = threading.Thread(target=python_thread)
    py.start()
    ts = [threading.Thread(target=run, args=(s,)) for s in sims]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    stop.set()
    py.join()
    (a0, a1), (b0, b1) = spans
    assert max(a0, b0) < min(a1, b1), "the two stepping threads overlap"
    assert ticks[0] > 1000, "a Python thread ran while the engine stepped"
