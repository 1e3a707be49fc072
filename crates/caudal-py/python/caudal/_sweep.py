"""Sweeps from Python: :func:`sweep` runs a study file's cases on this machine (the Rust core's
rayon sweep, as ``caudal sweep`` does) or as Ray tasks on a cluster (``executor="ray"``).

Both write the same ``results.csv`` (a row appended and flushed as each case finishes) and
``results.parquet`` through the same Rust code, and both resume: cases already in
``results.csv`` are skipped, so a killed sweep loses at most the cases that were running.
"""

from __future__ import annotations

import math
import os
import sys
from typing import Any, Callable, List, Optional, Sequence, Tuple, Union

from . import _caudal

PathLike = Union[str, "os.PathLike[str]"]
Progress = Union[bool, Callable[[int, int], None], None]


class Study:
    """A study file (TOML): a robot, fixed settings and a grid of parameters."""

    __slots__ = ("_native",)

    def __init__(self, native: Any):
        self._native = native

    @classmethod
    def load(cls, path: PathLike) -> "Study":
        """Read and check a study file; :class:`caudal.InputError` names a bad key."""
        return cls(_caudal.Study.load(os.path.abspath(os.fspath(path))))

    @property
    def path(self) -> str:
        """The study file's (absolute) path."""
        return os.fspath(self._native.path)

    @property
    def n_cases(self) -> int:
        """Number of cases (the product of the parameters' value counts)."""
        return self._native.n_cases

    @property
    def columns(self) -> List[str]:
        """Columns of ``results.csv``: ``case``, the parameters, the metrics (units in the
        names), ``wall_time_s`` and ``error``."""
        return list(self._native.header)

    @property
    def parameters(self) -> List[str]:
        """The swept parameters, in column order."""
        return list(self._native.parameters)

    def __repr__(self) -> str:
        return f"Study(path={self.path!r}, n_cases={self.n_cases})"


def _run_chunk(study_path: str, cases: Sequence[int]) -> List[Tuple[Any, ...]]:
    """A Ray task: run `cases` of the study one after another (one CPU) in the Rust core."""
    s = _caudal.Study.load(study_path)
    rows: List[Tuple[Any, ...]] = []
    for k in cases:
        rows.extend(s.run_cases([int(k)]))
    return rows


def _ticker(progress: Progress, total_hint: int) -> Tuple[Callable[[int, int], None], Callable[[], None]]:
    """A progress callback and its closer: tqdm when asked for and installed."""
    if callable(progress):
        return progress, lambda: None
    if not progress:
        return (lambda done, total: None), lambda: None
    try:
        from tqdm.auto import tqdm  # type: ignore
    except ImportError:
        last = [-1]

        tty = sys.stderr.isatty()

        def tick(done: int, total: int) -> None:
            pct = 100 * done // max(total, 1)
            if pct != last[0] and (pct % 10 == 0 or done == total):
                last[0] = pct
                # A terminal gets one line rewritten; a log gets a line per step.
                end = "\n" if (done == total or not tty) else ""
                print(f"{chr(13) if tty else ''}cases {done}/{total} ({pct}%)", end=end, file=sys.stderr)

        return tick, lambda: None
    bar = tqdm(total=total_hint, unit="case")

    def tick(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    return tick, bar.close


def _frame(columns: List[str], rows: List[Tuple[Any, ...]]) -> Any:
    records = [(r[0], *r[1], *r[2], r[3], r[4] or "") for r in rows]
    try:
        import pandas as pd
    except ImportError:
        import numpy as np

        out: dict = {}
        for i, c in enumerate(columns):
            vals = [rec[i] for rec in records]
            out[c] = np.asarray(vals, dtype=object if c == "error" else (np.int64 if c == "case" else np.float64))
        return out
    return pd.DataFrame.from_records(records, columns=columns)


def sweep(
    study: Union[PathLike, Study],
    out: Optional[PathLike] = None,
    *,
    executor: str = "local",
    shard: Tuple[int, int] = (0, 1),
    fresh: bool = False,
    chunk_size: Optional[int] = None,
    progress: Progress = True,
) -> Any:
    """Run a study's cases; returns one row per case, sorted by case: a pandas DataFrame
    (a dict of numpy arrays without pandas) with the columns of ``results.csv``.

    :param study: a study file (TOML) or a loaded :class:`Study`.
    :param out: results folder: ``results.csv`` grows a row as each case finishes,
        ``results.parquet`` is written at the end; a folder holding part of this study's
        results is resumed (the cases there are skipped), one of another study is refused
        unless ``fresh``.
    :param executor: ``"local"`` (this machine's cores, the Rust core's thread pool) or
        ``"ray"``: chunks of cases as Ray tasks on the cluster ``ray.init()`` connects to
        (``RAY_ADDRESS``, else a local one). The workers need ``caudal`` installed and the
        study's files at the same paths (a shared filesystem).
    :param shard: ``(K, N)``: only the cases ``k`` with ``k mod N = K``, as ``--shard K/N``.
    :param fresh: remove another study's results from ``out`` instead of refusing.
    :param chunk_size: cases per Ray task (default: about four tasks per CPU, at most 64).
    :param progress: a progress bar (tqdm if installed) when True, none when False, or a
        callable ``progress(done, total)``.
    :raises InputError: a bad study file, shard or results folder (the CLI's message).
    """
    s = study if isinstance(study, Study) else Study.load(study)
    out_path = None if out is None else os.path.abspath(os.fspath(out))
    tick, close = _ticker(progress, s.n_cases)
    try:
        if executor == "local":
            rows, notes = s._native.sweep(out_path, tuple(shard), bool(fresh), tick)
        elif executor == "ray":
            rows, notes = _ray_sweep(s, out_path, tuple(shard), bool(fresh), chunk_size, tick)
        else:
            raise _caudal.InputError(f"executor = {executor!r} is out of range: one of 'local', 'ray'")
    finally:
        close()
    for n in notes:
        print(n, file=sys.stderr)
    return _frame(s.columns, rows)


def _ray_sweep(
    s: Study,
    out: Optional[str],
    shard: Tuple[int, int],
    fresh: bool,
    chunk_size: Optional[int],
    tick: Callable[[int, int], None],
) -> Tuple[List[Tuple[Any, ...]], List[str]]:
    import ray

    k_shard, n_shard = shard
    if n_shard <= 0 or not (0 <= k_shard < n_shard):
        raise _caudal.InputError(f"--shard = {k_shard}/{n_shard} is out of range: K/N with 0 ≤ K < N")
    if not ray.is_initialized():
        ray.init(log_to_driver=False)
    folder = _caudal.SweepFolder.open(s._native, out, fresh) if out is not None else None
    try:
        if folder is not None:
            todo = folder.todo(s._native, shard)
            done = folder.done()
        else:
            todo = [k for k in range(s.n_cases) if k % n_shard == k_shard]
            done = 0
        total = done + len(todo)
        tick(done, total)
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        size = chunk_size or max(1, min(64, math.ceil(len(todo) / (4 * cpus))))
        task = ray.remote(num_cpus=1)(_run_chunk)
        pending = [task.remote(s.path, todo[i : i + size]) for i in range(0, len(todo), size)]
        rows: List[Tuple[Any, ...]] = []
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                chunk = ray.get(ref)
                if folder is not None:
                    folder.append(chunk)
                else:
                    rows.extend(chunk)
                done += len(chunk)
                tick(done, total)
        if folder is not None:
            return folder.finish(s._native)
        rows.sort(key=lambda r: r[0])
        return rows, []
    finally:
        if folder is not None:
            folder.close()
