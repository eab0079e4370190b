"""Parameter studies: a grid of parameter sets, run serially, on local processes or under MPI.

A *study file* is a Python file that defines

``parameters``
    dict ``name -> list of values`` (scalars: int, float, bool or str). The grid is the
    Cartesian product, in a fixed order: the first parameter varies slowest (the order of
    ``itertools.product`` and of Exudyn's ``ParameterVariation``). The position of a set in
    this order is its *run index*.
``evaluate(params: dict) -> dict``
    the results of one parameter set: a dict ``name -> scalar``. A run that raises is recorded
    with its error and does not stop the others.

and optionally

``OUTPUT``
    the default output folder (relative to the working directory), when ``out`` is not given;
    otherwise ``results/<file stem>``.
``RESULTS``
    the result column names, in order (otherwise the keys of the first result, in order; keys
    first seen later are appended).

:func:`run_study` writes ``DIR/results.csv``: the parameter columns, the result columns, then
``status`` (``ok`` or ``error``), ``error`` (``ExceptionType: message`` of a failed run),
``run`` (the run index) and ``key`` (a hash of the parameter set). Each row is written and
flushed as its run finishes; at the end the file is rewritten sorted by run index, so serial,
process and MPI runs give the same file. Tracebacks of failed runs go to ``DIR/errors.log``.

Resume: rerunning a study with the same output folder keeps the rows of ``results.csv`` whose
``key`` matches a parameter set of the current grid and runs only the others (failed runs are
kept as well unless ``retry_errors``). Rows of parameter sets that are no longer in the grid
are moved to ``DIR/results.orphaned.csv``. Resume trusts the recorded rows: after changing
``evaluate``, use a fresh output folder (or delete ``results.csv``).

Engines. ``exudyn.processing.ParameterVariation`` was the first choice, but it cannot give what
a study needs: it collects results with ``Pool.imap`` / ``MPIPoolExecutor.map`` in submission
order (a finished run waits for all earlier ones before it is written), an exception in one run
ends the whole variation, and its results file has no per-run key to resume from. This module
therefore drives the same standard executors directly: serial in this process,
:class:`concurrent.futures.ProcessPoolExecutor` (``workers`` processes) or
:class:`mpi4py.futures.MPIPoolExecutor` (the ranks started by ``mpiexec -n K python -m
mpi4py.futures ...``), collecting with ``wait(FIRST_COMPLETED)``. Each worker process loads the
study file itself (by its absolute path), so the study needs no pickling.

Modules: this one is the public entry point (:func:`run_study`, :func:`run_script` and the
resumable ``results.csv``); :mod:`workbench.study.files` loads and validates study files (the
grid, run keys, result checks; its public names are re-exported here);
:mod:`workbench.study.engines` holds the engines and the function a worker runs.

Example
-------
>>> from workbench.study import run_study
>>> path = run_study("studies/door_parametric.py", workers=2)  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import os
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError
from workbench.study.engines import make_executor, resolve_workers, run_one, run_parallel
from workbench.study.files import (
    STATUS_COLUMNS,
    Study,
    check_results,
    load_study,
    parameter_grid,
    run_key,
)
from workbench.study.files import Scalar as Scalar  # re-exported: the type of parameter values

__all__ = [
    "Study", "load_study", "parameter_grid", "run_key", "run_study", "run_script",
    "STATUS_COLUMNS",
]

RESULTS_FILE = "results.csv"
ORPHANED_FILE = "results.orphaned.csv"
ERRORS_FILE = "errors.log"


# --------------------------------------------------------------------------- results file
def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


class _ResultsFile:
    """``results.csv``: rows keyed by run index, appended and flushed as runs finish."""

    def __init__(self, path: Path, param_names: list[str], result_names: list[str]) -> None:
        self.path = path
        self.param_names = param_names
        self.result_names = list(result_names)
        self.rows: dict[int, dict[str, str]] = {}
        self._handle: Any = None
        self._writer: Any = None

    @property
    def columns(self) -> list[str]:
        return [*self.param_names, *self.result_names, *STATUS_COLUMNS]

    def normalise(self, declared: Iterable[str]) -> None:
        """Result columns: the declared ones, then first appearance in run-index order."""
        names = list(declared)
        fixed = {*self.param_names, *STATUS_COLUMNS}
        for index in sorted(self.rows):
            names += [k for k in self.rows[index] if k not in fixed and k not in names]
        names += [k for k in self.result_names if k not in names]
        self.result_names = names

    def rewrite(self, *, sort: bool = True) -> None:
        """Write all rows to a fresh file (atomically); call :meth:`open` to append."""
        self.close()
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.columns, extrasaction="ignore")
            writer.writeheader()
            for index in sorted(self.rows) if sort else self.rows:
                writer.writerow(self.rows[index])
        os.replace(tmp, self.path)

    def open(self) -> None:
        self._handle = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._handle, fieldnames=self.columns,
                                      extrasaction="ignore")

    def add(self, index: int, row: dict[str, str], new_results: list[str]) -> None:
        self.rows[index] = row
        if new_results:  # a result column first seen now: rewrite with the wider header
            self.result_names.extend(new_results)
            self.rewrite(sort=False)
            self.open()
            return
        self._writer.writerow(row)
        self._handle.flush()

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = self._writer = None


def _read_previous(
    path: Path, study: Study, keys: dict[str, int], retry_errors: bool
) -> tuple[dict[int, dict[str, str]], list[str], list[dict[str, str]]]:
    """Rows of an earlier (possibly interrupted) run: (kept by run index, result names, orphans)."""
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = list(reader.fieldnames or [])
        rows = list(reader)
    params = list(study.parameters)
    if header[: len(params)] != params or not set(STATUS_COLUMNS) <= set(header):
        raise WorkbenchError(
            f"{path} was not written by this study (columns {header[: len(params) + 2]}, "
            f"expected parameters {params}); choose another output folder or delete it"
        )
    result_names = [c for c in header[len(params):] if c not in STATUS_COLUMNS]
    kept: dict[int, dict[str, str]] = {}
    orphans: list[dict[str, str]] = []
    for row in rows:
        key = row.get("key") or ""
        index = keys.get(key)
        if index is None:
            complete = len(key) == 16 and None not in row and None not in row.values()
            if complete:  # a parameter set that is no longer in the grid
                orphans.append(row)
            continue  # or a row cut off by a crash: run it again
        if retry_errors and row.get("status") != "ok":
            continue
        row = {k: (v or "") for k, v in row.items() if k is not None}
        row["run"] = str(index)
        kept[index] = row
    return kept, result_names, orphans


def _write_orphans(path: Path, rows: list[dict[str, str]]) -> None:
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k is not None and k not in columns]
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerows(rows)


# --------------------------------------------------------------------------- run_study
def run_study(
    path: str | os.PathLike,
    *,
    workers: int | None = 1,
    mpi: bool = False,
    out: str | os.PathLike | None = None,
    progress: bool = True,
    retry_errors: bool = False,
) -> Path:
    """Run every parameter set of a study file and write ``results.csv``.

    Parameters
    ----------
    path : path-like
        The study file (see the module docstring).
    workers : int or None, default 1
        Local worker processes: 1 runs serially in this process; N > 1 uses a
        ``ProcessPoolExecutor`` with N processes; None uses one per available CPU
        (``os.sched_getaffinity``). Ignored with ``mpi``.
    mpi : bool, default False
        Run on the MPI workers of ``mpiexec -n K python -m mpi4py.futures ...`` (K − 1 workers;
        rank 0 runs this function) through ``mpi4py.futures.MPIPoolExecutor``.
    out : path-like, optional
        Output folder; default the study's ``OUTPUT`` or ``results/<file stem>`` (relative to
        the working directory). Created if needed.
    progress : bool, default True
        One line on stderr per finished run (``study NAME: k/N run i ok 1.23 s``).
    retry_errors : bool, default False
        On resume, also rerun the parameter sets recorded as failed.

    Returns
    -------
    path : Path
        ``DIR/results.csv``, sorted by run index.

    Raises
    ------
    WorkbenchError
        A malformed study file (see :func:`load_study`), ``evaluate`` returning something else
        than a dict of scalars (the rows finished until then are kept), an existing
        ``results.csv`` from another study, bad ``workers``, or ``mpi`` without mpi4py.
    RuntimeError
        A worker process died (``BrokenProcessPool``); finished rows are kept, rerun to resume.
    """
    study = load_study(path)
    n_workers = resolve_workers(workers)
    folder = Path(out if out is not None else (study.output or Path("results") / study.name))
    folder.mkdir(parents=True, exist_ok=True)
    csv_path = folder / RESULTS_FILE

    grid = parameter_grid(study.parameters)
    keys = {run_key(p): i for i, p in enumerate(grid)}
    param_names = list(study.parameters)
    result_names = list(study.results or ())
    done: dict[int, dict[str, str]] = {}
    if csv_path.exists() and csv_path.stat().st_size > 0:
        done, previous_results, orphans = _read_previous(csv_path, study, keys, retry_errors)
        result_names += [r for r in previous_results if r not in result_names]
        if orphans:
            _write_orphans(folder / ORPHANED_FILE, orphans)
            _say(progress, f"study {study.name}: {len(orphans)} rows of parameter sets not in "
                           f"the grid moved to {ORPHANED_FILE}")
    results_file = _ResultsFile(csv_path, param_names, result_names)
    results_file.rows = done
    results_file.rewrite()  # drops rows cut off by a crash, normalises the header
    results_file.open()

    todo = [i for i in range(len(grid)) if i not in done]
    n_total = len(grid)
    n_done = len(done)
    executor, engine = make_executor(min(n_workers, max(1, len(todo))), mpi)
    skipped = f"{n_done} of {n_total} runs already in {csv_path}, " if n_done else ""
    _say(progress, f"study {study.name}: {skipped}running {len(todo)} on {engine}")

    failures = 0

    def record(outcome: dict[str, Any]) -> None:
        nonlocal n_done, failures
        index = int(outcome["run"])
        params = grid[index]
        if outcome["status"] == "invalid":  # a bug of the study file, not of this run
            raise WorkbenchError(outcome["error"])
        if outcome["status"] == "ok":
            check_results(study, index, params, outcome["results"])
        else:
            failures += 1
            with (folder / ERRORS_FILE).open("a") as log:
                log.write(f"--- run {index} {params!r}\n{outcome['traceback']}\n")
        results = outcome["results"]
        new = [r for r in results if r not in results_file.result_names]
        row = {k: _format(v) for k, v in params.items()}
        row.update({k: _format(v) for k, v in results.items()})
        row.update(status=outcome["status"], error=outcome["error"], run=str(index),
                   key=run_key(params))
        results_file.add(index, row, new)
        n_done += 1
        detail = "ok" if outcome["status"] == "ok" else f"FAILED ({outcome['error']})"
        _say(progress, f"study {study.name}: {n_done}/{n_total}  run {index} {detail}  "
                       f"{outcome['seconds']:.2f} s")

    spath = str(study.path)
    try:
        if executor is None:
            for index in todo:
                record(run_one(spath, index, grid[index]))
        else:
            size = int(getattr(executor, "num_workers", n_workers) or n_workers)
            run_parallel(executor, spath, grid, todo, record, window=4 * size)
    except BaseException:
        results_file.close()
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
        raise
    if executor is not None:
        executor.shutdown(wait=True)
    results_file.normalise(study.results or ())
    results_file.rewrite()  # final order: by run index
    if failures:
        _say(progress, f"study {study.name}: {failures} run(s) failed; see the error column "
                       f"of {csv_path} and {folder / ERRORS_FILE}")
    return csv_path


def _say(enabled: bool, line: str) -> None:
    if enabled:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()


def run_script(
    path: str | os.PathLike, default_out: str, argv: list[str] | None = None,
    description: str = "",
) -> tuple[Path, Path]:
    """Command line of a study script: ``python studies/X.py [--out DIR] [--workers N]``.

    Parameters
    ----------
    path : path-like
        The study file (``__file__`` of the script).
    default_out : str
        Output folder when neither ``--out`` nor ``$WORKBENCH_OUT`` is given.
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    description : str
        Help text.

    Returns
    -------
    results : Path
        The study's ``results.csv``.
    out : Path
        The output folder.
    """
    import argparse

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", default=os.environ.get("WORKBENCH_OUT", default_out))
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    out = Path(args.out)
    return run_study(path, workers=args.workers, out=out), out
