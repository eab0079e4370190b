"""Where the main job's time goes: every stage of ``workbench.app.main_job.run``, timed in one run.

Runs the main job (default: the Evolution Door, as ``workbench run``) twice in this process
and reports the second, warm run (imports done, numba caches loaded, files in the page
cache): the kinematic analysis, the Exudyn simulation, the validation, writing
``trajectory.npz`` and ``axes.csv``, the summary (with the singular points met along the
run), each figure (built and written) and the animation, each with its share of the whole
run. The stages are timed by wrapping the functions the main job calls (nothing in the job
itself changes); time outside them is listed as "other".

Then, unless ``--no-cli``, the whole command ``workbench run`` is timed as a fresh process
(imports and start-up included): once cold, then ``--repeat`` (default 3) warm runs, whose
best and median wall times are printed: the number the README's timing claim is about
(goal: <= 3 s on two idle cores, issue 28). Warm means numba's kernel cache and Python's
bytecode cache written by an earlier run, as on a user's machine: ``PYTHONDONTWRITEBYTECODE``
is left out of the fresh processes' environment (``--keep-environment`` keeps it). The
table also gives
each stage's CPU time (all threads of the process): on a shared, loaded machine the wall
times grow with the load, the CPU times much less.

What the interactive page costs (issue 27: at most 1 s warm): ``--page-cost N`` (default 2)
further warm runs in this process, alternating with and without ``scene.html`` (the job's
outputs without ``"scene_html"``, :data:`workbench.app.main_job.OUTPUTS`), N of each; their
median wall times, the difference (with - without) and the page's own stage time are
printed. ``--page-cost 0`` skips them.

The stage table is of runs with every figure drawn in this process
(``WORKBENCH_PARALLEL_FIGURES=0``); one more warm run as the command runs it (a share of the
figures drawn by a forked second process, :func:`workbench.app.outputs.write_outputs`)
gives its wall time and the CPU time of both processes. ``--paired N`` (default 0) times N
pairs of fresh processes, one with the second process and one without, alternating, so
that both see the same load.

Run: ``python studies/benchmarks/mainjob_time.py [NAME] [--no-cli] [--repeat N]
[--page-cost N] [--paired N]``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import workbench.app.main_job as mainjob
import workbench.app.outputs as outputs
import workbench.draw as draw
from workbench.motion.trajectory import Trajectory

#: (owner, attribute, stage): the functions the main job calls, by stage.
STAGES = [
    (mainjob, "analyze", "analysis"),
    (mainjob, "integrate", "simulate"),  # Exudyn's part; its checks count as "other"
    (mainjob, "validate", "validate"),
    (Trajectory, "save", "save npz"),
    (outputs, "axes_csv", "csv"),
    (mainjob, "main_summary", "summary"),
    (mainjob, "singular_points_met", "singular points"),
    (draw, "plot_scene", "scene.png"),
    (draw, "plot_axodes", "axodes.png"),
    (draw, "plot_time_series", "validation.png"),
    (draw, "animate", "animation.gif"),
    (draw, "write_scene_html", "scene.html"),
]


@contextlib.contextmanager
def timed_stages(totals: dict[str, float], cpu: dict[str, float]) -> Iterator[None]:
    """Wrap the stage functions so that their wall (and CPU) times add up in ``totals``
    (and ``cpu``).

    A figure's stage also gets the time of the :func:`workbench.draw.save_figure` call that
    writes it (the figure carries its stage until then).
    """
    saved: list[tuple[Any, str, Any]] = []
    active: list[str] = []  # nested calls (validate inside a figure) count once

    def wrap(fn: Callable[..., Any], stage: str) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            if active:
                return fn(*args, **kwargs)
            active.append(stage)
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                result = fn(*args, **kwargs)
            finally:
                totals[stage] += time.perf_counter() - t0
                cpu[stage] += time.process_time() - c0
                active.pop()
            if hasattr(result, "savefig"):
                result._benchmark_stage = stage
            return result

        return timed

    def save(fig: Any, *args: Any, **kwargs: Any) -> Any:
        stage = getattr(fig, "_benchmark_stage", "other figures")
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return original_save(fig, *args, **kwargs)
        finally:
            totals[stage] += time.perf_counter() - t0
            cpu[stage] += time.process_time() - c0

    original_save = draw.save_figure
    for owner, attr, stage in STAGES:
        saved.append((owner, attr, getattr(owner, attr)))
        setattr(owner, attr, wrap(getattr(owner, attr), stage))
    saved.append((draw, "save_figure", original_save))
    draw.save_figure = save
    try:
        yield
    finally:
        for owner, attr, fn in reversed(saved):
            setattr(owner, attr, fn)


class Run:
    """Wall and CPU time [s] of one ``mainjob.run`` and of its stages."""

    def __init__(self, name: str, folder: Path, *, page: bool = True,
                 parallel: bool = False) -> None:
        self.stages: dict[str, float] = defaultdict(float)
        self.cpu_stages: dict[str, float] = defaultdict(float)
        names = mainjob.OUTPUTS
        if not page:  # the same job without scene.html (job_outputs reads OUTPUTS per call)
            mainjob.OUTPUTS = tuple(n for n in names if n != "scene_html")
        flag = os.environ.get(outputs.PARALLEL_FIGURES_VARIABLE)
        os.environ[outputs.PARALLEL_FIGURES_VARIABLE] = "1" if parallel else "0"
        try:
            with timed_stages(self.stages, self.cpu_stages):
                t0, c0, k0 = time.perf_counter(), time.process_time(), children_cpu()
                mainjob.run(name, out=folder, progress=False)
                self.wall, self.cpu = time.perf_counter() - t0, time.process_time() - c0
                self.child_cpu = children_cpu() - k0  # the second process's figures
        finally:
            mainjob.OUTPUTS = names
            if flag is None:
                os.environ.pop(outputs.PARALLEL_FIGURES_VARIABLE)
            else:
                os.environ[outputs.PARALLEL_FIGURES_VARIABLE] = flag
        if not page and (folder / "scene.html").exists():
            raise RuntimeError("the run without the page wrote scene.html")

    def table(self) -> str:
        """Stage, wall time, share of the wall time, CPU time (all threads of the process)."""
        order = list(dict.fromkeys(s for *_, s in STAGES))
        order += [s for s in self.stages if s not in order]
        rows = [(s, self.stages.get(s, 0.0), self.cpu_stages.get(s, 0.0)) for s in order]
        rows.append(("other", max(self.wall - sum(r[1] for r in rows), 0.0),
                     max(self.cpu - sum(r[2] for r in rows), 0.0)))
        width = max(len(r[0]) for r in rows) + 2
        lines = [f"{'stage':<{width}}{'wall [s]':>9}{'share':>8}{'cpu [s]':>9}"]
        lines += [f"{s:<{width}}{w:>9.2f}{100 * w / self.wall:>7.1f}%{c:>9.2f}"
                  for s, w, c in rows]
        lines.append(f"{'total (in process)':<{width}}{self.wall:>9.2f}{100.0:>7.1f}%"
                     f"{self.cpu:>9.2f}")
        return "\n".join(lines)


def children_cpu() -> float:
    """User and system CPU time [s] of the waited-for child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


#: Fresh processes write and reuse Python's bytecode cache as Python does by default (a
#: user's second run imports the workbench from ``__pycache__``): ``PYTHONDONTWRITEBYTECODE``,
#: set on some machines (CI sandboxes), is left out of their environment unless
#: ``--keep-environment`` (measured on a 2-core machine: about 0.3 s more per run without
#: the cache, the ~80 workbench modules compiled from source every time).
BYTECODE_VARIABLE = "PYTHONDONTWRITEBYTECODE"
KEEP_ENVIRONMENT = False


def cli_wall(name: str, folder: Path, parallel: bool | None = None) -> tuple[float, float]:
    """Wall and CPU time [s] (with its second process) of ``workbench run NAME --out
    FOLDER`` as a fresh process; ``parallel=False``: ``WORKBENCH_PARALLEL_FIGURES=0``."""
    exe = shutil.which("workbench", path=os.path.dirname(sys.executable)) or "workbench"
    env = dict(os.environ)
    if not KEEP_ENVIRONMENT:
        env.pop(BYTECODE_VARIABLE, None)
    if parallel is not None:
        env[outputs.PARALLEL_FIGURES_VARIABLE] = "1" if parallel else "0"
    t0, k0 = time.perf_counter(), children_cpu()
    subprocess.run([exe, "run", name, "--out", os.fspath(folder)], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0, children_cpu() - k0


def paired(name: str, tmp: Path, n: int) -> None:
    """Print n pairs of fresh ``workbench run`` processes with and without the second
    process, alternating in order: medians of wall and CPU and the median wall ratio."""
    walls: dict[bool, list[float]] = {True: [], False: []}
    cpus: dict[bool, list[float]] = {True: [], False: []}
    ratios = []
    for i in range(n):
        got = {}
        for parallel in (i % 2 == 0, i % 2 != 0):
            got[parallel] = cli_wall(name, tmp / "paired", parallel)
            walls[parallel].append(got[parallel][0])
            cpus[parallel].append(got[parallel][1])
        ratios.append(got[True][0] / got[False][0])
    med = statistics.median
    print(f"paired fresh processes, {n} each (load average {os.getloadavg()[0]:.2f}): with the "
          f"second process {med(walls[True]):.2f} s wall, {med(cpus[True]):.2f} s cpu; "
          f"serial {med(walls[False]):.2f} s wall, {med(cpus[False]):.2f} s cpu; "
          f"wall ratio {med(ratios):.2f} (median of pairs)")


def page_cost(name: str, tmp: Path, n: int) -> None:
    """Print what ``scene.html`` adds to a warm main job: n runs with and n without the
    page, alternating (so that a drift of the machine's load falls on both), medians."""
    runs: dict[bool, list[Run]] = {True: [], False: []}
    for i in range(n):
        for page in (i % 2 == 0, i % 2 != 0):  # with/without, then without/with
            folder = tmp / f"page-{page}-{i}"
            runs[page].append(Run(name, folder, page=page))
            shutil.rmtree(folder)
    with_page = statistics.median(r.wall for r in runs[True])
    without = statistics.median(r.wall for r in runs[False])
    stage = statistics.median(r.stages.get("scene.html", 0.0) for r in runs[True])
    stage_cpu = statistics.median(r.cpu_stages.get("scene.html", 0.0) for r in runs[True])
    print(f"scene.html, warm, {n} runs each, alternating (load average: "
          f"{os.getloadavg()[0]:.2f}): with the page {with_page:.2f} s, without "
          f"{without:.2f} s (median wall); the page adds {with_page - without:+.2f} s; its "
          f"own stage {stage:.2f} s wall, {stage_cpu:.2f} s cpu (goal: at most 1 s)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("name", nargs="?", default="evolution_door")
    parser.add_argument("--no-cli", action="store_true",
                        help="skip timing the whole command as a fresh process")
    parser.add_argument("--repeat", type=int, default=3,
                        help="warm runs of the whole command (best and median reported)")
    parser.add_argument("--paired", type=int, default=0, metavar="N",
                        help="pairs of fresh processes with and without the second process")
    parser.add_argument("--page-cost", type=int, default=2, metavar="N",
                        help="warm runs with and without scene.html, N of each, alternating "
                             "(0: skip)")
    parser.add_argument("--keep-environment", action="store_true",
                        help=f"fresh processes keep {BYTECODE_VARIABLE} if it is set (default: "
                             "left out, so that they reuse the bytecode cache as a user's do)")
    args = parser.parse_args(argv)
    global KEEP_ENVIRONMENT
    KEEP_ENVIRONMENT = args.keep_environment
    print(f"cores available: {len(os.sched_getaffinity(0))}")
    if os.environ.get(BYTECODE_VARIABLE) and not args.keep_environment:
        print(f"{BYTECODE_VARIABLE} is set here: left out of the fresh processes' environment "
              "(they write and reuse the bytecode cache; --keep-environment keeps it)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "out"
        cold = Run(args.name, folder)
        warm = Run(args.name, folder)
        print(f"main job {args.name!r}: first run {cold.wall:.2f} s; second (warm) run by "
              f"stage (load average: {os.getloadavg()[0]:.2f}):")
        print(warm.table())
        forked = Run(args.name, folder, parallel=True)
        print(f"warm, as the command runs it (figures shared with a second process): "
              f"{forked.wall:.2f} s wall; cpu {forked.cpu:.2f} s here + {forked.child_cpu:.2f} s "
              f"in the second process (serial: {warm.wall:.2f} s wall, {warm.cpu:.2f} s cpu)")
        if args.page_cost > 0:
            page_cost(args.name, Path(tmp), args.page_cost)
        if not args.no_cli:
            print(f"load average: {os.getloadavg()[0]:.2f}")
            runs = [cli_wall(args.name, Path(tmp) / "cli") for _ in range(1 + args.repeat)]
            walls = sorted(w for w, _ in runs[1:])
            cpu = statistics.median(c for _, c in runs[1:])
            print(f"`workbench run {args.name}` as a fresh process (imports and start-up "
                  f"included): first {runs[0][0]:.2f} s; warm, best of {args.repeat} "
                  f"{walls[0]:.2f} s, median {walls[len(walls) // 2]:.2f} s wall; median "
                  f"{cpu:.2f} s cpu (both processes; load average {os.getloadavg()[0]:.2f})")
        if args.paired > 0:
            paired(args.name, Path(tmp), args.paired)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
