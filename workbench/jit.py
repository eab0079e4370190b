"""Compiled kernels run once, in a process where numba has not started: interpreted.

numba's first compiled call in a process starts its CPU target (its typing and lowering
registries, some 40 modules imported): about 0.25 s, measured on this project's machine,
before the kernel itself is even read from the cache. A process whose only need of a
kernel is one small evaluation pays that for microseconds of work. The Exudyn solve of
the main job is such a process (:func:`workbench.app.main_job.run`): it builds its model
from the rows' Jacobian at the assembled configuration and their independent subset, one
call of each kernel, then integrates without them.

:func:`one_off` gives the kernel to call for such an evaluation: the compiled one where
numba has started (or the work is large), otherwise the same Python function run by the
interpreter (:func:`interpreted`), with the compiled kernels it calls replaced by theirs.
Both run the same statements in IEEE double arithmetic; kernels compiled with ``fastmath``
may round differently and are not for this (the tests compare both, bit for bit, for each
kernel given to :func:`one_off`).

Like :mod:`workbench.checks`, this module depends on nothing else of the house but
:mod:`workbench.errors`.
"""

from __future__ import annotations

import numbers
import sys
import types
from collections.abc import Callable
from typing import Any

from workbench.errors import WorkbenchError

__all__ = ["ONE_OFF_WORK", "STARTED_MODULE", "interpreted", "numba_started", "one_off"]

#: Largest work (the caller's measure: rows of a Jacobian) that :func:`one_off` interprets
#: in a process where numba has not started. The interpreted rows' Jacobian and independent
#: rows cost about 0.2 ms per row (5 ms for the Evolution Door's 24 rows, measured), so
#: 200 rows stay well below numba's start-up.
ONE_OFF_WORK = 200

#: The module numba imports when its CPU target starts (:func:`numba_started`).
STARTED_MODULE = "numba.np.arrayobj"

_INTERPRETED: dict[Any, Callable[..., Any]] = {}


def numba_started() -> bool:
    """Whether numba's CPU target has started in this process (a compiled call was made).

    Read from the modules loaded: numba imports its array implementations
    (:data:`STARTED_MODULE`) when its CPU target starts, not before (numba 0.68, the
    version installed; the tests check it against a compiled call). Should a numba
    version import it earlier, this says True and the compiled kernels are called, as
    without this module.
    """
    return STARTED_MODULE in sys.modules


def interpreted(kernel: Any) -> Callable[..., Any]:
    """The Python function of a compiled kernel, run by the interpreter.

    Parameters
    ----------
    kernel : numba dispatcher
        A kernel made by ``numba.njit`` (its ``py_func`` is the function decorated).

    Returns
    -------
    function : callable
        The kernel's Python function, in a copy of its module's namespace where every
        compiled kernel it can call (by a global name) is interpreted too. Made once per
        kernel.

    Raises
    ------
    WorkbenchError
        ``kernel`` is not a numba dispatcher (a ``ValueError``).
    """
    from numba.core.dispatcher import Dispatcher

    if not isinstance(kernel, Dispatcher):
        raise WorkbenchError(f"kernel: expected a numba-compiled function, got {kernel!r}")
    done = _INTERPRETED.get(kernel)
    if done is not None:
        return done
    source = kernel.py_func
    namespace = dict(source.__globals__)
    function = types.FunctionType(source.__code__, namespace, source.__name__,
                                  source.__defaults__, source.__closure__)
    function.__doc__ = source.__doc__
    _INTERPRETED[kernel] = function  # before the callees: kernels that call each other
    for name, value in namespace.items():
        if isinstance(value, Dispatcher):
            namespace[name] = interpreted(value)
    return function


def one_off(kernel: Any, work: int) -> Callable[..., Any]:
    """The kernel to call for one evaluation of size ``work``.

    Parameters
    ----------
    kernel : numba dispatcher
    work : int
        The evaluation's size in the caller's measure (compared with :data:`ONE_OFF_WORK`).

    Returns
    -------
    function : callable
        ``kernel`` itself where numba has started in this process or ``work`` is above
        :data:`ONE_OFF_WORK`; otherwise :func:`interpreted` (``kernel``), which does not
        start numba.

    Raises
    ------
    WorkbenchError
        ``work`` not a non-negative integer, or (interpreted) ``kernel`` not a numba
        dispatcher (a ``ValueError``).
    """
    if isinstance(work, bool) or not isinstance(work, numbers.Integral) or work < 0:
        raise WorkbenchError(f"work: expected a non-negative integer, got {work!r}")
    if work > ONE_OFF_WORK or numba_started():
        return kernel
    return interpreted(kernel)
