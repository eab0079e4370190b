"""A second process for the jobs: work forked off while this process does other work.

On Linux with two cores the main job hands work to a forked process twice: the Exudyn
solve, while this process imports what drawing needs (:func:`call_meanwhile`; Exudyn holds
the GIL while it solves, so a thread would not run beside it), and a share of the figures
(:func:`workbench.app.outputs.write_outputs`). ``WORKBENCH_PARALLEL_FIGURES=0`` keeps all
of it in the job's own process. Elsewhere nothing is forked: fork without exec is not safe
with every system library (e.g. macOS's Accelerate), and fork copies only the calling
thread, so nothing is forked while other threads run either.
"""

from __future__ import annotations

import contextlib
import gc
import os
import pickle
import select
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

__all__ = ["PARALLEL_FIGURES_VARIABLE", "call_meanwhile", "cores", "end_child", "flush_streams",
           "fork_allowed", "fork_with_pipe", "freeze_heap", "frozen_heap", "how_it_ended",
           "thaw_heap", "write_all"]

#: ``WORKBENCH_PARALLEL_FIGURES=0`` runs the solve and draws every figure in the job's own
#: process (default: in a second, forked process where :func:`fork_allowed`).
PARALLEL_FIGURES_VARIABLE = "WORKBENCH_PARALLEL_FIGURES"

T = TypeVar("T")


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def fork_allowed() -> bool:
    """Whether work may go to a forked process: Linux, two cores or more, no other thread
    running, and not ``WORKBENCH_PARALLEL_FIGURES=0``."""
    return (sys.platform.startswith("linux") and cores() >= 2
            and os.environ.get(PARALLEL_FIGURES_VARIABLE, "1") != "0"
            and threading.active_count() == 1)


def flush_streams() -> None:
    """Flush stdout and stderr before a fork: the child then writes none of their buffers."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # a closed or odd stream: nothing more to do
            pass


def freeze_heap() -> bool:
    """Put every object so far out of the garbage collector's sight (``gc.freeze``).

    Before a fork (the child's collections would otherwise write to, and so copy, every page
    holding an object) and for the length of a job (its collections then walk only what
    the job makes, not the ~10⁵ objects of numba, matplotlib and the imports). Returns
    whether this call is the outermost (nothing frozen before), for :func:`thaw_heap`.
    """
    outermost = gc.get_freeze_count() == 0
    gc.freeze()
    return outermost


def thaw_heap(outermost: bool) -> None:
    """Undo :func:`freeze_heap` if it was the outermost one (an inner one leaves the
    outer freeze in place)."""
    if outermost:
        gc.unfreeze()


@contextlib.contextmanager
def frozen_heap() -> Iterator[None]:
    """:func:`freeze_heap` for the block, :func:`thaw_heap` after it."""
    outermost = freeze_heap()
    try:
        yield
    finally:
        thaw_heap(outermost)


def how_it_ended(status: int) -> str:
    """A child's wait status in words: ``"was killed by SIGKILL"``, ``"ended with status 1"``."""
    if os.WIFSIGNALED(status):
        number = os.WTERMSIG(status)
        try:
            return f"was killed by {signal.Signals(number).name}"
        except ValueError:
            return f"was killed by signal {number}"
    return f"ended with status {os.waitstatus_to_exitcode(status)}"


def fork_with_pipe() -> tuple[int, int, int, bool]:
    """Fork, with a pipe from the child to this process and the heap frozen for both.

    Streams flushed first (the child writes none of their buffers); in the child the pipe's
    read end is closed and SIGINT / SIGTERM are back to their defaults (the parent's
    handlers raise into its own code). Nothing is left open or frozen if the fork fails.

    Returns
    -------
    pid : int
        0 in the child.
    read_fd, write_fd : int
        The pipe (in the child, ``read_fd`` is closed already; the caller closes
        ``write_fd`` in the parent).
    outermost : bool
        Of :func:`freeze_heap`, for :func:`thaw_heap` once the child is done.
    """
    flush_streams()
    read_fd, write_fd = os.pipe()
    outermost = freeze_heap()
    try:
        pid = os.fork()
    except BaseException:
        thaw_heap(outermost)
        os.close(read_fd)
        os.close(write_fd)
        raise
    if pid == 0:  # pragma: no cover - the child
        os.close(read_fd)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return pid, read_fd, write_fd, outermost


def write_all(fd: int, data: bytes) -> None:
    """Write all of ``data`` to ``fd`` (a pipe takes it in parts)."""
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def call_meanwhile(fn: Callable[[], T], meanwhile: Callable[[], Any],
                   died: Callable[[str], BaseException],
                   waiting: Callable[[Callable[[], bool]], Any] | None = None) -> T:
    """``fn()`` in a forked process while ``meanwhile()`` runs here; its value or its error.

    Where :func:`fork_allowed` says no, ``meanwhile()`` then ``fn()`` run here, in this
    order. Otherwise the child runs ``fn()`` and hands back its value (pickled through a
    pipe) or the exception it raised, which is raised here; the warnings ``fn`` gave are
    given again here. What ``fn`` changes in its process stays there: only its value comes
    back.

    Parameters
    ----------
    fn : callable
        ``fn()``, whose value can be pickled.
    meanwhile : callable
        ``meanwhile()``, run here (its value is discarded).
    died : callable
        ``died(how)``: the exception raised when the child ends without an answer, ``how``
        saying how it ended (``"was killed by SIGKILL"``).
    waiting : callable, optional
        ``waiting(answered)``: work worth doing only while the child works (e.g. loading
        caches that the work after it uses), called after ``meanwhile()`` and only where
        ``fn`` was forked; ``answered()`` says whether the child's answer has come, for
        ``waiting`` to stop at (its value is discarded).

    Returns
    -------
    value
        ``fn()``.
    """
    if not fork_allowed():
        meanwhile()
        return fn()
    pid, read_fd, write_fd, outermost = fork_with_pipe()
    if pid == 0:  # pragma: no cover - the child (its answer is checked by the parent)
        _answer(fn, write_fd)
    os.close(write_fd)
    done = False
    try:
        meanwhile()
        if waiting is not None:
            waiting(lambda: bool(select.select([read_fd], [], [], 0)[0]))
        chunks = []
        while data := os.read(read_fd, 1 << 20):
            chunks.append(data)
        _, status = os.waitpid(pid, 0)
        done = True
    finally:
        os.close(read_fd)
        if not done:  # meanwhile() failed, or an interrupt: the child's work is not wanted
            end_child(pid)
        thaw_heap(outermost)
    try:
        ok, value, caught = pickle.loads(b"".join(chunks))
    except Exception:  # nothing, or not the whole answer
        raise died(how_it_ended(status)) from None
    for message, category, filename, lineno in caught:
        warnings.warn_explicit(message, category, filename, lineno)
    if not ok:
        raise value
    return value


def _answer(fn: Callable[[], Any], write_fd: int) -> None:  # pragma: no cover
    """The child's part of :func:`call_meanwhile`: run, answer, exit (never returns)."""
    code = 0
    try:
        with warnings.catch_warnings(record=True) as caught:
            try:
                ok, value = True, fn()
            except Exception as exc:
                ok, value = False, exc
        seen = [(w.message, w.category, w.filename, w.lineno) for w in caught]
        try:
            data = pickle.dumps((ok, value, seen), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # an answer that does not pickle: its words at least
            text = f"{type(value).__name__}: {value}" if not ok else "its value"
            problem = RuntimeError(f"{text} could not be handed back from the second "
                                   f"process ({type(exc).__name__}: {exc})")
            data = pickle.dumps((False, problem, []), protocol=pickle.HIGHEST_PROTOCOL)
        write_all(write_fd, data)
    except BaseException:
        code = 1
    finally:
        flush_streams()
        os._exit(code)


def end_child(pid: int) -> None:
    """Kill a child (SIGKILL) and reap it; one that is gone already is no error."""
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except OSError:
        pass
