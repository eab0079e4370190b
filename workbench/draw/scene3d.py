"""The 3D scene of the paper's Fig. 1 (bodies, screw axes, pitch triangles) and its animation.

Internal module: use :func:`workbench.draw.plot_scene` and :func:`workbench.draw.animate`.

Drawing rules (the legend and caption of every figure repeat them)
-----------------------------------------------------------------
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
"""

from __future__ import annotations

import math
import os
import shutil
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
    PlotError,
    body_color,
    caption,
    check_steps,
    close_figure,
    default_view,
    joint_positions,
    moving_steps,
    nice_floor,
    set_equal_3d,
    significant_motion,
    transform_points,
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

__all__ = ["plot_scene", "animate", "SceneAnimation", "choose_steps", "MAX_PANELS",
           "MAX_FRAMES"]

#: Most panels of one scene figure (small multiples).
MAX_PANELS = 12
#: Most frames of one animation.
MAX_FRAMES = 2000

# drawing order (computed_zorder off: an axis is never hidden behind a translucent body)
_Z_BODY, _Z_PATH, _Z_TRIANGLE, _Z_AXIS, _Z_LABEL = 1.0, 1.5, 3.0, 4.0, 5.0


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


class _Panel:
    """What moves in one 3D axes: bodies, axes, labels and the rest note at one step.

    Built once; :meth:`update` moves everything to another step (the animation reuses the
    artists frame after frame instead of drawing them anew). All bodies are one collection
    (gid ``"bodies:K"``, K the step; its faces depth-sorted together).
    """

    def __init__(self, ax: Any, scene: Scene, *, fade: float = 1.0, labels: bool = True,
                 animated: bool = False, fontsize: float = 9.0,
                 note_at: tuple[float, float, str] = (0.02, 0.97, "left")) -> None:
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
        self.bodies = Poly3DCollection([f for fs in scene.faces for f in fs], facecolors=faces,
                                       edgecolors=edges, linewidths=0.8, zorder=_Z_BODY,
                                       animated=animated)
        ax.add_collection3d(self.bodies, autolim=False)
        self.rod_bodies = rods
        self.rods = Line3DCollection([], colors=[to_rgba(body_color(b), 0.4 + 0.6 * fade)
                                                 for b in rods] or ["0.5"],
                                     linewidths=3.0, capstyle="round", zorder=_Z_BODY,
                                     animated=animated)
        self.rods.set_visible(bool(rods))
        ax.add_collection3d(self.rods, autolim=False)
        self.layers = [_Layer(ax, "body", fade, animated), _Layer(ax, "relative", fade, animated)]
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
        arts += self.marks + self.labels + [self.rest]
        return sorted(arts, key=lambda a: a.get_zorder())  # stable: as the axes draws them

    def update(self, k: int, prims: dict | None = None) -> None:
        """Move to step k (``prims``: its :func:`slot_primitives`, if already known)."""
        scene, traj = self.scene, self.scene.traj
        self.step = k
        moved = []
        for i, b in enumerate(scene.bodies):
            pts = transform_points(traj, k, b, np.concatenate(scene.faces[i]))
            cuts = np.cumsum([len(f) for f in scene.faces[i]])[:-1]
            moved += np.split(pts, cuts)
        self.bodies.set_verts(moved)
        self.bodies.set_gid(f"bodies:{k}")
        if self.rod_bodies:
            shapes = [traj.mechanism.bodies[b].shape for b in self.rod_bodies]
            self.rods.set_segments([transform_points(traj, k, b, np.array([s.start, s.end]))
                                    for b, s in zip(self.rod_bodies, shapes, strict=True)])
        slots = slot_primitives(scene, k) if prims is None else prims
        for layer in self.layers:
            kind = "body" if layer is self.layers[0] else "relative"
            layer.update([p for key, p in slots.items() if key[0] == kind and p is not None])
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
    for b in scene.bodies:
        (line,) = ax.plot(*traj.positions[:, b].T, color=body_color(b), lw=1.0, ls=":",
                          alpha=0.9, zorder=_Z_PATH, animated=animated)
        line.set_gid(f"path:{traj.body_names[b]}")


def _legend_handles(scene: Scene, prims: list[AxisPrimitive], rest: bool) -> list[Any]:
    """Legend entries for what is drawn: axis kinds, pitch encodings and scale, rest."""
    signs = {p.pitch_sign for p in prims if p.triangle is not None}
    handles = [Line2D([], [], color=BODY_AXIS_COLOR, lw=2.2, label="body ISA")]
    if scene.rel_axes:
        handles.append(Line2D([], [], color=RELATIVE_AXIS_COLOR, lw=2.2,
                              label="relative ISA (joined bodies)"))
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
    text = (f"{where} at t = {ts} s{' (earlier ones fainter)' if overlay else ''}. "
            f"Triangles link each axis to its body's centre of mass (relative: midpoint of "
            f"the two); axes drawn over {scene.length:.3g} m around the foot of the "
            f"perpendicular; dotted: paths of the centres of mass.")
    if scene.off_view:
        n = scene.off_view
        text += f" {n} {'axis' if n == 1 else 'axes'} far outside the scene not drawn."
    return text


def _limits(scene: Scene, prims: list[AxisPrimitive]) -> tuple[np.ndarray, np.ndarray]:
    """Box of the bodies, the drawn axes and the paths of the centres of mass."""
    lo, hi = scene_limits(scene, prims)
    path = scene.traj.positions[:, scene.bodies].reshape(-1, 3)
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

    Returns
    -------
    matplotlib.figure.Figure
        Each panel's axes has the gid ``"scene-panel:K"`` (K the step drawn).

    Raises
    ------
    PlotError
        Unknown body, step or instant out of range, both ``steps`` and ``instants``, more
        than :data:`MAX_PANELS` panels, malformed ``relative``, bad lengths.
    """
    k_steps = choose_steps(traj, steps, instants)
    if ax is None and len(k_steps) > MAX_PANELS:
        raise PlotError(f"steps: at most {MAX_PANELS} panels, got {len(k_steps)} steps")
    scene = prepare_scene(traj, k_steps, bodies, relative, axis_length, pitch_scale)
    name = title if title is not None else f"{traj.mechanism.name}: instantaneous screw axes"
    n = len(k_steps)
    if ax is not None:  # overlay in the caller's axes, earlier fainter
        fig = ax.get_figure()
        prims = []
        for i, k in enumerate(k_steps):
            slots = slot_primitives(scene, int(k))  # once per step: off-view axes counted once
            prims += [p for p in slots.values() if p is not None]
            panel = _Panel(ax, scene, fade=(i + 1) / n, labels=i == n - 1)
            panel.update(int(k), slots)
            panel.rest.set_visible(i == n - 1)  # one note, of the last configuration
        _draw_paths(ax, scene)
        _setup_axes(ax, scene, *_limits(scene, prims), view)
        ax.set_gid(f"scene-panel:{int(k_steps[-1])}")
        ax.set_title(name, fontsize=12)
        ax.legend(handles=_legend_handles(scene, prims, False), loc="upper left", fontsize=7)
        return fig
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
                       note_at=(0.02, 0.97, "left") if n == 1 else (0.5, 1.0, "center"))
        slots = slot_primitives(scene, int(k))  # once per step: off-view axes counted once
        panel.update(int(k), slots)
        panels.append(panel)
        prims += [p for p in slots.values() if p is not None]
        _draw_paths(a, scene)
        a.set_gid(f"scene-panel:{int(k)}")
    lo, hi = _limits(scene, prims)
    for a in axes:
        _setup_axes(a, scene, lo, hi, view, zoom=1.0 if n == 1 else 1.15)
    for a in axes[:-1]:  # same limits everywhere: the numbers once, on the last panel
        for axis in (a.xaxis, a.yaxis, a.zaxis):
            axis.set_ticklabels([])
            axis.label.set_text("")
    fig.suptitle(name, fontsize=13, x=cols * pw / width / 2, y=1 - 0.15 / height, va="top")
    rest = any(p.rest.get_text() for p in panels)
    fig.legend(handles=_legend_handles(scene, prims, rest), loc="upper left",
               bbox_to_anchor=(cols * pw / width, 1 - top_h / height), fontsize=9,
               frameon=False, handlelength=2.2, title="blue: bodies, red: relative",
               title_fontsize=9)
    caption(fig, _caption(scene, traj.time[k_steps], False))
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
                 animated: bool = False) -> None:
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
        lo, hi = _limits(scene, prims)
        self.fig = fig = Figure(figsize=(8.6, 6.0), dpi=dpi, layout="none")
        self.ax = ax = fig.add_axes((0.0, 0.0, 0.66, 0.9), projection="3d")
        ax.set_gid("animation-axes")
        _setup_axes(ax, scene, lo, hi, view)
        _draw_paths(ax, scene)
        self.panel = _Panel(ax, scene, animated=animated, fontsize=8.5)
        rest = any(_rest_note(scene, int(k)) for k in shown)
        self.legend = fig.legend(handles=_legend_handles(scene, prims, rest),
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
                          dpi=dpi, animated=suffix == ".gif")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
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


def _frame_rgb(anim: SceneAnimation, background: Any, i: int) -> np.ndarray:
    """Frame i drawn over the saved background: only the moving artists are drawn."""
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
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _write_gif(anim: SceneAnimation, out: Path, fps: int) -> None:
    """Write the frames as a GIF with one palette (from a few frames) shared by all."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(anim.fig)
    canvas.draw()  # everything but the animated artists, once
    background = canvas.copy_from_bbox(anim.fig.bbox)
    n = len(anim.steps)
    sample = np.unique(np.round(np.linspace(0, n - 1, min(n, 5))).astype(int))
    # every second pixel of a few frames: all their colours, a quarter of the work
    strip = np.concatenate([_frame_rgb(anim, background, int(i))[::2, ::2] for i in sample])
    palette = Image.fromarray(strip).quantize(colors=255, method=Image.Quantize.MEDIANCUT,
                                              dither=Image.Dither.NONE)
    images = [Image.fromarray(_frame_rgb(anim, background, i)).quantize(
        palette=palette, dither=Image.Dither.NONE) for i in range(n)]
    images[0].save(out, save_all=True, append_images=images[1:], duration=round(1000 / fps),
                   loop=0, optimize=False)
