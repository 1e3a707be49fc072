"""Gymnasium environments: learning controllers on caudal's engine (issue 16).

Registered under ``caudal/`` ids when gymnasium is installed (``import caudal`` registers them):

=============================  ===============================================================
id                             task
=============================  ===============================================================
``caudal/TadpoleCruise-v0``    tail N3 (robots/tadpole-n3.toml) swims at a target speed
``caudal/TadpoleHeading-v0``   tail N3 turns to a target heading and holds it
``caudal/StiffnessFish-v0``    the chapter-4 fish chooses its slider's free length L_s online
                               for speed at least cost (the learned counterpart of eq. 4.48)
=============================  ===============================================================

Every environment steps the engine by one control period (``control_hz``, 20 Hz by default)
per ``step``. Actions lie in ``[-1, 1]`` and map linearly onto documented bounds (the
``ACTION_BOUNDS`` of each class); they go to the CPG (eq. 3.1), whose filters carry the tail
smoothly to the new amplitude and bias, or, with ``action_mode="joints"`` (tadpole tasks),
straight to the joints as targets (``gait="direct"``). Observations are what the robot's own
sensors could give: IMU yaw (as the sine and cosine of the heading error for the heading task)
and yaw rate, the actuated joints' angles and rates, and the servos' currents; with
``true_velocity=True`` the twin's forward and lateral speed are appended. Episodes are
reproducible: ``reset(seed=...)`` draws the task (target speed, heading or frequency) from the
environment's generator and the engine is deterministic.

Rewards per step (``dt`` the control period, ``P`` the actuator power averaged over the step):

==============================  ============================================================
environment                     reward
==============================  ============================================================
TadpoleCruise                   ``-|u - u*| / u* - w_p P / P_ref`` (``u`` forward speed over
                                the step, ``u*`` the target, ``w_p = 0.05``,
                                ``P_ref = 1 W``)
TadpoleHeading                  ``-|e| / π - w_r |r| / r_ref - w_p P / P_ref`` (``e`` heading
                                error wrapped to ``(-π, π]``, ``r`` yaw rate, ``w_r = 0.05``,
                                ``r_ref = 1 rad/s``, ``w_p = 0.01``)
StiffnessFish                   ``c₁ u / V_ref - (1 - c₁) P / P_ref`` (``u`` distance over
                                the step per ``dt``; ``c₁ = 0.5`` as eq. 4.47's weight,
                                ``V_ref = 0.2 m/s``, ``P_ref = 1 W``)
==============================  ============================================================
"""

from __future__ import annotations

import math
from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import Robot, Simulator

__all__ = ["TadpoleCruiseEnv", "TadpoleHeadingEnv", "StiffnessFishEnv", "register"]


def _wrap(a: float) -> float:
    """An angle wrapped to (-π, π]."""
    return math.atan2(math.sin(a), math.cos(a))


def _load(robot: Any, default: str) -> Robot:
    if robot is None:
        return Robot.bundled(default)
    if isinstance(robot, Robot):
        return robot
    return Robot.load(robot)


class _SwimEnv(gym.Env):
    """What the environments share: the engine, the control period, the sensor vector."""

    metadata = {"render_modes": []}

    def __init__(self, robot: Robot, control_hz: float, episode_s: float, true_velocity: bool):
        if not (math.isfinite(control_hz) and 0.5 <= control_hz <= 1000.0):
            raise ValueError(f"control_hz = {control_hz} is out of range: 0.5 ≤ control_hz ≤ 1000")
        if not (math.isfinite(episode_s) and episode_s > 0.0):
            raise ValueError(f"episode_s = {episode_s} is out of range: episode_s > 0")
        self.robot = robot
        self.dt = 1.0 / control_hz
        self.max_steps = max(1, int(round(episode_s * control_hz)))
        self.true_velocity = bool(true_velocity)
        self.sim: Optional[Simulator] = None
        self._steps = 0
        self._last: Dict[str, Any] = {}

    def _sensors(self, s: Dict[str, Any]) -> list:
        v = [s["yaw_rate_rad_s"], *s["joint_angle_rad"], *s["joint_rate_rad_s"], *s["servo_current_a"]]
        if self.true_velocity:
            v += [s["forward_speed_m_s"], s["lateral_speed_m_s"]]
        return v

    def _n_sensors(self, sim: Simulator) -> int:
        s = sim.state()
        return len(self._sensors(s))

    def _advance(self) -> Tuple[Dict[str, Any], Dict[str, Any], float, float]:
        """Step the engine one control period: (before, after, distance along the start
        heading per dt [m/s], mean power [W])."""
        assert self.sim is not None
        a = self._last
        self.sim.advance(self.dt)
        b = self.sim.state()
        self._last = b
        self._steps += 1
        # Speed over the step along the head's mean heading (the fish's swim, not its sway).
        yaw = 0.5 * (a["yaw_rad"] + b["yaw_rad"])
        u = ((b["x_m"] - a["x_m"]) * math.cos(yaw) + (b["y_m"] - a["y_m"]) * math.sin(yaw)) / self.dt
        p = (b["work_j"] - a["work_j"]) / self.dt
        return a, b, u, p

    def _truncated(self) -> bool:
        return self._steps >= self.max_steps

    @staticmethod
    def _map(x: float, lo: float, hi: float) -> float:
        x = float(np.clip(x, -1.0, 1.0))
        return lo + 0.5 * (x + 1.0) * (hi - lo)

    @staticmethod
    def _unmap(v: float, lo: float, hi: float) -> float:
        return 2.0 * (v - lo) / (hi - lo) - 1.0


class _TadpoleEnv(_SwimEnv):
    """Tail N3 of the robotic tadpole driven through its CPG or by joint targets."""

    #: Joint-target bounds of ``action_mode="joints"``, degrees.
    JOINT_BOUNDS_DEG = (-45.0, 45.0)

    def __init__(self, robot: Any, control_hz: float, episode_s: float, true_velocity: bool, action_mode: str):
        if action_mode not in ("cpg", "joints"):
            raise ValueError(f"action_mode = {action_mode!r} is out of range: one of 'cpg', 'joints'")
        super().__init__(_load(robot, "tadpole-n3"), control_hz, episode_s, true_velocity)
        self.action_mode = action_mode
        probe = self._make_sim()
        self.n_joints = len(probe.joints)
        self._n_obs_sensors = self._n_sensors(probe)

    def _make_sim(self) -> Simulator:
        return self.robot.simulator(gait="direct" if self.action_mode == "joints" else None)

    def _joint_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(self.n_joints,), dtype=np.float32)

    def _apply_joints(self, action: np.ndarray) -> None:
        assert self.sim is not None
        lo, hi = self.JOINT_BOUNDS_DEG
        self.sim.set(joint_targets_deg=[self._map(x, lo, hi) for x in np.asarray(action).ravel()])


class TadpoleCruiseEnv(_TadpoleEnv):
    """Tail N3 swims at a target forward speed, drawn per episode from ``target_range_m_s``
    (or fixed by ``target_speed_m_s``).

    Actions (``action_mode="cpg"``): ``[amplitude, frequency]`` in ``[-1, 1]`` mapped onto
    :attr:`ACTION_BOUNDS` (amplitude degrees, frequency Hz). Observation: yaw rate (rad/s),
    joint angles (rad), joint rates (rad/s), servo currents (A), [true forward and lateral
    speed, m/s], the CPG's commanded amplitude and frequency (as actions), the target
    speed (m/s).
    """

    #: Bounds of the CPG actions: amplitude (deg), frequency (Hz, the servo's 2 Hz limit).
    ACTION_BOUNDS = {"amplitude_deg": (5.0, 45.0), "frequency_hz": (0.5, 2.0)}
    W_POWER = 0.05
    P_REF_W = 1.0

    def __init__(
        self,
        robot: Any = None,
        *,
        control_hz: float = 20.0,
        episode_s: float = 20.0,
        target_speed_m_s: Optional[float] = None,
        target_range_m_s: Tuple[float, float] = (0.05, 0.2),
        true_velocity: bool = False,
        action_mode: str = "cpg",
    ):
        super().__init__(robot, control_hz, episode_s, true_velocity, action_mode)
        self.target_speed_m_s = target_speed_m_s
        self.target_range_m_s = target_range_m_s
        self.target = float(target_speed_m_s or np.mean(target_range_m_s))
        self.action_space = self._joint_space() if action_mode == "joints" else spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        n = self._n_obs_sensors + 3
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self._cmd = np.zeros(2)

    def _obs(self) -> np.ndarray:
        return np.asarray([*self._sensors(self._last), *self._cmd, self.target], dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        lo, hi = self.target_range_m_s
        self.target = float(self.target_speed_m_s if self.target_speed_m_s is not None else self.np_random.uniform(lo, hi))
        self.sim = self._make_sim()
        self._steps = 0
        self._last = self.sim.state()
        self._cmd = np.zeros(2)
        return self._obs(), {"target_speed_m_s": self.target}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).ravel()
        assert self.sim is not None
        if self.action_mode == "joints":
            self._apply_joints(a)
        else:
            (alo, ahi), (flo, fhi) = self.ACTION_BOUNDS.values()
            self.sim.set(amplitude_deg=self._map(a[0], alo, ahi), frequency_hz=self._map(a[1], flo, fhi))
            self._cmd = np.clip(a[:2], -1.0, 1.0)
        _, b, u, p = self._advance()
        reward = -abs(u - self.target) / self.target - self.W_POWER * p / self.P_REF_W
        info = {"speed_m_s": u, "power_w": p, "t_s": b["t_s"]}
        return self._obs(), float(reward), False, self._truncated(), info


class TadpoleHeadingEnv(_TadpoleEnv):
    """Tail N3 turns to a target heading and holds it. The target is drawn per episode from
    ``±target_range_deg`` (or fixed by ``target_heading_deg``), relative to the start heading.

    Actions (``action_mode="cpg"``): ``[bias]`` in ``[-1, 1]`` mapped onto
    :attr:`ACTION_BOUNDS` (degrees); the gait's amplitude and frequency stay the robot file's.
    Observation: sine and cosine of the heading error, yaw rate (rad/s), joint angles (rad),
    joint rates (rad/s), servo currents (A), [true speeds, m/s], the commanded bias (as an
    action).
    """

    #: Bounds of the CPG's bias, degrees (past about 25° tail N3 turns more slowly).
    ACTION_BOUNDS = {"bias_deg": (-25.0, 25.0)}
    W_RATE = 0.05
    W_POWER = 0.01
    P_REF_W = 1.0

    def __init__(
        self,
        robot: Any = None,
        *,
        control_hz: float = 20.0,
        episode_s: float = 40.0,
        target_heading_deg: Optional[float] = None,
        target_range_deg: Tuple[float, float] = (30.0, 90.0),
        true_velocity: bool = False,
        action_mode: str = "cpg",
    ):
        super().__init__(robot, control_hz, episode_s, true_velocity, action_mode)
        self.target_heading_deg = target_heading_deg
        self.target_range_deg = target_range_deg
        self.target = math.radians(target_heading_deg if target_heading_deg is not None else 90.0)
        self.action_space = self._joint_space() if action_mode == "joints" else spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        n = self._n_obs_sensors + 3
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self._cmd = 0.0

    def error(self) -> float:
        """Heading error target − yaw, rad, wrapped to (-π, π]."""
        return _wrap(self.target - self._last["yaw_rad"])

    def _obs(self) -> np.ndarray:
        e = self.error()
        return np.asarray([math.sin(e), math.cos(e), *self._sensors(self._last), self._cmd], dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if self.target_heading_deg is not None:
            deg = float(self.target_heading_deg)
        else:
            lo, hi = self.target_range_deg
            deg = float(self.np_random.uniform(lo, hi)) * (1.0 if self.np_random.random() < 0.5 else -1.0)
        self.sim = self._make_sim()
        self._steps = 0
        self._last = self.sim.state()
        self.target = self._last["yaw_rad"] + math.radians(deg)
        self._cmd = 0.0
        return self._obs(), {"target_heading_deg": deg}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).ravel()
        assert self.sim is not None
        if self.action_mode == "joints":
            self._apply_joints(a)
        else:
            lo, hi = self.ACTION_BOUNDS["bias_deg"]
            self.sim.set(bias_deg=self._map(a[0], lo, hi))
            self._cmd = float(np.clip(a[0], -1.0, 1.0))
        _, b, u, p = self._advance()
        e = self.error()
        reward = -abs(e) / math.pi - self.W_RATE * abs(b["yaw_rate_rad_s"]) - self.W_POWER * p / self.P_REF_W
        info = {"heading_error_deg": math.degrees(e), "power_w": p, "speed_m_s": u, "t_s": b["t_s"]}
        return self._obs(), float(reward), False, self._truncated(), info


class StiffnessFishEnv(_SwimEnv):
    """The chapter-4 fish chooses its slider's free length ``L_s`` online. The beat frequency
    is drawn per episode from ``frequency_range_hz`` (or fixed by ``frequency_hz``) at the
    robot file's amplitude; the rule ``L_ss(f)`` of eq. (4.48) is what a good policy learns.

    Action: ``[L_s]`` in ``[-1, 1]`` mapped onto the spring's range
    (``spring.min_free_length_m … spring.max_free_length_m``, m); the slider moves at the next
    stroke boundary (between strokes, Fig. 4.21). Observation: yaw rate (rad/s), the driven
    joint's angle (rad) and rate (rad/s), the two servos' currents (A), [true speeds, m/s],
    the slider's free length now (as an action) and the frequency (Hz).
    """

    C1 = 0.5
    V_REF_M_S = 0.2
    P_REF_W = 1.0

    def __init__(
        self,
        robot: Any = None,
        *,
        control_hz: float = 20.0,
        episode_s: float = 10.0,
        frequency_hz: Optional[float] = None,
        frequency_range_hz: Tuple[float, float] = (1.0, 3.0),
        true_velocity: bool = False,
    ):
        super().__init__(_load(robot, "stiffness-fish"), control_hz, episode_s, true_velocity)
        probe = self.robot.simulator()
        rng = probe.free_length_range_m
        if rng is None:
            raise ValueError(f"robot = {self.robot.path} is out of range: a stiffness-fish robot (kind = \"stiffness-fish\")")
        self.ls_range = rng
        self.frequency_hz = frequency_hz
        self.frequency_range_hz = frequency_range_hz
        self.f = float(frequency_hz or np.mean(frequency_range_hz))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        n = self._n_sensors(probe) + 2
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)

    def _obs(self) -> np.ndarray:
        ls = self._last["free_length_m"]
        return np.asarray([*self._sensors(self._last), self._unmap(ls, *self.ls_range), self.f], dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        lo, hi = self.frequency_range_hz
        self.f = float(self.frequency_hz if self.frequency_hz is not None else self.np_random.uniform(lo, hi))
        self.sim = self.robot.simulator(frequency_hz=self.f)
        self._steps = 0
        self._last = self.sim.state()
        return self._obs(), {"frequency_hz": self.f}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).ravel()
        assert self.sim is not None
        self.sim.set(free_length_m=self._map(a[0], *self.ls_range))
        _, b, u, p = self._advance()
        reward = self.C1 * u / self.V_REF_M_S - (1.0 - self.C1) * p / self.P_REF_W
        info = {"speed_m_s": u, "power_w": p, "free_length_m": b["free_length_m"], "t_s": b["t_s"]}
        return self._obs(), float(reward), False, self._truncated(), info


_IDS = {
    "caudal/TadpoleCruise-v0": "caudal.envs:TadpoleCruiseEnv",
    "caudal/TadpoleHeading-v0": "caudal.envs:TadpoleHeadingEnv",
    "caudal/StiffnessFish-v0": "caudal.envs:StiffnessFishEnv",
}


def register() -> None:
    """Register the environments under their ``caudal/`` ids (done by ``import caudal``)."""
    for env_id, entry in _IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry)
