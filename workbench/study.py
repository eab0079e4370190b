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

Example
-------
>>> from workbench.study import run_study
>>> path = run_study("studies/door_parametric.py", workers=2)  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import hashlib
import importlib.util
import itertools
import json
import math
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError

__all__ = [
    "Study", "load_study", "parameter_grid", "run_key", "run_study", "run_script",
    "STATUS_COLUMNS",
]

Scalar = int | float | bool | str | None

STATUS_COLUMNS: tuple[str, ...] = ("status", "error", "run", "key")
"""Columns after the result columns of ``results.csv`` (``key`` is last on purpose: a row cut
off by a crash has a broken key and is simply run again)."""

RESULTS_FILE = "results.csv"
ORPHANED_FILE = "results.orphaned.csv"
ERRORS_FILE = "errors.log"


# --------------------------------------------------------------------------- study files
@dataclass(frozen=True)
class Study:
    """A loaded study file.

    Attributes
    ----------
    name : str
        The file stem.
    path : Path
        Absolute path of the study file.
    parameters : dict of str to tuple
        Parameter name → values (validated scalars).
    evaluate : callable
        ``evaluate(params: dict) -> dict`` of scalar results.
    output : str or None
        The study's ``OUTPUT`` (default output folder), if it defines one.
    results : tuple of str or None
        The study's ``RESULTS`` (result column order), if it defines one.
    """

    name: str
    path: Path
    parameters: dict[str, tuple[Scalar, ...]]
    evaluate: Callable[[dict[str, Any]], Mapping[str, Any]]
    output: str | None = None
    results: tuple[str, ...] | None = None

    @property
    def size(self) -> int:
        """Number of parameter sets in the grid."""
        return math.prod(len(v) for v in self.parameters.values())


_LOADED: dict[tuple[str, int, int], Study] = {}  # per process: (path, mtime, size) -> Study


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _to_scalar(value: Any) -> Any:
    """Python scalar of ``value`` (numpy scalars and 0-d arrays unwrapped), else ``value``."""
    if value is None or type(value) in (bool, int, float, str):
        return value
    if getattr(value, "shape", None) == () and hasattr(value, "item"):
        return value.item()  # numpy scalars (np.float64 is a float subclass) and 0-d arrays
    for kind in (bool, int, float, str):
        if isinstance(value, kind):
            return kind(value)
    return value


def load_study(path: str | os.PathLike) -> Study:
    """Load and validate a study file.

    The file is executed as a module named after its path (its ``if __name__ ==
    "__main__":`` block does not run; no bytecode is cached next to it); its folder is put on
    ``sys.path`` so that it can import helper modules next to it. A file is loaded once per
    process and version of the file (worker processes load it themselves).

    Parameters
    ----------
    path : path-like
        The study file (``.py``).

    Returns
    -------
    study : Study

    Raises
    ------
    WorkbenchError
        The file does not exist or cannot be imported, ``parameters`` is missing or not a
        dict of non-empty lists of scalars, ``evaluate`` is missing or not callable, or
        ``OUTPUT`` / ``RESULTS`` are malformed.
    """
    file = Path(path).expanduser().resolve()
    if not file.is_file():
        raise WorkbenchError(f"study file {str(path)!r} does not exist")
    stat = file.stat()
    cache_key = (str(file), stat.st_mtime_ns, stat.st_size)  # an edited file is loaded anew
    cached = _LOADED.get(cache_key)
    if cached is not None:
        return cached
    digest = hashlib.sha1(str(file).encode()).hexdigest()[:10]
    module_name = f"_workbench_study_{file.stem}_{digest}"
    spec = importlib.util.spec_from_file_location(module_name, file)
    if spec is None or spec.loader is None:
        raise WorkbenchError(f"study file {str(path)!r} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    if str(file.parent) not in sys.path:
        sys.path.insert(0, str(file.parent))
    sys.modules[module_name] = module
    previous = sys.dont_write_bytecode
    sys.dont_write_bytecode = True  # no __pycache__ next to the study file
    try:
        spec.loader.exec_module(module)
    except WorkbenchError:
        del sys.modules[module_name]
        raise
    except Exception as exc:
        del sys.modules[module_name]
        raise WorkbenchError(
            f"study file {file.name}: importing it failed: {type(exc).__name__}: {exc}"
        ) from exc
    finally:
        sys.dont_write_bytecode = previous
    study = _validate(file, module)
    _LOADED[cache_key] = study
    return study


def _validate(file: Path, module: Any) -> Study:
    where = f"study file {file.name}"
    if not hasattr(module, "parameters"):
        raise WorkbenchError(f"{where}: no `parameters` (a dict: name -> list of values)")
    params = module.parameters
    if not isinstance(params, Mapping) or not params:
        raise WorkbenchError(
            f"{where}: `parameters` must be a non-empty dict name -> list of values, "
            f"got {type(params).__name__}"
        )
    grid: dict[str, tuple[Scalar, ...]] = {}
    for name, values in params.items():
        if not isinstance(name, str) or not name:
            raise WorkbenchError(f"{where}: parameter names must be strings, got {name!r}")
        if name in STATUS_COLUMNS:
            raise WorkbenchError(f"{where}: parameter name {name!r} is reserved")
        if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
            raise WorkbenchError(
                f"{where}: parameter {name!r} must be a list of values, "
                f"got {type(values).__name__}"
            )
        vals = tuple(_to_scalar(v) for v in values)
        if not vals:
            raise WorkbenchError(f"{where}: parameter {name!r} has an empty list of values")
        for v in vals:
            if not _is_scalar(v) or v is None:
                raise WorkbenchError(
                    f"{where}: parameter {name!r}: values must be int, float, bool or str, "
                    f"got {type(v).__name__} {v!r}"
                )
        if len({_canonical(v) for v in vals}) != len(vals):
            raise WorkbenchError(f"{where}: parameter {name!r} lists a value twice")
        grid[name] = vals
    evaluate = getattr(module, "evaluate", None)
    if evaluate is None:
        raise WorkbenchError(f"{where}: no `evaluate(params: dict) -> dict` function")
    if not callable(evaluate):
        raise WorkbenchError(f"{where}: `evaluate` must be a function")
    output = getattr(module, "OUTPUT", None)
    if output is not None and not isinstance(output, (str, os.PathLike)):
        raise WorkbenchError(f"{where}: `OUTPUT` must be a folder path, got {output!r}")
    results = getattr(module, "RESULTS", None)
    if results is not None:
        if isinstance(results, str) or not all(isinstance(r, str) for r in results):
            raise WorkbenchError(f"{where}: `RESULTS` must be a list of column names")
        results = tuple(results)
        _check_result_names(where, results, grid)
    return Study(
        name=file.stem,
        path=file,
        parameters=grid,
        evaluate=evaluate,
        output=None if output is None else str(output),
        results=results,
    )


def _check_result_names(where: str, names: Iterable[str], grid: Mapping[str, Any]) -> None:
    for r in names:
        if r in grid or r in STATUS_COLUMNS:
            raise WorkbenchError(
                f"{where}: result {r!r} clashes with a parameter or a status column "
                f"({', '.join(STATUS_COLUMNS)})"
            )


# --------------------------------------------------------------------------- grid and keys
def parameter_grid(parameters: Mapping[str, Iterable[Scalar]]) -> list[dict[str, Scalar]]:
    """All parameter sets of a grid, in run-index order (first parameter slowest).

    Parameters
    ----------
    parameters : mapping of str to iterable
        Name → values.

    Returns
    -------
    list of dict
        ``grid[i]`` is the parameter set of run ``i``.
    """
    names = list(parameters)
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(tuple(v) for v in parameters.values()))]


def _canonical(value: Scalar) -> str:
    if isinstance(value, bool):
        return f"b:{value}"
    if isinstance(value, int):
        return f"i:{value}"
    if isinstance(value, float):
        return f"f:{value!r}"
    return f"s:{value}"


def run_key(params: Mapping[str, Scalar]) -> str:
    """Stable key of a parameter set (names and values, type-aware): 16 hex digits.

    Parameters
    ----------
    params : mapping of str to scalar

    Returns
    -------
    str
    """
    text = json.dumps([[k, _canonical(v)] for k, v in params.items()])
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


# --------------------------------------------------------------------------- one run
def _run_one(path: str, index: int, params: dict[str, Scalar]) -> dict[str, Any]:
    """Evaluate one parameter set (in whatever process this runs); never raises Exception."""
    t0 = time.perf_counter()
    try:
        study = load_study(path)
        results = study.evaluate(dict(params))
        if isinstance(results, Mapping):
            results = {k: _to_scalar(v) for k, v in results.items()}
        status, error, tb = "ok", "", ""
        try:  # checked here too, so that no unpicklable object travels back
            _check_results(study, index, params, results)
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


def _check_results(study: Study, index: int, params: Mapping[str, Any], out: Any) -> None:
    where = f"study file {study.path.name}: evaluate({dict(params)!r}) (run {index})"
    if not isinstance(out, Mapping):
        raise WorkbenchError(f"{where} returned {type(out).__name__}, expected a dict")
    for name, value in out.items():
        if not isinstance(name, str) or not name:
            raise WorkbenchError(f"{where}: result names must be strings, got {name!r}")
        if not _is_scalar(value):
            raise WorkbenchError(
                f"{where}: result {name!r} is not a scalar ({type(value).__name__}); "
                "return numbers, booleans or strings"
            )
    _check_result_names(where, out, study.parameters)


# --------------------------------------------------------------------------- results file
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


# --------------------------------------------------------------------------- executors
def _executor(workers: int, mpi: bool) -> tuple[Executor | None, str]:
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


def _resolve_workers(workers: int | None) -> int:
    if workers is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # pragma: no cover - not Linux
            return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise WorkbenchError(f"workers: expected a positive integer or None, got {workers!r}")
    return workers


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
    n_workers = _resolve_workers(workers)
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
    executor, engine = _executor(min(n_workers, max(1, len(todo))), mpi)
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
            _check_results(study, index, params, outcome["results"])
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
                record(_run_one(spath, index, grid[index]))
        else:
            size = int(getattr(executor, "num_workers", n_workers) or n_workers)
            _run_parallel(executor, spath, grid, todo, record, window=4 * size)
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


def _run_parallel(
    executor: Executor,
    spath: str,
    grid: list[dict[str, Scalar]],
    todo: list[int],
    record: Callable[[dict[str, Any]], None],
    window: int,
) -> None:
    """Keep up to ``window`` runs in flight; record each as soon as it finishes."""
    from concurrent.futures.process import BrokenProcessPool

    pending = iter(todo)
    running: set[Future] = set()

    def fill() -> None:
        for index in itertools.islice(pending, max(0, window - len(running))):
            running.add(executor.submit(_run_one, spath, index, grid[index]))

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
