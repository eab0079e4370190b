"""The ``workbench`` command line.

Every command that takes a mechanism takes a library name or a description file (``.json``
in the versioned format, or ``.py`` defining ``build(**params)``; see
``docs/your-own-mechanism.md``). Every failure caused by the user's input (unknown mechanism,
malformed parameter or file, impossible geometry) ends with a one-line
``workbench: error: ...`` on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from collections.abc import Sequence
from typing import Any

from workbench import __version__
from workbench.errors import SimulationError, WorkbenchError
from workbench.measure.filters import DEFAULT_FILTER, FILTERS, filter_choices


def _one_line(text: str) -> str:
    """``text`` on one line: control characters (newlines in an argument) escaped."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


#: What the command prints escaped: C0 controls but tab and newline, DEL, C1 controls (a
#: name in a description file cannot rewrite the user's terminal).
_ESCAPES = {c: f"\\x{c:02x}" for c in (*range(0x20), 0x7F, *range(0x80, 0xA0)) if c not in (9, 10)}


class _EscapingStream:
    """A text stream that writes through ``stream`` with :data:`_ESCAPES` applied."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        self._stream.write(text.translate(_ESCAPES))
        return len(text)

    def __getattr__(self, name: str) -> Any:  # flush, fileno, encoding, isatty, ...
        return getattr(self._stream, name)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2
        sys.stderr.write(f"workbench: error: {_one_line(message)}\n")
        raise SystemExit(2)


def _fmt(v: Any) -> str:
    import numpy as np

    vals = np.round(np.asarray(v, dtype=float), 4) + 0.0  # no "-0.0000"
    return "(" + ", ".join(f"{x: .4f}" for x in vals) + ")"


def _describe_axis(label: str, axis) -> str:
    if bool(axis.is_rest):
        return f"{label:<14} rest"
    if bool(axis.is_translation):
        speed = float(axis.magnitude)
        return f"{label:<14} translation  dir {_fmt(axis.direction)}  speed {speed:.4g}"
    return (
        f"{label:<14} dir {_fmt(axis.direction)}  point {_fmt(axis.point)}  "
        f"pitch {float(axis.pitch): .5f}  rate {float(axis.magnitude):.4g}"
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    """Screw axes of two bodies with known twists, by the closed form and the direct twist."""
    import numpy as np

    from workbench import screw

    # body i: screw about the z axis through (1, 0, 0), pitch 0.1 m/rad, 2 rad/s
    # body j: rotation about the x axis through (0, 0, 0.5), 1 rad/s
    wi = np.array([0.0, 0.0, 2.0])
    vi = np.cross(wi, np.zeros(3) - np.array([1.0, 0.0, 0.0])) + 0.1 * wi
    wj = np.array([1.0, 0.0, 0.0])
    vj = np.cross(wj, np.zeros(3) - np.array([0.0, 0.0, 0.5]))
    ai = screw.axis_from_twist(wi, vi)
    aj = screw.axis_from_twist(wj, vj)
    closed = screw.relative_axis(ai, aj)
    direct = screw.relative_axis_from_twists(wi, vi, wj, vj)
    print("Screw-axis demo: two bodies with known twists (velocities at the origin)")
    print(_describe_axis("body i", ai))
    print(_describe_axis("body j", aj))
    print(_describe_axis("j rel. i", closed))
    print(_describe_axis("direct twist", direct))
    ang = float(screw.axis_angle(closed, direct))
    dist = float(screw.axis_distance(closed, direct))
    dh = abs(float(closed.pitch - direct.pitch))
    print(f"closed form vs direct twist: angle {ang:.2e} rad, distance {dist:.2e} m, "
          f"pitch {dh:.2e} m/rad")
    return 0


MAX_PARAM_CHARS = 1000
"""Longest ``--param KEY=VALUE`` [characters] (docs/your-own-mechanism.md, section 3): a
parameter is a number, an integer, True/False or a string; a longer one is refused before it
is parsed."""


def _parse_params(items: Sequence[str] | None) -> dict[str, object]:
    """``key=value`` strings to a dict, each value parsed without recursion.

    A value is an integer if ``int(text, 0)`` reads it (``12``, ``-3``, ``0x10``, ``1_000``),
    else a float if ``float`` does (``0.4``, ``1e-3``, ``nan``, ``inf``), else ``True``,
    ``False`` or ``None``, else a quoted string literal (``'abc'``, read as one), else the
    text itself (stripped). The builder then checks the value's kind against its default.

    Raises
    ------
    WorkbenchError
        An item longer than :data:`MAX_PARAM_CHARS`, or not ``key=value`` with an identifier
        for the key; one line.
    """
    import ast

    out: dict[str, object] = {}
    for item in items or []:
        if len(item) > MAX_PARAM_CHARS:
            shown = _one_line(item[:40])
            raise WorkbenchError(f"--param {shown}...: {len(item)} characters, more than a "
                                 f"parameter may have ({MAX_PARAM_CHARS})")
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise WorkbenchError(f"--param {item!r}: expected key=value")
        text = text.strip()
        value: object = text
        try:
            value = int(text, 0)
        except ValueError:
            try:
                value = float(text)
            except ValueError:
                if text in ("True", "False", "None"):
                    value = {"True": True, "False": False, "None": None}[text]
                elif text[:1] in ("'", '"'):
                    try:  # bounded by MAX_PARAM_CHARS; only a string literal is taken
                        literal = ast.literal_eval(text)
                    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
                        literal = None
                    if isinstance(literal, str):
                        value = literal
        out[key] = value
    return out


def _print_entry(name: str, info: dict) -> None:
    print(f"{name:<20} {info['description']}")
    for key, (default, doc) in info["parameters"].items():
        print(f"    {key:<16} = {default!r:<22} {doc}")


def _print_job(name: str) -> None:
    """``list NAME`` of a library mechanism: the configuration and stroke run and simulate use."""
    from workbench.app.main_job import DEFAULTS, job_settings, stroke_description
    from workbench.app.sources import load_mechanism

    params, t_end, step = job_settings(name)
    mech = load_mechanism(name, **params)
    own = DEFAULTS.get(name, {}).get("params", {})
    shown = ", ".join(f"{k}={v!r}" for k, v in own.items()) or "the defaults above"
    print(f"  run and simulate use: {shown}; {t_end:g} s in steps of {step:g} s")
    print(f"  {stroke_description(name, mech, t_end)}")


def _entry_json(info: dict) -> dict:
    return {
        "description": info["description"],
        "parameters": {k: {"default": d, "doc": doc}
                       for k, (d, doc) in info["parameters"].items()},
    }


def _cmd_list(args: argparse.Namespace) -> int:
    import mechanisms
    from workbench.app.sources import describe_source

    if args.source is not None:
        entries = {args.source: describe_source(args.source)}
    else:
        entries = {name: mechanisms.describe(name) for name in mechanisms.names()}
    if args.json:
        import json

        data = {"format": "workbench-mechanisms", "version": 1,
                "mechanisms": {k: _entry_json(v) for k, v in entries.items()}}
        print(json.dumps(data, indent=2, allow_nan=False, default=repr))
        return 0
    for name, info in entries.items():
        _print_entry(name, info)
    if args.source is not None and args.source in mechanisms.names():
        _print_job(args.source)
    if args.source is not None and str(args.source).lower().endswith(".py"):
        print("(a .py description is code: listing it ran its module-level code, with your "
              "rights, like any script)")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    import os
    from pathlib import Path

    from workbench.app.outputs import check_output_folder
    from workbench.app.sources import load_mechanism
    from workbench.model import mechanism_to_json

    text = mechanism_to_json(load_mechanism(args.name, **_parse_params(args.param)))
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    if out.suffix.lower() != ".json":
        raise WorkbenchError(f"--out {args.out!r}: a description is written as a .json file")
    check_output_folder(out.parent, "--out")
    if out.is_dir():
        raise WorkbenchError(f"--out {args.out!r}: a folder, not a file")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:  # written whole or not at all
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    print(f"wrote {out}")
    return 0


#: largest number of axes ``analyze`` lists without --mode K
MAX_LISTED_AXES = 200_000


def _modes_of(args: argparse.Namespace, mobility: int) -> list[int]:
    if args.mode is None or args.mode == "all":
        return list(range(mobility))
    try:
        k = int(args.mode)
    except ValueError:
        raise WorkbenchError(f"--mode: expected a mode index or 'all', got {args.mode!r}") from None
    if not 0 <= k < mobility:
        raise WorkbenchError(f"--mode {k}: the mechanism has {mobility} mode(s), 0 to "
                             f"{mobility - 1}" if mobility else f"--mode {k}: mobility 0")
    return [k]


def _cmd_analyze(args: argparse.Namespace) -> int:
    import itertools

    from workbench.app.outputs import analysis_document
    from workbench.app.sources import load_mechanism
    from workbench.kinematics import analyze
    from workbench.model import GROUND

    mech = load_mechanism(args.name, **_parse_params(args.param))
    names = mech.body_names
    index = {n: k for k, n in enumerate(names)}
    joined_idx = sorted({(min(index[j.parent], index[j.child]),
                          max(index[j.parent], index[j.child])) for j in mech.joints
                         if GROUND not in (j.parent, j.child) and j.parent != j.child})
    joined = {(names[a], names[b]) for a, b in joined_idx}
    n_pairs = (len(joined_idx) if args.pairs == "joined"
               else len(names) * (len(names) - 1) // 2)

    def check_listed(n_modes: int) -> None:  # counted, before anything is built
        listed = n_modes * (len(names) + n_pairs)
        if listed > MAX_LISTED_AXES:
            raise WorkbenchError(
                f"{n_modes} mode(s) x ({len(names)} bodies + {n_pairs} pairs) = {listed} "
                f"axes: more than analyze lists ({MAX_LISTED_AXES}); choose --mode K and/or "
                "--pairs joined"
            )

    # before the analysis: one mode at least with --mode K, and with all modes at least
    # 6 B - (joint rows) of them (the null space of a 6 B-column matrix)
    grubler = 6 * len(names) - sum(j.n_constraints for j in mech.joints)
    check_listed(1 if args.mode not in (None, "all") else max(grubler, 0))
    ana = analyze(mech)
    modes = _modes_of(args, int(ana.mobility))
    check_listed(len(modes))
    if args.pairs == "joined":
        pairs = [(names[a], names[b]) for a, b in joined_idx]
    else:
        pairs = list(itertools.combinations(names, 2))
    result = analysis_document(mech, ana, source=args.name, modes=modes, pairs=pairs,
                               joined=joined)
    if args.json:
        from workbench.model.description_files import compact_json

        print(compact_json(result))
        return 0
    print(f"{mech.name}: mobility {result['mobility']}, redundant constraints "
          f"{result['redundant']}, singular {result['singular']}, input-singular "
          f"{result['input_singular']}")
    for k in modes:
        print(f"body axes (mode {k}):")
        for name, axis in ana.body_axes(k).items():
            print("  " + _describe_axis(name, axis))
        if pairs:
            print(f"relative axes (mode {k}), key body_i/body_j = motion of body_j relative "
                  "to body_i (* joined):")
            for (i, j), axis in ana.relative_axes(k, pairs=pairs).items():
                mark = "*" if (i, j) in joined else " "
                print(f" {mark}" + _describe_axis(f"{i}/{j}", axis))
    return 0


def _sim_kwargs(args: argparse.Namespace) -> dict[str, object]:
    kw: dict[str, object] = {}
    if args.t_end is not None:
        kw["t_end"] = args.t_end
    if args.step is not None:
        kw["step"] = args.step
    if args.max_memory is not None:
        kw["max_memory"] = args.max_memory
    return kw


def _pairs_option(values: Sequence[str] | None) -> object:
    """``--pairs``: None (not given), ``"joined"``, ``"all"`` or a list of (i, j) names."""
    if not values:
        return None
    words = [w.strip() for v in values for w in v.split(",") if w.strip()]
    if not words:
        raise WorkbenchError("--pairs: expected joined, all or body_i/body_j pairs, got "
                             f"{_one_line(repr(values))}")
    for kind in ("joined", "all"):
        if kind in words:
            if len(set(words)) > 1:
                raise WorkbenchError(f"--pairs: {kind} stands alone, not with other pairs "
                                     f"({_one_line(', '.join(words))})")
            return kind
    pairs = []
    for word in words:
        parts = word.split("/")
        if len(parts) != 2 or not all(part.strip() for part in parts):
            raise WorkbenchError(f"--pairs: expected body_i/body_j, got {_one_line(word)!r}")
        pairs.append((parts[0].strip(), parts[1].strip()))
    return pairs


def _cmd_simulate(args: argparse.Namespace) -> int:

    from workbench.app.main_job import DEFAULTS, default_drive, job_settings, stroke_description
    from workbench.app.outputs import check_output_folder, write_outputs
    from workbench.app.results import JobResults
    from workbench.app.sources import load_mechanism
    from workbench.bridge import simulate
    from workbench.bridge.budget import check_run_size
    from workbench.motion.tables import axes_csv_pairs
    from workbench.motion.validation import validate

    out = check_output_folder(args.out)
    if args.axes_format == "parquet":
        from workbench.motion.tables import parquet_modules

        parquet_modules()  # before the run: the error that says how to install pyarrow
    # the main job's defaults (parameters, run length, step): `simulate NAME` runs what
    # `run NAME` runs
    params, t_end, step = job_settings(args.name, _parse_params(args.param), args.t_end,
                                       args.step)
    mech = load_mechanism(args.name, **params)
    pairs = _pairs_option(args.pairs)
    # the pairs named and the memory they need, checked before the run starts
    check_run_size(len(mech.bodies), t_end, step, args.max_memory,
                   n_pairs=len(axes_csv_pairs(mech, pairs)))
    own = DEFAULTS.get(args.name, {}).get("params", {})
    if own:
        shown = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in params.items() if k in own)
        print(f"{mech.name}: {shown} (the main job's defaults; --param to change)")
    print(stroke_description(args.name, mech, t_end))
    progress = None
    if not args.quiet:  # on stderr: the compile note, the solver's bar or lines
        from workbench.app.progress import SolveProgress, note_compile

        note_compile()
        progress = SolveProgress(t_end)
    try:
        traj = simulate(mech, t_end=t_end, step=step, drive=default_drive(args.name, mech),
                        max_memory=args.max_memory, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    out.mkdir(parents=True, exist_ok=True)
    results = JobResults(traj, validate(traj), csv_layout=args.csv_layout,
                         second_order=False if args.no_second_order else None, pairs=pairs)
    table = "parquet" if args.axes_format == "parquet" else "csv"
    files = write_outputs(("npz", table, "validation_json", "scene_html"), results, out)
    print(results.report)
    print("wrote " + ", ".join(str(p) for p in files.values()))
    _note_second_order(results.summary)
    return 0


def _note_second_order(summary: dict[str, Any]) -> None:
    """The note of an axes table written without its second-order columns by default."""
    from workbench.app.outputs import OUTPUTS

    for key, output in (("axes_csv", "csv"), ("axes_parquet", "parquet")):
        missing = summary.get(key, {}).get("second_order_missing")
        if missing:
            print(f"note: {OUTPUTS[output].filename} has no second-order columns: {missing}")


def _cmd_run(args: argparse.Namespace) -> int:
    import json

    from workbench.app.main_job import run

    files = run(args.name, out=args.out, params=_parse_params(args.param),
                progress=not args.quiet, csv_layout=args.csv_layout,
                second_order=False if args.no_second_order else None,
                pairs=_pairs_option(args.pairs), axes_format=args.axes_format,
                **_sim_kwargs(args), **_figure_kwargs(args))
    print(f"results of {args.name} in {files['summary'].parent}/:")
    for kind, path in files.items():
        print(f"  {kind:<11} {path}")
    _note_second_order(json.loads(files["summary"].read_text()))
    return 0


def _instants(text: str | None) -> object:
    """``--instants``: a count (``4``) or comma-separated times (``0.5,1,1.5``)."""
    if text is None:
        return None
    import math

    items = [t.strip() for t in text.split(",") if t.strip()]
    try:
        if len(items) == 1 and items[0].isdigit():
            return int(items[0])
        values = [float(t) for t in items]
    except ValueError:
        raise WorkbenchError(f"--instants {text!r}: expected a count or times in s, e.g. "
                             "4 or 0.5,1,1.5") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise WorkbenchError(f"--instants {text!r}: expected a count or finite times")
    return values


def _figure_kwargs(args: argparse.Namespace) -> dict[str, object]:
    if args.frames is not None and args.frames < 2:
        raise WorkbenchError(f"--frames: at least 2, got {args.frames}")
    kw: dict[str, object] = {"instants": _instants(args.instants),
                             "animation": not args.no_animation, "body": args.body}
    if args.frames is not None:
        kw["frames"] = args.frames
    return kw


def _cmd_plot(args: argparse.Namespace) -> int:

    from workbench.app.outputs import check_against_manifest, check_output_folder, write_figures
    from workbench.motion.trajectory import Trajectory
    from workbench.motion.validation import validate

    out = check_output_folder(args.out)
    check_against_manifest(args.result)
    traj = Trajectory.load(args.result)
    out.mkdir(parents=True, exist_ok=True)
    files = write_figures(traj, validate(traj), out, **_figure_kwargs(args))
    for kind, path in files.items():
        print(f"  {kind:<11} {path}")
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from pathlib import Path

    from workbench.bridge import view

    if args.image is None and args.step is not None:
        raise WorkbenchError("--step: only with --image (the interactive view plays the run)")
    if args.image is None:
        view.require_display()  # before the simulation: refuse at once
    if args.source.lower().endswith(".npz"):
        from workbench.motion.trajectory import Trajectory

        if not Path(args.source).is_file():
            raise WorkbenchError(f"{args.source}: no such trajectory file")
        traj = Trajectory.load(args.source)
    else:
        from workbench.app.main_job import default_drive
        from workbench.app.sources import load_mechanism
        from workbench.bridge import simulate

        mech = load_mechanism(args.source, **_parse_params(args.param))
        traj = simulate(mech, drive=default_drive(args.source, mech))
    if args.image is None:
        view.show(traj, relative=args.relative, up=args.up)
        return 0
    step = traj.n_steps // 2 if args.step is None else args.step
    path = view.render_image(traj, step, args.image, relative=args.relative, up=args.up)
    print(f"wrote {path} (step {step}, t = {traj.time[step]:.4g} s)")
    return 0


def _positive_seconds(text: str) -> float:
    """``--run-timeout``: seconds > 0 (argparse turns the ValueError into one error line)."""
    import math

    value = float(text)
    if not (math.isfinite(value) and 0 < value < 1e9):
        raise ValueError(text)
    return value


_positive_seconds.__name__ = "seconds (> 0)"  # argparse's "invalid ... value" names it


#: The exit code of ``workbench study`` when some runs failed (their rows say ``error``).
STUDY_FAILED_RUNS = 3

#: The exit code of ``workbench study`` when its output pipe closed (``... | head -2``):
#: 128 + SIGPIPE, as for a process ended by the signal; the finished rows are kept and a
#: rerun resumes the study.
STUDY_OUTPUT_CLOSED = 141


def _devnull_output() -> None:
    """Send what is left to write on stdout and stderr nowhere (their pipe is closed)."""
    import os

    null = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.__stdout__, sys.__stderr__):
        try:
            os.dup2(null, stream.fileno())
        except (AttributeError, OSError, ValueError):
            continue


def _cmd_study(args: argparse.Namespace) -> int:
    import csv

    from workbench.errors import StudyOutputClosed
    from workbench.study import run_study

    try:
        path = run_study(args.file, workers=args.workers, mpi=args.mpi, out=args.out,
                         progress=not args.quiet, retry_errors=args.retry_errors,
                         run_timeout=args.run_timeout)
    except StudyOutputClosed as exc:
        try:
            sys.stderr.write(f"workbench: {_one_line(str(exc))}; the finished runs are kept: "
                             "run the study again to resume\n")
            sys.stderr.flush()
        except OSError:
            pass
        _devnull_output()
        return STUDY_OUTPUT_CLOSED
    csv.field_size_limit(2**31 - 1)  # a result may be long; the study wrote it
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        failed = [row for row in csv.DictReader(fh) if row.get("status") == "error"]
    try:
        print(f"results in {path}")
        sys.stdout.flush()
    except BrokenPipeError:
        _devnull_output()
        return STUDY_OUTPUT_CLOSED
    if failed:
        shown = "; ".join(f"run {row.get('run')}: {row.get('error', '')[:80]}"
                          for row in failed[:5])
        more = f" (and {len(failed) - 5} more)" if len(failed) > 5 else ""
        sys.stderr.write(f"workbench: {len(failed)} run(s) failed: {_one_line(shown)}{more}; "
                         "rerun with --retry-errors after fixing the cause\n")
        return STUDY_FAILED_RUNS
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``workbench`` command."""
    parser = _Parser(prog="workbench", description=(
        "Instantaneous screw axes of rigid multibody systems: kinematic analysis, Exudyn "
        "simulation, validation, figures, studies and measured motion. Run 'workbench run' "
        "for the main job (the Evolution Door)."))
    parser.add_argument("--version", action="version", version=f"workbench {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    def add(name: str, func, help_: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=func)
        return p

    source_help = ("library mechanism (see `workbench list`) or a description file "
                   "(.json, or .py defining build(**params))")

    def mech_args(p: argparse.ArgumentParser, optional: bool = False) -> None:
        if optional:
            p.add_argument("name", nargs="?", default="evolution_door", metavar="MECHANISM",
                           help=source_help + " (default: evolution_door)")
        else:
            p.add_argument("name", metavar="MECHANISM", help=source_help)
        p.add_argument("--param", action="append", metavar="KEY=VALUE",
                       help="builder parameter (repeatable)")

    def figure_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--instants", metavar="N|T1,T2,...",
                       help="scene: N panels spread over the motion, or these times [s] "
                            "(default: one configuration)")
        p.add_argument("--frames", type=int, help="animation frames (default 48)")
        p.add_argument("--no-animation", action="store_true", help="skip animation.gif")
        p.add_argument("--body", help="body of the axode figure (default: the most spatial)")

    def sim_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--t-end", type=float, help="end time [s]")
        p.add_argument("--step", type=float, help="fixed time step [s]")
        p.add_argument("--csv-layout", choices=("long", "wide"), default="long",
                       help="axes.csv: one row per step and axis (long, default) or per "
                            "step (wide)")
        p.add_argument("--format", choices=("csv", "parquet"), default="csv",
                       dest="axes_format",
                       help="the axes table: axes.csv (default) or axes.parquet in its "
                            "place (needs pyarrow: pip install 'screw-workbench[parquet]')")
        p.add_argument("--no-second-order", action="store_true",
                       help="axes.csv without the second-order columns (axis rates, "
                            "axode invariants; default: with them where the accelerations "
                            "can be solved)")
        p.add_argument("--pairs", action="append", metavar="joined|all|I/J[,K/L]",
                       help="relative axes in axes.csv: of the joined pairs (default), of "
                            "every pair of moving bodies (all), or of the joined pairs and these "
                            "(body_i/body_j, comma-separated or repeated; ground allowed)")
        p.add_argument("--max-memory", metavar="SIZE",
                       help="refuse runs estimated above SIZE (e.g. 8G; default 4G or "
                            "$WORKBENCH_MAX_MEMORY)")

    add("demo", _cmd_demo, "screw axes of two bodies with known twists")
    p = add("list", _cmd_list, "list the library mechanisms and their parameters (of a .py "
                                "description file: runs its module-level code)")
    p.add_argument("source", nargs="?", metavar="MECHANISM",
                   help="show one: a library name or a description file")
    p.add_argument("--json", action="store_true", help="print JSON")
    p = add("export", _cmd_export, "print a mechanism's description as JSON (the file format)")
    mech_args(p)
    p.add_argument("--out", metavar="FILE.json", help="write it to a file instead")
    p = add("analyze", _cmd_analyze, "kinematic analysis at the assembled configuration")
    mech_args(p)
    p.add_argument("--json", action="store_true",
                   help="print JSON (format workbench-analysis, version 1)")
    p.add_argument("--mode", metavar="K|all",
                   help="which kinematic mode (default: all)")
    p.add_argument("--pairs", choices=("all", "joined"), default="all",
                   help="relative axes of all pairs of bodies (default) or only joined ones")
    p = add("simulate", _cmd_simulate, "simulate with Exudyn and save the trajectory")
    mech_args(p)
    sim_args(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (the solver's bar or lines, the compile note)")
    p = add("run", _cmd_run, "the main job: simulate, analyse, validate, plot")
    mech_args(p, optional=True)
    sim_args(p)
    p.add_argument("--out", help="output folder (default results/NAME)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    figure_args(p)
    p = add("plot", _cmd_plot, "figures of a saved trajectory")
    p.add_argument("result", help="trajectory.npz written by run or simulate")
    p.add_argument("--out", required=True, help="output folder")
    figure_args(p)
    p = add("view", _cmd_view, "a run and its screw axes in Exudyn's renderer")
    p.add_argument("source", metavar="MECHANISM_OR_NPZ",
                   help="library mechanism or description file (simulated, default stroke), "
                        "or a trajectory .npz")
    p.add_argument("--param", action="append", metavar="KEY=VALUE",
                   help="builder parameter (repeatable; with NAME)")
    p.add_argument("--relative", action="store_true", help="also relative axes of joined pairs")
    p.add_argument("--up", choices=("x", "y", "z"),
                   help="world axis shown up (default: guessed from the mechanism)")
    p.add_argument("--image", metavar="FILE.png",
                   help="render one frame headless (raytracer) instead of opening a window")
    p.add_argument("--step", type=int, metavar="K",
                   help="frame of --image, a step index (default: the middle step)")
    p = add("study", _cmd_study, "run a parameter study file")
    p.add_argument("file", help="study file defining `parameters` and `evaluate`")
    p.add_argument("--retry-errors", action="store_true",
                   help="on resume, run the parameter sets recorded as failed again")
    p.add_argument("--run-timeout", type=_positive_seconds, metavar="SECONDS",
                   help="time limit of one run: a run past it is recorded as failed and its "
                        "worker process replaced (with --workers 1, the runs then go to one "
                        "worker process)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=1, help="local worker processes")
    g.add_argument("--mpi", action="store_true", help="run under MPI (mpi4py.futures)")
    p.add_argument("--out", help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress messages")

    def _cmd_markers(args: argparse.Namespace) -> int:
        """Screw axes of measured segments: delegates to :func:`workbench.app.marker_job.run`."""
        import json
        import warnings

        from workbench.app import marker_job as markerjob
        from workbench.errors import MeasurementWarning

        segments = markerjob.parse_segments(args.segment)
        pairs = markerjob.parse_pairs(args.relative, list(segments))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MeasurementWarning)
            files = markerjob.run(args.file, segments, relative=pairs, filter=args.filter,
                                  step_deg=args.step_deg, out=args.out,
                                  reference_axis=args.reference_axis,
                                  reference_point=args.reference_point)
        said = set()
        for w in caught:  # the measurement's warnings in one line each, others as they were
            if issubclass(w.category, MeasurementWarning):
                if str(w.message) not in said:
                    said.add(str(w.message))
                    print(f"workbench: warning: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        print(f"screw axes of {', '.join(segments)} from {args.file} in "
              f"{files['summary'].parent}/:")
        for kind, path in files.items():
            print(f"  {kind:<11} {path}")
        summary = json.loads(files["summary"].read_text(encoding="utf-8"))
        for line in markerjob.report_lines(summary):
            print(line)
        return 0

    p = add("markers", _cmd_markers,
            "screw axes from measured markers (C3D, TRC, CSV or NPZ file)")
    p.add_argument("file", metavar="FILE", help="marker file: .c3d (ezc3d), .trc, .csv or .npz")
    p.add_argument("--segment", action="append", metavar="NAME=M1,M2,M3",
                   help="a rigid segment and its marker labels, at least 3 (repeatable)")
    p.add_argument("--relative", action="append", metavar="I/J",
                   help="relative axes and finite helical axes of J w.r.t. I (repeatable)")
    p.add_argument("--filter", default=DEFAULT_FILTER,
                   help=f"{filter_choices(DEFAULT_FILTER)} (the filters below)")
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.epilog = "filters (workbench.measure.filters.FILTERS):\n" + "\n".join(
        f"  {f.syntax}\n" + textwrap.fill(f"{f.description}: {f.convention}.", width=88,
                                         initial_indent="      ", subsequent_indent="      ",
                                         break_on_hyphens=False)
        for f in FILTERS.values())
    p.add_argument("--step-deg", type=float, default=10.0,
                   help="relative rotation per finite-helical-axis window [deg] (default 10)")
    p.add_argument("--reference-axis", metavar="X,Y,Z",
                   help="the axis series.png measures the pairs' axes against, in the first "
                        "segment's reference coordinates (default: the mean helical axis)")
    p.add_argument("--reference-point", metavar="X,Y,Z",
                   help="the point [m] the axes' distance is measured from, same frame "
                        "(default: the joint-centre estimate on the mean axis)")
    p.add_argument("--out", required=True, help="output folder")
    return parser


def _end_past_user_threads(code: int) -> None:
    """End the process now (output flushed) when a ``.py`` description's code left a thread
    running that nobody will wait for
    (:func:`workbench.model.description_files.abandoned_threads`):
    Python's exit would wait for a non-daemon one forever."""
    files = sys.modules.get("workbench.model.description_files")
    if files is None or not files.abandoned_threads():
        return
    import os

    from workbench.app.processes import flush_streams

    flush_streams()
    os._exit(code)


#: The BLAS thread variables the command sets to 1 unless the user set them.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _one_blas_thread() -> None:
    """One BLAS thread for the command (before numpy is imported), unless the user chose.

    The workbench's linear algebra is many small solves (an elimination step, a 6 × 6 block,
    a few hundred right-hand sides), where BLAS threads only wait for each other; on a
    loaded two-core machine they spin against the other process (measured: a 50 × 50
    lattice analysed in 40 s with OpenBLAS's default threads, 3.5 s with one; 3.7 against
    3.2 s when idle), and the job's second process (the figures) takes the other core.
    """
    import os

    if "numpy" in sys.modules:  # too late: the library read its settings at import
        return
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Called without ``argv`` (the ``workbench`` command, ``python -m workbench``) it reads
    ``sys.argv``, uses one BLAS thread unless the environment says otherwise
    (:func:`_one_blas_thread`), and after the command ends the process without waiting for
    threads a ``.py`` description's code left running (:func:`_end_past_user_threads`) and
    without the final garbage collection's walk over every object the command made
    (``gc.freeze``: measured 0.4 s of the main job's exit, its objects being numba's,
    matplotlib's and the run's; files are closed and committed by then).
    """
    if argv is None:
        import gc

        _one_blas_thread()
        try:
            code = _command(sys.argv[1:], process=True)
        except KeyboardInterrupt:  # raised while the command's handlers were put back
            code = _interrupted()
        if _INTERRUPTED:  # also one the solver swallowed, or one that came late
            code = _interrupted()
        _end_past_user_threads(code)
        gc.freeze()
        return code
    return _command(argv)


def _interrupted() -> int:
    """Say ``workbench: interrupted`` (once per command) and give its exit code, 130."""
    if not _SAID:
        _SAID.append(True)
        sys.stderr.write("workbench: interrupted\n")
    return 130


def _command(argv: Sequence[str], *, process: bool = False) -> int:
    """:func:`main` for ``argv``; ``process``: the command is the process (``workbench``,
    ``python -m workbench``), whose signal handlers then stay in place after it, recording
    a late signal instead of raising it (:func:`_terminate_as_interrupt`)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:  # no command: the usage, as for a wrong one
        usage = " ".join(parser.format_usage().split())  # the usage, on the one error line
        sys.stderr.write(f"workbench: error: a command is required; {usage} "
                         "(see workbench --help)\n")
        return 2
    previous = _terminate_as_interrupt()
    stdout = sys.stdout
    sys.stdout = _EscapingStream(stdout)
    try:
        return int(args.func(args))
    except BrokenPipeError:  # e.g. `workbench list | head -1`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (WorkbenchError, SimulationError, OSError) as exc:
        if _INTERRUPTED:  # the interrupt, reported by the solver as its failure
            return _interrupted()
        message = _one_line(str(exc)) if str(exc) else type(exc).__name__
        sys.stderr.write(f"workbench: error: {message}\n")
        return 2
    except KeyboardInterrupt:
        return _interrupted()
    except Exception:
        # a KeyboardInterrupt raised inside compiled code (numba loading a cached kernel, an
        # Exudyn user function) comes back wrapped in another exception (SystemError)
        if _INTERRUPTED:
            return _interrupted()
        raise
    finally:
        sys.stdout = stdout
        if previous is not None:
            import signal

            for sig, handler in previous.items():
                signal.signal(sig, _record_signal if process else handler)


#: Set when SIGINT or SIGTERM arrived during a command: Exudyn turns the KeyboardInterrupt
#: raised inside one of its user functions into a solver failure, which is then reported as
#: the interrupt it was.
_INTERRUPTED: list[int] = []
#: Whether ``workbench: interrupted`` was said during the command (:func:`_interrupted`).
_SAID: list[bool] = []


def _record_signal(signum: int, frame: Any) -> None:
    """After the command, in its own process: a SIGINT or SIGTERM is recorded (the process
    then exits with 130), not raised into the interpreter's exit."""
    _INTERRUPTED.append(signum)


def _terminate_as_interrupt() -> Any:
    """SIGINT and SIGTERM end a command alike (one line, exit 130, temporary files removed).

    The handler records the signal and raises KeyboardInterrupt where the main thread runs
    Python. Raised inside an Exudyn user function (the solver's progress, a drive), the
    interrupt can come back as the solver's failure (reported as the interrupt it was), or be
    swallowed by the solver, which then goes on to the end of the run; and a signal can come
    while the command's handlers are being put back. The ``workbench`` process exits with 130
    in every one of these cases (:func:`main`): the signal was recorded. Where a library
    drops the KeyboardInterrupt as "unraisable" (llvmlite's ctypes callbacks while numba
    loads a kernel), its traceback is not printed (:func:`_quiet_unraisable`).

    Returns the previous handlers (None where none could be set: not the main thread).
    """
    import signal
    import threading

    _SAID.clear()
    if threading.current_thread() is not threading.main_thread():
        return None
    _INTERRUPTED.clear()

    def interrupt(signum: int, frame: Any) -> None:
        _INTERRUPTED.append(signum)
        raise KeyboardInterrupt

    if sys.unraisablehook is not _quiet_unraisable:
        _quiet_unraisable.previous = sys.unraisablehook  # type: ignore[attr-defined]
        sys.unraisablehook = _quiet_unraisable
    return {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}


def _quiet_unraisable(unraisable: Any) -> None:
    """``sys.unraisablehook`` during a command: our own interrupt, dropped by a library where
    it could not be raised (the signal is recorded), is not printed; anything else is, by the
    hook there was before."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and _INTERRUPTED:
        return
    _quiet_unraisable.previous(unraisable)  # type: ignore[attr-defined]


_quiet_unraisable.previous = sys.__unraisablehook__  # type: ignore[attr-defined]


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
