"""The figures' PNG writer (workbench.draw.common.png_bytes, used by save_figure): the pixels
and metadata of matplotlib's own PNG, checked with Pillow's decoder as the oracle."""

from __future__ import annotations

import io

import matplotlib
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure
from PIL import Image

from workbench.draw import save_figure
from workbench.draw.common import DRAWING_STYLE, drawing_style, png_bytes
from workbench.errors import PlotError


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="none")
    ax = fig.add_subplot(111)
    x = np.linspace(0.0, 10.0, 400)
    ax.plot(x, np.sin(x), lw=0.7)
    ax.fill_between(x, np.cos(x), alpha=0.3)
    ax.set_title("pitch h [m/rad], ω")
    return fig


@pytest.mark.parametrize(("width", "height", "dpi"),
                         [(6.4, 4.8, 150), (8.6, 6.0, 80), (3.33, 2.71, 72.5),
                          # 17.099999999999998 in: 2565 px, one more than int(in x dpi)
                          (3 * 4.6 + 3.3, 4.2 + 1.0 + 0.6, 150)])
def test_save_figure_writes_matplotlibs_pixels_and_metadata(tmp_path, width, height, dpi):
    ours = save_figure(_figure(width, height), tmp_path / "ours.png", dpi=dpi)
    theirs = tmp_path / "theirs.png"
    with drawing_style():  # the figures' style, as save_figure draws
        _figure(width, height).savefig(theirs, dpi=dpi)  # matplotlib's writer (Pillow's)
    with Image.open(ours) as a, Image.open(theirs) as b:
        assert a.format == "PNG" and a.mode == b.mode == "RGBA"
        assert a.size == b.size
        assert np.array_equal(np.asarray(a), np.asarray(b))
        assert a.info["Software"] == b.info["Software"]
        assert a.info["Software"].startswith(f"Matplotlib version{matplotlib.__version__}")
        assert a.info["dpi"] == pytest.approx(b.info["dpi"])


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.integers(0, 2**32 - 1))
def test_png_bytes_round_trips_through_pillow(h, w, seed):
    rgba = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    with Image.open(io.BytesIO(png_bytes(rgba, 96))) as img:
        assert img.size == (w, h)
        assert np.array_equal(np.asarray(img.convert("RGBA")), rgba)
        # pHYs holds whole pixels per metre: within 0.5 / m = 0.0127 dpi
        assert img.info["dpi"] == pytest.approx((96, 96), abs=0.0128)


@pytest.mark.parametrize("shape", [(4, 4, 3), (4, 4), (0, 4, 4), (4, 0, 4), (2, 2, 2, 4)])
def test_png_bytes_refuses_what_is_not_an_rgba_image(shape):
    with pytest.raises(PlotError, match="rgba"):
        png_bytes(np.zeros(shape, np.uint8))


def test_the_drawing_style_leaves_the_users_settings_as_they_were():
    before = {k: matplotlib.rcParams[k] for k in DRAWING_STYLE}
    with matplotlib.rc_context({"text.hinting": "force_autohint"}):
        with drawing_style():
            assert {k: matplotlib.rcParams[k] for k in DRAWING_STYLE} == DRAWING_STYLE
        assert matplotlib.rcParams["text.hinting"] == "force_autohint"
    assert {k: matplotlib.rcParams[k] for k in DRAWING_STYLE} == before
