"""Execution back-ends of :mod:`workbench.study`: one run, and the engines that run many.

Internal module: use :func:`workbench.study.run_study`. Three engines: serial in this process,
:class:`concurrent.futures.ProcessPoolExecutor` and :class:`mpi4py.futures.MPIPoolExecutor`
(refused outside ``mpiexec``), collected with ``wait(FIRST_COMPLETED)``. Workers receive
:func:`run_one` by its module path and load the study file themselves (by its absolute path).
"""

from __future__ import annotations

import itertools
import os
import time
import traceback
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from typing import Any

from workbench.errors import WorkbenchError
from workbench.study.files import Scalar, check_results, load_study, to_scalar

__all__ = ["run_one", "make_executor", "resolve_workers", "run_parallel"]


# --------------------------------------------------------------------------- one run
def run_one(path: str, index: int, params: dict[str, Scalar]) -> dict[str, Any]:
    """Evaluate one parameter set (in whatever process this runs); never raises Exception.

    Parameters
    ----------
    path : str
        Absolute path of the study file (loaded here, once per process).
    index : int
        The run index.
    params : dict of str to scalar
        The parameter set of run ``index``.

    Returns
    -------
    outcome : dict
        ``run`` (the index), ``status`` (``ok``, ``error`` when ``evaluate`` raised, or
        ``invalid`` when it returned something else than a dict of scalars), ``error``,
        ``results`` (dict of scalars, empty unless ``ok``), ``traceback`` and ``seconds``.
    """
    t0 = time.perf_counter()
    try:
        study = load_study(path)
        results = study.evaluate(dict(params))
        if isinstance(results, Mapping):
            results = {k: to_scalar(v) for k, v in results.items()}
        status, error, tb = "ok", "", ""
        try:  # checked here too, so that no unpicklable object travels back
            check_results(study, index, params, results)
        except WorkbenchError as exc:
            results, status, error = {}, "invalid", str(exc)
    except Exception as exc:  # recorded, the study goes on
        results = {}
        status = "error"
        error = " ".join(f"{type(exc).__name__}: {exc}".split())
        tb = traceback.format_exc()
    return {
        "run": index,
        "status": status,
        "error": error,
        "results": results,
        "traceback": tb,
        "seconds": time.perf_counter() - t0,
    }


# --------------------------------------------------------------------------- executors
def make_executor(workers: int, mpi: bool) -> tuple[Executor | None, str]:
    """The executor of a study and its name for the progress line.

    Parameters
    ----------
    workers : int
        Local processes (>= 1); 1 means serial (no executor). Ignored with ``mpi``.
    mpi : bool
        Use the MPI workers of ``mpiexec -n K python -m mpi4py.futures ...``.

    Returns
    -------
    executor : Executor or None
        ``MPIPoolExecutor``, ``ProcessPoolExecutor`` or None (serial, in this process).
    engine : str
        e.g. ``"2 processes"``.

    Raises
    ------
    WorkbenchError
        ``mpi`` without mpi4py, or not started under ``mpiexec`` with at least 2 ranks.
    """
    if mpi:
        try:
            from mpi4py.futures import MPIPoolExecutor
        except ImportError as exc:
            raise WorkbenchError(
                "--mpi needs mpi4py (pip install mpi4py mpich, or the workbench `test` extra)"
            ) from exc
        from mpi4py import MPI

        if MPI.COMM_WORLD.Get_size() < 2:
            # outside `mpiexec -n K python -m mpi4py.futures ...` the executor would try to
            # spawn workers (and hang where spawning is not available)
            raise WorkbenchError(
                "--mpi: not started under MPI; run `mpiexec -n K python -m mpi4py.futures "
                "-m workbench study FILE --mpi` with K >= 2"
            )
        ex = MPIPoolExecutor()
        return ex, "MPI workers"
    if workers == 1:
        return None, "1 process (serial)"
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers), f"{workers} processes"


def resolve_workers(workers: int | None) -> int:
    """Number of local worker processes: ``workers``, or one per available CPU for None.

    Raises
    ------
    WorkbenchError
        ``workers`` is not a positive integer (bool included) or None.
    """
    if workers is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # pragma: no cover - not Linux
            return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise WorkbenchError(f"workers: expected a positive integer or None, got {workers!r}")
    return workers


# --------------------------------------------------------------------------- collecting
def run_parallel(
    executor: Executor,
    spath: str,
    grid: list[dict[str, Scalar]],
    todo: list[int],
    record: Callable[[dict[str, Any]], None],
    window: int,
) -> None:
    """Keep up to ``window`` runs in flight; record each as soon as it finishes.

    Parameters
    ----------
    executor : Executor
        Process or MPI pool; :func:`run_one` is submitted to it by module path.
    spath : str
        Absolute path of the study file.
    grid : list of dict
        All parameter sets, by run index.
    todo : list of int
        The run indices to run, in submission order.
    record : callable
        Called in this process with each outcome of :func:`run_one`, as it finishes.
    window : int
        Runs in flight at most.

    Raises
    ------
    RuntimeError
        A worker process died (``BrokenProcessPool``).
    """
    from concurrent.futures.process import BrokenProcessPool

    pending = iter(todo)
    running: set[Future] = set()

    def fill() -> None:
        for index in itertools.islice(pending, max(0, window - len(running))):
            running.add(executor.submit(run_one, spath, index, grid[index]))

    fill()
    while running:
        finished, running = wait(running, return_when=FIRST_COMPLETED)
        for future in finished:
            try:
                outcome = future.result()
            except BrokenProcessPool as exc:
                raise RuntimeError(
                    "a worker process died (crashed or was killed); the finished runs are in "
                    "results.csv: run the study again to resume"
                ) from exc
            record(outcome)
        fill()

