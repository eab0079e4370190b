"""The 3D scene of the paper's Fig. 1 (bodies, screw axes, pitch triangles) and its animation.

Internal module: use :func:`workbench.draw.plot_scene` and :func:`workbench.draw.animate`.

Drawing rules (the legend and caption of every figure repeat them)
------------------------------------------------------------------
* Bodies are drawn from their shapes at the chosen step: one configuration per panel (small
  multiples with the same view, limits and scale), or overlaid in a given axes (earlier
  configurations fainter).
* A body's ISA is a blue line, a relative ISA (body j w.r.t. body i) a red one. Each line is
  the segment of length ``axis_length`` (default: 0.6 times the largest extent of the bodies
  over the run) centred on the foot F of the perpendicular from the body's centre of mass c
  (for a relative axis: the midpoint of the two centres). Axes whose foot lies more than
  ``axis_length / 2`` outside the bodies' bounding box are not drawn (they are counted in
  the caption).
* The triangle (c, F − w/2·n, F + w/2·n) links each axis to its body; its base
  ``w = k·|h|`` along the axis shows the pitch h [m/rad], with the scale k [m per m/rad]
  stated in the legend. Filled: h > 0 (right-handed screw); hatched: h < 0; h ≈ 0 (base
  below 0.5 % of ``axis_length``): a thin line c–F and a dot at F. The scale k is the run's
  (:func:`workbench.motion.scene.run_scale`): the same in the scene, the animation and the
  Exudyn view of one run.
* A pure translation is an arrow at the body's centre of mass. A body at rest (its rate
  below ``workbench.motion.scene.MIN_RATE`` = 1e-3 of its largest over the run: its axis is
  round-off, see ``significant_motion``) has no axis; the panel or frame says "at rest".
* Planar scenes (second order, purple, ``curvature=True``): at a step where every drawn
  body that turns moves in parallel planes (:meth:`SecondOrder.planar_instants`), each such
  body whose pole moves gets its inflection circle (through the pole P, diameter d), P
  (dot) and the inflection pole W = P + d (triangle), and the centre of curvature of the
  path of each of its characteristic points (``Body.points``; Euler–Savary,
  :meth:`SecondOrder.curvature_centres`): a cross, joined to its point by a thin line.
  Not drawn, and counted in the caption: centres at infinity (straight paths: points on
  the inflection circle) and centres farther from the centre of the bodies' box than 1.5
  times its half diagonal (:func:`curvature_reach`; the circle is drawn up to there). A
  body turning about a fixed pivot (pole at rest, ``d`` below :data:`FIXED_POLE_RTOL` of
  the scene size) has every centre on its pivot: named in the caption, not drawn.
  A body whose screw axis is a translation at the step (first order) does not count. Spatial
  scenes (the Evolution Door) get nothing; a run whose accelerations cannot be solved gets
  a caption note.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from workbench.draw.common import (
    BODY_AXIS_COLOR,
    RELATIVE_AXIS_COLOR,
    SECOND_ORDER_COLOR,
    PlotError,
    body_color,
    caption,
    check_steps,
    close_figure,
    default_view,
    drawing_style,
    faces_3d,
    joint_positions,
    moving_steps,
    nice_floor,
    second_order,
    set_equal_3d,
    significant_motion,
)
from workbench.motion.scene import (
    SMALL_BASE,
    AxisPrimitive,
    Scene,
    prepare_scene,
    rest_bodies,
    scene_limits,
    slot_primitives,
)
from workbench.motion.second_order import SecondOrder

__all__ = ["plot_scene", "animate", "SceneAnimation", "choose_steps", "MAX_PANELS",
           "MAX_FRAMES", "PlanarCurvature", "CurvatureStep", "curvature_reach",
           "PLANE_TOL", "FIXED_POLE_RTOL", "MAX_CURVATURE_BODIES"]

#: Most panels of one scene figure (small multiples).
MAX_PANELS = 12
#: Most frames of one animation.
MAX_FRAMES = 2000

#: At most this many bodies of a planar scene get their inflection circle and centres of
#: curvature (the first in the scene's order; the others are counted in the caption).
MAX_CURVATURE_BODIES = 6
#: Bodies move in parallel planes at a step when their plane normals differ by less than
#: this (``|n_b × n_ref|``).
PLANE_TOL = 1e-6
#: A planar body's pole counts as at rest (it turns about a fixed pivot, the inflection
#: circle degenerates to the pole) when its inflection diameter is below this fraction of
#: the scene size (rationale: docs/second-order.md, section "Thresholds of the figures").
FIXED_POLE_RTOL = 1e-4

# drawing order (computed_zorder off: an axis is never hidden behind a translucent body)
_Z_BODY, _Z_PATH, _Z_TRIANGLE, _Z_CURVATURE, _Z_AXIS, _Z_LABEL = 1.0, 1.5, 3.0, 3.5, 4.0, 5.0
_Z_POLES = 5.2  # poles and centres of curvature: above the axes' dots and the joint marks


# --------------------------------------------------------------------------- steps
def choose_steps(traj: Any, steps: Any = None, instants: Any = None) -> np.ndarray:
    """The steps a scene draws, shape (K,), sorted and unique.

    Parameters
    ----------
    steps : int or sequence of int, optional
        Step indices (negative count from the end).
    instants : int, float or sequence of float, optional
        An int n: n instants spread evenly over the steps where something moves (first and
        last included); a float or a sequence of floats: times [s], each drawn at the
        nearest stored step.

    Neither: one configuration, a quarter of the way through the steps where something
    moves (mid-stroke is often a symmetric, degenerate configuration).
    """
    if steps is not None and instants is not None:
        raise PlotError("instants: give either steps or instants, not both")
    if steps is not None:
        return check_steps(traj, steps)
    cand = _all_moving_steps(traj)
    if instants is None:
        return cand[[int(round(0.25 * (cand.size - 1)))]]
    if isinstance(instants, (bool, np.bool_)):
        raise PlotError(f"instants: expected a count or times [s], got {instants!r}")
    if isinstance(instants, (int, np.integer)):
        if not 1 <= instants <= MAX_PANELS:
            raise PlotError(f"instants: expected a count in [1, {MAX_PANELS}], got {instants!r}")
        pick = np.unique(np.round(np.linspace(0, cand.size - 1, min(int(instants), cand.size))))
        return cand[pick.astype(int)]
    try:
        times = np.atleast_1d(np.asarray(instants, dtype=float))
    except (TypeError, ValueError):
        raise PlotError(f"instants: expected a count or times [s], got {instants!r}") from None
    t = traj.time
    if times.ndim != 1 or times.size == 0 or not np.all(np.isfinite(times)):
        raise PlotError(f"instants: expected a non-empty list of times [s], got {instants!r}")
    tol = 1e-9 * max(abs(float(t[-1])), abs(float(t[0])), 1.0)
    if np.any(times < t[0] - tol) or np.any(times > t[-1] + tol):
        raise PlotError(f"instants: times must lie in the run [{t[0]:g}, {t[-1]:g}] s, "
                        f"got {instants!r}")
    return np.unique(np.abs(t[None, :] - times[:, None]).argmin(axis=1))


def _all_moving_steps(traj: Any) -> np.ndarray:
    """Steps where every body moves noticeably; else where one does; else all steps."""
    idx = np.flatnonzero(significant_motion(traj).all(axis=1))
    return idx if idx.size else moving_steps(traj)


# --------------------------------------------------------------------------- artists
def _arrow_segments(start: np.ndarray, vec: np.ndarray) -> list[np.ndarray]:
    """Shaft and two barbs of a 3D arrow."""
    n = vec / max(float(np.linalg.norm(vec)), 1e-300)
    helper = np.eye(3)[int(np.argmin(np.abs(n)))]
    e = np.cross(n, helper)
    e /= np.linalg.norm(e)
    tip = start + vec
    back = tip - 0.3 * vec
    width = 0.12 * float(np.linalg.norm(vec))
    return [np.array([start, tip]), np.array([tip, back + width * e]),
            np.array([tip, back - width * e])]


class _Stamp(Artist):
    """A text at a 3D point, rendered once into a bitmap and stamped there frame by frame.

    For the animation: laying out and rasterising the same label again in every frame is
    the costliest part of drawing a frame. Draws like ``ax.text(x, y, z, text)`` (left,
    baseline at the point), into the renderer directly (Agg).
    """

    def __init__(self, ax: Any, text: str, *, dpi: float, **props: Any) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        super().__init__()
        self.axes = ax
        self.set_figure(ax.get_figure())
        self.text = text
        self.xyz = np.zeros(3)
        fig = Figure(figsize=(4.0, 1.0), dpi=dpi)
        fig.patch.set_alpha(0.0)
        canvas = FigureCanvasAgg(fig)
        label = fig.text(0.0, 0.5, text, ha="left", va="baseline", **props)
        with drawing_style():  # as the figure it is drawn into
            canvas.draw()
        box = label.get_window_extent(canvas.get_renderer())
        buf = np.asarray(canvas.buffer_rgba())
        height = buf.shape[0]
        x0, x1 = max(int(math.floor(box.x0)), 0), int(math.ceil(box.x1))
        y0, y1 = max(int(math.floor(box.y0)), 0), int(math.ceil(box.y1))
        self.image = np.ascontiguousarray(buf[height - y1:height - y0, x0:x1])
        self.offset = (x0 - 0.0, y0 - 0.5 * height)  # bitmap corner from the anchor [px]

    def set_position_3d(self, xyz: Any) -> None:
        self.xyz = np.asarray(xyz, dtype=float)

    def draw(self, renderer: Any) -> None:
        if not self.get_visible() or self.image.size == 0:
            return
        x, y, _ = proj3d.proj_transform(*self.xyz, self.axes.M)
        px, py = self.axes.transData.transform((x, y))
        gc = renderer.new_gc()
        renderer.draw_image(gc, round(px + self.offset[0]), round(py + self.offset[1]),
                            self.image[::-1])
        gc.restore()


class _Layer:
    """The axes of one kind ("body" or "relative") at one step, as a few collections.

    Segments, zero-pitch lines and dots, filled (h > 0) and hatched (h < 0) triangles and
    translation arrows: one artist each however many axes, so that a frame costs the same
    for 4 or 400 axes. Each artist has the gid ``KIND-axis``, ``KIND-triangle`` (h > 0),
    ``KIND-triangle-negative``, ``KIND-zero-pitch``, ``KIND-zero-pitch-dot`` or
    ``KIND-translation``; it is invisible when empty.
    """

    def __init__(self, ax: Any, kind: str, fade: float, animated: bool) -> None:
        color = BODY_AXIS_COLOR if kind == "body" else RELATIVE_AXIS_COLOR
        a = 0.25 + 0.75 * fade**2
        common = dict(animated=animated)
        self.segments = Line3DCollection([], colors=[to_rgba(color, a)],
                                         linewidths=0.8 + 1.6 * fade**2, zorder=_Z_AXIS,
                                         **common)
        self.positive = Poly3DCollection([], facecolors=to_rgba(color, 0.3 * a),
                                         edgecolors=to_rgba(color, a), linewidths=1.0,
                                         zorder=_Z_TRIANGLE, **common)
        self.negative = Poly3DCollection([], facecolors="none", edgecolors=to_rgba(color, a),
                                         linewidths=1.0, hatch="////", zorder=_Z_TRIANGLE,
                                         **common)
        self.zero = Line3DCollection([], colors=[to_rgba(color, 0.8 * a)], linewidths=0.8,
                                     zorder=_Z_AXIS, **common)
        (self.dots,) = ax.plot([], [], [], ls="none", marker="o", markersize=3.5, color=color,
                               alpha=a, zorder=_Z_AXIS, **common)
        self.arrows = Line3DCollection([], colors=[to_rgba(color, a)], linewidths=2.5,
                                       zorder=_Z_AXIS, **common)
        for art, gid in ((self.segments, "axis"), (self.positive, "triangle"),
                         (self.negative, "triangle-negative"), (self.zero, "zero-pitch"),
                         (self.dots, "zero-pitch-dot"), (self.arrows, "translation")):
            art.set_gid(f"{kind}-{gid}")
            if art is not self.dots:
                ax.add_collection3d(art, autolim=False)

    def artists(self) -> list[Any]:
        return [self.positive, self.negative, self.segments, self.zero, self.dots, self.arrows]

    def update(self, prims: list[AxisPrimitive]) -> None:
        segs, pos, neg, zero, arrows = [], [], [], [], []
        for p in prims:
            if p.arrow is not None:
                arrows += _arrow_segments(*p.arrow)
                continue
            if p.segment is not None:
                segs.append(np.array(p.segment))
            if p.pitch_sign == 0:
                zero.append(p.triangle[:2])
            else:
                (pos if p.pitch_sign > 0 else neg).append(p.triangle)
        for coll, data in ((self.segments, segs), (self.zero, zero), (self.arrows, arrows)):
            coll.set_segments(data)
            coll.set_visible(bool(data))
        for coll, data in ((self.positive, pos), (self.negative, neg)):
            coll.set_verts(data)
            coll.set_visible(bool(data))
        feet = np.reshape([z[1] for z in zero], (-1, 3))
        self.dots.set_data_3d(*feet.T)
        self.dots.set_visible(bool(zero))


# --------------------------------------------------------------------------- planar scenes
def curvature_reach(scene: Scene) -> tuple[np.ndarray, float]:
    """Centre q (3,) and radius F [m] of the ball in which second-order items are drawn.

    q is the centre of the bodies' box (at the steps drawn), F 1.5 times half its diagonal
    (the box with a margin of a quarter of its size).
    """
    lo, hi = np.asarray(scene.lo, dtype=float), np.asarray(scene.hi, dtype=float)
    return 0.5 * (lo + hi), max(0.75 * float(np.linalg.norm(hi - lo)), 1e-9)


def _circle_arc(centre: np.ndarray, radius: float, e1: np.ndarray, e2: np.ndarray,
                q: np.ndarray, reach: float, n: int = 241) -> np.ndarray | None:
    """The part of the circle ``centre + radius (cos θ e1 + sin θ e2)`` within the ball
    ``|x − q| <= reach``, as (n, 3) points (one arc: a circle meets a ball in one arc), or
    None."""
    v = centre - q
    a = float(v @ v) + radius * radius
    b1, b2 = float(v @ e1), float(v @ e2)
    b = math.hypot(b1, b2)
    lim = reach * reach
    if b * radius <= 1e-300:
        if a > lim:
            return None
        lo_t, hi_t = 0.0, 2.0 * math.pi
    else:  # |x − q|² = a + 2 r b cos(θ − θ0) <= F²
        s = (lim - a) / (2.0 * radius * b)
        if s <= -1.0:
            return None
        th0 = math.atan2(b2, b1)
        half = 0.0 if s >= 1.0 else math.acos(s)
        lo_t, hi_t = th0 + half, th0 + 2.0 * math.pi - half
    th = np.linspace(lo_t, hi_t, n)
    return centre + radius * (np.cos(th)[:, None] * e1 + np.sin(th)[:, None] * e2)


@dataclass
class CurvatureStep:
    """What a planar scene draws of one body at one step (global coordinates [m]).

    Attributes
    ----------
    circle : ndarray, shape (N, 3), or None
        The drawn arc of the inflection circle (None: entirely beyond the reach).
    pole, inflection_pole : ndarray, shape (3,), or None
        P and W (None: beyond the reach).
    rays : ndarray, shape (R, 2, 3)
        ``[Y, C]``: a characteristic point and the centre of curvature of its path.
    points : ndarray of int, shape (R,)
        Index into ``Body.points`` of each ray.
    """

    circle: np.ndarray | None
    pole: np.ndarray | None
    inflection_pole: np.ndarray | None
    rays: np.ndarray
    points: np.ndarray

    def vertices(self) -> np.ndarray:
        """Every drawn point, shape (V, 3) (for the axes limits)."""
        parts = [self.rays.reshape(-1, 3)]
        parts += [np.reshape(x, (-1, 3)) for x in (self.circle, self.pole,
                                                    self.inflection_pole) if x is not None]
        return np.concatenate(parts)


@dataclass
class PlanarCurvature:
    """Second-order geometry of a planar scene at the steps drawn.

    Attributes
    ----------
    steps : dict of int to dict of str to CurvatureStep
        Per drawn step k, per body drawn there (empty at a spatial step).
    straight, far : int
        Centres of curvature not drawn, over all steps: at infinity (straight paths), and
        beyond the reach.
    pivots : list of str
        Planar bodies turning about a fixed pivot at a drawn planar step (not drawn).
    diameters : dict of str to list of float
        Inflection diameters [m] of the drawn bodies (over the drawn steps).
    failed : str or None
        Why nothing was computed (the accelerations could not be solved).
    point_counts : dict of str to int
        Number of characteristic points of each body drawn at some step.
    omitted : list of str
        Planar bodies with a moving pole left out (beyond :data:`MAX_CURVATURE_BODIES`).
    """

    steps: dict[int, dict[str, CurvatureStep]] = field(default_factory=dict)
    straight: int = 0
    far: int = 0
    pivots: list[str] = field(default_factory=list)
    diameters: dict[str, list[float]] = field(default_factory=dict)
    failed: str | None = None

    point_counts: dict[str, int] = field(default_factory=dict)
    omitted: list[str] = field(default_factory=list)

    @property
    def bodies(self) -> list[str]:
        """Bodies drawn at some step, in scene order."""
        return list(dict.fromkeys(n for per in self.steps.values() for n in per))

    def vertices(self) -> np.ndarray:
        """Every drawn point, shape (V, 3)."""
        parts = [c.vertices() for per in self.steps.values() for c in per.values()]
        return np.concatenate(parts) if parts else np.zeros((0, 3))

    @classmethod
    def of(cls, scene: Scene, steps: Any, enabled: Any = True) -> PlanarCurvature:
        """The geometry at ``steps`` (K,) of ``scene``; empty when not ``enabled``.

        ``enabled``: True (the run's :class:`~workbench.motion.second_order.SecondOrder`),
        False, or a ``SecondOrder`` of the scene's trajectory to use.
        """
        out = cls()
        if enabled is False or enabled is np.False_:
            return out
        traj = scene.traj
        names = [traj.body_names[b] for b in scene.bodies]
        shown = [int(k) for k in np.atleast_1d(steps)]

        geo = enabled if isinstance(enabled, SecondOrder) else None

        def compute() -> dict[str, Any]:
            nonlocal geo
            geo = SecondOrder(traj) if geo is None else geo
            return {n: geo.planar_instants(n) for n in names}

        inst, out.failed = second_order(compute)
        if inst is None:
            return out
        q, reach = curvature_reach(scene)
        size = max(float(np.max(np.asarray(scene.hi) - np.asarray(scene.lo))), 1e-9)
        centres: dict[str, np.ndarray] = {}
        for k in shown:
            out.steps[k] = {}
            turning = [n for n in names  # a first-order translation is no turn
                       if inst[n].defined[k] and scene.body_axes[n].is_rotation[k]]
            if not turning or not all(inst[n].planar[k] for n in turning):
                continue
            ref = inst[turning[0]].normal[k]
            if any(np.linalg.norm(np.cross(inst[n].normal[k], ref)) > PLANE_TOL
                   for n in turning):
                continue  # planar bodies, but not in parallel planes
            for n in turning:
                it = inst[n]
                diam = float(it.inflection_diameter[k])
                if not diam > FIXED_POLE_RTOL * size:
                    if n not in out.pivots:
                        out.pivots.append(n)
                    continue
                if n not in centres and len(centres) >= MAX_CURVATURE_BODIES:
                    if n not in out.omitted:
                        out.omitted.append(n)
                    continue
                if n not in centres:
                    pts = traj.mechanism.bodies[traj.mechanism.body_index(n)].points
                    centres[n] = geo.curvature_centres(n, pts)[0]
                    out.point_counts[n] = len(pts)
                b = traj.mechanism.body_index(n)
                out.steps[k][n] = _body_curvature(scene, it, k, b, centres[n][k], q, reach, out)
                out.diameters.setdefault(n, []).append(diam)
        out.pivots = [n for n in names if n in out.pivots and n not in out.bodies]
        return out


def _body_curvature(scene: Scene, it: Any, k: int, b: int, centres: np.ndarray,
                    q: np.ndarray, reach: float, out: PlanarCurvature) -> CurvatureStep:
    """One body's :class:`CurvatureStep` at step k; counts the centres left out in ``out``."""
    traj = scene.traj
    pole, w, n = it.pole[k], it.inflection_pole[k], it.normal[k]
    d = w - pole
    radius = 0.5 * float(np.linalg.norm(d))
    e1 = d / (2.0 * radius)
    e2 = np.cross(n, e1)
    circle = _circle_arc(it.inflection_centre[k], radius, e1, e2, q, reach)
    inside = [None if np.linalg.norm(x - q) > reach else x for x in (pole, w)]
    ys = traj.body_points(b, step=k, points=traj.mechanism.bodies[b].points)
    rays, idx = [], []
    for i, (y, c) in enumerate(zip(ys, centres, strict=True)):
        if not np.all(np.isfinite(c)):
            out.straight += 1
        elif np.linalg.norm(c - q) > reach:
            out.far += 1
        elif np.linalg.norm(c - y) > 0.0:  # a point at the pole: centre on it, no ray
            rays.append(np.array([y, c]))
            idx.append(i)
    return CurvatureStep(circle, inside[0], inside[1], np.reshape(rays, (-1, 2, 3)),
                         np.array(idx, dtype=int))


class _CurvatureLayer:
    """The artists of a planar scene for each body drawn at some step, all ``Line3D``:
    gids ``inflection-circle:NAME`` (the arc), ``pole:NAME``, ``inflection-pole:NAME``,
    ``curvature-centre:NAME`` (the centres, one marker each) and ``curvature-ray:NAME:I``
    (point I of ``Body.points`` to its centre); invisible where nothing is drawn."""

    def __init__(self, ax: Any, curv: PlanarCurvature, fade: float, animated: bool) -> None:
        self.curv = curv
        a = 0.3 + 0.7 * fade**2
        color = to_rgba(SECOND_ORDER_COLOR, a)
        lines = dict(animated=animated, zorder=_Z_CURVATURE)
        marks = dict(animated=animated, zorder=_Z_POLES, ls="none")
        self.parts: dict[str, tuple[Any, Any, Any, Any, list[Any]]] = {}
        for name, count in curv.point_counts.items():
            (circle,) = ax.plot([], [], [], color=color, lw=1.3, **lines)
            (pole,) = ax.plot([], [], [], marker="o", ms=5.5, mfc=color, mec="white",
                              mew=0.6, **marks)
            (wpole,) = ax.plot([], [], [], marker="^", ms=6.5, mfc=color, mec="white",
                               mew=0.6, **marks)
            (cross,) = ax.plot([], [], [], marker="x", ms=6.0, mew=1.4, color=color, **marks)
            rays = [ax.plot([], [], [], color=to_rgba(SECOND_ORDER_COLOR, 0.8 * a), lw=0.7,
                            **lines)[0] for _ in range(count)]
            for art, gid in ((circle, "inflection-circle"), (pole, "pole"),
                             (wpole, "inflection-pole"), (cross, "curvature-centre"),
                             *((r, f"curvature-ray:{name}:{i}") for i, r in enumerate(rays))):
                art.set_gid(gid if gid.startswith("curvature-ray") else f"{gid}:{name}")
                art.set_visible(False)
            self.parts[name] = (circle, pole, wpole, cross, rays)

    def artists(self) -> list[Any]:
        return [a for (*single, rays) in self.parts.values() for a in (*single, *rays)]

    def update(self, k: int) -> None:
        per = self.curv.steps.get(k, {})
        for name, (circle, pole, wpole, cross, rays) in self.parts.items():
            c = per.get(name)
            for art, x in ((circle, None if c is None else c.circle),
                           (pole, None if c is None else c.pole),
                           (wpole, None if c is None else c.inflection_pole),
                           (cross, None if c is None or not len(c.rays) else c.rays[:, 1])):
                art.set_data_3d(*np.reshape(x if x is not None else [], (-1, 3)).T)
                art.set_visible(x is not None)
            drawn = {} if c is None else dict(zip(c.points.tolist(), c.rays, strict=True))
            for i, ray in enumerate(rays):
                seg = drawn.get(i)
                ray.set_data_3d(*np.reshape(seg if seg is not None else [], (-1, 3)).T)
                ray.set_visible(seg is not None)


def _curvature_handles(curv: PlanarCurvature) -> list[Any]:
    """Legend entries of a planar scene's second-order items: only of what is drawn."""
    drawn = [c for per in curv.steps.values() for c in per.values()]
    color = SECOND_ORDER_COLOR
    handles = []
    if any(c.circle is not None for c in drawn):
        handles.append(Line2D([], [], color=color, lw=1.3,
                              label="inflection circle\n(planar motion)"))
    if any(c.pole is not None for c in drawn):
        handles.append(Line2D([], [], ls="none", marker="o", ms=5.5, mfc=color, mec="white",
                              label="pole P"))
    if any(c.inflection_pole is not None for c in drawn):
        handles.append(Line2D([], [], ls="none", marker="^", ms=6.5, mfc=color, mec="white",
                              label="inflection pole W"))
    if any(len(c.rays) for c in drawn):
        handles.append(Line2D([], [], color=color, lw=0.7, marker="x", ms=6.0, mew=1.4,
                              label="centre of curvature of\na point's path"))
    return handles


def _curvature_caption(curv: PlanarCurvature, scene: Scene) -> str:
    """What a planar scene draws of second order and what it leaves out ("" for none)."""
    if curv.failed is not None:
        return f" Centres of curvature not drawn: {curv.failed}."
    if not curv.bodies and not curv.pivots:
        return ""
    text = ""
    if curv.bodies:
        text = _drawn_caption(curv, scene)
    if curv.pivots:
        one = len(curv.pivots) == 1
        verb = "turns about a fixed pivot" if one else "turn about fixed pivots"
        text += (f" Planar motion: {', '.join(curv.pivots)} {verb} (pole at rest: every "
                 f"centre of curvature on the pivot axis; not drawn).")
    return text


def _drawn_caption(curv: PlanarCurvature, scene: Scene) -> str:
    """The caption's part on the drawn inflection circles and centres of curvature."""
    per = ", ".join(f"{n} (d = " + "–".join(dict.fromkeys(f"{d:.3g}" for d in (
        min(curv.diameters[n]), max(curv.diameters[n])))) + " m)" for n in curv.bodies)
    text = (f" Purple, planar motion: inflection circle, pole P and inflection pole W of "
            f"{per}; crosses: centres of curvature of the paths of their characteristic "
            f"points (Euler–Savary), joined to the points.")
    drawn = [c for per in curv.steps.values() for c in per.values()]
    if any(c.pole is None or c.inflection_pole is None for c in drawn):
        text += " Poles beyond the drawn region are not marked."
    left = []
    if curv.straight:
        left.append(f"{curv.straight} at infinity (straight paths)")
    if curv.far:
        _, reach = curvature_reach(scene)
        left.append(f"{curv.far} farther than {reach:.3g} m from the scene's centre")
    if left:
        text += f" Centres not drawn: {'; '.join(left)}."
    if curv.omitted:
        text += (f" {len(curv.omitted)} more planar bodies not drawn (at most "
                 f"{MAX_CURVATURE_BODIES}; choose them with bodies=).")
    return text


class _Panel:
    """What moves in one 3D axes: bodies, axes, labels and the rest note at one step.

    Built once; :meth:`update` moves everything to another step (the animation reuses the
    artists frame after frame instead of drawing them anew). All bodies are one collection
    (gid ``"bodies:K"``, K the step; its faces depth-sorted together).
    """

    def __init__(self, ax: Any, scene: Scene, *, fade: float = 1.0, labels: bool = True,
                 animated: bool = False, fontsize: float = 9.0,
                 note_at: tuple[float, float, str] = (0.02, 0.97, "left"),
                 curvature: PlanarCurvature | None = None) -> None:
        self.ax, self.scene = ax, scene
        traj = scene.traj
        faces, edges, owner, rods = [], [], [], []
        for i, b in enumerate(scene.bodies):
            body = traj.mechanism.bodies[b]
            kind = body.shape.kind if body.shape is not None else "polygon"
            face_alpha = (0.06 + 0.5 * fade**2) if kind == "polygon" else (0.1 + 0.7 * fade**2)
            edge = ((0, 0, 0, 0) if kind in ("cylinder", "sphere")
                    else to_rgba("0.2", 0.15 + 0.75 * fade**2))
            faces += [to_rgba(body_color(b), face_alpha)] * len(scene.faces[i])
            edges += [edge] * len(scene.faces[i])
            owner += [i] * len(scene.faces[i])
            if kind == "cylinder":
                rods.append(b)
        self.owner = np.array(owner, dtype=int)
        self.bodies = Poly3DCollection(faces_3d([f for fs in scene.faces for f in fs]),
                                       facecolors=faces, edgecolors=edges, linewidths=0.8,
                                       zorder=_Z_BODY, animated=animated)
        ax.add_collection3d(self.bodies, autolim=False)
        self.rod_bodies = rods
        self.rods = Line3DCollection([], colors=[to_rgba(body_color(b), 0.4 + 0.6 * fade)
                                                 for b in rods] or ["0.5"],
                                     linewidths=3.0, capstyle="round", zorder=_Z_BODY,
                                     animated=animated)
        self.rods.set_visible(bool(rods))
        ax.add_collection3d(self.rods, autolim=False)
        self.layers = [_Layer(ax, "body", fade, animated), _Layer(ax, "relative", fade, animated)]
        self.curvature = (_CurvatureLayer(ax, curvature, fade, animated)
                          if curvature is not None and curvature.bodies else None)
        self.labels: list[Any] = []
        self.marks: list[Any] = []
        if labels:
            for b in scene.bodies:
                props = dict(fontsize=fontsize, fontweight="bold", color="0.1")
                text = f"  {traj.body_names[b]}"
                if animated:  # drawn by the animation itself: a stamp, rendered once
                    txt = _Stamp(ax, text, dpi=ax.get_figure().dpi, **props)
                    txt.set_zorder(_Z_LABEL)
                else:
                    txt = ax.text(0.0, 0.0, 0.0, text, zorder=_Z_LABEL, **props)
                txt.set_gid(f"label:{traj.body_names[b]}")
                self.labels.append(txt)
            style = dict(ls="none", zorder=_Z_LABEL, animated=animated)
            (self.centres,) = ax.plot([], [], [], marker="o", ms=3.5, color="0.1", **style)
            (self.joints,) = ax.plot([], [], [], marker="o", ms=4.5, mfc="white", mec="0.1",
                                     **style)
            (self.ground,) = ax.plot([], [], [], marker="s", ms=5.5, color="0.1", **style)
            self.marks = [self.centres, self.joints, self.ground]
        self.rest = ax.text2D(note_at[0], note_at[1], "", transform=ax.transAxes,
                              fontsize=fontsize + 1, fontweight="bold", color="0.35",
                              va="top", ha=note_at[2], zorder=_Z_LABEL, animated=animated)
        self.rest.set_gid("rest-label")
        self.step = -1

    def artists(self) -> list[Any]:
        """The moving artists, in drawing order."""
        arts = [self.bodies, self.rods]
        arts += [a for layer in self.layers for a in layer.artists()]
        if self.curvature is not None:
            arts += self.curvature.artists()
        arts += self.marks + self.labels + [self.rest]
        return sorted(arts, key=lambda a: a.get_zorder())  # stable: as the axes draws them

    def update(self, k: int, prims: dict | None = None) -> None:
        """Move to step k (``prims``: its :func:`slot_primitives`, if already known)."""
        scene, traj = self.scene, self.scene.traj
        self.step = k
        moved = []
        for i, b in enumerate(scene.bodies):
            pts = traj.body_points(b, step=k, points=np.concatenate(scene.faces[i]))
            cuts = np.cumsum([len(f) for f in scene.faces[i]])[:-1]
            moved += np.split(pts, cuts)
        self.bodies.set_verts(faces_3d(moved))
        self.bodies.set_gid(f"bodies:{k}")
        if self.rod_bodies:
            shapes = [traj.mechanism.bodies[b].shape for b in self.rod_bodies]
            self.rods.set_segments([traj.body_points(b, step=k, points=np.array([s.start, s.end]))
                                    for b, s in zip(self.rod_bodies, shapes, strict=True)])
        slots = slot_primitives(scene, k) if prims is None else prims
        for layer in self.layers:
            kind = "body" if layer is self.layers[0] else "relative"
            layer.update([p for key, p in slots.items() if key[0] == kind and p is not None])
        if self.curvature is not None:
            self.curvature.update(k)
        if self.labels:
            centres = traj.positions[k, scene.bodies]
            for txt, c in zip(self.labels, centres, strict=True):
                txt.set_position_3d(c)
            self.centres.set_data_3d(*centres.T)
            pts, grounded = joint_positions(traj, k)
            pts = np.reshape(pts, (-1, 3))
            self.joints.set_data_3d(*pts[~grounded].T)
            self.ground.set_data_3d(*pts[grounded].T)
        self.rest.set_text(_rest_note(scene, k))


def _rest_note(scene: Scene, k: int) -> str:
    """"at rest" when no drawn body moves at step k, else the bodies at rest, else ""."""
    still = rest_bodies(scene, k)
    if not still:
        return ""
    if len(still) == len(scene.bodies):
        return "at rest: no screw axes"
    return "at rest (no axis): " + ", ".join(still)


def _draw_paths(ax: Any, scene: Scene, animated: bool = False) -> None:
    traj = scene.traj
    clip = traj.provenance.measured is not None  # a walk: clipped to the segments' box
    for b in scene.bodies:
        (line,) = ax.plot(*traj.positions[:, b].T, color=body_color(b), lw=1.0, ls=":",
                          alpha=0.9, zorder=_Z_PATH, animated=animated, axlim_clip=clip)
        line.set_gid(f"path:{traj.body_names[b]}")


def _legend_handles(scene: Scene, prims: list[AxisPrimitive], rest: bool,
                    curv: PlanarCurvature | None = None) -> list[Any]:
    """Legend entries for what is drawn: axis kinds, pitch encodings and scale, rest, the
    second-order items of a planar scene."""
    signs = {p.pitch_sign for p in prims if p.triangle is not None}
    handles = [Line2D([], [], color=BODY_AXIS_COLOR, lw=2.2, label="body ISA")]
    if scene.rel_axes:
        handles.append(Line2D([], [], color=RELATIVE_AXIS_COLOR, lw=2.2,
                              label="relative ISA (the --relative pairs)"
                              if scene.traj.provenance.measured is not None
                              else "relative ISA (joined bodies)"))
    tri = dict(color=BODY_AXIS_COLOR, ls="none", markersize=11, marker="<")
    if 1 in signs:
        handles.append(Line2D([], [], markerfacecolor=to_rgba(BODY_AXIS_COLOR, 0.35), **tri,
                              label="h > 0: filled (right-handed)"))
    if -1 in signs:
        handles.append(Patch(facecolor="none", edgecolor=BODY_AXIS_COLOR, hatch="////",
                             label="h < 0: hatched (left-handed)"))
    if 0 in signs:
        small = "h = 0" if scene.scale is None else \
            f"|h| < {SMALL_BASE * scene.length / scene.scale:.2g} m/rad"
        handles.append(Line2D([], [], color=BODY_AXIS_COLOR, marker="o", markersize=4, lw=0.8,
                              label=f"{small}:\nline to the foot"))
    handles.append(Line2D([], [], ls="none", label=_scale_text(scene)))
    if any(p.arrow is not None for p in prims):
        handles.append(Line2D([], [], color=BODY_AXIS_COLOR, marker=">", lw=2.5,
                              label="pure translation"))
    if rest:
        handles.append(Line2D([], [], ls="none", label="at rest: no axis drawn"))
    if curv is not None:
        handles += _curvature_handles(curv)
    return handles


def _scale_text(scene: Scene) -> str:
    """The pitch scale, as written in every legend."""
    if scene.scale is None:
        return "pitch scale: none\n(every axis has h = 0)"
    ref = nice_floor(0.3 * scene.length / scene.scale)
    return (f"pitch scale: base = {scene.scale:g}·|h|\n"
            f"(|h| = {ref:g} m/rad → {scene.scale * ref:.3g} m;\nsame in every figure of the run)")


def _caption(scene: Scene, times: np.ndarray, overlay: bool) -> str:
    ts = ", ".join(f"{t:.3g}" for t in times)
    where = "Configuration" if len(times) == 1 else "Configurations"
    # a measured segment has no mass: its reference point is its markers' centroid
    centre = ("marker centroid" if scene.traj.provenance.measured is not None
              else "centre of mass")
    text = (f"{where} at t = {ts} s{' (earlier ones fainter)' if overlay else ''}. "
            f"Triangles link each axis to its body's {centre} (relative: midpoint of "
            f"the two); axes drawn over {scene.length:.3g} m around the foot of the "
            f"perpendicular; dotted: paths of the "
            f"{'centres of mass' if centre == 'centre of mass' else centre + 's'}.")
    if scene.off_view:
        n = scene.off_view
        text += f" {n} {'axis' if n == 1 else 'axes'} far outside the scene not drawn."
    return text


def _limits(scene: Scene, prims: list[AxisPrimitive], curv: PlanarCurvature | None = None
            ) -> tuple[np.ndarray, np.ndarray]:
    """Box of the bodies, the drawn axes, the paths of the centres of mass and the
    second-order items of a planar scene. For measured motion, the box of the segments and
    their axes only: a subject walks across a lab many times its segments' size, and the
    paths are clipped to the box (:func:`_draw_paths`)."""
    lo, hi = scene_limits(scene, prims)
    if scene.traj.provenance.measured is not None:
        return lo, hi
    path = scene.traj.positions[:, scene.bodies].reshape(-1, 3)
    if curv is not None and curv.bodies:
        path = np.concatenate([path, curv.vertices()])
    return np.minimum(lo, path.min(axis=0)), np.maximum(hi, path.max(axis=0))


def _setup_axes(ax: Any, scene: Scene, lo: np.ndarray, hi: np.ndarray, view: Any,
                zoom: float = 1.0) -> None:
    set_equal_3d(ax, lo, hi, zoom=zoom)
    opts = default_view(scene.lo, scene.hi)
    if view is not None:
        try:
            opts["elev"], opts["azim"] = (float(v) for v in view)
        except (TypeError, ValueError):
            raise PlotError(f"view: expected (elevation, azimuth) in degrees, "
                            f"got {view!r}") from None
    ax.view_init(**opts)
    ax.computed_zorder = False


def _grid(n: int) -> tuple[int, int]:
    cols = n if n <= 3 else math.ceil(math.sqrt(n))
    return cols, math.ceil(n / cols)


# --------------------------------------------------------------------------- public
def plot_scene(
    traj: Any,
    steps: Any = None,
    *,
    instants: Any = None,
    bodies: Any = None,
    relative: Any = "joined",
    ax: Any = None,
    axis_length: float | None = None,
    title: str | None = None,
    pitch_scale: float | None = None,
    view: tuple[float, float] | None = None,
    curvature: bool = True,
) -> Figure:
    """Configurations of a motion with body (blue) and relative (red) screw axes.

    The paper's Fig. 1: bodies drawn from their shapes, each ISA a line, each axis linked
    to its body by a triangle whose base shows the pitch (rules: module docstring of
    :mod:`workbench.draw.scene3d`, repeated in the legend and caption). One configuration
    by default; several are drawn as small multiples, one panel per instant with the same
    view, limits and pitch scale.

    Parameters
    ----------
    traj : Trajectory
        The recorded motion (M steps, B bodies).
    steps : int or sequence of int, optional
        Step indices to draw (negative count from the end).
    instants : int, float or sequence of float, optional
        Instead of ``steps``: an int n draws n instants spread evenly over the steps where
        something moves (first and last included, at most :data:`MAX_PANELS`); floats are
        times [s], each drawn at the nearest stored step. Default (neither given): one
        configuration a quarter of the way through the steps where something moves.
    bodies : sequence of str, optional
        Bodies to draw (default all).
    relative : {"joined", "all"}, None or sequence of (str, str), default "joined"
        Relative axes: of the pairs of moving bodies sharing a joint (pairs with the ground
        are the body axes themselves), of all pairs of drawn bodies, none, or the given
        pairs (``"ground"`` allowed).
    ax : mpl_toolkits.mplot3d.Axes3D, optional
        Axes to draw into (its figure is returned); several steps are then overlaid in it,
        earlier ones fainter. Default: a new figure, one panel per step, with the legend
        beside the panels and the caption below.
    axis_length : float, optional
        Length of each drawn axis segment [m]; default 0.6 times the largest extent of the
        bodies over the run.
    title : str, optional
        Default: the mechanism's name.
    pitch_scale : float, optional
        Triangle base per pitch, k in ``w = k·|h|`` [m per m/rad]; default the run's
        (:func:`workbench.motion.scene.run_scale`), the same as :func:`animate` and the
        Exudyn view use for this run.
    view : (float, float), optional
        (elevation, azimuth) in degrees; default looks along the thinnest direction of the
        scene (for the door: at the wall from the user side, from above).
    curvature : bool or SecondOrder, default True
        At planar steps (every drawn body that turns moves in parallel planes), draw the
        inflection circle, the pole and the inflection pole of each body whose pole moves,
        and the centres of curvature of its characteristic points' paths (purple; module
        docstring). Nothing at spatial steps; overlaid in ``ax``: of the last step only. A
        :class:`~workbench.motion.second_order.SecondOrder` of ``traj``: its geometry
        (True: the run's).
        Needs the run's accelerations (:class:`~workbench.motion.second_order.SecondOrder`); where
        they cannot be solved the caption says so.

    Returns
    -------
    matplotlib.figure.Figure
        Each panel's axes has the gid ``"scene-panel:K"`` (K the step drawn); the
        second-order artists have gids ``inflection-circle:BODY``, ``pole:BODY``,
        ``inflection-pole:BODY``, ``curvature-ray:BODY`` (segments point → centre) and
        ``curvature-centre:BODY``.

    Raises
    ------
    PlotError
        Unknown body, step or instant out of range, both ``steps`` and ``instants``, more
        than :data:`MAX_PANELS` panels, malformed ``relative``, bad lengths.
    """
    k_steps = choose_steps(traj, steps, instants)
    if ax is None and len(k_steps) > MAX_PANELS:
        raise PlotError(f"steps: at most {MAX_PANELS} panels, got {len(k_steps)} steps")
    if not isinstance(curvature, (bool, np.bool_, SecondOrder)):
        raise PlotError(
            f"curvature: expected True, False or a SecondOrder, got {curvature!r}")
    scene = prepare_scene(traj, k_steps, bodies, relative, axis_length, pitch_scale)
    name = title if title is not None else f"{traj.mechanism.name}: instantaneous screw axes"
    n = len(k_steps)
    if ax is not None:  # overlay in the caller's axes, earlier fainter
        fig = ax.get_figure()
        curv = PlanarCurvature.of(scene, k_steps[-1:], curvature)
        prims = []
        for i, k in enumerate(k_steps):
            slots = slot_primitives(scene, int(k))  # once per step: off-view axes counted once
            prims += [p for p in slots.values() if p is not None]
            panel = _Panel(ax, scene, fade=(i + 1) / n, labels=i == n - 1,
                           curvature=curv if i == n - 1 else None)
            panel.update(int(k), slots)
            panel.rest.set_visible(i == n - 1)  # one note, of the last configuration
        _draw_paths(ax, scene)
        _setup_axes(ax, scene, *_limits(scene, prims, curv), view)
        ax.set_gid(f"scene-panel:{int(k_steps[-1])}")
        ax.set_title(name, fontsize=12)
        ax.legend(handles=_legend_handles(scene, prims, False, curv), loc="upper left",
                  fontsize=7)
        return fig
    curv = PlanarCurvature.of(scene, k_steps, curvature)
    cols, rows = _grid(n)
    pw, ph = (6.8, 5.9) if n == 1 else (4.6, 4.2)
    band = 0.0 if n == 1 else 0.6  # panel title above each panel
    legend_w, top_h, bottom_h = 3.3, 0.6, 0.75 if n == 1 else 1.0
    width, height = cols * pw + legend_w, rows * ph + top_h + bottom_h
    fig = Figure(figsize=(width, height), layout="none")
    axes = []
    for i in range(n):
        r, c = divmod(i, cols)
        rect = (c * pw / width, (bottom_h + (rows - 1 - r) * ph) / height, pw / width,
                (ph - band) / height)
        axes.append(fig.add_axes(rect, projection="3d"))
        if i < len(k_steps) and n > 1:
            k = int(k_steps[i])
            fig.text((c + 0.5) * pw / width, (bottom_h + (rows - r) * ph - 0.08) / height,
                     f"t = {traj.time[k]:.3g} s", ha="center", va="top", fontsize=10,
                     gid=f"panel-title:{k}")
    prims: list[AxisPrimitive] = []
    panels = []
    for a, k in zip(axes, k_steps, strict=True):
        panel = _Panel(a, scene, fontsize=9.0 if n == 1 else 7.5,
                       note_at=(0.02, 0.97, "left") if n == 1 else (0.5, 1.0, "center"),
                       curvature=curv)
        slots = slot_primitives(scene, int(k))  # once per step: off-view axes counted once
        panel.update(int(k), slots)
        panels.append(panel)
        prims += [p for p in slots.values() if p is not None]
        _draw_paths(a, scene)
        a.set_gid(f"scene-panel:{int(k)}")
    lo, hi = _limits(scene, prims, curv)
    for a in axes:
        _setup_axes(a, scene, lo, hi, view, zoom=1.0 if n == 1 else 1.15)
    for a in axes[:-1]:  # same limits everywhere: the numbers once, on the last panel
        for axis in (a.xaxis, a.yaxis, a.zaxis):
            axis.set_ticklabels([])
            axis.label.set_text("")
    fig.suptitle(name, fontsize=13, x=cols * pw / width / 2, y=1 - 0.15 / height, va="top")
    rest = any(p.rest.get_text() for p in panels)
    fig.legend(handles=_legend_handles(scene, prims, rest, curv), loc="upper left",
               bbox_to_anchor=(cols * pw / width, 1 - top_h / height), fontsize=9,
               frameon=False, handlelength=2.2, title="blue: bodies, red: relative",
               title_fontsize=9)
    caption(fig, _caption(scene, traj.time[k_steps], False) + _curvature_caption(curv, scene))
    return fig


class SceneAnimation:
    """The animation's figure, built once: :meth:`update` moves it to frame i.

    One axes with fixed camera and limits (over every frame), the legend beside it (inside
    the figure), the title with the time and "at rest" on rest frames. Used by
    :func:`animate`; the tests inspect it frame by frame.

    Attributes
    ----------
    fig, ax : the figure and its 3D axes
    steps : ndarray of int, shape (frames,)
        The step shown by each frame.
    panel : the moving artists
    title : matplotlib.text.Text
        The frame's title (``"at rest"`` on rest frames).
    """

    def __init__(self, traj: Any, *, frames: int = 60, relative: Any = "joined",
                 bodies: Any = None, axis_length: float | None = None,
                 pitch_scale: float | None = None, view: Any = None, dpi: int = 80,
                 animated: bool = False, curvature: bool = True) -> None:
        for name, val in (("frames", frames), ("dpi", dpi)):
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise PlotError(f"{name}: expected a positive integer, got {val!r}")
        if frames > MAX_FRAMES:
            raise PlotError(f"frames: at most {MAX_FRAMES}, got {frames!r}")
        self.traj = traj
        self.steps = np.round(np.linspace(0, traj.n_steps - 1, int(frames))).astype(int)
        shown = np.unique(self.steps)
        self.scene = scene = prepare_scene(traj, shown, bodies, relative, axis_length,
                                           pitch_scale)
        self.prims = {int(k): slot_primitives(scene, int(k)) for k in shown}
        prims = [p for slots in self.prims.values() for p in slots.values() if p is not None]
        self.curvature = curv = PlanarCurvature.of(scene, shown, curvature)
        lo, hi = _limits(scene, prims, curv)
        self.fig = fig = Figure(figsize=(8.6, 6.0), dpi=dpi, layout="none")
        self.ax = ax = fig.add_axes((0.0, 0.0, 0.66, 0.9), projection="3d")
        ax.set_gid("animation-axes")
        _setup_axes(ax, scene, lo, hi, view)
        _draw_paths(ax, scene)
        self.panel = _Panel(ax, scene, animated=animated, fontsize=8.5, curvature=curv)
        rest = any(_rest_note(scene, int(k)) for k in shown)
        self.legend = fig.legend(handles=_legend_handles(scene, prims, rest, curv),
                                 loc="upper left", bbox_to_anchor=(0.655, 0.9), fontsize=8,
                                 frameon=False, handlelength=2.0,
                                 title="blue: bodies, red: relative", title_fontsize=8)
        fig.text(0.33, 0.965, traj.mechanism.name, ha="right", va="top", fontsize=10)
        # the changing part short: text is the costliest thing a frame draws
        self.title = fig.text(0.345, 0.965, "", ha="left", va="top", fontsize=10,
                              animated=animated)
        self.title.set_gid("frame-title")

    def artists(self) -> list[Any]:
        """What changes from frame to frame, in drawing order."""
        return [*self.panel.artists(), self.title]

    def update(self, i: int) -> None:
        """Move every moving artist to frame i (0-based)."""
        k = int(self.steps[i])
        self.panel.update(k, self.prims[k])
        rest = "   at rest" if _rest_note(self.scene, k) else ""
        self.title.set_text(f"t = {self.traj.time[k]:.3f} s{rest}")


def animate(
    traj: Any,
    path: str | os.PathLike,
    *,
    fps: int = 20,
    frames: int = 60,
    relative: Any = "joined",
    bodies: Any = None,
    axis_length: float | None = None,
    pitch_scale: float | None = None,
    view: tuple[float, float] | None = None,
    dpi: int = 80,
    curvature: bool = True,
) -> Path:
    """Animation of a run with the screw axes moving (GIF via Pillow; MP4 via ffmpeg).

    The camera and the limits are fixed over all frames (the box of every frame's bodies
    and axes), the legend sits inside the figure, and frames where the bodies are at rest
    (no screw axis) say so in their title ("at rest") and in the axes. The pitch scale is
    the run's, as in :func:`plot_scene`. A GIF is drawn incrementally: the static background
    (panes, grid, paths, legend) once, then per frame only what moves (a few collections),
    written with one shared palette.

    Parameters
    ----------
    traj : Trajectory
    path : str or os.PathLike
        Output file; ``.gif`` (Pillow) or ``.mp4`` (needs ``ffmpeg`` on the PATH).
    fps : int, default 20
        Frames per second.
    frames : int, default 60
        Number of frames (at most :data:`MAX_FRAMES`), spread evenly over the run (steps
        repeat when the run has fewer).
    relative, bodies, axis_length, pitch_scale, view
        As in :func:`plot_scene`.
    dpi : int, default 80
        Resolution (the figure is 8.6 x 6 inches: 688 x 480 pixels at 80 dpi).
    curvature : bool or SecondOrder, default True
        As in :func:`plot_scene`: at planar steps the inflection circle, the poles and the
        centres of curvature, frame by frame.

    Returns
    -------
    path : pathlib.Path
        The written file (``frames`` frames).

    Raises
    ------
    PlotError
        Unsupported suffix, ``.mp4`` without ffmpeg, ``frames`` or ``fps`` < 1, bad bodies.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise PlotError(f"path: expected a .gif or .mp4 file, got {os.fspath(path)!r}")
    if suffix == ".mp4" and (shutil.which("ffmpeg") is None
                             or not animation.writers.is_available("ffmpeg")):
        raise PlotError(f"path: writing {out.name!r} needs ffmpeg, which is not installed; "
                        f"use a .gif path instead")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise PlotError(f"fps: expected a positive integer, got {fps!r}")
    anim = SceneAnimation(traj, frames=frames, relative=relative, bodies=bodies,
                          axis_length=axis_length, pitch_scale=pitch_scale, view=view,
                          dpi=dpi, animated=suffix == ".gif", curvature=curvature)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with drawing_style():
            if suffix == ".gif":
                _write_gif(anim, out, int(fps))
            else:
                writer = animation.FFMpegWriter(fps=int(fps))
                with writer.saving(anim.fig, os.fspath(out), dpi):
                    for i in range(len(anim.steps)):
                        anim.update(i)
                        writer.grab_frame()
    finally:
        close_figure(anim.fig)
    return out


def _frame_rgb(anim: SceneAnimation, background: Any, i: int) -> Any:
    """Frame i drawn over the saved background (only the moving artists are drawn), as an
    RGB ``PIL.Image``."""
    from PIL import Image

    canvas = anim.fig.canvas
    renderer = canvas.get_renderer()
    canvas.restore_region(background)
    anim.update(i)
    for art in anim.artists():
        if not art.get_visible():
            continue
        if hasattr(art, "do_3d_projection"):
            art.do_3d_projection()
        art.draw(renderer)
    # the canvas's RGBA bytes without alpha (a C copy; numpy's strided [..., :3] is slower)
    return Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw",
                            "RGBA", 0, 1).convert("RGB")


def _write_gif(anim: SceneAnimation, out: Path, fps: int) -> None:
    """Write the frames as a GIF with one palette (from a few frames) shared by all."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(anim.fig)
    canvas.draw()  # everything but the animated artists, once
    background = canvas.copy_from_bbox(anim.fig.bbox)
    n = len(anim.steps)
    sample = np.unique(np.round(np.linspace(0, n - 1, min(n, 5))).astype(int))
    drawn = {int(i): _frame_rgb(anim, background, int(i)) for i in sample}  # kept for below
    # every second pixel of a few frames: all their colours, a quarter of the work
    strip = np.concatenate([np.asarray(drawn[int(i)])[::2, ::2] for i in sample])
    palette = Image.fromarray(strip).quantize(colors=255, method=Image.Quantize.MEDIANCUT,
                                              dither=Image.Dither.NONE)
    images = [(drawn.pop(i) if i in drawn else _frame_rgb(anim, background, i)).quantize(
        palette=palette, dither=Image.Dither.NONE) for i in range(n)]
    images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=False)
