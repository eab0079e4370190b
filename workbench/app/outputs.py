"""The files the jobs write: one writer per output file, and the registry that names them.

A job is a list of names (:data:`workbench.app.main_job.OUTPUTS`,
:data:`workbench.app.marker_job.OUTPUTS`): :func:`write_outputs` writes each, in order,
into the job's folder. A name is an output file of :data:`OUTPUTS` (below) or a figure of
:data:`workbench.app.figures.FIGURES`. Adding an output file is a writer and its entry here,
plus its name in the job's list.

=====================  ======================  =============================================
name                   file                    writer
=====================  ======================  =============================================
``"npz"``              ``trajectory.npz``      :func:`write_trajectory`
``"csv"``              ``axes.csv``            :func:`write_axes_csv`
``"parquet"``          ``axes.parquet``        :func:`write_axes_parquet` (``--format``)
``"fha"``              ``fha.csv``             :func:`write_fha_csv`
``"validation_json"``  ``validation.json``     :func:`write_validation_json`
``"scene_html"``       ``scene.html``          :func:`write_scene_page` (the interactive 3D view)
``"summary"``          ``summary.json``        :func:`write_summary` (last: it lists the files)
=====================  ======================  =============================================

The analysis JSON of ``workbench analyze --json`` is :func:`analysis_document`.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench.app.commit import JOURNAL, commit_files, recover_folder
from workbench.app.figures import FIGURES, RUN_FIGURES, check_figure_body, import_drawing
from workbench.app.processes import (
    PARALLEL_FIGURES_VARIABLE,
    end_child,
    fork_allowed,
    fork_with_pipe,
    how_it_ended,
    thaw_heap,
    write_all,
)
from workbench.app.results import Deferred, JobResults
from workbench.errors import WorkbenchError, os_reason
from workbench.motion.npz import software_versions
from workbench.motion.second_order import SecondOrder
from workbench.motion.tables import axes_csv, axes_parquet, second_order_geometry
from workbench.motion.trajectory import Trajectory

__all__ = [
    "ANALYSIS_UNITS", "FHA_COLUMNS", "FOLDER_LOCK", "MANIFEST", "OUTPUTS", "JobResults", "Output",
    "PARALLEL_FIGURES_VARIABLE",
    "analysis_document", "check_against_manifest", "check_output_folder", "read_manifest",
    "axis_json", "json_default", "main_summary", "markers_summary", "write_axes_csv",
    "write_axes_parquet",
    "write_fha_csv", "write_figures", "write_scene_page", "write_outputs", "write_summary",
    "write_trajectory",
    "write_validation_json",
]


@dataclass(frozen=True)
class Output:
    """An output file: its name in a job's list, its file name and its writer.

    Attributes
    ----------
    filename : str
        The file written into the job's folder.
    write : callable
        ``write(results, path)``: writes the file from :class:`JobResults`.
    cost : float
        Its rough share of the work (as :attr:`workbench.app.figures.Figure.cost`): by it
        :func:`write_outputs` shares the figures between two processes.
    """

    filename: str
    write: Callable[[JobResults, Path], None]
    cost: float = 0.05


def json_default(value: Any) -> Any:
    """JSON of what :mod:`json` does not know: numpy scalars and arrays, ±inf and NaN as text."""
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return str(value)


def axis_json(axis: Any, joined: bool | None = None, *, finite: bool = False) -> dict[str, Any]:
    """One axis as JSON.

    Parameters
    ----------
    axis : ScrewAxis or FiniteHelicalAxis
        One axis (scalar).
    joined : bool, optional
        Whether its pair is joined (an entry ``"joined"``; none when None).
    finite : bool, default False
        A finite helical axis: ``{"direction", "point", "pitch", "angle_deg"}`` (its
        magnitude is the rotation angle). Else an instantaneous axis: ``{"kind",
        "direction", "point", "pitch", "magnitude"}``, where a translation or rest has
        ``point`` and ``pitch`` null (JSON has no infinity).

    Returns
    -------
    dict
    """
    if finite:
        return {"direction": [float(x) for x in axis.direction],
                "point": [float(x) for x in axis.point], "pitch": float(axis.pitch),
                "angle_deg": float(np.degrees(axis.magnitude))}
    kind = ("rest" if bool(axis.is_rest) else
            "translation" if bool(axis.is_translation) else "rotation")
    out: dict[str, Any] = {
        "kind": kind,
        "direction": [float(x) for x in axis.direction],
        "point": [float(x) for x in axis.point] if kind == "rotation" else None,
        "pitch": float(axis.pitch) if kind == "rotation" else None,
        "magnitude": float(axis.magnitude),
    }
    if joined is not None:
        out["joined"] = joined
    return out


#: The units of the analysis JSON.
ANALYSIS_UNITS = {
    "length": "m", "angle": "rad", "pitch": "m/rad",
    "magnitude": "rad or m per unit of the mode coordinate (per unit input rate when the "
                 "input drives the mode)",
}


def analysis_document(mechanism: Any, analysis: Any, *, source: str, modes: Sequence[int],
                      pairs: Sequence[tuple[str, str]],
                      joined: set[tuple[str, str]]) -> dict[str, Any]:
    """The analysis JSON (``workbench analyze --json``, format ``workbench-analysis`` 1).

    Parameters
    ----------
    mechanism : Mechanism
        The mechanism analysed.
    analysis : KinematicAnalysis
        ``analyze(mechanism)``.
    source : str
        The name or file it was loaded from.
    modes : sequence of int
        The modes listed.
    pairs : sequence of (str, str)
        The pairs of the relative axes.
    joined : set of (str, str)
        The pairs joined by a joint (their entries say ``"joined": true``).

    Returns
    -------
    dict
        ``modes`` lists the body and relative axes per mode; ``bodies`` and ``relative``
        repeat the first listed mode's.
    """
    from workbench import __version__

    per_mode = []
    for k in modes:
        body = analysis.body_axes(k)
        rel = analysis.relative_axes(k, pairs=list(pairs)) if pairs else {}
        per_mode.append({
            "mode": k,
            "bodies": {n: axis_json(a) for n, a in body.items()},
            "relative": {f"{i}/{j}": axis_json(a, (i, j) in joined)
                         for (i, j), a in rel.items()},
        })
    has_input = mechanism.input is not None
    return {
        "format": "workbench-analysis",
        "version": 1,
        "workbench_version": __version__,
        "mechanism": mechanism.name,
        "source": source,
        "parameters": {k: v for k, v in mechanism.parameters.items()
                       if isinstance(v, (int, float, str, bool)) or v is None},
        "input": mechanism.input,
        "units": ANALYSIS_UNITS,
        "mobility": int(analysis.mobility),
        "redundant": int(analysis.redundant),
        "singular": None if analysis.singular is None else bool(analysis.singular),
        "input_singular": bool(analysis.input_singular) if has_input else None,
        "modes": per_mode,
        "bodies": per_mode[0]["bodies"] if per_mode else {},
        "relative": per_mode[0]["relative"] if per_mode else {},
    }


def main_summary(traj: Trajectory, report: Any, analysis: Any) -> dict[str, Any]:
    """The ``summary.json`` content of a simulated run (before the files are listed).

    Parameters
    ----------
    traj : Trajectory
        The run.
    report : ValidationReport or Deferred
        ``validate(traj)``; a :class:`~workbench.app.results.Deferred` one is computed when
        ``summary.json`` is written (its entry is a callable, :func:`write_summary`).
    analysis : KinematicAnalysis
        The analysis at the assembled configuration.

    Returns
    -------
    dict
        Mechanism, parameters, mobility, redundancy, singularity at the start, steps, time
        span, the pitch range of each body (rotation steps only, with the counts of
        translation and rest steps), the validation report, solver, released constraints,
        versions.
    """
    pitch = {}
    for name, ax in traj.body_axes().items():
        finite = ax.pitch[ax.is_rotation]
        pitch[name] = {
            "min": float(finite.min()) if finite.size else None,
            "max": float(finite.max()) if finite.size else None,
            "rotation_steps": int(finite.size),
            "translation_steps": int(np.count_nonzero(ax.is_translation)),
            "rest_steps": int(np.count_nonzero(ax.is_rest)),
        }
    return {
        "mechanism": traj.mechanism.name,
        "parameters": {k: v for k, v in traj.mechanism.parameters.items()
                       if isinstance(v, (int, float, str, bool))},
        "mobility": int(analysis.mobility),
        "redundant": int(analysis.redundant),
        "singular_at_start": None if analysis.singular is None else bool(analysis.singular),
        "input_singular_at_start": bool(analysis.input_singular)
        if traj.mechanism.input is not None else False,
        "steps": traj.n_steps,
        "time": [float(traj.time[0]), float(traj.time[-1])],
        "pitch_range": pitch,
        "validation": _validation_entry(report),
        "solver": {} if traj.provenance.solver is None else traj.provenance.solver.to_dict(),
        # the configuration and what moved it: the input joint, its value at assembly
        # (None: as assembled) and the drive (the stroke's law, or free motion)
        "input": traj.mechanism.input,
        "input_value": (None if traj.mechanism.input_value is None
                        else float(traj.mechanism.input_value)),
        "drive": (None if traj.provenance.drive is None
                  else traj.provenance.drive.to_dict()),
        "released_constraints": list(traj.provenance.released_constraints or ()),
        "versions": software_versions(),
    }


def _validation_entry(report: Any) -> Any:
    """``summary.json``'s ``validation``: the report's dict, or for a
    :class:`~workbench.app.results.Deferred` report a callable giving it when the file is
    written (:func:`write_summary`)."""
    if isinstance(report, Deferred):
        return lambda: report.value().to_dict()
    return report.to_dict()


def markers_summary(traj: Trajectory, report: Any, *, source: str,
                    segments: dict[str, list[str]], pairs: Sequence[tuple[str, str]],
                    fhas: Sequence[Any], step_deg: float) -> dict[str, Any]:
    """The ``summary.json`` content of the markers job (before the files are listed).

    Parameters
    ----------
    traj : Trajectory
        The measured motion.
    report : ValidationReport
        ``validate(traj)``.
    source : str
        The marker file.
    segments : dict of str to list of str
        The segments and their markers.
    pairs : sequence of (str, str)
        The ``--relative`` pairs.
    fhas : sequence of FiniteHelicalAxes
        Their finite helical axes.
    step_deg : float
        Relative rotation per window [deg].

    Returns
    -------
    dict
        ``measurement``: the entries of ``provenance.measured`` that say how the file was
        read and fitted (``reading``, ``frames``, ``gaps``, ``marker_gaps``, ``pieces``,
        ``dropped_pieces``, ``clusters``, ``shared_markers``, ``warnings``).
    """
    summary: dict[str, Any] = {
        "file": source,
        "segments": segments,
        "relative": [f"{i}/{j}" for i, j in pairs],
        "filter": dict(traj.provenance.measured.filter),
        "steps": traj.n_steps,
        "time": [float(traj.time[0]), float(traj.time[-1])],
        "validation": _validation_entry(report),
        "finite_helical_axes": {},
        "versions": software_versions(),
    }
    for fha in fhas:
        key = f"{fha.pair[0]}/{fha.pair[1]}"
        entry: dict[str, Any] = {"windows": len(fha), "step_deg": float(step_deg)}
        if len(fha):
            entry["mean_axis_body_frame"] = axis_json(fha.mean(), finite=True)
            entry["mean_axis_global"] = axis_json(fha.mean(frame="global"), finite=True)
        summary["finite_helical_axes"][key] = entry
    # what the reader and the fit report: the file's units and notes, the markers not seen
    # and why, the gaps and the pieces dropped, each cluster's conditioning, the warnings
    measured = traj.provenance.measured.to_dict()
    summary["measurement"] = {k: measured[k] for k in (
        "reading", "frames", "gaps", "marker_gaps", "pieces", "dropped_pieces", "clusters",
        "shared_markers", "warnings") if k in measured}
    return summary


def write_trajectory(results: JobResults, path: Path) -> None:
    """``trajectory.npz``: the run (:meth:`Trajectory.save`)."""
    results.traj.save(path)


def write_axes_csv(traj: Trajectory, path: str | os.PathLike, *, layout: str = "long",
                   second_order: bool | None = None,
                   say: Callable[[str], None] | None = None,
                   geometry: SecondOrder | None = None, pairs: Any = None) -> dict[str, Any]:
    """Write a run's ``axes.csv`` and say which columns it has.

    Parameters
    ----------
    traj : Trajectory
        The run.
    path : path-like
        File to write.
    layout : {"long", "wide"}, default "long"
        :func:`workbench.motion.tables.axes_csv`.
    second_order : bool or None, default None
        The second-order columns: None where the accelerations can be solved
        (:func:`workbench.motion.tables.second_order_geometry`), else left out with a
        note to ``say``; True always (raises the solve's ``WorkbenchError`` where they
        cannot be solved); False never.
    say : callable, optional
        Progress messages.
    geometry : SecondOrder, optional
        The run's second-order geometry, built already (else built here).
    pairs : None, "joined", "all" or iterable of (str, str), default None
        The relative axes written (:func:`workbench.motion.tables.axes_csv_pairs`): by
        default those of the joined pairs; given pairs: the joined ones and these.

    Returns
    -------
    dict
        ``{"layout": ..., "second_order": bool, "second_order_missing": reason or None}``
        (the reason only where ``second_order`` was None and the solve failed).
    """
    return _write_axes_table("axes.csv", traj, path, layout, second_order, say, geometry, pairs)


def write_axes_parquet(traj: Trajectory, path: str | os.PathLike, *, layout: str = "long",
                       second_order: bool | None = None,
                       say: Callable[[str], None] | None = None,
                       geometry: SecondOrder | None = None, pairs: Any = None
                       ) -> dict[str, Any]:
    """Write a run's ``axes.parquet``: the table of ``axes.csv`` as Parquet (``--format``).

    Arguments and result as :func:`write_axes_csv`; the file:
    :func:`workbench.motion.tables.axes_parquet` (needs pyarrow).
    """
    return _write_axes_table("axes.parquet", traj, path, layout, second_order, say, geometry,
                             pairs)


def _write_axes_table(kind: str, traj: Trajectory, path: str | os.PathLike, layout: str,
                      second_order: bool | None, say: Callable[[str], None] | None,
                      geometry: SecondOrder | None, pairs: Any) -> dict[str, Any]:
    if layout not in ("long", "wide"):
        raise WorkbenchError(f"csv_layout: expected 'long' or 'wide', got {layout!r}")
    reason = None
    if second_order is not False and geometry is None:
        geometry, reason = second_order_geometry(traj)
    if second_order is None and reason is not None and say is not None:
        say(f"{kind} without the second-order columns: {reason}")
    given = False if second_order is False else (geometry if geometry is not None
                                                  else bool(second_order))
    if kind == "axes.parquet":
        axes_parquet(traj, path, layout=layout, second_order=given, pairs=pairs)
    else:
        axes_csv(traj, path, layout=layout, second_order=given, pairs=pairs, text=False)
    return {"layout": layout, "second_order": given is not False,
            "second_order_missing": reason if second_order is None else None}


def _axes_csv_output(results: JobResults, path: Path) -> None:
    results.summary["axes_csv"] = write_axes_csv(path=path, **_axes_table_args(results))


def _axes_parquet_output(results: JobResults, path: Path) -> None:
    results.summary["axes_parquet"] = write_axes_parquet(path=path, **_axes_table_args(results))


def _axes_table_args(results: JobResults) -> dict[str, Any]:
    return {"traj": results.traj, "layout": results.csv_layout,
            "second_order": results.second_order, "say": results.say,
            "geometry": results.geometry,
            "pairs": (results.pairs if results.pairs is not None  # the pairs the user asked
                      else results.figure_options.get("relative"))}


#: The columns of ``fha.csv``.
FHA_COLUMNS = ("time_start", "time_stop", "body_i", "body_j", "frame", "dx", "dy", "dz",
               "px", "py", "pz", "pitch", "angle_deg")


def write_fha_csv(results: JobResults, path: Path) -> None:
    """``fha.csv``: per window of each pair's finite helical axes, two rows.

    One row in the first body's frame (``frame`` = ``body``), one in the global frame
    (``global``); columns :data:`FHA_COLUMNS` (direction, a point, pitch [m/rad] and the
    window's rotation angle [deg]).
    """
    with open(path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(FHA_COLUMNS)
        for fha in results.fhas:
            for k in range(len(fha)):
                for frame, ax in (("body", fha.axes), ("global", fha.global_axes)):
                    writer.writerow([
                        f"{fha.time[k, 0]:.9g}", f"{fha.time[k, 1]:.9g}", fha.pair[0],
                        fha.pair[1], frame, *(f"{x:.12g}" for x in ax.direction[k]),
                        *(f"{x:.12g}" for x in ax.point[k]), f"{ax.pitch[k]:.12g}",
                        f"{np.degrees(ax.magnitude[k]):.9g}"])


def write_validation_json(results: JobResults, path: Path) -> None:
    """``validation.json``: the validation report (:meth:`ValidationReport.to_dict`)."""
    path.write_text(json.dumps(results.report.to_dict(), indent=2, default=json_default))


def write_scene_page(results: JobResults, path: Path) -> None:
    """``scene.html``: the interactive 3D view (:func:`workbench.draw.write_scene_html`).

    Its relative axes are the scene's (``figure_options["relative"]``, default the joined
    pairs); its axodes those of the axode figure's body (``figure_options["body"]``, default
    :func:`workbench.app.figures.most_spatial_body`).
    """
    from workbench.app.figures import most_spatial_body
    from workbench.draw import write_scene_html

    opts = results.figure_options
    body = opts.get("body") or most_spatial_body(results.traj)
    write_scene_html(results.traj, path, relative=opts.get("relative", "joined"),
                     axodes=[body] if body in results.traj.body_names else False)


def write_summary(results: JobResults, path: Path) -> None:
    """``summary.json``: :attr:`JobResults.summary` (its ``files`` listing what was written).

    An entry given as a callable (no arguments) is computed here, when the file is written,
    and replaced by its value (the main job's singular points: computed while the second
    process draws its figures, :func:`write_outputs`).
    """
    for key, value in list(results.summary.items()):
        if callable(value):
            results.summary[key] = value()
    path.write_text(json.dumps(results.summary, indent=2, default=json_default))


#: The output files by name (the figures are :data:`workbench.app.figures.FIGURES`).
OUTPUTS: dict[str, Output] = {
    "npz": Output("trajectory.npz", write_trajectory, cost=0.14),
    "csv": Output("axes.csv", _axes_csv_output, cost=0.12),
    "parquet": Output("axes.parquet", _axes_parquet_output, cost=0.12),
    "fha": Output("fha.csv", write_fha_csv),
    "validation_json": Output("validation.json", write_validation_json, cost=0.01),
    "scene_html": Output("scene.html", write_scene_page, cost=0.54),
    "summary": Output("summary.json", write_summary, cost=0.01),
}


#: The record of a complete set of outputs, written last into the folder
#: (:func:`write_outputs`): each file's name, size and SHA-256.
MANIFEST = "manifest.json"

#: Held (``fcntl.flock``) by the run writing a folder; a second run on it is refused.
FOLDER_LOCK = ".workbench.lock"


def _staged(path: Path) -> Path:
    """The temporary name a file is written under before the set is committed (same folder,
    same suffix, so writers that choose a format by suffix keep it)."""
    return path.with_name(f".{path.stem}.partial{path.suffix}")


def _digest(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


class _FolderLock:
    """``fcntl.flock`` on ``folder/.workbench.lock`` for the time of a ``with`` block."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / FOLDER_LOCK
        self.fd: int | None = None

    def __enter__(self) -> _FolderLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
            os.close(fd)
            raise WorkbenchError(
                f"{self.path.parent}: another run is writing this folder (pid {holder}); "
                "wait for it or choose another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode("ascii"), 0)
        self.fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None:
            try:
                self.path.unlink(missing_ok=True)  # a folder this run made stays removable
            except OSError:
                pass
            os.close(self.fd)  # releases the lock


#: Most folder levels an output path may have (``Path.mkdir(parents=True)`` recurses once
#: per missing level: 2000 levels met Python's recursion limit).
MAX_PATH_DEPTH = 256


def check_output_folder(folder: str | os.PathLike, option: str = "--out") -> Path:
    """An output folder that can be made: refused before anything runs if it cannot.

    Parameters
    ----------
    folder : path-like
        The folder (made later if missing).
    option : str, default "--out"
        How the user named it (for the message).

    Returns
    -------
    Path

    Raises
    ------
    WorkbenchError
        A path longer than the system allows (``PC_PATH_MAX``, 4096 where unknown) or with
        a component longer than ``PC_NAME_MAX``; more than :data:`MAX_PATH_DEPTH` levels;
        a component that exists and is not a folder; an existing folder that cannot be
        written.
    """
    path = Path(os.fspath(folder))
    text = os.fspath(path.absolute())
    try:
        path_max = os.pathconf("/", "PC_PATH_MAX")
        name_max = os.pathconf("/", "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):  # pragma: no cover - not POSIX
        path_max, name_max = 4096, 255
    if len(os.fsencode(text)) >= path_max:
        raise WorkbenchError(f"{option}: the path is too long ({len(text)} characters; "
                             f"the system allows {path_max - 1})")
    depth = len(Path(text).parts)
    if depth > MAX_PATH_DEPTH:
        raise WorkbenchError(f"{option}: the path is {depth} folders deep, more than an output "
                             f"path may be ({MAX_PATH_DEPTH}, MAX_PATH_DEPTH)")
    for part in path.parts:
        if len(os.fsencode(part)) > name_max:
            raise WorkbenchError(f"{option}: the component {part[:40]!r}... is longer than "
                                 f"{name_max} bytes")
    for parent in (path, *path.parents):
        if parent.exists():
            if not parent.is_dir():
                raise WorkbenchError(f"{option} {os.fspath(path)!r}: {os.fspath(parent)!r} "
                                     "is a file, not a folder")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise WorkbenchError(f"{option} {os.fspath(path)!r}: {os.fspath(parent)!r} "
                                     "cannot be written")
            break
    return path


def read_manifest(folder: str | os.PathLike) -> dict[str, Any] | None:
    """The manifest of a folder of outputs, or None where it has none.

    Parameters
    ----------
    folder : path-like

    Returns
    -------
    dict or None
        ``{"format": "workbench-manifest", "version": 1, "files": {name: {"file",
        "bytes", "sha256"}}}``.

    Raises
    ------
    ResultFileError
        A manifest that is not one (unreadable, not JSON, wrong structure).
    """
    from workbench.errors import ResultFileError

    path = Path(os.fspath(folder)) / MANIFEST
    if not path.exists():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        ok = (doc.get("format") == "workbench-manifest" and isinstance(doc.get("files"), dict)
              and all(isinstance(v, dict) and isinstance(v.get("file"), str)
                      and isinstance(v.get("sha256"), str) for v in doc["files"].values()))
    except (OSError, ValueError, AttributeError) as exc:
        raise ResultFileError(f"{path}: not a readable manifest ({exc})") from None
    if not ok:
        raise ResultFileError(f"{path}: not a workbench manifest")
    return doc


def _recover_for_reading(folder: Path) -> None:
    """Put right a folder whose commit was cut off before reading it (under its lock)."""
    from workbench.errors import ResultFileError

    if not (folder / JOURNAL).exists() and not any(folder.glob(".*.previous")):
        return
    try:
        with _FolderLock(folder):
            recover_folder(folder)
    except ResultFileError:
        raise
    except WorkbenchError:  # the lock is held: the commit is under way
        raise ResultFileError(f"{folder}: a run is committing its files into this folder; "
                              "wait for it to end") from None
    except OSError as exc:
        raise ResultFileError(f"{folder}: a run's commit was cut off and the folder cannot "
                              f"be put right ({os_reason(exc)})") from None


def check_against_manifest(path: str | os.PathLike) -> None:
    """Refuse a result file that is not the one its folder's manifest records.

    A folder whose manifest lists the file with another digest holds the files of two runs
    (an earlier complete one and an interrupted one); a folder without a manifest is taken
    as it is.

    Parameters
    ----------
    path : path-like
        A file of a folder of outputs (e.g. its ``trajectory.npz``).

    Raises
    ------
    ResultFileError
        The manifest lists the file with another size or digest, or not at all while it lists
        others of its kind.
    """
    from workbench.errors import ResultFileError

    p = Path(os.fspath(path))
    _recover_for_reading(p.parent)
    doc = read_manifest(p.parent)
    if doc is None or not p.is_file():
        return
    entry = next((v for v in doc["files"].values() if v["file"] == p.name), None)
    if entry is None or entry.get("bytes") != p.stat().st_size or entry["sha256"] != _digest(p):
        raise ResultFileError(
            f"{p}: not the file of the run recorded in {p.parent / MANIFEST} (the folder mixes "
            "two runs, e.g. an interrupted one); run the job again")


def write_outputs(names: Sequence[str], results: JobResults, folder: Path) -> dict[str, Path]:
    """Write a job's outputs and figures into ``folder``, all or none.

    Each file is written under a temporary name in the folder; when every one is complete,
    they are committed together with a new manifest (their names, sizes and SHA-256),
    written last, by :func:`workbench.app.commit.commit_files`: the earlier files are kept
    until the new manifest is in place, so a job that fails or is killed at any moment
    leaves the previous complete result or the new one, never a mix (a commit cut off by a
    kill is put right by the next run or reader of the folder,
    :func:`workbench.app.commit.recover_folder`). One run writes a folder at a time
    (:data:`FOLDER_LOCK`).

    Parameters
    ----------
    names : sequence of str
        Names of :data:`OUTPUTS` and of :data:`workbench.app.figures.FIGURES`, written in
        this order. Where ``"summary"`` is among them, ``results.summary["files"]`` lists
        every file first.
    results : JobResults
        What the job computed.
    folder : Path
        Existing output folder.

    Returns
    -------
    files : dict of str to Path
        What was written, by name, in the order of ``names``.

    Raises
    ------
    WorkbenchError
        An unknown name, or another run writing the folder.
    """
    unknown = [n for n in names if n not in OUTPUTS and n not in FIGURES]
    if unknown:
        raise WorkbenchError(f"unknown output(s) {unknown}; known: "
                             f"{', '.join([*OUTPUTS, *FIGURES])}")
    folder = Path(folder)
    files: dict[str, Path] = {}
    for name in names:
        entry = OUTPUTS.get(name) or FIGURES[name]
        files[name] = folder / entry.filename
    staged = {name: _staged(files[name]) for name in names}
    forked, here = _figures_elsewhere(names)
    child: _FigureProcess | None = None
    with _FolderLock(folder):
        recover_folder(folder)  # a commit cut off by a kill: the earlier result back first
        try:
            if any(n in FIGURES for n in names):
                results.say("figures")
            if forked:
                for name in forked:
                    if FIGURES[name].slow:
                        results.say(name)
                import_drawing()  # here, once: both processes draw
                if any(FIGURES[name].reads_report for name in forked):
                    results.report  # noqa: B018 - a Deferred one computed once, here
                child = _FigureProcess.start(forked, results, staged)
            for name in here:
                tmp = staged[name]
                if name in OUTPUTS:
                    if name == "summary":
                        results.summary["files"] = {k: str(v) for k, v in files.items()}
                    OUTPUTS[name].write(results, tmp)
                else:
                    if FIGURES[name].slow:
                        results.say(name)
                    FIGURES[name].write(results, tmp)
            if child is not None:
                child.join()
                child = None
            manifest = {"format": "workbench-manifest", "version": 1, "files": {
                name: {"file": files[name].name, "bytes": tmp.stat().st_size,
                       "sha256": _digest(tmp)} for name, tmp in staged.items()}}
            try:
                commit_files(folder, [(tmp, files[name]) for name, tmp in staged.items()],
                             folder / MANIFEST, json.dumps(manifest, indent=2))
            except OSError:  # a rename or write failed: the earlier result back
                recover_folder(folder)
                raise
            staged.clear()
        finally:
            if child is not None:
                child.kill()
            for tmp in staged.values():
                try:
                    tmp.unlink(missing_ok=True)
                except OSError:
                    pass
    return files


def _figures_elsewhere(names: Sequence[str]) -> tuple[list[str], list[str]]:
    """The figures drawn by a second process and the names written here, in order.

    The figures are shared by their :attr:`~workbench.app.figures.Figure.cost`, the
    costliest first, each to the process with less work so far (this one starts with the
    output files). None where :func:`workbench.app.processes.fork_allowed` says no
    (``WORKBENCH_PARALLEL_FIGURES=0``, not Linux, one core, other threads running).
    """
    figures = [n for n in names if n in FIGURES]
    if len(figures) < 2 or not fork_allowed():
        return [], list(names)
    here_work = sum(OUTPUTS[n].cost for n in names if n in OUTPUTS)
    there_work, forked = 0.0, set()
    for name in sorted(figures, key=lambda n: -FIGURES[n].cost):  # stable: ties in order
        if there_work < here_work:
            forked.add(name)
            there_work += FIGURES[name].cost
        else:
            here_work += FIGURES[name].cost
    if len(forked) == len(figures):  # keep one here
        forked.discard(min(forked, key=lambda n: FIGURES[n].cost))
    return ([n for n in figures if n in forked], [n for n in names if n not in forked])


#: How long the job waits for its second process once its own files are written: at least
#: the first [s], else the second times as long as the job's share took (a hung drawing is a
#: failed run naming its figures, not a hang of the job).
FIGURE_WAIT = (120.0, 10.0)


class _FigureProcess:
    """Figures drawn by a forked process into their staged files, joined or killed."""

    def __init__(self, pid: int, read_fd: int, names: list[str], outermost: bool) -> None:
        import time

        self.pid, self.read_fd, self.names = pid, read_fd, names
        self.outermost = outermost  # of the heap's freeze (thawed when joined or killed)
        self.started = time.monotonic()

    @classmethod
    def start(cls, names: list[str], results: JobResults,
              staged: dict[str, Path]) -> _FigureProcess:
        parent = os.getpid()
        # the heap frozen until the child is joined: its collections would write to every
        # page holding an object (copied page by page after the fork, in the child and here)
        pid, read_fd, write_fd, outermost = fork_with_pipe()
        if pid == 0:  # pragma: no cover - the child (its figures are checked by the parent)
            code, name = 0, names[0]
            try:
                for name in names:
                    if os.getppid() != parent:  # the job is gone: nothing to draw for
                        break
                    FIGURES[name].write(results, staged[name])
                if os.getppid() != parent:  # and nobody commits what was drawn
                    for done in names:
                        staged[done].unlink(missing_ok=True)
            except BaseException as exc:  # reported to the parent, which raises it
                from workbench.errors import one_line

                write_all(write_fd, f"{name}: {one_line(exc)}".encode()[:4000])
                code = 1
            finally:
                os._exit(code)
        os.close(write_fd)
        return cls(pid, read_fd, names, outermost)

    def join(self) -> None:
        """Wait for the figures (at most :data:`FIGURE_WAIT`); raise their error (a PlotError
        naming the figure)."""
        import select
        import time

        from workbench.errors import PlotError

        now = time.monotonic()
        limit = max(FIGURE_WAIT[0], FIGURE_WAIT[1] * (now - self.started))
        deadline, chunks = now + limit, []
        while True:  # the pipe ends (EOF) when the child does; an error is written first
            left = deadline - time.monotonic()
            ready = select.select([self.read_fd], [], [], left)[0] if left > 0 else []
            if not ready:
                self.kill()
                raise PlotError(f"figures {', '.join(self.names)}: the process drawing them "
                                f"had not ended {limit:.0f} s after the job's own files were "
                                "written; it was ended and nothing was written")
            data = os.read(self.read_fd, 4096)
            if not data:
                break
            chunks.append(data)
        _, status = os.waitpid(self.pid, 0)
        message = b"".join(chunks).decode("utf-8", "replace")
        os.close(self.read_fd)
        self.pid = 0
        thaw_heap(self.outermost)
        if status != 0:
            raise PlotError(message or f"figures {', '.join(self.names)}: the process drawing "
                                       f"them {how_it_ended(status)}; nothing was written")

    def kill(self) -> None:
        """End the drawing process (the job failed)."""
        if self.pid:
            end_child(self.pid)
            os.close(self.read_fd)
            self.pid = 0
            thaw_heap(self.outermost)


def write_figures(traj: Trajectory, report: Any, folder: Path, *, frames: int = 48,
                  say: Callable[[str], None] | None = None, instants: Any = None,
                  animation: bool = True, body: str | None = None,
                  geometry: SecondOrder | None = None) -> dict[str, Path]:
    """Write the figures of a run (:data:`RUN_FIGURES`) and ``scene.html`` into ``folder``.

    Parameters
    ----------
    traj : Trajectory
        Any recorded motion.
    report : ValidationReport
        ``validate(traj)``.
    folder : Path
        Existing output folder.
    frames : int, default 48
        Frames of the animation.
    say : callable, optional
        Progress messages.
    instants : int, float or sequence of float, optional
        The scene's instants (:func:`workbench.draw.plot_scene`): a count n of panels
        spread over the motion, or times [s]; default one configuration.
    animation : bool, default True
        Write ``animation.gif`` (the slowest figure).
    body : str, optional
        Body of the axode figure (default :func:`workbench.app.figures.most_spatial_body`).
    geometry : SecondOrder, optional
        The run's second-order geometry for the figures (default: built by each figure).

    Returns
    -------
    dict of str to Path
        What was written, by name.

    Raises
    ------
    PlotError
        ``body`` names no body of the run.
    """
    check_figure_body(traj, body)
    results = JobResults(traj, report, geometry=geometry, say=say or (lambda _m: None),
                         figure_options={"frames": frames, "instants": instants, "body": body})
    names = [n for n in RUN_FIGURES if animation or n != "animation"] + ["scene_html"]
    return write_outputs(names, results, Path(folder))
