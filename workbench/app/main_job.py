"""The main job: simulate a mechanism's default stroke and analyse its screw axes.

``workbench run [NAME]`` (default: the Evolution Door) runs :func:`run`: the kinematic
analysis at the assembled configuration, the Exudyn simulation of the default stroke, body
and relative screw axes per step, the validation against numerical twists and kinematic
modes, and writes into the output folder (default ``results/NAME/``):

* ``scene.png`` — the paper's Fig. 1: configurations of the motion with the body axes (blue)
  and the relative axes of joined bodies (red), triangles sized by the pitch;
* ``animation.gif`` — the motion with its axes;
* ``axodes.png`` — fixed and moving axodes of the most spatial body;
* ``validation.png`` — pitch, axis position and validation errors over the run;
* ``scene.html`` — the interactive 3D view: bodies, axes and triangles, paths and the
  axodes of the axode body, with a slider over the run (:func:`workbench.draw.write_scene_html`);
* ``trajectory.npz`` and ``axes.csv`` — the per-step results (``axes.csv`` with the
  second-order columns where the accelerations can be solved,
  :func:`workbench.app.outputs.write_axes_csv`);
* ``summary.json`` — mobility, redundancy, singular points met, pitch range per body,
  validation errors, versions.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from workbench.app.figures import RUN_FIGURES, check_figure_body, import_drawing
from workbench.app.outputs import check_output_folder, main_summary, write_outputs
from workbench.app.processes import call_meanwhile, frozen_heap
from workbench.app.results import Deferred, JobResults
from workbench.app.sources import load_mechanism, source_label
from workbench.bridge import FreeMotion, Integration, integrate, simulate
from workbench.bridge.budget import check_run_size
from workbench.checks import check_real
from workbench.errors import SimulationError, WorkbenchError
from workbench.kinematics import analyze
from workbench.model import Mechanism
from workbench.motion.tables import axes_csv_pairs, parquet_modules, second_order_geometry
from workbench.motion.trajectory import Trajectory
from workbench.motion.validation import validate

__all__ = ["DEFAULTS", "OUTPUTS", "default_drive", "job_outputs", "job_settings", "run",
           "singular_points_met", "stroke_description"]

#: The main job's outputs and figures, in order (:func:`workbench.app.outputs.write_outputs`;
#: ``animation`` is left out with ``animation=False``).
OUTPUTS = ("npz", "csv", *RUN_FIGURES, "scene_html", "summary")

#: Per-mechanism defaults of the main job: builder parameters and run length.
DEFAULTS: dict[str, dict[str, Any]] = {
    "evolution_door": {"params": {"opening": 0.08}, "t_end": 2.0, "step": 2.5e-4},
    # no input: torque-free spin close to the intermediate principal axis (Poinsot)
    "free_body": {"drive": FreeMotion(initial_twists_com=[[0.2, 3.0, 0.1, 0.0, 0.0, 0.0]]),
                  "t_end": 4.0},
}


def default_drive(name: str, mechanism) -> FreeMotion | None:
    """The job's drive for ``name``: its DEFAULTS entry, else None (the default stroke)."""
    drive = DEFAULTS.get(name, {}).get("drive")
    if drive is None and mechanism.input is None and mechanism.joints == ():
        n = len(mechanism.bodies)
        twists = np.zeros((n, 6))
        twists[:, :3] = (0.2, 3.0, 0.1)
        drive = FreeMotion(initial_twists_com=twists)
    return drive



def stroke_description(name: str, mech: Mechanism, t_end: float) -> str:
    """One line: what the main job drives, the input's stroke over the run, or free motion.

    Parameters
    ----------
    name : str
        The mechanism's source (library name or description file).
    mech : Mechanism
        The mechanism as built for the job.
    t_end : float
        Run length [s].

    Returns
    -------
    str
        E.g. ``"evolution_door: input J1 from 0.08 to 1.49 rad over 2 s (the default
        stroke)"``.
    """
    from workbench.bridge.drive_functions import default_stroke
    from workbench.model.joints import KINDS

    if default_drive(name, mech) is not None or mech.input is None:
        return f"{mech.name}: no drive, free motion from initial velocities for {t_end:g} s"
    start, stop = default_stroke(mech)
    kind = KINDS.get(mech.joint(mech.input).kind)
    unit = "m" if kind is not None and str(kind.driven).startswith("t") else "rad"
    if mech.input_value is None:
        return (f"{mech.name}: input {mech.input} moved by {stop - start:.6g} {unit} from "
                f"the assembled configuration over {t_end:g} s (the default stroke)")
    v0 = float(mech.input_value)
    return (f"{mech.name}: input {mech.input} from {v0:.6g} to {v0 + stop - start:.6g} {unit} "
            f"over {t_end:g} s (the default stroke)")


def job_settings(name: str, params: dict[str, Any] | None = None, t_end: float | None = None,
                 step: float | None = None) -> tuple[dict[str, Any], float, float]:
    """The main job's builder parameters, run length and step for ``name``.

    Parameters
    ----------
    name : str
        A library mechanism or a description file.
    params : dict, optional
        Builder parameters given (over the job's :data:`DEFAULTS`).
    t_end, step : float, optional
        Given run length and step [s] (default: the job's, else 2 s and 1 ms).

    Returns
    -------
    params : dict
    t_end, step : float

    Raises
    ------
    WorkbenchError
        ``t_end`` or ``step`` not a positive number.
    """
    defaults = DEFAULTS.get(name, {})
    merged = {**defaults.get("params", {}), **(params or {})}
    t_end = check_real(t_end if t_end is not None else defaults.get("t_end", 2.0), "t_end",
                       positive=True, error=WorkbenchError)
    step = check_real(step if step is not None else defaults.get("step", 1e-3), "step",
                      positive=True, error=WorkbenchError)
    return merged, t_end, step


def _progress(enabled: bool) -> Callable[[str], None]:
    start = time.perf_counter()

    def say(message: str) -> None:
        if enabled:
            sys.stderr.write(f"[{time.perf_counter() - start:6.1f} s] {message}\n")
            sys.stderr.flush()

    return say


def job_outputs(axes_format: str = "csv", animation: bool = True) -> list[str]:
    """The names of the main job's outputs (:data:`OUTPUTS`) for these options.

    Parameters
    ----------
    axes_format : {"csv", "parquet"}, default "csv"
        The axes table's format: ``"parquet"`` writes ``axes.parquet`` in place of
        ``axes.csv`` (checked here: pyarrow must be installed).
    animation : bool, default True
        With ``animation.gif``.

    Returns
    -------
    names : list of str
    """
    if axes_format not in ("csv", "parquet"):
        raise WorkbenchError(f"axes_format: expected 'csv' or 'parquet', got {axes_format!r}")
    if axes_format == "parquet":
        parquet_modules()  # before the run: the error that says how to install pyarrow
    return [("parquet" if n == "csv" and axes_format == "parquet" else n) for n in OUTPUTS
            if animation or n != "animation"]


def singular_points_met(traj: Trajectory, samples: int = 41) -> list[dict[str, Any]]:
    """Configurations along the run that the kinematic analysis reports singular.

    Parameters
    ----------
    traj : Trajectory
    samples : int, default 41
        Number of evenly spaced steps analysed.

    Returns
    -------
    points : list of dict
        ``{"time", "step", "singular", "input_singular"}`` for each flagged sample.
    """
    from workbench.kinematics import analyze_configuration

    pts = traj.mechanism
    out = []
    for k in np.unique(np.linspace(0, traj.n_steps - 1, samples).astype(int)):
        nodes = np.concatenate([traj.body_points(b, body.points, step=int(k))
                                for b, body in enumerate(pts.bodies)])
        # stored configurations of overconstrained loops drift off the constraint manifold
        # by O(h²): a looser rank tolerance than at assembly
        ana = analyze_configuration(pts, nodes, tol=1e-6)
        sing = bool(ana.singular)  # None (undecided) counts as not singular
        insing = bool(ana.input_singular) if pts.input is not None else False
        if sing or insing:
            out.append({"time": float(traj.time[k]), "step": int(k), "singular": sing,
                        "input_singular": insing})
    return out


#: Most stored body-steps (steps × bodies) of a run solved in a second process
#: (:func:`workbench.app.processes.call_meanwhile`); a larger trajectory is solved here
#: (handed over, it would be held twice for a moment).
FORKED_SOLVE_BODY_STEPS = 500_000


def _solve_meanwhile(solve: Callable[[], Integration], meanwhile: Callable[[], Any],
                     body_steps: int,
                     waiting: Callable[[Callable[[], bool]], Any] | None = None
                     ) -> Integration:
    """``solve()`` in a second process while this one runs ``meanwhile()`` (the kinematic
    analysis, the drawing modules' imports; Exudyn holds the GIL while it solves: a thread
    would not run beside it), then ``waiting`` (:func:`_warm_kernels`) until the solve
    answers; here, after ``meanwhile()`` and without ``waiting``, for runs above
    :data:`FORKED_SOLVE_BODY_STEPS`, where nothing is forked, or where the drawing modules
    are imported already (a second job in one process: the fork's cost, 0.3 s measured,
    would buy nothing)."""
    if body_steps > FORKED_SOLVE_BODY_STEPS or "workbench.draw" in sys.modules:
        meanwhile()
        return solve()

    def died(how: str) -> SimulationError:
        return SimulationError(f"the process running the Exudyn solve {how} before it "
                               f"answered (WORKBENCH_PARALLEL_FIGURES=0 solves in the job's "
                               f"own process)")

    return call_meanwhile(solve, meanwhile, died, waiting)


#: Steps of the short run of :func:`_warm_kernels`.
WARM_STEPS = 40


def _warm_kernels(mech: Mechanism, drive: Any, t_end: float, step: float,
                  second_order: bool | None, answered: Callable[[], bool]) -> None:
    """Load the compiled kernels that the job's validation and second-order geometry run,
    while the solve's process works: the first call of each of the ~25 kernels in a process
    reads it from numba's cache (4-8 ms each, 0.1 s of the validation's 0.19 s measured on
    the Evolution Door), which the run's own calls then skip.

    A run of :data:`WARM_STEPS` steps of the same drive (the same code paths, so the same
    kernels and argument types) is simulated, validated and given its geometry here, its
    results discarded; each part only while ``answered()`` is False. Its errors and
    warnings are dropped: whatever it could not do, the job's own run does and reports.
    """
    import warnings

    from workbench.bridge import SmoothStroke, default_stroke

    if drive is None and mech.input is not None:  # the default stroke, over the whole run
        drive = SmoothStroke(*default_stroke(mech), t_end)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            short = simulate(mech, t_end=WARM_STEPS * step, step=step, drive=drive)
            if answered():
                return
            validate(short)
            if answered() or second_order is False:
                return
            second_order_geometry(short)
        except Exception:  # noqa: BLE001 - a warm-up only: the job's run reports its errors
            pass


def run(
    name: str = "evolution_door",
    *,
    out: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    t_end: float | None = None,
    step: float | None = None,
    frames: int = 48,
    progress: bool = True,
    max_memory: Any = None,
    csv_layout: str = "long",
    instants: Any = None,
    animation: bool = True,
    body: str | None = None,
    second_order: bool | None = None,
    pairs: Any = None,
    axes_format: str = "csv",
) -> dict[str, Path]:
    """Run the main job for mechanism ``name`` and write its results.

    Parameters
    ----------
    name : str, default "evolution_door"
        A library mechanism (``mechanisms.names()``) or a description file (``.json`` or
        ``.py``, :func:`workbench.app.sources.load_mechanism`).
    out : path-like, optional
        Output folder (default ``results/NAME``, for a file ``results/STEM``).
    params : dict, optional
        Builder parameters (override the job's defaults).
    t_end, step : float, optional
        Run length and fixed step [s].
    frames : int, default 48
        Frames of the animation.
    progress : bool, default True
        Report progress on stderr: the steps of the job, the note before the first compile
        of the kernels and the solver's progress with the time left
        (:class:`workbench.app.progress.SolveProgress`).
    max_memory : int or str, optional
        Limit of the run's estimated memory (:mod:`workbench.bridge.budget`; default
        4 GiB or ``$WORKBENCH_MAX_MEMORY``): a larger request is refused before it starts.
    csv_layout : {"long", "wide"}, default "long"
        Layout of ``axes.csv`` (:func:`workbench.motion.tables.axes_csv`).
    instants, animation, body
        Of the figures (:func:`workbench.app.outputs.write_figures`).
    second_order : bool or None, default None
        The second-order columns of ``axes.csv``
        (:func:`workbench.app.outputs.write_axes_csv`): None where the accelerations can be
        solved (else left out, with a progress note and the reason
        in ``summary.json``'s ``axes_csv``), True always, False never
        (``--no-second-order``).
    pairs : None, "joined", "all" or sequence of (str, str), default None
        The relative axes of ``axes.csv`` (``--pairs``,
        :func:`workbench.motion.tables.axes_csv_pairs`): by default the joined pairs; given
        pairs: the joined ones and these; ``"all"``: every pair of bodies (quadratic in the
        number of bodies, counted by the memory estimate).
    axes_format : {"csv", "parquet"}, default "csv"
        The axes table: ``axes.csv``, or ``axes.parquet`` in its place (``--format``; needs
        pyarrow, :func:`workbench.motion.tables.axes_parquet`).

    Returns
    -------
    files : dict of str to Path
        What was written, by kind.
    """
    say = _progress(progress)
    merged, t_end, step = job_settings(name, params, t_end, step)
    mech = load_mechanism(name, **merged)
    n_steps = check_run_size(len(mech.bodies), t_end, step, max_memory,
                             n_pairs=len(axes_csv_pairs(mech, pairs)))
    if csv_layout not in ("long", "wide"):
        raise WorkbenchError(f"csv_layout: expected 'long' or 'wide', got {csv_layout!r}")
    names = job_outputs(axes_format, animation)
    folder = check_output_folder(out if out is not None else Path("results") / source_label(name))
    made = [p for p in (folder, *folder.parents) if not p.exists()]  # innermost first
    folder.mkdir(parents=True, exist_ok=True)
    try:
        say(stroke_description(name, mech, t_end))
        bar = None
        if progress:  # the compile note, then the solver's bar or lines (stderr)
            from workbench.app.progress import SolveProgress, note_compile

            note_compile()
            bar = SolveProgress(t_end)
        analyses = []

        def analysis_step() -> None:
            say(f"{mech.name}: kinematic analysis")
            analyses.append(analyze(mech))
            say(f"mobility {analyses[0].mobility}, redundant {analyses[0].redundant}; "
                f"simulating {n_steps} steps")

        # the analysis while Exudyn solves, unless a terminal's bar would be cut by its lines
        overlap = bar is None or not bar.bar
        if not overlap:
            analysis_step()

        def meanwhile() -> None:
            if overlap:
                analysis_step()
            import_drawing()

        def solve() -> Integration:
            # Exudyn's part only: the checks (compiled kernels, which the solve's process
            # does not start) run here, where the kernels are loaded meanwhile
            try:
                return integrate(mech, t_end=t_end, step=step, drive=default_drive(name, mech),
                                 max_memory=max_memory, progress=bar)
            finally:
                if bar is not None:
                    bar.close()

        try:
            integration = _solve_meanwhile(
                solve, meanwhile, n_steps * len(mech.bodies),
                lambda answered: _warm_kernels(mech, default_drive(name, mech), t_end, step,
                                               second_order, answered))
        finally:
            if bar is not None:
                bar.close()
        traj = integration.trajectory()  # checked: as simulate returns it
        analysis = analyses[0]
        with frozen_heap():  # collections walk what the job makes, not the imports
            say("screw axes and validation")
            check_figure_body(traj, body)
            geometry = None
            if second_order is not False:  # one second-order geometry for the file and figures
                geometry = second_order_geometry(traj)[0]
            # the validation where it is first read (validation.png, summary.json): by this
            # process, while the second one draws the figures that do not need it
            report = Deferred(lambda: validate(traj))
            summary = main_summary(traj, report, analysis)
            # computed when summary.json is written, while the figures are drawn elsewhere
            summary["singular_points_met"] = lambda: singular_points_met(traj)
            results = JobResults(traj, report, summary=summary, geometry=geometry,
                                 second_order=second_order, csv_layout=csv_layout, say=say,
                                 pairs=pairs,
                                 figure_options={"frames": frames, "instants": instants,
                                                 "body": body})
            files = write_outputs(names, results, folder)
    except BaseException:
        # a run that fails (the solver, an unassemblable parameter) leaves no empty
        # folders behind: remove those this call made, innermost first, while empty
        for made_dir in made:
            try:
                made_dir.rmdir()
            except OSError:
                break
        raise
    say("done")
    return files
