"""Shared pieces of :mod:`workbench.draw`: argument checks, 3D views, saving figures.

Internal module: use :mod:`workbench.draw`. Everything here reads a
:class:`~workbench.motion.trajectory.Trajectory`; nothing builds or simulates a model. The
library-free geometry (colours, body faces, which axes are drawn) lives in
:mod:`workbench.motion.scene` and is re-exported here for the plot modules.
"""

from __future__ import annotations

import io
import os
import sys
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from workbench.errors import PlotError, WorkbenchError
from workbench.motion.scene import (
    BODY_AXIS_COLOR,
    MIN_RATE,
    RELATIVE_AXIS_COLOR,
    body_color,
    body_polygons,
    check_bodies,
    check_body,
    clip_segment,
    joint_positions,
    nice_floor,
    significant_motion,
)

__all__ = [
    "PlotError",
    "BODY_AXIS_COLOR",
    "RELATIVE_AXIS_COLOR",
    "SECOND_ORDER_COLOR",
    "second_order",
    "body_color",
    "body_polygons",
    "check_body",
    "check_bodies",
    "joint_positions",
    "check_steps",
    "moving_steps",
    "significant_motion",
    "MIN_RATE",
    "new_figure_3d",
    "set_equal_3d",
    "faces_3d",
    "default_view",
    "clip_segment",
    "nice_floor",
    "DRAWING_STYLE",
    "drawing_style",
    "png_bytes",
    "save_figure",
    "close_figure",
    "caption",
]

#: Colour of the second-order geometry (striction curves of the axodes; inflection circle,
#: poles and centres of curvature of a planar scene): purple, apart from the body axes'
#: blue, the relative axes' red and the muted body colours.
SECOND_ORDER_COLOR = "#7b2cbf"


def second_order(compute: Callable[[], Any]) -> tuple[Any, str | None]:
    """``(compute(), None)``, or ``(None, reason)`` when the run's accelerations cannot be
    solved: any :class:`~workbench.errors.WorkbenchError` of the second-order pass (a free
    run whose applied forces are not stored, bodies without mass properties).

    The figures draw their second-order parts only when this succeeds and say why not in
    the caption otherwise (``reason`` completes "... not drawn: "); they never fail
    because of it.
    """
    try:
        return compute(), None
    except WorkbenchError as exc:
        text = " ".join(str(exc).split())
        text = text if len(text) <= 160 else text[:157] + "..."
        return None, f"the accelerations of this run could not be solved ({text})"


def moving_steps(traj: Any) -> np.ndarray:
    """Steps at which at least one body moves noticeably (else the whole run), shape (K,)."""
    idx = np.flatnonzero(significant_motion(traj).any(axis=1))
    return idx if idx.size else np.arange(traj.n_steps)


def check_steps(traj: Any, steps: Any, default: int = 4) -> np.ndarray:
    """Step indices to draw, shape (K,), sorted and unique.

    ``None``: ``default`` steps spread evenly over the steps where something moves (the
    last one included); an int ``n`` < 0 counts from the end as in Python indexing.
    """
    m = traj.n_steps
    if steps is None:
        cand = moving_steps(traj)
        pick = np.unique(np.round(np.linspace(0, cand.size - 1, min(default, cand.size))))
        return cand[pick.astype(int)]
    try:
        arr = np.atleast_1d(np.asarray(steps))
    except (TypeError, ValueError):
        raise PlotError(f"steps: expected step indices, got {steps!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise PlotError(f"steps: expected a non-empty sequence of integer indices, got {steps!r}")
    if np.any(arr >= m) or np.any(arr < -m):
        raise PlotError(f"steps: indices must be in [-{m}, {m - 1}] ({m} steps), got {steps!r}")
    return np.unique(np.where(arr < 0, arr + m, arr))


# --------------------------------------------------------------------------- 3D axes
def new_figure_3d(size: tuple[float, float] = (10.0, 7.5),
                  rect: Sequence[float] = (0.0, 0.07, 0.7, 0.87)) -> tuple[Figure, Any]:
    """A pyplot-free figure (never opens a window) with one 3D axes in ``rect``."""
    fig = Figure(figsize=size, layout="none")
    ax = fig.add_axes(rect, projection="3d")
    return fig, ax


def default_view(lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    """``view_init`` arguments that look along the thinnest direction of the scene, tilted.

    A mechanism in the x–y plane (the door's wall, planar linkages) is seen from +z with y
    up, from slightly above and to the side; otherwise z is up.
    """
    ext = np.asarray(hi) - np.asarray(lo)
    thin = int(np.argmin(ext))
    if thin == 2:  # x right, y up, z toward the viewer
        return {"elev": 24.0, "azim": -32.0, "vertical_axis": "y"}
    if thin == 0:  # y right, z up, x toward the viewer
        return {"elev": 24.0, "azim": -32.0, "vertical_axis": "z"}
    return {"elev": 24.0, "azim": -58.0, "vertical_axis": "z"}  # x right, z up


def set_equal_3d(ax: Any, lo: np.ndarray, hi: np.ndarray, pad: float = 0.04,
                 zoom: float = 1.0) -> None:
    """Limits [lo, hi] (padded) with equal scaling on the three axes, labels in metres.

    ``zoom`` enlarges the box within the axes (matplotlib's ``set_box_aspect``).
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    ext = hi - lo
    big = max(float(ext.max()), 1e-9)
    ext = np.maximum(ext, 0.06 * big)
    mid = 0.5 * (lo + hi)
    lo, hi = mid - 0.5 * ext * (1 + 2 * pad), mid + 0.5 * ext * (1 + 2 * pad)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo), zoom=zoom)
    ax.set_proj_type("persp", focal_length=0.6)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.tick_params(labelsize=7)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.pane.set_alpha(0.25)
        axis.label.set_fontsize(9)


def faces_3d(faces: Sequence[Any]) -> Any:
    """Polygons for a ``Poly3DCollection``: as given where they have equal vertex counts,
    else one masked array (F, V, 3), each padded with copies of its first vertex (masked).

    matplotlib (3.10, 3.11; matplotlib issue 32272) pads polygons of unequal vertex counts
    with uninitialised memory (``np.empty``), then projects and autoscales over the padding
    too: it meets whatever the heap held, a warning ("overflow encountered") or an error
    (infinite limits) depending on what ran before. Given padded and masked, the same
    polygons are drawn (the mask is the one matplotlib builds) from finite numbers.

    Parameters
    ----------
    faces : sequence of array-like, each shape (n_i, 3)

    Returns
    -------
    list or numpy.ma.MaskedArray
    """
    counts = [len(f) for f in faces]
    if len(set(counts)) <= 1:
        return faces
    out = np.empty((len(faces), max(counts), 3))
    hidden = np.zeros(out.shape, dtype=bool)
    for i, (face, n) in enumerate(zip(faces, counts, strict=True)):
        out[i, :n] = face
        out[i, n:] = out[i, 0] if n else 0.0
        hidden[i, n:] = True
    return np.ma.MaskedArray(out, mask=hidden)


def caption(fig: Figure, text: str, *, fontsize: float = 8.0, x: float = 0.015,
            y: float = 0.012, **kwargs: Any) -> Any:
    """A caption along the bottom of ``fig``, wrapped to its width.

    Wrapped here by an estimate of the characters per line (DejaVu Sans averages about
    0.55 em per character) instead of matplotlib's ``wrap=True``, which measures the text
    word by word each time the figure is drawn.
    """
    width_in = fig.get_figwidth() * (1.0 - 2.0 * x)
    chars = max(int(width_in * 72.0 / (0.56 * fontsize)), 20)
    return fig.text(x, y, textwrap.fill(text, chars), fontsize=fontsize, color="0.2",
                    va="bottom", **kwargs)


# --------------------------------------------------------------------------- output
def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, parent folders created) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or os.PathLike
        Output file, e.g. ``results/door/scene.png`` (PNG, PDF, SVG, ... by suffix).
    dpi : int, default 150
        Resolution of raster formats.

    Returns
    -------
    path : pathlib.Path
        The written file.
    """
    out = Path(path)
    if not out.suffix:
        raise PlotError(f"path: needs a file suffix such as .png, got {os.fspath(path)!r}")
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with drawing_style():
            if out.suffix.lower() == ".png":
                # the pixels as matplotlib draws them for savefig, encoded here (png_bytes)
                buffer = io.BytesIO()
                fig.savefig(buffer, format="rgba", dpi=dpi)
                # the renderer's size, by matplotlib's rule (get_width_height): inches x dpi
                # truncated, but rounded up within 1e-8 px (17.1 in x 150 dpi: 2565 px)
                width, height = (int(v * dpi + 1e-8) for v in fig.bbox_inches.max)
                pixels = np.frombuffer(buffer.getbuffer(), np.uint8)
                if pixels.size != 4 * width * height:  # pragma: no cover - not matplotlib's
                    raise PlotError(f"{out.name}: matplotlib drew {pixels.size} bytes, not "
                                    f"{width} x {height} RGBA pixels")
                out.write_bytes(png_bytes(pixels.reshape(height, width, 4), dpi))
            else:
                fig.savefig(out, dpi=dpi)
    finally:
        _close(fig)
    return out


#: The matplotlib settings every figure is drawn with (:func:`save_figure`, the
#: animation): text without FreeType's hinting, its glyphs as the font draws them rather than
#: snapped to the pixel grid; at the figures' 80-150 dpi no different to the eye, and 10-15 %
#: less drawing time (the main job's four figures 0.17 s of 1.7 s, measured).
DRAWING_STYLE = {"text.hinting": "no_hinting"}


def drawing_style() -> Any:
    """A context in which figures are drawn with :data:`DRAWING_STYLE`
    (``matplotlib.rc_context``; the settings outside it are left as they were)."""
    import matplotlib

    return matplotlib.rc_context(DRAWING_STYLE)


def png_bytes(rgba: Any, dpi: float | None = None) -> bytes:
    """An RGBA image as a PNG file: unfiltered rows, zlib level 3.

    Pillow's PNG encoder (matplotlib's) tries five filters on every row, which costs three
    times the compression (0.11 s of 0.15 s for a 2460 x 1500 figure, measured); a plot's
    flat colours and hairlines compress as well without a filter (files within 5 % of
    Pillow's, measured on the main job's figures). The pixels are exactly the given ones;
    the metadata is matplotlib's (``Software``) with the resolution (``pHYs``).

    Parameters
    ----------
    rgba : array-like of uint8, shape (H, W, 4)
        Rows top to bottom.
    dpi : float, optional
        Resolution recorded in the file [dots per inch].

    Returns
    -------
    bytes
    """
    import struct
    import zlib

    import matplotlib

    a = np.ascontiguousarray(rgba, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 4 or a.shape[0] < 1 or a.shape[1] < 1:
        raise PlotError(f"rgba: expected shape (H, W, 4), got {a.shape}")
    h, w = a.shape[:2]
    rows = np.zeros((h, 4 * w + 1), np.uint8)  # each row: filter type 0 (none), then pixels
    rows[:, 1:] = a.reshape(h, 4 * w)

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    parts = [b"\x89PNG\r\n\x1a\n",
             chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))]
    if dpi is not None:
        per_metre = round(float(dpi) / 0.0254)
        parts.append(chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)))
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    parts += [chunk(b"tEXt", b"Software\0" + software.encode("latin-1")),
              chunk(b"IDAT", zlib.compress(rows.data, 3)), chunk(b"IEND", b"")]
    return b"".join(parts)


def _close(fig: Figure) -> None:
    """Close a figure whether or not pyplot manages it."""
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None and fig.canvas.manager is not None:
        plt.close(fig)
    else:
        close_figure(fig)


def close_figure(fig: Figure) -> None:
    """Empty a pyplot-free figure: its axes removed (not reset one by one, as
    ``Figure.clear`` does, which rebuilds every tick only to throw it away)."""
    for ax in tuple(fig.axes):
        fig.delaxes(ax)
    fig.clear()
