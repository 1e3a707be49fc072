"""``caudal.optimize``, ``caudal.identify`` and ``caudal.analyze``: the CLI's commands as
functions. Each result's ``summary`` is the object the command prints with ``--json`` (built
by the same Rust code), and its tables are DataFrames (dicts of numpy arrays without pandas).
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _caudal

PathLike = Union[str, "os.PathLike[str]"]


def _table(columns: Sequence[Tuple[str, Sequence[float]]]) -> Any:
    import numpy as np

    arrays = {name: np.asarray(values, dtype=np.float64) for name, values in columns}
    try:
        import pandas as pd
    except ImportError:
        return arrays
    return pd.DataFrame(arrays)


def _records(rows: List[Dict[str, Any]]) -> Any:
    try:
        import pandas as pd
    except ImportError:
        keys: List[str] = []
        for r in rows:
            keys += [k for k in r if k not in keys]
        return {k: [r.get(k) for r in rows] for k in keys}
    return pd.DataFrame.from_records(rows)


class OptimizeResult:
    """The result of :func:`optimize`: ``summary`` (``caudal optimize --json``: ``best``,
    ``index``, ``speed_m_s``, ``mean_power_w``, ``grid_best``, ``pareto``, ``per``, …),
    ``pareto`` (the Pareto front of speed against power) and ``per`` (the optimum per group,
    when the study's ``[optimize]`` has ``per``) as tables."""

    __slots__ = ("summary",)

    def __init__(self, summary: Dict[str, Any]):
        self.summary = summary

    @property
    def best(self) -> Dict[str, float]:
        """The best parameters (name → value, in the study's units)."""
        return dict(self.summary["best"])

    @property
    def pareto(self) -> Any:
        """The Pareto front: the parameters, ``speed_m_s`` and ``mean_power_w``."""
        return _records(self.summary["pareto"])

    @property
    def per(self) -> Any:
        """The optimum per group: ``value``, the best parameters, ``index``, speed, power, CoT."""
        rows = [{"value": g["value"], **g["best"], **{k: v for k, v in g.items() if k not in ("value", "best")}} for g in self.summary["per"]]
        return _records(rows)

    def __repr__(self) -> str:
        return f"OptimizeResult(best={self.best!r}, index={self.summary['index']!r})"


def optimize(study: PathLike, out: Optional[PathLike] = None) -> OptimizeResult:
    """Optimise a study with an ``[optimize]`` table, as ``caudal optimize STUDY --json``:
    the grid (resumable in ``out``), then Nelder–Mead over its ``range`` parameters.

    :param study: the study file (TOML).
    :param out: results folder (``results.csv``, ``results.parquet``, ``pareto.csv``).
    :raises InputError: a bad study file or one without ``[optimize]``.
    """
    text = _caudal.optimize(os.path.abspath(os.fspath(study)), None if out is None else os.path.abspath(os.fspath(out)))
    return OptimizeResult(json.loads(text))


class IdentifyResult:
    """The result of :func:`identify`: ``summary`` (``caudal identify --json``: ``best``
    coefficients, ``rmse`` with ``rmse_unit``, ``evaluations``, ``cases``, …), the RMSE
    ``surface`` of the grid, the Nelder–Mead ``evaluations`` and one ``fits`` table per test
    case (``t_s``, measured and simulated)."""

    __slots__ = ("summary", "_surface", "_history", "_fits")

    def __init__(self, summary, surface, history, fits):
        self.summary: Dict[str, Any] = summary
        self._surface = surface
        self._history = history
        self._fits = fits

    @property
    def best(self) -> Dict[str, float]:
        """The identified coefficients (name → value)."""
        return dict(self.summary["best"])

    @property
    def cases(self) -> Any:
        """The test cases with their RMSE at the best coefficients."""
        return _records(self.summary["cases"])

    @property
    def surface(self) -> Any:
        """The evaluated grid: one row per point, the coefficients and the mean RMSE."""
        return _table(self._surface)

    @property
    def evaluations(self) -> Any:
        """Every Nelder–Mead evaluation in order (empty for the grid)."""
        return _table(self._history)

    @property
    def fits(self) -> List[Any]:
        """Per test case: ``t_s``, the measured and the simulated series."""
        return [_table(f) for f in self._fits]

    def __repr__(self) -> str:
        return f"IdentifyResult(best={self.best!r}, rmse={self.summary['rmse']!r} {self.summary['rmse_unit']})"


def identify(path: PathLike, method: str = "grid", out: Optional[PathLike] = None) -> IdentifyResult:
    """Identify hydrodynamic coefficients from measurements, as ``caudal identify FILE --json``
    (eqs. 3.22, 3.23, 4.34: the mean RMSE over the test cases is minimised).

    :param path: the identification file (TOML).
    :param method: ``"grid"`` (brute force) or ``"nelder-mead"``.
    :param out: folder for ``result.json``, the surface, its heat map and the fits.
    :raises InputError: a bad identification file, measurement or method.
    """
    text, surface, history, fits = _caudal.identify(
        os.path.abspath(os.fspath(path)), method, None if out is None else os.path.abspath(os.fspath(out))
    )
    return IdentifyResult(json.loads(text), surface, history, fits)


class AnalysisResult:
    """The result of :func:`analyze`: ``summary`` (``caudal analyze --json``: the metrics,
    combined over the runs when there are several, each with an ``_uncertainty`` twin; ``runs``;
    ``skipped``) and ``runs``, one row per run."""

    __slots__ = ("summary",)

    def __init__(self, summary: Dict[str, Any]):
        self.summary = summary

    @property
    def runs(self) -> Any:
        """One row per run: its metrics and uncertainties (``files`` as the number found)."""
        rows = []
        for r in self.summary["runs"]:
            r = {"run": r.get("run"), **r}
            r["files"] = len(r.get("files", []))
            r["notes"] = "; ".join(r.get("notes", []))
            rows.append(r)
        return _records(rows)

    def __repr__(self) -> str:
        return f"AnalysisResult(runs={len(self.summary['runs'])}, speed_m_s={self.summary.get('speed_m_s')!r})"


def analyze(
    path: PathLike,
    *,
    mass_kg: Optional[float] = None,
    body_length_m: Optional[float] = None,
    frequency_hz: Optional[float] = None,
    lever_ratio: Optional[float] = None,
    body: Optional[str] = None,
    fin_marker: Optional[str] = None,
    max_gap_s: Optional[float] = None,
) -> AnalysisResult:
    """Swimming metrics of pool recordings, as ``caudal analyze PATH --json``: a recording
    (Motive export, pose, load-cell or power CSV), a run folder or a folder of runs.

    :param mass_kg: robot mass for the CoT, kg (default: the run's ``run.toml``).
    :param body_length_m: body length for BL-normalised speed, m.
    :param frequency_hz: beat frequency, Hz (default: ``run.toml``, else detected).
    :param lever_ratio: lever ratio of the thrust rig.
    :param body: rigid body to analyse (default: the first in the take).
    :param fin_marker: fin-tip marker.
    :param max_gap_s: longest tracking dropout bridged by interpolation, s.
    :raises InputError: a missing path, an unreadable recording or a bad option.
    """
    text = _caudal.analyze(
        os.path.abspath(os.fspath(path)),
        mass_kg=mass_kg,
        body_length_m=body_length_m,
        frequency_hz=frequency_hz,
        lever_ratio=lever_ratio,
        body=body,
        fin_marker=fin_marker,
        max_gap_s=max_gap_s,
    )
    return AnalysisResult(json.loads(text))
