"""Execution back-ends of :mod:`workbench.study`: one run, and the engines that run many.

Internal module: use :func:`workbench.study.run_study`. Three engines: serial in this process,
:class:`concurrent.futures.ProcessPoolExecutor` and :class:`mpi4py.futures.MPIPoolExecutor`
(refused outside ``mpiexec``), collected with ``wait(FIRST_COMPLETED)``. Workers receive
:func:`run_one` by its module path and load the study file themselves (by its absolute path).

Local workers end with the main process: each one ignores SIGINT (the main process handles
Ctrl-C and ends them, :func:`stop_executor`), asks Linux to kill it when its parent dies
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``) and runs a watchdog thread that ends it within half a
second once the main process is gone (its parent process's sentinel, or a new parent pid),
wherever ``prctl`` is not available; SIGKILL of the main process included.
"""

from __future__ import annotations

import contextlib
import ctypes
import itertools
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from typing import Any

from workbench.errors import StudyError, WorkbenchError
from workbench.study.study_files import Scalar, check_results, load_study, to_scalar

__all__ = ["run_one", "make_executor", "resolve_workers", "run_parallel", "stop_executor",
           "max_workers"]

_ERROR_CHARS = 2000  # an error message is cut to this in results.csv (the log has it all)


# --------------------------------------------------------------------------- one run

#: environment variables set by mpiexec launchers (MPICH/Hydra, Open MPI, Slurm's PMI)
_MPIEXEC_VARIABLES = ("PMI_RANK", "PMI_SIZE", "PMIX_RANK", "OMPI_COMM_WORLD_SIZE",
                      "MPI_LOCALNRANKS", "HYDRA_CONTROL_FD")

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
    digest = ""
    try:
        study = load_study(path)
        digest = study.digest
        results = study.evaluate(dict(params))
        if isinstance(results, Mapping):
            results = {k: to_scalar(v) for k, v in results.items()}
        status, error, tb = "ok", "", ""
        try:  # checked here too, so that no unpicklable object travels back
            check_results(study, index, params, results)
        except WorkbenchError as exc:
            results, status, error = {}, "invalid", str(exc)
    except (Exception, SystemExit) as exc:  # recorded, the study goes on
        results = {}
        status = "error"
        try:
            error = " ".join(f"{type(exc).__name__}: {exc}".split())
        except Exception:  # an exception whose str() fails
            error = type(exc).__name__
        if len(error) > _ERROR_CHARS:
            error = error[: _ERROR_CHARS - 20] + f" ... [{len(error):,} characters]"
        tb = traceback.format_exc()
    return {
        "run": index,
        "status": status,
        "error": error,
        "results": results,
        "traceback": tb,
        "seconds": time.perf_counter() - t0,
        "digest": digest,
    }


# --------------------------------------------------------------------------- worker lifetime
_PR_SET_PDEATHSIG = 1


def _pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process has the pid
        return True
    except OSError:  # pragma: no cover - e.g. Windows: os.kill(pid, 0) is not a probe
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            state = f.read().rsplit(b")", 1)[1].split()[0]
        return state not in (b"Z", b"X")
    except (OSError, IndexError):
        return True


_DEFERRED = {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM held back in the main thread while workers are started.

    A KeyboardInterrupt raised inside ``os.fork`` (in its at-fork hooks) is only printed
    ("Exception ignored ...") and lost; held back, it is raised right after, where the
    study ends its workers.
    """
    if (not hasattr(signal, "pthread_sigmask")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker_init(main_pid: int) -> None:
    """Initializer of each local worker: end it with the main process (``main_pid``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the main process ends the pool
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the main process's handler (fork)
    if hasattr(signal, "pthread_sigmask"):  # blocked while the main process forked us
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _DEFERRED)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog
            pass
    parent = os.getppid()

    def gone() -> bool:
        if os.getppid() != parent:  # reparented: the parent died
            return True
        return parent != main_pid and not _pid_alive(main_pid)  # e.g. forked by a server

    if parent != main_pid and not _pid_alive(main_pid):  # died before prctl took effect
        os._exit(1)
    sentinel = None
    try:
        import multiprocessing

        proc = multiprocessing.parent_process()
        sentinel = None if proc is None else proc.sentinel
    except (AttributeError, ValueError):  # pragma: no cover
        sentinel = None

    def watch() -> None:
        from multiprocessing.connection import wait as wait_for

        while True:
            # the sentinel is ready once every copy of the parent's end of a pipe is closed:
            # the main process is gone (a sibling forked later holds a copy until it ends)
            try:
                if sentinel is not None and wait_for([sentinel], timeout=0.5):
                    os._exit(1)
            except OSError:  # pragma: no cover
                pass
            if sentinel is None:  # pragma: no cover
                time.sleep(0.5)
            if gone():
                os._exit(1)

    threading.Thread(target=watch, name="workbench-study-watchdog", daemon=True).start()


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
    StudyError
        ``mpi`` without mpi4py, or not started under ``mpiexec`` with at least 2 ranks.
    """
    if mpi:
        try:
            from mpi4py.futures import MPIPoolExecutor
        except ImportError as exc:
            raise StudyError(
                "--mpi needs mpi4py (pip install mpi4py mpich, or the workbench `test` extra)"
            ) from exc
        from mpi4py import MPI

        if MPI.COMM_WORLD.Get_size() < 2:
            # outside `mpiexec -n K python -m mpi4py.futures ...` the executor would try to
            # spawn workers (and hang where spawning is not available)
            under_mpiexec = any(k in os.environ for k in _MPIEXEC_VARIABLES)
            raise StudyError(
                ("--mpi: started with 1 MPI rank; at least two are needed (one runs the "
                 "study, the others evaluate): `mpiexec -n K ...` with K >= 2")
                if under_mpiexec else
                ("--mpi: not started under MPI; run `mpiexec -n K python -m mpi4py.futures "
                 "-m workbench study FILE --mpi` with K >= 2")
            )
        ex = MPIPoolExecutor()
        return ex, "MPI workers"
    if workers == 1:
        return None, "1 process (serial)"
    from concurrent.futures import ProcessPoolExecutor

    executor = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                   initargs=(os.getpid(),))
    return executor, f"{workers} processes"


def stop_executor(executor: Executor | None) -> None:
    """End an executor now: cancel what has not started and terminate local workers.

    Local worker processes get SIGTERM (then SIGKILL after 2 s) and are reaped; MPI workers
    are only shut down (they belong to ``mpiexec``). Never raises.
    """
    if executor is None:
        return
    processes = list((getattr(executor, "_processes", None) or {}).values())
    manager = getattr(executor, "_executor_manager_thread", None)  # None after shutdown()
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except Exception:  # pragma: no cover - a broken pool
        pass
    for proc in processes:
        try:
            if proc.is_alive():
                proc.terminate()
        except (ValueError, OSError):  # closed, or already gone
            continue
    deadline = time.monotonic() + 2.0
    for proc in processes:
        try:
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)
        except (ValueError, OSError, AssertionError):
            continue
    # the pool's manager thread sees its workers gone and ends; waited for here, it cannot
    # race the interpreter's exit hook (which would print "Exception ignored ... EBADF")
    if isinstance(manager, threading.Thread) and manager is not threading.current_thread():
        manager.join(max(0.5, deadline + 3.0 - time.monotonic()))


def max_workers() -> int:
    """Most local worker processes a study may ask for: 4 per available CPU, at least 8."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(8, 4 * cpus)


def resolve_workers(workers: int | None) -> int:
    """Number of local worker processes: ``workers``, or one per available CPU for None.

    Raises
    ------
    StudyError
        ``workers`` is not a positive integer (bool included) or None, or above
        :func:`max_workers`.
    """
    if workers is None:
        try:
            return max(1, len(os.sched_getaffinity(0)))
        except AttributeError:  # pragma: no cover - not Linux
            return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise StudyError(f"workers: expected a positive integer or None, got {workers!r}")
    if workers > max_workers():
        raise StudyError(
            f"workers: {workers:,} processes asked for, above the limit of {max_workers()} "
            "(4 per available CPU, at least 8)"
        )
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
    StudyError
        A worker process died (``BrokenProcessPool``), or a run could not be sent to one or
        its outcome not received; the message names the runs that were in flight.
    """
    from concurrent.futures.process import BrokenProcessPool

    pending = iter(todo)
    running: dict[Future, int] = {}

    def fill() -> None:
        with _signals_deferred():  # submit() starts the worker processes
            for index in itertools.islice(pending, max(0, window - len(running))):
                running[executor.submit(run_one, spath, index, grid[index])] = index

    def lost(what: str, exc: BaseException) -> StudyError:
        runs = sorted(running.values())
        shown = ", ".join(map(str, runs[:8])) + (" ..." if len(runs) > 8 else "")
        were = "run {} was" if len(runs) == 1 else "runs {} were"
        return StudyError(
            f"{what} while {were.format(shown)} in flight ({type(exc).__name__}); the finished "
            "runs are in results.csv: run the study again to resume"
        )

    try:
        fill()
        while running:
            finished, _ = wait(set(running), return_when=FIRST_COMPLETED)
            for future in finished:
                try:
                    outcome = future.result()
                except BrokenProcessPool as exc:
                    raise lost("a worker process died (crashed or was killed)", exc) from exc
                except Exception as exc:  # e.g. an outcome that could not be pickled
                    reason = " ".join(str(exc).split())[:200]
                    raise lost(f"a run failed in transit ({reason})", exc) from exc
                del running[future]
                record(outcome)
            fill()
    except BrokenProcessPool as exc:  # raised by submit() once the pool is broken
        raise lost("a worker process died (crashed or was killed)", exc) from exc

