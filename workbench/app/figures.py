"""The figures a job writes, by name, and the lists of them each job draws.

A figure is drawn by a function of :mod:`workbench.draw` and written by its entry here:
:data:`FIGURES` names its file and its writer; :data:`RUN_FIGURES` and
:data:`MARKER_FIGURES` are the figures of the main job and of the markers job, in order.
Adding a figure is its drawing function in :mod:`workbench.draw` and its entry here.

================  ==================  ===========================================================
name              file                drawn by
================  ==================  ===========================================================
``scene``         ``scene.png``       :func:`workbench.draw.plot_scene` (the paper's Fig. 1)
``axodes``        ``axodes.png``      :func:`workbench.draw.plot_axodes`
``validation``    ``validation.png``  :func:`workbench.draw.plot_time_series`
``series``        ``series.png``      :func:`workbench.draw.plot_joint_series` (measured motion:
                                      the ``relative`` pairs; else ``plot_time_series``)
``finite_axes``   ``fha.png``         :func:`workbench.draw.plot_finite_axes` (markers job)
``animation``     ``animation.gif``   :func:`workbench.draw.animate`
================  ==================  ===========================================================

The options a figure reads (``JobResults.figure_options``): ``instants`` and ``relative``
(scene), ``body`` (axodes; default :func:`most_spatial_body`), ``frames`` (animation).
A measured motion (``provenance.measured``) is drawn as such: the scene without
second-order parts and in orthographic projection, the axodes of the first ``relative``
pair relative to its first segment, and ``series`` / ``finite_axes`` of the pairs against
``reference_axis`` and ``reference_point`` (:func:`workbench.draw.joint_series`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench.app.results import JobResults
from workbench.errors import PlotError
from workbench.motion.second_order import SecondOrder
from workbench.motion.trajectory import Trajectory

__all__ = ["FIGURES", "MARKER_FIGURES", "RUN_FIGURES", "Figure", "check_figure_body",
           "import_drawing", "most_spatial_body"]


@dataclass(frozen=True)
class Figure:
    """A figure file: its name, its writer, and whether it is slow (a progress note first).

    Attributes
    ----------
    filename : str
        The file written into the job's folder.
    write : callable
        ``write(results, path)``: draws and saves the figure from :class:`JobResults`.
    slow : bool
        Said by name before it is drawn.
    cost : float
        Its rough share of the work [CPU s, the Evolution Door's main job,
        ``studies/benchmarks/mainjob_time.py``]: only the ratios matter, by which
        :func:`workbench.app.outputs.write_outputs` shares the figures between two processes.
    reads_report : bool
        Draws the validation report (``results.report``): a report still
        :class:`~workbench.app.results.Deferred` is computed before such a figure is handed
        to a second process, so that it is computed once.
    """

    filename: str
    write: Callable[[JobResults, Path], None]
    slow: bool = False
    cost: float = 0.3
    reads_report: bool = False


def most_spatial_body(traj: Trajectory) -> str:
    """The body whose axis has the largest pitch range (ties: the first)."""
    best, best_val = traj.body_names[0], -1.0
    for name, ax in traj.body_axes().items():
        p = ax.pitch[ax.is_rotation]
        val = float(np.ptp(p)) if p.size else -1.0
        if val > best_val + 1e-12:
            best, best_val = name, val
    return best


def _curvature(results: JobResults) -> bool | SecondOrder:
    return True if results.geometry is None else results.geometry


def _measured(results: JobResults) -> bool:
    """A measured motion (markers): no masses, joints or modes to draw."""
    return results.traj.provenance.measured is not None


def _joint_series(results: JobResults) -> list[Any]:
    """The measured pairs' relative axes (``relative``; default each segment against the
    ground) against ``reference_axis`` and ``reference_point`` (default the mean helical
    axis and the joint-centre estimate on it), with their finite axes."""
    from workbench import draw
    from workbench.model import GROUND
    from workbench.motion.helical import finite_helical_axes

    opts = results.figure_options
    pairs = [tuple(p) for p in opts.get("relative") or ()] or [
        (GROUND, b) for b in results.traj.body_names]
    known = {f.pair: f for f in results.fhas}
    out = []
    for pair in pairs:
        fha = known.get(pair) or finite_helical_axes(results.traj, pair,
                                                     opts.get("step_deg", 10.0))
        out.append((draw.joint_series(results.traj, pair, fha,
                                      axis=opts.get("reference_axis"),
                                      point=opts.get("reference_point")), fha))
    return out


def _scene(results: JobResults, path: Path) -> None:
    from workbench import draw

    opts = results.figure_options
    kwargs: dict[str, Any] = {"instants": opts.get("instants"), "curvature": _curvature(results)}
    if "relative" in opts:
        kwargs["relative"] = opts["relative"]
    if _measured(results):  # no accelerations to draw; lengths alike in every direction
        kwargs["curvature"] = False
    fig = draw.plot_scene(results.traj, **kwargs)
    if _measured(results):
        for ax in fig.axes:
            if getattr(ax, "name", "") == "3d":
                ax.set_proj_type("ortho")
    draw.save_figure(fig, path)


def _axodes(results: JobResults, path: Path) -> None:
    from workbench import draw

    if _measured(results):  # the first pair's relative axodes, not metres-wide lab surfaces
        series, _ = _joint_series(results)[0]
        draw.save_figure(draw.plot_relative_axodes(results.traj, series), path)
        return
    body = results.figure_options.get("body") or most_spatial_body(results.traj)
    draw.save_figure(draw.plot_axodes(results.traj, body, second_order=results.geometry), path)


def _series(results: JobResults, path: Path) -> None:
    from workbench import draw

    draw.save_figure(draw.plot_time_series(results.traj, results.report), path)


def _marker_series(results: JobResults, path: Path) -> None:
    from workbench import draw

    if not _measured(results):
        _series(results, path)
        return
    series = [s for s, _ in _joint_series(results)]
    draw.save_figure(draw.plot_joint_series(results.traj, series), path)


def _finite_axes(results: JobResults, path: Path) -> None:
    from workbench import draw

    both = _joint_series(results)
    draw.save_figure(draw.plot_finite_axes(results.traj, [s for s, _ in both],
                                           [f for _, f in both]), path)


def _animation(results: JobResults, path: Path) -> None:
    from workbench import draw

    draw.animate(results.traj, path, frames=results.figure_options.get("frames", 48),
                 curvature=_curvature(results))


#: The figures by name.
FIGURES: dict[str, Figure] = {
    "scene": Figure("scene.png", _scene, cost=0.32),
    "axodes": Figure("axodes.png", _axodes, cost=0.34),
    "validation": Figure("validation.png", _series, cost=0.75, reads_report=True),
    "series": Figure("series.png", _marker_series, cost=0.5, reads_report=True),
    "finite_axes": Figure("fha.png", _finite_axes, cost=0.3),
    "animation": Figure("animation.gif", _animation, slow=True, cost=1.06),
}

#: The main job's figures (``workbench run``, ``workbench plot``), in order.
RUN_FIGURES = ("scene", "axodes", "validation", "animation")

#: The markers job's figures (``workbench markers``), in order.
MARKER_FIGURES = ("scene", "axodes", "series", "finite_axes")


def import_drawing() -> None:
    """Import what drawing a figure or the page needs (matplotlib with its Agg backend,
    :mod:`workbench.draw`, Pillow's file formats, plotly): once, before the figures are
    shared with a forked process (:func:`workbench.app.outputs.write_outputs`), so that
    neither process imports them again; the main job does it while Exudyn solves."""
    import plotly.graph_objects  # noqa: F401
    import plotly.offline  # noqa: F401
    from matplotlib.backends import backend_agg  # noqa: F401
    from PIL import Image

    from workbench import draw  # noqa: F401

    Image.preinit()


def check_figure_body(traj: Trajectory, body: str | None) -> None:
    """Refuse an axode body that is not one of the run's (:class:`PlotError` naming it)."""
    if body is not None and body not in traj.body_names:
        raise PlotError(f"--body {body!r}: no such body; bodies: {', '.join(traj.body_names)}")
