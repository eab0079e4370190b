"""Per-step tables of a recorded motion: ``axes.csv``, first- and second-order columns.

:func:`axes_csv` writes every axis of a run per step:
the body axes and the relative axes of the pairs (:func:`axes_csv_pairs`: by default the
joined pairs, on request every pair or named ones), each with its first-order columns (the
ISA: direction, point, pitch, magnitude) and, unless left out, its second-order columns
(how the axis moves: direction rate, foot-point velocity, pitch rate, and the invariants of
the fixed axode at the ISA: striction point, central tangent, distribution parameter).
Definitions of the second-order quantities, signs and units: ``docs/second-order.md``; the
file's columns: ``docs/result-files.md``.

Cells are empty where a quantity is not defined (never ``nan`` text): the pitch of a pure
translation or of rest, the point of rest, every rate where the axis has none (rest,
translation, a turn slower than :data:`workbench.motion.second_order.SLOW_RTOL` of the
fastest), and the striction point and central tangent of a cylindrical axode: its rulings
are parallel, every point of a ruling is central. (The API's stand-ins there, the axis
point and the unit normal velocity of the ruling, would repeat ``px..pz`` and, for a body
turning about a fixed axis, give a unit vector of round-off.) The distribution parameter
of a cylindrical axode is 0 (developable).

The file is written in chunks of steps by compiled kernels: numbers as ``"%.12g" % x``
gives them (the same text, round half to even on the exact binary value), times as
``"%.9g"``, text fields quoted as :mod:`csv` quotes them.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import math
import os
import warnings
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from workbench.errors import WorkbenchError
from workbench.model import GROUND
from workbench.motion.second_order import SecondOrder, unknown_loads

if TYPE_CHECKING:  # pragma: no cover
    from workbench.model import Mechanism
    from workbench.motion.trajectory import Trajectory

__all__ = [
    "axes_csv",
    "axes_parquet",
    "parquet_modules",
    "axes_csv_pairs",
    "second_order_geometry",
    "FIRST_ORDER_COLUMNS",
    "SECOND_ORDER_COLUMNS",
    "AXODE_KINDS",
]

#: The first-order columns of every axis (after its ``motion`` label), in file order.
FIRST_ORDER_COLUMNS = ("dx", "dy", "dz", "px", "py", "pz", "pitch", "magnitude")

#: The second-order columns of every axis, in file order: the ``axode`` label, the rates of
#: ``dx..dz`` (ṅ), of ``px..pz`` (the velocity of the axis point closest to the origin)
#: and of the pitch, the striction point ``sx..sz`` and the central tangent ``tx..tz`` of
#: the fixed axode, and its distribution parameter.
SECOND_ORDER_COLUMNS = (
    "axode", "dx_rate", "dy_rate", "dz_rate", "px_rate", "py_rate", "pz_rate", "pitch_rate",
    "sx", "sy", "sz", "tx", "ty", "tz", "distribution_parameter",
)

#: Values of the ``axode`` column: ``ruled`` (neighbouring rulings not parallel: a proper
#: striction point; skew, or developable with δ = 0 as a cone), ``cylindrical``
#: (neighbouring rulings parallel: planar motion, a fixed axis direction), ``undefined``
#: (no axis rate: rest, translation, a turn too slow to resolve).
AXODE_KINDS = ("ruled", "cylindrical", "undefined")

def second_order_geometry(traj: Trajectory) -> tuple[SecondOrder | None, str | None]:
    """The second-order geometry of ``traj`` with its run's loads, or why there is none.

    Parameters
    ----------
    traj : Trajectory
        The motion.

    Returns
    -------
    geometry : SecondOrder or None
        :class:`~workbench.motion.second_order.SecondOrder` of the run's drive and stored
        loads, or None.
    reason : str or None
        Why not, in one line: the :class:`~workbench.errors.WorkbenchError` of the solve (a
        free run whose applied forces are not stored, a body without mass properties where
        the drive leaves freedoms), or, where the drive leaves freedoms, a motion that
        stores no gravity (not a run of :func:`~workbench.bridge.simulate`: a recorded
        Exudyn model, whose loads are skipped on import, or arrays), whose accelerations
        would be those of a load-free run (build ``SecondOrder(traj, gravity=...,
        forces=...)`` and give it as ``second_order=``).
    """
    geo, exc = _geometry(traj)
    return geo, None if exc is None else _one_line(exc)


def _geometry(traj: Trajectory) -> tuple[SecondOrder | None, WorkbenchError | None]:
    unknown = unknown_loads(traj)
    if unknown is not None:
        return None, WorkbenchError(unknown)
    try:
        return SecondOrder(traj), None
    except WorkbenchError as exc:
        return None, exc


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def axes_csv_pairs(mechanism: Mechanism, pairs: Any = None) -> list[tuple[str, str]]:
    """The pairs whose relative axes :func:`axes_csv` writes, in file order.

    Parameters
    ----------
    mechanism : Mechanism
        The run's mechanism (its bodies and joints).
    pairs : None, "joined", "all" or iterable of (str, str), default None
        None or ``"joined"``: the joined pairs, the two moving bodies of every joint between
        moving bodies (a joint to the ground is a body axis already). ``"all"``: every pair
        of moving bodies (``B (B - 1) / 2``). An iterable of ``(body_i, body_j)``: the
        joined pairs and these (``"ground"`` allowed).

    Returns
    -------
    list of (str, str), length P
        ``(body_i, body_j)``, the motion of j relative to i: first the pairs of moving bodies
        with i before j in array order that are joined or named, in array order (the order
        of ``"all"``), then the named pairs that are none of these (j before i, the ground),
        in the order named; each pair once.

    Raises
    ------
    WorkbenchError
        ``pairs`` neither None, ``"joined"``, ``"all"`` nor pairs of names; a name that is
        no body of the mechanism (:class:`~workbench.errors.MechanismError`).
    """
    names = mechanism.body_names
    if isinstance(pairs, str):
        if pairs == "all":
            return [(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
        if pairs != "joined":
            raise WorkbenchError(f"pairs: expected None, 'joined', 'all' or (body_i, body_j) "
                                 f"pairs, got {pairs!r}")
        pairs = None
    index = {name: k for k, name in enumerate(names)}
    chosen = {tuple(sorted((j.parent, j.child), key=index.__getitem__))
              for j in mechanism.joints if GROUND not in (j.parent, j.child)}
    named: list[tuple[str, str]] = []
    try:
        given = [] if pairs is None else list(pairs)
    except TypeError:
        raise WorkbenchError(f"pairs: expected None, 'joined', 'all' or (body_i, body_j) "
                             f"pairs, got {pairs!r}") from None
    for pair in given:
        try:
            body_i, body_j = (None, None) if isinstance(pair, str) else pair
        except (TypeError, ValueError):
            body_i = None
        if not (isinstance(body_i, str) and isinstance(body_j, str)):
            raise WorkbenchError(f"pairs: expected (body_i, body_j), got {pair!r}")
        for name in (body_i, body_j):
            if name != GROUND:
                try:
                    mechanism.body_index(name)
                except WorkbenchError as exc:
                    raise type(exc)(f"pairs: {body_i}/{body_j}: {exc}") from None
        named.append((body_i, body_j))
    chosen.update(named)
    # the order of "all" (i before j in array order) without its B (B - 1) / 2 pairs
    first = sorted((p for p in chosen if index.get(p[0], -1) < index.get(p[1], -1)
                    and p[0] in index), key=lambda p: (index[p[0]], index[p[1]]))
    written = set(first)
    return first + list(dict.fromkeys(p for p in named if p not in written))


def axes_csv(
    traj: Trajectory,
    path: str | os.PathLike | None = None,
    *,
    relative: bool = True,
    pairs: Any = None,
    layout: str = "long",
    second_order: bool | SecondOrder | None = None,
    text: bool = True,
) -> str | None:
    """Per-step axes of a motion as CSV; returns the text and/or writes it to ``path``.

    Written in chunks of steps: besides the axes the trajectory and ``second_order`` hold
    (computed, where not yet, for the axes written), the memory it takes is one chunk's (a
    bounded number of cells, at least one step), whatever the length of the run; with
    ``text`` also the text.

    Parameters
    ----------
    traj : Trajectory
        The motion.
    path : path-like, optional
        File to write.
    relative : bool, default True
        Also relative axes (body j w.r.t. body i, :meth:`Trajectory.relative_axes`): those
        of ``pairs``.
    pairs : None, "joined", "all" or iterable of (str, str), default None
        The relative axes written (:func:`axes_csv_pairs`): by default those of the joined
        pairs of moving bodies; ``"all"``: of every pair (their number grows with the
        square of the bodies'); given pairs: the joined ones and these.
    layout : {"long", "wide"}, default "long"
        ``"long"``: one row per step and axis, columns ``step, time, kind, body_i, body_j,
        motion,`` :data:`FIRST_ORDER_COLUMNS` and :data:`SECOND_ORDER_COLUMNS`; ``"wide"``:
        one row per step, ``step, time`` and per axis ``NAME`` (a body, or ``I/J``)
        ``NAME.motion, NAME.dx ... NAME.magnitude, NAME.axode, NAME.dx_rate ...
        NAME.distribution_parameter``.
    second_order : bool, SecondOrder or None, default None
        The second-order columns. None: when the accelerations can be solved with the run's
        loads (:func:`second_order_geometry`), else the first-order columns only, with a
        ``UserWarning`` giving the reason. True: always (an error when they cannot be
        solved); False: never. A :class:`~workbench.motion.second_order.SecondOrder` of
        ``traj``: its geometry (e.g. built with ``gravity=`` for a recorded Exudyn model).
    text : bool, default True
        Return the CSV text (held whole in memory); False: only write ``path``.

    Returns
    -------
    str or None
        The CSV text (UTF-8 content, ``\\n`` line ends; the file's bytes); None with
        ``text=False``. Numbers as ``"%.12g" % x`` gives them, times as ``"%.9g"``.

    Raises
    ------
    WorkbenchError
        A bad ``layout`` or ``pairs``, ``pairs`` with ``relative=False``, ``text=False``
        without ``path``; with ``second_order=True``, accelerations that cannot be solved
        (the solve's own error type, e.g. :class:`~workbench.errors.MechanismError`, its
        message prefixed ``second-order columns:``).
    """
    if not text and path is None:
        raise WorkbenchError("text=False needs a path: nothing would be written")
    groups, with_rates = _axis_groups(traj, relative, pairs, layout, second_order)

    fields = list(FIRST_ORDER_COLUMNS) + (list(SECOND_ORDER_COLUMNS) if with_rates else [])
    long = layout == "long"
    if long:
        head = _row(["step", "time", "kind", "body_i", "body_j", "motion", *fields])
        prefixes = [f"{kind},{_quote(bi)},{_quote(bj)}" for kind, bi, bj, *_ in groups]
    else:
        names = [bj if kind == "body" else f"{bi}/{bj}" for kind, bi, bj, *_ in groups]
        head = _row(["step", "time", *(f"{n}.{f}" for n in names for f in ("motion", *fields))])
        prefixes = []
    parts: list[bytes] = []
    with contextlib.ExitStack() as stack:
        out = None if path is None else stack.enter_context(open(path, "wb"))
        for piece in itertools.chain([head.encode("utf-8")],
                                     _chunks(traj.time, groups, prefixes, with_rates, long)):
            if out is not None:
                out.write(piece)
            if text:
                parts.append(bytes(piece))
    return b"".join(parts).decode("utf-8") if text else None


def axes_parquet(
    traj: Trajectory,
    path: str | os.PathLike,
    *,
    relative: bool = True,
    pairs: Any = None,
    layout: str = "long",
    second_order: bool | SecondOrder | None = None,
) -> None:
    """Per-step axes of a motion as a Parquet file: the table of :func:`axes_csv`.

    The same rows and columns (names, order, ``layout``, ``pairs``, ``second_order``) as
    :func:`axes_csv`, with their types: ``step`` int64, ``time`` and every value float64
    (the full binary value, not 12 digits), labels (``kind``, ``body_i``, ``body_j``,
    ``motion``, ``axode``) dictionary-encoded strings; where the CSV cell is empty the value
    is null. Written in row groups of a bounded number of cells, like :func:`axes_csv`'s
    chunks, compressed with zstd. Needs pyarrow (``pip install "screw-workbench[parquet]"``).

    Parameters
    ----------
    traj : Trajectory
        The motion.
    path : path-like
        File to write.
    relative, pairs, layout, second_order
        As :func:`axes_csv`.

    Raises
    ------
    WorkbenchError
        pyarrow not installed; the arguments :func:`axes_csv` refuses.
    """
    pa, pq = parquet_modules()
    groups, with_rates = _axis_groups(traj, relative, pairs, layout, second_order)
    fields = list(FIRST_ORDER_COLUMNS) + (list(SECOND_ORDER_COLUMNS) if with_rates else [])
    n_first = len(FIRST_ORDER_COLUMNS)
    # per field its (index into the gathered values, or the label's -1 - code index)
    places = [-1, *range(n_first)] + ([-2, *range(n_first, n_first + 14)] if with_rates
                                      else [])
    words = pa.array(_WORDS, type=pa.string())
    labels = pa.dictionary(pa.int8(), pa.string())

    def field_type(place: int) -> Any:
        return labels if place < 0 else pa.float64()

    long = layout == "long"
    if long:
        schema = pa.schema([("step", pa.int64()), ("time", pa.float64()), ("kind", labels),
                            ("body_i", labels), ("body_j", labels),
                            *((f, field_type(q)) for f, q in zip(["motion", *fields], places,
                                                                 strict=True))])
        kinds, kind_index = np.unique([grp[0] for grp in groups], return_inverse=True)
        names_i, index_i = np.unique([grp[1] for grp in groups], return_inverse=True)
        names_j, index_j = np.unique([grp[2] for grp in groups], return_inverse=True)
    else:
        names = [bj if kind == "body" else f"{bi}/{bj}" for kind, bi, bj, *_ in groups]
        schema = pa.schema([("step", pa.int64()), ("time", pa.float64()),
                            *((f"{n}.{f}", field_type(q)) for n in names
                              for f, q in zip(["motion", *fields], places, strict=True))])
    m, g = traj.n_steps, len(groups)
    sources = _sources(groups, with_rates) if g else []
    chunk = max(1, _CHUNK_CELLS // (max(g, 1) * (len(places) + 6)))

    def label(codes: np.ndarray, dictionary: Any) -> Any:
        return pa.DictionaryArray.from_arrays(pa.array(codes.astype(np.int8)), dictionary)

    def column(place: int, code: np.ndarray, value: np.ndarray, blank: np.ndarray) -> Any:
        if place < 0:
            return label(code[..., -1 - place], words)
        return pa.array(value[..., place], mask=blank[..., place])

    with pq.ParquetWriter(os.fspath(path), schema, compression="zstd") as writer:
        for k0 in range(0, m, chunk) if g else ():
            k1 = min(m, k0 + chunk)
            code, value, blank = _gather(sources, k0, k1, with_rates)
            steps = np.arange(k0, k1, dtype=np.int64)
            times = np.asarray(traj.time[k0:k1], dtype=float)
            if long:
                s = k1 - k0
                arrays = [pa.array(np.repeat(steps, g)), pa.array(np.repeat(times, g)),
                          label(np.tile(kind_index, s), pa.array(kinds.tolist())),
                          label(np.tile(index_i, s), pa.array(names_i.tolist())),
                          label(np.tile(index_j, s), pa.array(names_j.tolist())),
                          *(column(q, code.reshape(s * g, -1), value.reshape(s * g, -1),
                                   blank.reshape(s * g, -1)) for q in places)]
            else:
                arrays = [pa.array(steps), pa.array(times),
                          *(column(q, code[:, a], value[:, a], blank[:, a])
                            for a in range(g) for q in places)]
            writer.write_table(pa.Table.from_arrays(arrays, schema=schema))


def parquet_modules() -> tuple[Any, Any]:
    """``(pyarrow, pyarrow.parquet)``, or the error that says how to install them.

    Raises
    ------
    WorkbenchError
        pyarrow is not installed.
    """
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError as exc:
        raise WorkbenchError(
            f"Parquet output needs pyarrow ({exc}); install it with "
            "pip install \"screw-workbench[parquet]\" (or pip install pyarrow)") from None
    return pyarrow, pyarrow.parquet


def _axis_groups(traj: Trajectory, relative: bool, pairs: Any, layout: str,
                 second_order: bool | SecondOrder | None) -> tuple[list, bool]:
    """The axes a table writes, checked: ``(groups, with_rates)``.

    A group is ``(kind, body_i, body_j, first-order axes, rates or None, fixed axode or
    None)``; ``with_rates``: the second-order columns are written.
    """
    if layout not in ("long", "wide"):
        raise WorkbenchError(f"layout: expected 'long' or 'wide', got {layout!r}")
    if not relative and pairs is not None:
        raise WorkbenchError("pairs: given with relative=False (no relative axes)")
    plist = axes_csv_pairs(traj.mechanism, pairs) if relative else []
    geo = second_order if isinstance(second_order, SecondOrder) else None
    if geo is not None and geo.trajectory is not traj:
        raise WorkbenchError("second_order: a SecondOrder of another trajectory")
    if geo is None and second_order not in (None, True, False):
        raise WorkbenchError(f"second_order: expected True, False, None or a SecondOrder, "
                             f"got {second_order!r}")
    with_rates = second_order is not False
    if with_rates and geo is None:
        geo, exc = _geometry(traj)
        if geo is None:
            reason = _one_line(exc)
            if second_order:
                raise type(exc)(
                    f"second-order columns: {reason}; or leave them out "
                    "(second_order=False, --no-second-order)") from exc
            warnings.warn(f"axes CSV without the second-order columns: {reason}",
                          UserWarning, stacklevel=4)
            with_rates = False

    # groups: (kind, body_i, body_j, first-order axis, rates or None, fixed axode or None)
    groups: list[tuple[str, str, str, Any, Any, Any]] = []
    body_axes = traj.body_axes()
    if with_rates:
        rates = geo.axis_rates()
        axodes = geo.axode_invariants()
        rel_rates = geo.relative_axis_rates(plist) if plist else {}
        rel_axodes = geo.axode_invariants(plist) if plist else {}
    for name, ax in body_axes.items():
        groups.append(("body", GROUND, name, ax, rates[name] if with_rates else None,
                       axodes[name].fixed if with_rates else None))
    for pair, ax in traj.relative_axes(plist).items() if plist else ():
        groups.append(("relative", pair[0], pair[1], ax,
                       rel_rates[pair] if with_rates else None,
                       rel_axodes[pair].fixed if with_rates else None))

    return groups, with_rates


#: Cells (values and labels of the axes) of a chunk of steps: bounds the memory of writing.
_CHUNK_CELLS = 100_000

#: The words of the label columns, by code: ``motion`` (0–2) and ``axode`` (3–5).
_WORDS = ("rotation", "translation", "rest", *AXODE_KINDS)
_WORD_TEXT = np.frombuffer("".join(_WORDS).encode("ascii"), dtype=np.uint8)
_WORD_OFFSETS = np.cumsum([0, *map(len, _WORDS)]).astype(np.int64)


def _chunks(time: np.ndarray, groups: list, prefixes: list[str], with_rates: bool,
            long: bool) -> Iterator[np.ndarray]:
    """The lines of the steps as UTF-8 bytes (uint8 arrays), one per chunk of steps.

    ``prefixes``: per group its ``kind,body_i,body_j`` (long layout), or none (wide).
    """
    m, g = len(time), len(groups)
    if not g:
        return
    n_first = len(FIRST_ORDER_COLUMNS)
    # the cells of an axis in file order: motion, first-order values, axode, second-order
    # values (>= 0: a value's index, < 0: a label's, -1 - index)
    colmap = np.array([-1, *range(n_first)] + ([-2, *range(n_first, n_first + 14)]
                                               if with_rates else []), dtype=np.int64)
    group_text, group_offsets = _packed(prefixes)
    sources = _sources(groups, with_rates)
    chunk = max(1, _CHUNK_CELLS // (g * (colmap.size + 6)))
    for k0 in range(0, m, chunk):
        k1 = min(m, k0 + chunk)
        code, value, blank = _gather(sources, k0, k1, with_rates)
        mant, expo, kind = _decomposed(value, blank)
        step_text, step_offsets = _packed([f"{k},{t:.9g}" for k, t in
                                           zip(range(k0, k1), time[k0:k1].tolist(),
                                               strict=True)])
        s = k1 - k0
        rows = s * g if long else s
        # at most: the prefixes, a comma and the widest text before each cell, line ends
        size = ((g * len(step_text) + s * len(group_text) + rows) if long else len(step_text)
                ) + s * g * colmap.size * (_WIDTH + 1) + rows
        buf = np.empty(size, dtype=np.uint8)
        n = _write_rows(buf, long, step_text, step_offsets, group_text, group_offsets, code,
                        colmap, mant, expo, kind, _WORD_TEXT, _WORD_OFFSETS)
        yield buf[:n]


def _packed(strings: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """UTF-8 bytes of ``strings`` back to back, (N,) uint8, and their offsets (len + 1,)."""
    data = [s.encode("utf-8") for s in strings]
    offsets = np.zeros(len(data) + 1, dtype=np.int64)
    np.cumsum([len(d) for d in data], out=offsets[1:])
    return np.frombuffer(b"".join(data), dtype=np.uint8), offsets


#: The per-step arrays of an axis (its ScrewAxis, AxisRate and fixed RulingInvariants) in
#: the order of the values: (source, attribute, first value column or "defined" /
#: "cylindrical").
_FIELDS = (("axis", "direction", 0), ("axis", "point", 3), ("axis", "pitch", 6),
           ("axis", "magnitude", 7), ("rate", "direction_rate", 8),
           ("rate", "point_velocity", 11), ("rate", "pitch_rate", 14),
           ("fixed", "striction_point", 15), ("fixed", "central_tangent", 18),
           ("fixed", "distribution_parameter", 21), ("rate", "defined", "defined"),
           ("fixed", "cylindrical", "cylindrical"))


def _sources(groups: list, with_rates: bool) -> list[tuple[Any, list]]:
    """Per field of :data:`_FIELDS` (the first four without rates) its arrays as runs.

    A run is ``(start, stop, view)``: groups ``start:stop`` whose arrays are evenly spaced
    in one array's memory (the axes of one batch: bodies, pairs), ``view`` of shape
    (M, stop - start, ...) read-only; one assignment per run and chunk gathers them.
    """
    out = []
    for where, name, column in _FIELDS[:None if with_rates else 4]:
        pick = {"axis": 3, "rate": 4, "fixed": 5}[where]
        out.append((column, _runs([np.asarray(getattr(grp[pick], name)) for grp in groups])))
    return out


def _runs(arrays: list[np.ndarray]) -> list[tuple[int, int, np.ndarray]]:
    """``arrays`` (each (M, ...)) as runs ``(start, stop, view (M, stop - start, ...))``.

    A run's arrays are views of one C-contiguous array with equal shapes and strides, the
    next one a fixed number of bytes further each: ``view[:, k]`` is ``arrays[start + k]``
    (the same memory); any other array is a run of its own.
    """
    def pointer(a: np.ndarray) -> int:
        return a.__array_interface__["data"][0]

    runs, q = [], 0
    while q < len(arrays):
        a = arrays[q]
        r, step = q + 1, None
        base = a.base
        if (isinstance(base, np.ndarray) and base.flags.c_contiguous
                and base.dtype == a.dtype):
            while r < len(arrays):
                b = arrays[r]
                if (b.base is not base or b.shape != a.shape or b.strides != a.strides
                        or b.dtype != a.dtype):
                    break
                gap = pointer(b) - pointer(a)
                if step is None:
                    step = gap  # r == q + 1
                if not step or gap != step * (r - q):
                    break
                r += 1
        if r - q > 1:
            view = np.lib.stride_tricks.as_strided(
                a, (a.shape[0], r - q, *a.shape[1:]), (a.strides[0], step, *a.strides[1:]),
                writeable=False)
            lo = hi = pointer(a)
            for size, stride in zip(view.shape, view.strides, strict=True):
                lo, hi = (lo + (size - 1) * stride, hi) if stride < 0 else (
                    lo, hi + (size - 1) * stride)
            first = pointer(base)
            if not first <= lo <= hi + view.itemsize <= first + base.nbytes:
                r, view = q + 1, None  # not inside the memory: one at a time
        if r - q == 1:
            view = a[:, None]
        runs.append((q, r, view))
        q = r
    return runs


def _gather(sources: list, k0: int, k1: int, with_rates: bool
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Label codes (S, G, L), values (S, G, K) and their empty cells (S, G, K) of a chunk.

    ``sources``: :func:`_sources`. Codes index :data:`_WORDS` (``motion``, with
    second-order columns ``axode``); values are the 8 first-order values and the 14
    second-order ones (L = 2, K = 22), else the 8 first-order ones (L = 1, K = 8). Empty:
    the point at rest, the pitch unless a rotation; the second-order values unless a
    rotation with a defined rate, striction point and central tangent also on a
    cylindrical axode.
    """
    s, g = k1 - k0, sources[0][1][-1][1]
    value = np.empty((s, g, 22 if with_rates else 8))
    flags = {"defined": np.empty((s, g), dtype=bool),
             "cylindrical": np.empty((s, g), dtype=bool)}
    for column, runs in sources:
        for q, r, view in runs:
            part = view[k0:k1]
            if isinstance(column, str):
                flags[column][:, q:r] = part
            elif part.ndim == 3:
                value[:, q:r, column:column + 3] = part
            else:
                value[:, q:r, column] = part
    defined, cylindrical = flags["defined"], flags["cylindrical"]
    # as ScrewAxis.is_rest, .is_translation, .is_rotation
    rest = value[..., 7] == 0.0
    translation = np.isinf(value[..., 6])
    rotation = ~rest & ~translation
    blank = np.zeros(value.shape, dtype=bool)
    blank[..., 3:6] = rest[..., None]
    blank[..., 6] = ~rotation
    code = np.empty((s, g, 2 if with_rates else 1), dtype=np.int64)
    code[..., 0] = np.where(rotation, 0, np.where(translation, 1, 2))
    if with_rates:
        ok = defined & rotation
        cyl = cylindrical & ok
        blank[..., 8:] = ~ok[..., None]
        blank[..., 15:21] |= cyl[..., None]
        code[..., 1] = np.where(ok, np.where(cyl, 4, 3), 5)  # ruled, cylindrical, undefined
    return code, value, blank


# --------------------------------------------------------------------------- "%.12g" text
# A finite non-zero x is written from its 12 significant digits ``mant`` (an integer of 12
# digits) and decimal exponent ``expo`` (x = ±mant · 10**(expo - 11)) as "%.12g" writes it.
# They are found in floating point where the rounding is certain (the scaled value's
# fraction is at least _TIE_MARGIN from one half: its error is below 2.3e-4), else exactly
# from Python's "%.11e" (the same correctly rounded digits, round half to even).

#: Kinds of a cell in the text kernels.
_POSITIVE, _NEGATIVE, _ZERO, _NEGATIVE_ZERO, _NAN, _INF, _NEGATIVE_INF, _EMPTY, _EXACT = range(9)

_TIE_MARGIN = 1e-3

#: Characters of the longest number: "-1.23456789012e-308".
_WIDTH = 19

_POW10 = np.array([float(10**k) for k in range(23)])

_LOG10_2 = math.log10(2.0)

#: "00" to "99", back to back.
_PAIRS = np.frombuffer("".join(f"{k:02d}" for k in range(100)).encode("ascii"), dtype=np.uint8)


def _decomposed(value: np.ndarray, blank: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``mant`` (int64), ``expo`` (int64) and kind (uint8) of every value, shape of ``value``."""
    mant = np.empty(value.shape, dtype=np.int64)
    expo = np.empty(value.shape, dtype=np.int64)
    kind = np.empty(value.shape, dtype=np.uint8)
    _decompose(value.reshape(-1), blank.reshape(-1), _POW10, mant.reshape(-1),
               expo.reshape(-1), kind.reshape(-1))
    flat_kind = kind.reshape(-1)
    exact = np.flatnonzero(flat_kind == _EXACT)
    if exact.size:
        x = value.reshape(-1)[exact]
        # "d.ddddddddddde+XX" or "...e+XXX" of |x|: 12 digits, the exponent's sign, digits
        text = np.array([f"{a:.11e}" for a in np.abs(x).tolist()], dtype="S18")
        raw = text.view(np.uint8).reshape(-1, 18)
        chars = raw.astype(np.int64) - 48
        three = raw[:, 17] != 0  # else padding
        mant.reshape(-1)[exact] = chars[:, [0, *range(2, 13)]] @ (10 ** np.arange(11, -1, -1))
        power = np.where(three, chars[:, 15] * 100 + chars[:, 16] * 10 + chars[:, 17],
                         chars[:, 15] * 10 + chars[:, 16])
        expo.reshape(-1)[exact] = np.where(raw[:, 14] == ord("-"), -power, power)
        flat_kind[exact] = np.where(x < 0.0, _NEGATIVE, _POSITIVE)
    return mant, expo, kind


@numba.njit(cache=True, nogil=True)
def _decompose(value: np.ndarray, blank: np.ndarray, pow10: np.ndarray, mant: np.ndarray,
               expo: np.ndarray, kind: np.ndarray) -> None:
    """Fill ``mant``, ``expo``, ``kind`` (N,) of ``value`` (N,); ``_EXACT`` where uncertain."""
    for i in range(value.shape[0]):
        x = value[i]
        if blank[i]:
            kind[i] = _EMPTY
            continue
        if x != x:
            kind[i] = _NAN
            continue
        if x == 0.0:
            kind[i] = _NEGATIVE_ZERO if math.copysign(1.0, x) < 0.0 else _ZERO
            continue
        a = abs(x)
        if a == math.inf:
            kind[i] = _INF if x > 0.0 else _NEGATIVE_INF
            continue
        kind[i] = _EXACT
        e = int(math.floor((math.frexp(a)[1] - 1) * _LOG10_2))  # the exponent or one less
        y = 0.0
        found = False
        for _ in range(3):
            k = 11 - e
            if k > 44 or k < -44:
                break
            if k >= 0:
                y = a * pow10[k] if k <= 22 else a * pow10[22] * pow10[k - 22]
            else:
                y = a / pow10[-k] if k >= -22 else a / pow10[22] / pow10[-k - 22]
            if y < 1e11:
                e -= 1
            elif y >= 1e12:
                e += 1
            else:
                found = True
                break
        if not found:
            continue
        r = math.floor(y)
        f = y - r
        if abs(f - 0.5) < _TIE_MARGIN:
            continue
        m = np.int64(r) + (1 if f > 0.5 else 0)
        if m == 1_000_000_000_000:
            m = 100_000_000_000
            e += 1
        mant[i] = m
        expo[i] = e
        kind[i] = _NEGATIVE if x < 0.0 else _POSITIVE


@numba.njit(cache=True, nogil=True)
def _put(out: np.ndarray, pos: int, text: np.ndarray, start: int, stop: int) -> int:
    for j in range(start, stop):
        out[pos] = text[j]
        pos += 1
    return pos


@numba.njit(cache=True, nogil=True)
def _put_number(out: np.ndarray, pos: int, m: int, e: int, kd: int, digits: np.ndarray
                ) -> int:
    """Write one number of kind ``kd`` ("%.12g" of ±m · 10**(e - 11)); the new position."""
    if kd == _EMPTY:
        return pos
    if kd == _NEGATIVE or kd == _NEGATIVE_ZERO or kd == _NEGATIVE_INF:
        out[pos] = 45  # -
        pos += 1
    if kd == _ZERO or kd == _NEGATIVE_ZERO:
        out[pos] = 48
        return pos + 1
    if kd == _NAN or kd == _INF or kd == _NEGATIVE_INF:
        word = (110, 97, 110) if kd == _NAN else (105, 110, 102)  # nan, inf
        for c in word:
            out[pos] = c
            pos += 1
        return pos
    u = np.uint64(m)
    for j in range(10, -1, -2):  # two digits at a time
        q = u // np.uint64(100)
        r = 2 * np.int64(u - q * np.uint64(100))
        digits[j] = _PAIRS[r]
        digits[j + 1] = _PAIRS[r + 1]
        u = q
    sig = 12
    while sig > 1 and digits[sig - 1] == 48:
        sig -= 1
    if -4 <= e < 12:  # fixed point
        if e >= 0:
            for j in range(e + 1):
                out[pos + j] = digits[j]
            pos += e + 1
            if sig > e + 1:
                out[pos] = 46  # .
                pos += 1
                for j in range(e + 1, sig):
                    out[pos] = digits[j]
                    pos += 1
        else:
            out[pos] = 48
            out[pos + 1] = 46
            pos += 2
            for _ in range(-e - 1):
                out[pos] = 48
                pos += 1
            for j in range(sig):
                out[pos] = digits[j]
                pos += 1
        return pos
    out[pos] = digits[0]
    pos += 1
    if sig > 1:
        out[pos] = 46
        pos += 1
        for j in range(1, sig):
            out[pos] = digits[j]
            pos += 1
    out[pos] = 101  # e
    out[pos + 1] = 45 if e < 0 else 43
    pos += 2
    a = -e if e < 0 else e
    if a >= 100:
        out[pos] = 48 + a // 100
        pos += 1
    out[pos] = 48 + (a // 10) % 10
    out[pos + 1] = 48 + a % 10
    return pos + 2


@numba.njit(cache=True, nogil=True)
def _write_rows(out: np.ndarray, long: bool, step_text: np.ndarray, step_offsets: np.ndarray,
                group_text: np.ndarray, group_offsets: np.ndarray, code: np.ndarray,
                colmap: np.ndarray, mant: np.ndarray, expo: np.ndarray, kind: np.ndarray,
                word_text: np.ndarray, word_offsets: np.ndarray) -> int:
    """Write the lines of a chunk into ``out``; the number of bytes.

    Long: per step and group ``step,time,PREFIX`` and the group's cells; wide: per step
    ``step,time`` and the cells of every group. Each cell follows a comma: a word
    (``colmap`` < 0: label ``-colmap - 1``) or a number (value ``colmap``).
    """
    s_n, g_n = code.shape[0], code.shape[1]
    digits = np.empty(12, dtype=np.uint8)
    pos = 0
    for s in range(s_n):
        if not long:
            pos = _put(out, pos, step_text, step_offsets[s], step_offsets[s + 1])
        for g in range(g_n):
            if long:
                pos = _put(out, pos, step_text, step_offsets[s], step_offsets[s + 1])
                out[pos] = 44
                pos = _put(out, pos + 1, group_text, group_offsets[g], group_offsets[g + 1])
            for c in range(colmap.shape[0]):
                out[pos] = 44  # ,
                pos += 1
                col = colmap[c]
                if col < 0:
                    w = code[s, g, -col - 1]
                    pos = _put(out, pos, word_text, word_offsets[w], word_offsets[w + 1])
                else:
                    pos = _put_number(out, pos, mant[s, g, col], expo[s, g, col],
                                      kind[s, g, col], digits)
            if long:
                out[pos] = 10
                pos += 1
        if not long:
            out[pos] = 10
            pos += 1
    return pos


def _row(fields: list[str]) -> str:
    """One CSV line (``csv`` quoting, ``\\n`` terminated)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue()


def _quote(field: str) -> str:
    """A text field as ``csv`` writes it (quoted only where it must be)."""
    return _row([field])[:-1]
