"""Study files: loading and validating them, their parameter grid, run keys and result checks.

Internal module: use :mod:`workbench.study`, which documents what a study file defines and
re-exports the public names of this one. Nothing here runs a study or writes a file.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from workbench.errors import WorkbenchError

__all__ = [
    "Scalar", "STATUS_COLUMNS", "Study", "load_study", "parameter_grid", "run_key",
    "to_scalar", "check_results",
]

Scalar = int | float | bool | str | None

STATUS_COLUMNS: tuple[str, ...] = ("status", "error", "run", "key")
"""Columns after the result columns of ``results.csv`` (``key`` is last on purpose: a row cut
off by a crash has a broken key and is simply run again)."""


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


def to_scalar(value: Any) -> Any:
    """Python scalar of ``value`` (numpy scalars and 0-d arrays unwrapped), else ``value``.

    Parameters
    ----------
    value : Any
        A parameter value or a result of ``evaluate``.

    Returns
    -------
    int, float, bool, str, None or Any
        ``value`` as a plain Python scalar where it is one; anything else unchanged.
    """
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
        vals = tuple(to_scalar(v) for v in values)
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


# --------------------------------------------------------------------------- results of a run
def check_results(study: Study, index: int, params: Mapping[str, Any], out: Any) -> None:
    """Check what ``evaluate`` returned for run ``index``: a dict of scalars, no name clashes.

    Parameters
    ----------
    study : Study
    index : int
        The run index (for the message).
    params : mapping of str to scalar
        The parameter set of the run (for the message).
    out : Any
        What ``study.evaluate(params)`` returned.

    Raises
    ------
    WorkbenchError
        ``out`` is not a dict, a result name is not a non-empty string, a value is not a
        scalar, or a name clashes with a parameter or a status column.
    """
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

