"""The markers job: screw axes of measured segments from a marker file.

``workbench markers FILE --segment thigh=M1,M2,M3 --segment shank=M4,M5,M6 --relative
thigh/shank [--filter gcv|butter:6|sg] --out DIR`` runs :func:`run`: checks the filter
against the registry (:func:`workbench.measure.filters.parse_filter`), reads the labelled
markers (:func:`workbench.measure.read_markers`: C3D, CSV, NPZ), fits each segment's poses,
smooths and differentiates them (:func:`workbench.measure.from_markers`), and writes into
the output folder:

* ``axes.csv`` — the instantaneous screw axes of every segment and every pair per step
  (:func:`workbench.motion.tables.axes_csv`, first-order columns);
* ``fha.csv`` — the finite helical axes of each ``--relative`` pair over windows of
  ``--step-deg`` relative rotation, in the first segment's reference frame and globally;
* ``scene.png`` (the Fig.-1 scene with the relative axes), ``axodes.png`` (of the second
  segment of the first pair), ``series.png`` (pitch, axis position, validation errors);
* ``trajectory.npz`` — the measured trajectory (:meth:`Trajectory.save`);
* ``summary.json`` — the file, segments, filter, the validation report for measured data
  (fit residuals, smoothing parameters, excluded frames and slow steps), the mean helical
  axis of each pair, versions.

Nothing is written when the input is refused.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.errors import MarkerError
from workbench.measure.filters import DEFAULT_FILTER, parse_filter
from workbench.measure.fitting import from_markers
from workbench.measure.marker_files import read_markers
from workbench.motion.helical import finite_helical_axes
from workbench.motion.tables import axes_csv
from workbench.motion.validation import validate

__all__ = ["run", "parse_segments", "parse_pairs"]


def parse_segments(items: Sequence[str] | None) -> dict[str, list[str]]:
    """``NAME=M1,M2,M3`` strings to ``{NAME: [M1, M2, M3]}``.

    Parameters
    ----------
    items : sequence of str, length S, or None
        The ``--segment`` values.

    Returns
    -------
    segments : dict of str to list of str
        S segments, each with at least three marker labels.

    Raises
    ------
    MarkerError
        No segment, a malformed item, a duplicate segment or fewer than three labels.
    """
    out: dict[str, list[str]] = {}
    for item in items or []:
        name, sep, labels = item.partition("=")
        name = name.strip()
        marks = [m.strip() for m in labels.split(",") if m.strip()]
        if not sep or not name:
            raise MarkerError(f"--segment {item!r}: expected NAME=MARKER,MARKER,MARKER")
        if name in out:
            raise MarkerError(f"--segment {name!r}: given twice")
        if len(marks) < 3:
            raise MarkerError(f"segment {name!r}: {len(marks)} marker(s); a rigid pose needs "
                              "at least 3")
        out[name] = marks
    if not out:
        raise MarkerError("no --segment given (e.g. --segment thigh=M1,M2,M3)")
    return out


def parse_pairs(items: Sequence[str] | None, segments: Sequence[str]
                ) -> list[tuple[str, str]]:
    """``I/J`` strings to pairs of segment names (``ground`` allowed).

    Parameters
    ----------
    items : sequence of str, length P, or None
        The ``--relative`` values.
    segments : sequence of str
        The segment names.

    Returns
    -------
    pairs : list of (str, str), length P

    Raises
    ------
    MarkerError
        A malformed pair or one naming no segment (the message quotes it).
    """
    pairs = []
    for item in items or []:
        parts = [p.strip() for p in item.split("/")]
        if len(parts) != 2 or not all(parts):
            raise MarkerError(f"--relative {item!r}: expected SEGMENT_I/SEGMENT_J")
        for p in parts:
            if p != "ground" and p not in segments:
                raise MarkerError(f"--relative {item!r}: no segment {p!r} (segments: "
                                  f"{', '.join(segments)})")
        if parts[0] == parts[1]:
            raise MarkerError(f"--relative {item!r}: the two segments are the same")
        pairs.append((parts[0], parts[1]))
    return pairs


def _fha_rows(fha: Any) -> list[list[str]]:
    rows = []
    for k in range(len(fha)):
        for frame, ax in (("body", fha.axes), ("global", fha.global_axes)):
            rows.append([f"{fha.time[k, 0]:.9g}", f"{fha.time[k, 1]:.9g}", fha.pair[0],
                         fha.pair[1], frame, *(f"{x:.12g}" for x in ax.direction[k]),
                         *(f"{x:.12g}" for x in ax.point[k]), f"{ax.pitch[k]:.12g}",
                         f"{np.degrees(ax.magnitude[k]):.9g}"])
    return rows


def _axis_json(ax: Any) -> dict[str, Any]:
    return {"direction": [float(x) for x in ax.direction],
            "point": [float(x) for x in ax.point], "pitch": float(ax.pitch),
            "angle_deg": float(np.degrees(ax.magnitude))}


def run(
    path: str | os.PathLike, segments: dict[str, list[str]], *,
    relative: Sequence[tuple[str, str]] = (), filter: str | None = DEFAULT_FILTER,
    step_deg: float = 10.0, out: str | os.PathLike, figures: bool = True,
) -> dict[str, Path]:
    """Run the markers job (module docstring) and write its results.

    Parameters
    ----------
    path : path-like
        The marker file (``.c3d``, ``.csv``, ``.npz``).
    segments : dict of str to list of str
        ``{segment: [marker labels]}``, at least three labels each.
    relative : sequence of (str, str)
        Pairs (segment_i, segment_j): the motion of j relative to i.
    filter : str or None, default :data:`~workbench.measure.filters.DEFAULT_FILTER` ("gcv")
        A filter of the registry, see :func:`workbench.measure.filters.parse_filter`.
    step_deg : float, default 10
        Relative rotation per finite-helical-axis window [deg].
    out : path-like
        Output folder (created).
    figures : bool, default True
        Write the figures.

    Returns
    -------
    files : dict of str to Path
        What was written, by kind.

    Raises
    ------
    MarkerError
        The file, a label, a segment, the filter or a pair is refused (one line).
    """
    parse_filter(filter)  # a filter the registry does not know is refused before reading
    data = read_markers(path)
    markers, names = data.segments(segments)
    pairs = parse_pairs([f"{i}/{j}" for i, j in relative], list(segments))
    traj = from_markers(data.time, markers, filter=filter, marker_names=names,
                        name=Path(os.fspath(path)).stem)
    report = validate(traj)
    fhas = [finite_helical_axes(traj, p, step_deg) for p in pairs]
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    files["csv"] = folder / "axes.csv"
    # first order only: measured segments have no joints and no masses, their accelerations
    # are not determined by equations of motion (they would come from the filter)
    axes_csv(traj, files["csv"], second_order=False)
    files["fha"] = folder / "fha.csv"
    with open(files["fha"], "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(["time_start", "time_stop", "body_i", "body_j", "frame", "dx", "dy",
                         "dz", "px", "py", "pz", "pitch", "angle_deg"])
        for fha in fhas:
            writer.writerows(_fha_rows(fha))
    files["npz"] = folder / "trajectory.npz"
    traj.save(files["npz"])
    if figures:
        from workbench import draw

        files["scene"] = folder / "scene.png"
        draw.save_figure(draw.plot_scene(traj, relative=list(pairs) or None), files["scene"])
        files["axodes"] = folder / "axodes.png"
        body = pairs[0][1] if pairs else traj.body_names[0]
        draw.save_figure(draw.plot_axodes(traj, body), files["axodes"])
        files["series"] = folder / "series.png"
        draw.save_figure(draw.plot_time_series(traj, report), files["series"])
    from workbench.mainjob import _json_default
    from workbench.motion.npz import software_versions

    summary: dict[str, Any] = {
        "file": data.source,
        "segments": segments,
        "relative": [f"{i}/{j}" for i, j in pairs],
        "filter": traj.metadata["measured"]["filter"],
        "steps": traj.n_steps,
        "time": [float(traj.time[0]), float(traj.time[-1])],
        "validation": report.to_dict(),
        "finite_helical_axes": {},
        "versions": software_versions(),
    }
    for fha in fhas:
        key = f"{fha.pair[0]}/{fha.pair[1]}"
        entry: dict[str, Any] = {"windows": len(fha), "step_deg": float(step_deg)}
        if len(fha):
            entry["mean_axis_body_frame"] = _axis_json(fha.mean())
            entry["mean_axis_global"] = _axis_json(fha.mean(frame="global"))
        summary["finite_helical_axes"][key] = entry
    files["summary"] = folder / "summary.json"
    summary["files"] = {k: str(v) for k, v in files.items()}
    files["summary"].write_text(json.dumps(summary, indent=2, default=_json_default))
    return files
