"""numpy-style ``out=`` buffers of the batched functions of `workbench.screw`.

With ``out=`` a function fills the caller's preallocated arrays and returns a `ScrewAxis`
over them (no copies); the result is bit-identical to the call without ``out``. Buffers of
the wrong shape, dtype or layout, read-only buffers and unsafe aliasing of the inputs are
refused with a `ScrewInputError` naming the buffer. Property tests draw random batched
twists (seeded by the derandomized hypothesis profile of tests/conftest.py) with rest,
pure translations and parallel axes mixed in.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.errors import ScrewInputError
from workbench.screw import (
    RelativeBranch,
    ScrewAxis,
    angular_velocity_from_point_velocities,
    axis_from_point_velocities,
    axis_from_twist,
    relative_axis,
    relative_axis_from_twists,
)

batch_shapes = st.lists(st.integers(0, 4), min_size=0, max_size=3).map(tuple)


# --------------------------------------------------------------------------- helpers
def _buffers(shape: tuple[int, ...], fill: float = np.nan) -> tuple[np.ndarray, ...]:
    """Four ``out`` buffers of batch ``shape``, pre-filled with ``fill`` (all overwritten)."""
    return (
        np.full((*shape, 3), fill), np.full((*shape, 3), fill), np.full(shape, fill),
        np.full(shape, fill),
    )


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a).tobytes()


def _assert_bit_identical(with_out: ScrewAxis, plain: ScrewAxis) -> None:
    for field in ("direction", "point", "pitch", "magnitude"):
        a, b = getattr(with_out, field), getattr(plain, field)
        assert a.shape == b.shape and a.dtype == b.dtype, field
        assert _bits(a) == _bits(b), field


def _assert_over(axes: ScrewAxis, out: tuple[np.ndarray, ...]) -> None:
    """The fields of ``axes`` are the ``out`` arrays themselves (no copy)."""
    assert axes.direction is out[0] and axes.point is out[1]
    assert axes.pitch is out[2] and axes.magnitude is out[3]


def _twists(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Random twists (ω, v, P) of batch ``shape`` over 4 decades, with degenerate samples:
    rest, pure translation, tiny rates and large reference points mixed in."""
    n = int(np.prod(shape))
    scale = 10.0 ** rng.uniform(-2.0, 2.0, size=(3, n, 1))
    w, v, p = rng.normal(size=(3, n, 3)) * scale
    kind = rng.integers(0, 6, size=n)
    w[kind == 0] = 0.0  # pure translation
    w[kind == 1] = 0.0  # rest
    v[kind == 1] = 0.0
    w[kind == 2] *= 1e-9  # slow rotation: far axis point
    p[kind == 3] *= 1e6
    return tuple(a.reshape((*shape, 3)) for a in (w, v, p))


def _pairs(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[ScrewAxis, ScrewAxis]:
    """Axis pairs of batch ``shape`` reaching every branch of `relative_axis`."""
    wi, vi, p = _twists(rng, shape)
    wj, vj, _ = _twists(rng, shape)
    n = int(np.prod(shape))
    wi, vi, wj, vj = (a.reshape(n, 3) for a in (wi, vi, wj, vj))
    kind = rng.integers(0, 5, size=n)
    wj[kind == 0] = 2.5 * wi[kind == 0]  # exactly parallel axes
    wj[kind == 1] = wi[kind == 1]  # equal rates
    wj[kind == 2] = wi[kind == 2] + 1e-6 * np.linalg.norm(wi[kind == 2], axis=1)[:, None] * (
        rng.normal(size=(int(np.sum(kind == 2)), 3)))  # near-parallel
    ai = axis_from_twist(wi.reshape((*shape, 3)), vi.reshape((*shape, 3)), p)
    aj = axis_from_twist(wj.reshape((*shape, 3)), vj.reshape((*shape, 3)), p)
    return ai, aj


# --------------------------------------------------------------------------- bit-identical
@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), shape=batch_shapes, atol=st.sampled_from([0.0, 1e-3]))
def test_axis_from_twist_out_is_bit_identical(seed, shape, atol):
    w, v, p = _twists(np.random.default_rng(seed), shape)
    out = _buffers(shape)
    got = axis_from_twist(w, v, p, atol=atol, out=out)
    _assert_over(got, out)
    _assert_bit_identical(got, axis_from_twist(w, v, p, atol=atol))


@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), shape=batch_shapes)
def test_relative_axis_from_twists_out_is_bit_identical(seed, shape):
    rng = np.random.default_rng(seed)
    wi, vi, p = _twists(rng, shape)
    wj, vj, _ = _twists(rng, shape)
    wj.reshape(-1, 3)[::3] = wi.reshape(-1, 3)[::3]  # equal rates: relative translation
    out = _buffers(shape)
    got = relative_axis_from_twists(wi, vi, wj, vj, p, out=out)
    _assert_over(got, out)
    _assert_bit_identical(got, relative_axis_from_twists(wi, vi, wj, vj, p))


@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), shape=batch_shapes)
def test_relative_axis_out_is_bit_identical_on_every_branch(seed, shape):
    ai, aj = _pairs(np.random.default_rng(seed), shape)
    out = _buffers(shape)
    got = relative_axis(ai, aj, out=out)
    _assert_over(got, out)
    plain, branch = relative_axis(ai, aj, return_branch=True)
    _assert_bit_identical(got, plain)
    out5 = (*_buffers(shape), np.full(shape, -1, dtype=np.int8))
    got5, branch5 = relative_axis(ai, aj, return_branch=True, out=out5)
    _assert_over(got5, out5)
    assert branch5 is out5[4]
    _assert_bit_identical(got5, plain)
    np.testing.assert_array_equal(branch5, branch)


def test_the_pairs_reach_every_relative_branch():
    ai, aj = _pairs(np.random.default_rng(3), (3000,))
    _, branch = relative_axis(ai, aj, return_branch=True)
    assert set(np.unique(branch)) == set(range(8))  # RelativeBranch.GENERAL ... FAR_AXES


@settings(max_examples=20)
@given(seed=st.integers(0, 2**32 - 1), shape=batch_shapes)
def test_point_velocity_functions_out_are_bit_identical(seed, shape):
    rng = np.random.default_rng(seed)
    w, v, _ = _twists(rng, shape)
    x = rng.normal(size=(*shape, 3, 3))
    u = v[..., None, :] + np.cross(w[..., None, :], x)  # rigid field: u_k = v + ω × X_k
    out = _buffers(shape)
    got = axis_from_point_velocities(x, u, out=out)
    _assert_over(got, out)
    _assert_bit_identical(got, axis_from_point_velocities(x, u))
    omega = np.full((*shape, 3), np.nan)
    assert angular_velocity_from_point_velocities(x, u, out=omega) is omega
    assert _bits(omega) == _bits(angular_velocity_from_point_velocities(x, u))


# --------------------------------------------------------------------------- degenerate cases
def test_degenerate_twists_with_out():
    # rest, pure translation, rotation, screw; point given once for the whole batch
    w = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 3.0], [1.0, 0.0, 0.0]])
    v = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 4.0], [6.0, -3.0, 0.0], [2.0, 0.0, 0.0]])
    p = np.array([1.0, -2.0, 3.0])
    out = _buffers((4,))
    got = axis_from_twist(w, v, p, out=out)
    _assert_bit_identical(got, axis_from_twist(w, v, p))
    assert got.is_rest.tolist() == [True, False, False, False]
    assert got.is_translation.tolist() == [False, True, False, False]
    np.testing.assert_array_equal(out[0][0], 0.0)
    np.testing.assert_array_equal(out[1][:2], [p, p])
    assert out[2][0] == 0.0 and np.isposinf(out[2][1]) and out[3][1] == 5.0
    assert not any(np.isnan(b).any() for b in out)


def test_degenerate_pairs_with_out_keep_their_branches():
    z = np.array([0.0, 0.0, 1.0])
    rest = axis_from_twist(np.zeros(3), np.zeros(3))
    slide = axis_from_twist(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    turn = axis_from_twist(z, np.array([0.0, -1.0, 0.0]))  # about z through (1, 0, 0)
    faster = axis_from_twist(2.0 * z, np.array([0.0, 2.0, 0.0]))  # parallel, through (-1, 0, 0)
    # (v_O != 0: a relative axis through the origin would take the FAR_AXES branch)
    tilted = axis_from_twist(np.array([0.0, 1.0, 1.0]), np.array([0.0, 0.0, 1.0]))
    ai = ScrewAxis.stack([rest, slide, slide, turn, turn, turn])
    aj = ScrewAxis.stack([turn, slide, turn, turn, faster, tilted])
    out = (*_buffers((6,)), np.zeros(6, dtype=np.int8))
    got, branch = relative_axis(ai, aj, return_branch=True, out=out)
    plain, plain_branch = relative_axis(ai, aj, return_branch=True)
    _assert_bit_identical(got, plain)
    b = RelativeBranch
    expected = [b.AT_REST, b.BOTH_TRANSLATING, b.ONE_TRANSLATING, b.EQUAL_RATES, b.PARALLEL,
                b.GENERAL]
    assert branch.tolist() == plain_branch.tolist() == expected
    assert got.is_rest[1] and got.is_rest[3]  # identical motions: relative rest
    np.testing.assert_allclose(got.point[4], (-3.0, 0.0, 0.0), atol=1e-15)  # planar centre


def test_empty_and_unbatched_out():
    out = _buffers((0,))
    got = axis_from_twist(np.zeros((0, 3)), np.zeros((0, 3)), out=out)
    _assert_over(got, out)
    assert got.shape == (0,)
    out = _buffers(())
    got = axis_from_twist((0.0, 0.0, 2.0), (1.0, 0.0, 0.0), out=out)
    _assert_over(got, out)
    _assert_bit_identical(got, axis_from_twist((0.0, 0.0, 2.0), (1.0, 0.0, 0.0)))


# --------------------------------------------------------------------------- in place
def test_in_place_over_the_inputs():
    rng = np.random.default_rng(5)
    w, v, p = _twists(rng, (200,))
    plain = axis_from_twist(w, v, p)
    w2, v2 = w.copy(), v.copy()
    pitch, mag = np.empty(200), np.empty(200)
    got = axis_from_twist(w2, v2, p, out=(w2, v2, pitch, mag))  # direction over ω, point over v
    _assert_bit_identical(got, plain)
    ai, aj = _pairs(rng, (200,))
    rel = relative_axis(ai, aj)
    over_i = (ai.direction, ai.point, ai.pitch, ai.magnitude)
    _assert_bit_identical(relative_axis(ai, aj, out=over_i), rel)
    wi, vi, q = _twists(rng, (50,))
    wj, vj, _ = _twists(rng, (50,))
    direct = relative_axis_from_twists(wi, vi, wj, vj, q)
    got = relative_axis_from_twists(wi, vi, wj, vj, q, out=(wj, q, np.empty(50), np.empty(50)))
    _assert_bit_identical(got, direct)


# --------------------------------------------------------------------------- validation
def _call_twist(out):
    w = np.ones((4, 3))
    return axis_from_twist(w, np.ones((4, 3)), np.zeros(3), out=out)


@pytest.mark.parametrize(
    ("out", "match"),
    [
        ([np.zeros((4, 3))] * 3, r"^out: expected a tuple of 4 arrays"),
        (np.zeros((4, 3)), r"^out: expected a tuple of 4 arrays"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), [0.0] * 4, np.zeros(4)),
         r"^out\[2\] \(pitch\): expected a numpy array"),
        ((np.zeros((4, 3)), np.zeros((5, 3)), np.zeros(4), np.zeros(4)),
         r"^out\[1\] \(point\): expected shape \(4, 3\), got \(5, 3\)"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4), np.zeros((4, 1))),
         r"^out\[3\] \(magnitude\): expected shape \(4,\)"),
        ((np.zeros((4, 3), np.float32), np.zeros((4, 3)), np.zeros(4), np.zeros(4)),
         r"^out\[0\] \(direction\): expected dtype float64, got float32"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4, int), np.zeros(4)),
         r"^out\[2\] \(pitch\): expected dtype float64"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4, complex), np.zeros(4)),
         r"^out\[2\] \(pitch\): expected dtype float64"),
        ((np.zeros((4, 3)), np.zeros((4, 3), order="F"), np.zeros(4), np.zeros(4)),
         r"^out\[1\] \(point\): must be C-contiguous"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(8)[::2], np.zeros(4)),
         r"^out\[2\] \(pitch\): must be C-contiguous"),
    ],
)
def test_out_rejects_wrong_buffers(out, match):
    with pytest.raises(ScrewInputError, match=match):
        _call_twist(out)


def test_out_rejects_read_only_and_overlapping_buffers():
    ro = np.zeros(4)
    ro.flags.writeable = False
    with pytest.raises(ScrewInputError, match=r"^out\[3\] \(magnitude\): is read-only"):
        _call_twist((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4), ro))
    with pytest.raises(ScrewInputError, match=r"^out\[0\] \(direction\): is read-only"):
        _call_twist((np.frombuffer(bytes(96)).reshape(4, 3), np.zeros((4, 3)), np.zeros(4),
                     np.zeros(4)))  # a view of immutable memory
    same = np.zeros((4, 3))
    with pytest.raises(ScrewInputError, match=r"^out\[1\] \(point\): overlaps out\[0\]"):
        _call_twist((same, same, np.zeros(4), np.zeros(4)))
    flat = np.zeros(8)
    with pytest.raises(ScrewInputError, match=r"^out\[3\] \(magnitude\): overlaps out\[2\]"):
        _call_twist((np.zeros((4, 3)), np.zeros((4, 3)), flat[:4], flat[2:6]))


def test_out_rejects_unsafe_aliasing_of_inputs():
    base = np.ones((5, 3))
    w = base[1:]  # shifted against the direction buffer: sample k would clobber ω[k - 1]
    with pytest.raises(ScrewInputError, match=r"^out\[0\] \(direction\): overlaps the input omega"):
        axis_from_twist(w, np.ones((4, 3)), out=(base[:4], np.zeros((4, 3)), np.zeros(4),
                                                 np.zeros(4)))
    buf = np.zeros((4, 3))
    p = buf[:1]  # one reference point broadcast over the batch, inside the point buffer
    with pytest.raises(ScrewInputError, match=r"^out\[1\] \(point\): overlaps the input point"):
        axis_from_twist(np.ones((4, 3)), np.ones((4, 3)), p,
                        out=(np.zeros((4, 3)), buf, np.zeros(4), np.zeros(4)))
    wide = np.ones((4, 6))  # ω and v interleaved in one array; the pitch inside it
    with pytest.raises(ScrewInputError, match=r"^out\[2\] \(pitch\): overlaps the input omega"):
        axis_from_twist(wide[:, :3], wide[:, 3:],
                        out=(np.zeros((4, 3)), np.zeros((4, 3)), wide.reshape(-1)[:4],
                             np.zeros(4)))
    # the three-point functions have no input of an output's shape: any overlap is refused
    x = np.tile(np.eye(3), (4, 1, 1))
    u = np.zeros((4, 3, 3))
    with pytest.raises(ScrewInputError, match=r"^out\[0\] \(direction\): overlaps the input "
                       r"velocities"):
        axis_from_point_velocities(x, u, out=(u.reshape(-1)[:12].reshape(4, 3),
                                              *_buffers((4,))[1:]))
    with pytest.raises(ScrewInputError, match=r"^out\[3\] \(magnitude\): overlaps the input "
                       r"points"):
        axis_from_point_velocities(x, u, out=(*_buffers((4,))[:3], x.reshape(-1)[:4]))
    with pytest.raises(ScrewInputError, match=r"^out: overlaps the input velocities"):
        angular_velocity_from_point_velocities(x, u, out=u.reshape(-1)[:12].reshape(4, 3))
    base = np.zeros((5, 3))
    ai = axis_from_twist(np.ones((4, 3)), np.zeros((4, 3)))
    aj = axis_from_twist(np.eye(4, 3), np.ones((4, 3)), out=(np.zeros((4, 3)), base[1:],
                                                              np.zeros(4), np.zeros(4)))
    with pytest.raises(ScrewInputError, match=r"^out\[1\] \(point\): overlaps the input "
                       r"axis_j.point"):
        relative_axis(ai, aj, out=(np.zeros((4, 3)), base[:4], np.zeros(4), np.zeros(4)))


def test_relative_axis_out_length_follows_return_branch():
    ai = axis_from_twist(np.ones((4, 3)), np.zeros((4, 3)))
    aj = axis_from_twist(np.eye(4, 3), np.ones((4, 3)))
    four = _buffers((4,))
    with pytest.raises(ScrewInputError, match=r"^out: expected a tuple of 5 arrays .*branch"):
        relative_axis(ai, aj, return_branch=True, out=four)
    with pytest.raises(ScrewInputError, match=r"^out: expected a tuple of 4 arrays"):
        relative_axis(ai, aj, out=(*four, np.zeros(4, np.int8)))
    with pytest.raises(ScrewInputError, match=r"^out\[4\] \(branch\): expected dtype int8"):
        relative_axis(ai, aj, return_branch=True, out=(*four, np.zeros(4)))
    with pytest.raises(ScrewInputError, match=r"^out\[0\] \(direction\): expected shape"):
        relative_axis(ai, aj, out=_buffers((1,)))


def test_angular_velocity_out_validation():
    x = np.tile(np.eye(3), (4, 1, 1))
    u = np.zeros((4, 3, 3))
    for bad, match in [
        ((np.zeros((4, 3)),), r"^out: expected a numpy array, got tuple"),
        (np.zeros((4, 2)), r"^out: expected shape \(4, 3\), got \(4, 2\)"),
        (np.zeros((4, 3), np.float32), r"^out: expected dtype float64"),
        (np.zeros((3, 4)).T, r"^out: must be C-contiguous"),
    ]:
        with pytest.raises(ScrewInputError, match=match):
            angular_velocity_from_point_velocities(x, u, out=bad)


def test_out_errors_are_value_errors_and_inputs_are_still_checked():
    assert issubclass(ScrewInputError, ValueError)
    w = np.ones((4, 3))
    w[2, 1] = np.nan
    with pytest.raises(ScrewInputError, match=r"^omega: non-finite value at batch index \(2,\)"):
        axis_from_twist(w, np.ones((4, 3)), out=_buffers((4,)))
    with pytest.raises(ScrewInputError, match="^velocity_j"):
        relative_axis_from_twists(np.ones(3), np.ones(3), np.ones(3), np.full(3, np.inf),
                                  out=_buffers(()))
