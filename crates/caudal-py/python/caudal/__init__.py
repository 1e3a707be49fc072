"""caudal in Python: simulate biomimetic fish robots with caudal's Rust engine.

>>> import caudal
>>> robot = caudal.Robot.load("robots/tadpole-n3.toml")
>>> result = robot.simulate(amplitude_deg=30, frequency_hz=2, phase_lag_deg=30, duration_s=20)
>>> result.summary["speed_m_s"]          # the same number as `caudal simulate ... --json`
>>> result.timeseries                     # a pandas DataFrame (dict of numpy arrays without pandas)

Units are in the names: ``_deg`` degrees, ``_hz`` Hz, ``_s`` seconds, ``_m_s`` m/s, ``_w`` W.
The engine runs with the GIL released, so simulations on Python threads run in parallel.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Tuple, Union

from . import _caudal

__all__ = [
    "InputError",
    "Robot",
    "SimulationResult",
    "Simulator",
    "Study",
    "sweep",
    "optimize",
    "identify",
    "analyze",
]
__version__ = "0.1.0"

InputError = _caudal.InputError
InputError.__module__ = "caudal"


class SimulationResult:
    """The result of :meth:`Robot.simulate`.

    ``summary`` is a dict with exactly the keys of ``caudal simulate ROBOT --json``
    (``speed_m_s`` in m/s, ``mean_power_w`` in W, ``cot`` dimensionless, …, plus
    ``wall_time_s``, ``solver``, ``inputs`` and ``warnings``). ``timeseries`` holds the sampled
    trajectory, one column per quantity with its unit in the name (``t_s``, ``head_x_m``,
    ``forward_speed_m_s``, ``power_w``, joint angles ``*_angle_deg``, …).
    """

    __slots__ = ("summary", "_columns", "_timeseries")

    def __init__(self, summary: Dict[str, Any], columns: List[Tuple[str, Any]]):
        self.summary: Dict[str, Any] = summary
        self._columns = columns
        self._timeseries: Any = None

    @property
    def warnings(self) -> List[str]:
        """Warnings of the engine and of the summary (also in ``summary["warnings"]``)."""
        return list(self.summary.get("warnings", []))

    @property
    def timeseries(self) -> Any:
        """The time series: a pandas DataFrame when pandas is installed, else a dict of
        float64 numpy arrays keyed by column name (units in the names)."""
        if self._timeseries is None:
            import numpy as np

            # The engine's buffers, handed over without a copy (float64 numpy arrays).
            arrays = {name: np.asarray(values, dtype=np.float64) for name, values in self._columns}
            try:
                import pandas as pd
            except ImportError:
                self._timeseries = arrays
            else:
                self._timeseries = pd.DataFrame(arrays, copy=False)
        return self._timeseries

    def __repr__(self) -> str:
        s = self.summary
        return (
            f"SimulationResult(robot={s['inputs']['robot']!r}, speed_m_s={s.get('speed_m_s')!r}, "
            f"mean_power_w={s.get('mean_power_w')!r})"
        )


class Robot:
    """A robot loaded from its TOML file (``robots/*.toml``)."""

    __slots__ = ("_native",)

    def __init__(self, native: Any):
        self._native = native

    @classmethod
    def load(cls, path: Union[str, "os.PathLike[str]"]) -> "Robot":
        """Load a robot file (TOML).

        Raises :class:`InputError` if the file is missing or invalid (the CLI's message).
        """
        return cls(_caudal.Robot.load(os.fspath(path)))

    @classmethod
    def bundled(cls, name: str) -> "Robot":
        """A robot bundled in the package: the repository's ``robots/NAME.toml`` (embedded in
        the wheel), e.g. ``"tadpole-n3"`` or ``"stiffness-fish"``."""
        return cls(_caudal.Robot.bundled(name))

    def simulator(
        self,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        *,
        current_m_s: Optional[float] = None,
        servo_model: bool = False,
        gait: Optional[str] = None,
        mode: Optional[str] = None,
        gamma_m: Optional[float] = None,
        delta_l_m: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
    ) -> "Simulator":
        """A steppable engine (issue 7's stepping): built once, advanced by any time step,
        steered between steps.

        The parameters are :meth:`simulate`'s (same checks, same messages); ``gait`` may also
        be ``"direct"``: the joints follow targets set by ``set(joint_targets_deg=...)``
        through the gait's critically damped filter (chain robots).

        >>> sim = caudal.Robot.bundled("tadpole-n3").simulator()
        >>> sim.advance(5.0); sim.set(bias_deg=10); sim.advance(5.0)
        >>> sim.state()["yaw_rad"]
        """
        return Simulator(
            self._native.simulator(
                amplitude_deg=_float(amplitude_deg),
                frequency_hz=_float(frequency_hz),
                phase_lag_deg=_float(phase_lag_deg),
                bias_deg=_float(bias_deg),
                current_m_s=_float(current_m_s),
                servo_model=bool(servo_model),
                gait=gait,
                mode=mode,
                gamma_m=_float(gamma_m),
                delta_l_m=_float(delta_l_m),
                rtol=_float(rtol),
                atol=_float(atol),
            )
        )

    @property
    def name(self) -> str:
        """The robot's name (the file's ``name``)."""
        return self._native.name

    @property
    def path(self) -> str:
        """The path the robot was loaded from."""
        return self._native.path

    def simulate(
        self,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        duration_s: Optional[float] = None,
        *,
        current_m_s: Optional[float] = None,
        thrust_test: bool = False,
        servo_model: bool = False,
        gait: Optional[str] = None,
        mode: Optional[str] = None,
        gamma_m: Optional[float] = None,
        delta_l_m: Optional[float] = None,
        rtol: Optional[float] = None,
        atol: Optional[float] = None,
        samples_per_cycle: Optional[int] = None,
    ) -> SimulationResult:
        """Simulate one gait, as ``caudal simulate ROBOT --json`` does with the same flags.

        Every parameter left at ``None`` keeps the robot file's value.

        :param amplitude_deg: joint amplitude A, degrees.
        :param frequency_hz: beat frequency f, Hz.
        :param phase_lag_deg: phase lag ξ between neighbouring joints, degrees (CPG gait).
        :param bias_deg: tail bias B held by the bias joint, degrees (non-zero: the robot turns).
        :param duration_s: simulated time, s (1e-3 … 1e6).
        :param current_m_s: uniform water current along the initial heading, m/s (-5 … 5).
        :param thrust_test: clamp the head on the thrust rig and report the mean thrust (N).
        :param servo_model: joints follow a servo model with speed and torque limits.
        :param gait: ``"cpg"`` (eq. 3.1) or ``"wave"`` (eqs. 2.1–2.3).
        :param mode: bistable fish: ``"monostable"`` or ``"bistable"``.
        :param gamma_m: bistable fish: γ of the monostable arc, m.
        :param delta_l_m: bistable fish: precompression ΔL of the bistable path, m.
        :param rtol: relative tolerance of the integrator (1e-12 … 0.1).
        :param atol: absolute tolerance of the integrator (1e-15 … 1).
        :param samples_per_cycle: samples recorded per beat period (4 … 10000).
        :returns: a :class:`SimulationResult` (``.summary`` dict, ``.timeseries`` table).
        :raises InputError: a parameter out of range or not applicable to this robot; the
            message names the field (as the CLI's flag) and its allowed range.

        The GIL is released while the engine runs.
        """
        if samples_per_cycle is not None and samples_per_cycle < 0:
            raise InputError(
                f"--samples-per-cycle = {samples_per_cycle} is out of range: "
                "4 ≤ --samples-per-cycle ≤ 10000"
            )
        text, columns = self._native.simulate(
            amplitude_deg=_float(amplitude_deg),
            frequency_hz=_float(frequency_hz),
            phase_lag_deg=_float(phase_lag_deg),
            bias_deg=_float(bias_deg),
            duration_s=_float(duration_s),
            current_m_s=_float(current_m_s),
            thrust_test=bool(thrust_test),
            servo_model=bool(servo_model),
            gait=gait,
            mode=mode,
            gamma_m=_float(gamma_m),
            delta_l_m=_float(delta_l_m),
            rtol=_float(rtol),
            atol=_float(atol),
            samples_per_cycle=samples_per_cycle,
        )
        return SimulationResult(json.loads(text), columns)

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, path={self.path!r})"


class Simulator:
    """A robot's engine stepped and steered from Python (see :meth:`Robot.simulator`).

    ``advance`` releases the GIL. The stiffness fish's slider (``set(free_length_m=...)``)
    moves at the next beat-period boundary (the model is rebuilt there with the state
    carried over); time, work and energy run on.
    """

    __slots__ = ("_native",)

    def __init__(self, native: Any):
        self._native = native

    def set(
        self,
        *,
        amplitude_deg: Optional[float] = None,
        frequency_hz: Optional[float] = None,
        phase_lag_deg: Optional[float] = None,
        bias_deg: Optional[float] = None,
        amplitudes_deg: Optional[List[float]] = None,
        biases_deg: Optional[List[float]] = None,
        joint_targets_deg: Optional[List[float]] = None,
        free_length_m: Optional[float] = None,
    ) -> None:
        """Steer between steps; arguments left at ``None`` are unchanged.

        :param amplitude_deg: amplitude of every undulating joint, degrees (CPG: filtered).
        :param frequency_hz: beat frequency, Hz (the phase runs on).
        :param phase_lag_deg: phase lag ξ between neighbouring joints, degrees.
        :param bias_deg: bias B of the bias joint, degrees (CPG: filtered, eq. 3.1).
        :param amplitudes_deg: amplitude per oscillator, degrees.
        :param biases_deg: bias per oscillator, degrees.
        :param joint_targets_deg: target per joint channel, degrees (``gait="direct"``).
        :param free_length_m: stiffness fish: slider free length L_s, m (its range is
            :attr:`free_length_range_m`).
        :raises InputError: a value out of range or a command this gait does not take.
        """
        self._native.set(
            amplitude_deg=_float(amplitude_deg),
            frequency_hz=_float(frequency_hz),
            phase_lag_deg=_float(phase_lag_deg),
            bias_deg=_float(bias_deg),
            amplitudes_deg=None if amplitudes_deg is None else [float(v) for v in amplitudes_deg],
            biases_deg=None if biases_deg is None else [float(v) for v in biases_deg],
            joint_targets_deg=None
            if joint_targets_deg is None
            else [float(v) for v in joint_targets_deg],
            free_length_m=_float(free_length_m),
        )

    def advance(self, dt: float) -> None:
        """Advance by ``dt`` seconds, landing on ``time_s + dt`` exactly (GIL released)."""
        self._native.advance(float(dt))

    def reset(self) -> None:
        """Back to the start state (the gait it was built with, the file's free length)."""
        self._native.reset()

    def state(self) -> Dict[str, Any]:
        """What the sensors (and the twin) read now, units in the keys: ``t_s``, ``x_m``,
        ``y_m``, ``yaw_rad``, ``yaw_rate_rad_s`` (IMU), ``forward_speed_m_s``,
        ``lateral_speed_m_s`` (head axes; the twin's truth), ``joint_angle_rad``,
        ``joint_rate_rad_s``, ``joint_torque_n_m`` (lists over :attr:`joints`),
        ``servo_current_a`` (one per servo: two for a five-bar joint), ``power_w``,
        ``work_j``, ``electrical_energy_j``, ``free_length_m`` (stiffness fish, else None)."""
        return self._native.state()

    @property
    def time_s(self) -> float:
        """Time since the start, s."""
        return self._native.time_s

    @property
    def period_s(self) -> float:
        """Beat period of the gait now, s."""
        return self._native.period_s

    @property
    def joints(self) -> List[str]:
        """Names of the actuated joints (order of the state's joint lists)."""
        return self._native.joints

    @property
    def mass_kg(self) -> float:
        """Robot mass, kg."""
        return self._native.mass_kg

    @property
    def body_length_m(self) -> float:
        """Body length, m."""
        return self._native.body_length_m

    @property
    def free_length_range_m(self) -> Optional[Tuple[float, float]]:
        """The stiffness fish's slider range ``(min, max)``, m; None for other robots."""
        return self._native.free_length_range_m

    def __repr__(self) -> str:
        return f"Simulator(t_s={self.time_s!r}, joints={self.joints!r})"


from ._sweep import Study, sweep  # noqa: E402
from ._reports import analyze, identify, optimize  # noqa: E402

try:  # Gymnasium environments under caudal/ ids, when gymnasium is installed.
    import gymnasium as _gym  # noqa: F401
except ImportError:  # pragma: no cover
    pass
else:
    from . import envs as _envs

    _envs.register()


def _float(v: Optional[float]) -> Optional[float]:
    return None if v is None else float(v)
