"""The Gymnasium environments under caudal/ ids: they pass the checker, vectorise, seed
reproducibly, and their actions reach the robot (a turn policy turns, a faster gait is
faster, the slider follows the action)."""

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import caudal  # noqa: E402,F401  (registers the environments)

IDS = ["caudal/TadpoleCruise-v0", "caudal/TadpoleHeading-v0", "caudal/StiffnessFish-v0"]


def test_at_least_three_environments_are_registered():
    assert set(IDS) <= {i for i in gym.registry if i.startswith("caudal/")}


@pytest.mark.parametrize("env_id", IDS)
def test_the_checker_passes(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ["caudal/TadpoleCruise-v0", "caudal/TadpoleHeading-v0"])
def test_joint_targets_mode_passes_the_checker(env_id):
    check_env(gym.make(env_id, action_mode="joints").unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", IDS)
def test_a_seed_replays_the_episode(env_id):
    def episode():
        env = gym.make(env_id, episode_s=2.0)
        env.action_space.seed(3)
        obs, info = env.reset(seed=7)
        out = [obs]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(obs)
            out.append(np.float32(r))
            if term or trunc:
                break
        return np.concatenate([np.atleast_1d(o) for o in out]), info

    (a, ia), (b, ib) = episode(), episode()
    assert ia == ib
    assert np.array_equal(a, b)


def test_vector_environments_step():
    envs = gym.make_vec("caudal/TadpoleCruise-v0", num_envs=2, vectorization_mode="sync", episode_s=1.0)
    obs, _ = envs.reset(seed=0)
    assert obs.shape[0] == 2
    obs, r, term, trunc, _ = envs.step(envs.action_space.sample())
    assert r.shape == (2,) and np.all(np.isfinite(r))
    envs.close()


def test_a_held_bias_turns_toward_its_side():
    # The tail's first swing turns the head the other way (about 15° in 4 s); then it turns.
    env = gym.make("caudal/TadpoleHeading-v0", target_heading_deg=60.0, episode_s=20.0).unwrapped
    env.reset(seed=0)
    e0 = env.error()
    for _ in range(400):
        env.step(np.array([0.6], dtype=np.float32))  # bias +15°
    assert env.error() < e0 - math.radians(10), "a positive bias turns toward a positive target"


def test_a_larger_amplitude_cruises_faster():
    def speed(a):
        env = gym.make("caudal/TadpoleCruise-v0", target_speed_m_s=0.1, episode_s=8.0).unwrapped
        env.reset(seed=0)
        us = []
        for _ in range(160):
            _, _, _, _, info = env.step(np.array([a, 0.5], dtype=np.float32))
            us.append(info["speed_m_s"])
        return np.mean(us[80:])

    assert speed(0.5) > speed(-0.8) > 0.0


def test_the_slider_follows_the_action():
    env = gym.make("caudal/StiffnessFish-v0", frequency_hz=2.0, episode_s=3.0).unwrapped
    env.reset(seed=0)
    lo, hi = env.ls_range
    for _ in range(30):
        _, r, _, _, info = env.step(np.array([1.0], dtype=np.float32))
    assert info["free_length_m"] == pytest.approx(hi)
    assert np.isfinite(r)
