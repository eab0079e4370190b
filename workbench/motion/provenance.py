"""Where a motion comes from: the typed provenance record of a trajectory (no Exudyn).

A :class:`~workbench.motion.Trajectory` carries a :class:`Provenance`: what made its states
(the drive, the loads and the solver of a simulated run; the recording of a user's Exudyn
run; the fit and the filter of measured data) and whether step 0 is the assembled
configuration. :meth:`Provenance.to_dict` is the ``metadata`` object of its NPZ file
(:mod:`workbench.motion.npz`); :meth:`Provenance.from_dict` reads such an object back, those
of files written by earlier versions included (the same layout). Every record is frozen;
containers inside are tuples and read-only mappings.

The dict, key by key (a key is absent where its field is None):

===========================  ==========================================================
``starts_at_assembly``       :attr:`Provenance.starts_at_assembly` (always written)
``solver``                   :class:`Solver`
``drive``                    :class:`~workbench.model.drives.SmoothStroke` or
                             :class:`~workbench.model.drives.FreeMotion` (their
                             ``to_dict()``; kind ``"smooth_stroke"`` or ``"free"``)
``released_constraints``     list of str (:attr:`Provenance.released_constraints`)
``exudyn_version``           str
``segments``                 list of :class:`Segment`
``gravity``, ``forces``      :class:`Loads` (``gravity`` present: the loads are stored)
``measured``                 :class:`Measured`
``source``, ``recorded_by``  str
``recording``                :class:`Recording`
``skipped``                  list of str
``integrity``                str
any other key                :attr:`Provenance.extra`, kept as it is
===========================  ==========================================================
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from workbench.checks import short_repr
from workbench.errors import TrajectoryError, WorkbenchError
from workbench.model.drives import FreeMotion, SmoothStroke, drive_from_dict

__all__ = ["Provenance", "Loads", "Solver", "Segment", "Recording", "Measured"]


# --------------------------------------------------------------------------- JSON values
class _ReadOnly(Mapping):
    """A read-only mapping (like ``MappingProxyType``, which does not pickle): what
    :func:`frozen` makes of a mapping, so that a record, and a trajectory holding it, can
    be handed to another process."""

    __slots__ = ("_items",)

    def __init__(self, items: dict[str, Any]) -> None:
        object.__setattr__(self, "_items", items)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"read-only mapping: cannot set {name!r}")

    def __getitem__(self, key: str) -> Any:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return repr(self._items)

    def __reduce__(self) -> tuple[Any, ...]:
        return (_ReadOnly, (self._items,))


def frozen(value: Any) -> Any:
    """A JSON-like value made read-only: mappings as read-only mappings, lists as tuples.

    Parameters
    ----------
    value : Any
        Mappings, lists and tuples of JSON values, at any depth (other values as they are).

    Returns
    -------
    Any
        The same content: a read-only mapping for every mapping, ``tuple`` for every list.
    """
    if isinstance(value, Mapping):
        return _ReadOnly({k: frozen(v) for k, v in value.items()})
    if isinstance(value, list | tuple):
        return tuple(frozen(v) for v in value)
    return value


def plain(value: Any) -> Any:
    """The JSON-ready form of a record's value: records as their ``to_dict()``, mappings as
    dicts, tuples as lists (the inverse of :func:`frozen`).

    Parameters
    ----------
    value : Any

    Returns
    -------
    Any
        Dicts, lists and the values inside as they are.
    """
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value


def _expected(where: str, what: str, value: Any) -> TrajectoryError:
    return TrajectoryError(f"{where}: expected {what}, got {short_repr(value)}")


def _read_str(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise _expected(where, "a string", value)
    return value


def _read_bool(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _expected(where, "true or false", value)
    return value


def _read_float(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _expected(where, "a number", value)
    return float(value)


def _read_int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _expected(where, "an integer", value)
    return value


def _read_strs(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list | tuple):
        raise _expected(where, "a list of strings", value)
    return tuple(_read_str(v, f"{where}[{i}]") for i, v in enumerate(value))


def _read_json(value: Any, where: str) -> Any:  # noqa: ARG001
    return frozen(value)


def _read_object(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _expected(where, "an object", value)
    return frozen(value)


def _entry(read: Callable[[Any, str], Any], *, omit_none: bool = True) -> Any:
    """A field of a record read from its dict entry by ``read``; None when absent (then not
    written, unless ``omit_none`` is False: written as null)."""
    return field(default=None, metadata={"read": read, "omit_none": omit_none})


def _no_extra() -> Mapping[str, Any]:
    return _ReadOnly({})


class _Record:
    """Dict form of a frozen record of :func:`_entry` fields and an ``extra`` mapping."""

    extra: Mapping[str, Any]

    def __post_init__(self) -> None:
        object.__setattr__(self, "extra", frozen(dict(self.extra)))
        for f in fields(self):  # type: ignore[arg-type]
            if f.name != "extra":
                object.__setattr__(self, f.name, frozen(getattr(self, f.name)))

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready dict (its keys the field names, then :attr:`extra`).

        Returns
        -------
        dict of str to Any
            Fields that are None left out (those written as null kept).
        """
        out: dict[str, Any] = {}
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.name == "extra" or (value is None and f.metadata["omit_none"]):
                continue
            out[f.name] = plain(value)
        out.update(plain(self.extra))
        return out

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Any:
        """The record of a dict written by :meth:`to_dict` (keys it does not know: ``extra``).

        Parameters
        ----------
        data : mapping of str to Any
        where : str
            Its place, for messages (e.g. ``"metadata.solver"``).

        Returns
        -------
        The record.

        Raises
        ------
        TrajectoryError
            Not an object, or an entry of the wrong type (the message names ``where`` and
            the key).
        """
        if not isinstance(data, Mapping):
            raise _expected(where, "an object", data)
        known = {f.name: f for f in fields(cls) if f.name != "extra"}  # type: ignore[arg-type]
        values: dict[str, Any] = {}
        extra: dict[str, Any] = {}
        for key, value in data.items():
            f = known.get(key)
            if f is None:
                extra[key] = value
            elif value is not None:
                values[key] = f.metadata["read"](value, f"{where}.{key}")
        return cls(**values, extra=extra)


# --------------------------------------------------------------------------- the records
@dataclass(frozen=True)
class Loads:
    """The applied loads of a simulated run: gravity and the names of the forces.

    Parameters
    ----------
    gravity : tuple of 3 float, optional
        Gravitational acceleration [m/s²]; None: no gravity.
    forces : tuple of str, default ()
        Names of the bodies that carried an applied force (their values are not stored).
    """

    gravity: tuple[float, float, float] | None = None
    forces: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.gravity is not None:
            g = tuple(_read_float(x, "gravity") for x in self.gravity)
            if len(g) != 3:
                raise _expected("gravity", "3 numbers", self.gravity)
            object.__setattr__(self, "gravity", g)
        object.__setattr__(self, "forces", _read_strs(self.forces, "forces"))

    def to_dict(self) -> dict[str, Any]:
        """``{"gravity": list of 3 float or None, "forces": list of str}``.

        Returns
        -------
        dict of str to Any
        """
        return {"gravity": None if self.gravity is None else list(self.gravity),
                "forces": list(self.forces)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "metadata") -> Loads:
        """The loads of a dict with ``gravity`` (and ``forces``, default none).

        Parameters
        ----------
        data : mapping of str to Any
        where : str, default "metadata"
            Its place, for messages.

        Returns
        -------
        Loads

        Raises
        ------
        TrajectoryError
            ``gravity`` not null or 3 numbers, ``forces`` not a list of names.
        """
        g = data.get("gravity")
        if g is not None and not (isinstance(g, list | tuple) and len(g) == 3):
            raise _expected(f"{where}.gravity", "null or 3 numbers", g)
        gravity = None if g is None else tuple(
            _read_float(x, f"{where}.gravity[{i}]") for i, x in enumerate(g))
        return cls(gravity, _read_strs(data.get("forces") or [], f"{where}.forces"))


@dataclass(frozen=True)
class Solver(_Record):
    """The settings Exudyn integrated a simulated run with (None: not recorded).

    Parameters
    ----------
    integrator : str, optional
        ``"generalized-alpha"``.
    index2 : bool, optional
        Index-2 (velocity-level) constraints.
    newmark : bool, optional
        Newmark's method.
    step : float, optional
        Fixed time step [s].
    t_end : float, optional
        End time of the solver's run [s].
    spectral_radius : float, optional
        Numerical damping parameter.
    newton_relative_tolerance : float, optional
        Relative Newton tolerance used.
    adaptive_step : bool, optional
        Whether the step was adaptive.
    linear_solver : str, optional
        Exudyn's ``LinearSolverType`` name (``"EigenSparse"``, ``"EXUdense"``).
    extra : mapping of str to Any, optional
        Other entries, kept as read.
    """

    integrator: str | None = _entry(_read_str)
    index2: bool | None = _entry(_read_bool)
    newmark: bool | None = _entry(_read_bool)
    step: float | None = _entry(_read_float)
    t_end: float | None = _entry(_read_float)
    spectral_radius: float | None = _entry(_read_float)
    newton_relative_tolerance: float | None = _entry(_read_float)
    adaptive_step: bool | None = _entry(_read_bool)
    linear_solver: str | None = _entry(_read_str)
    extra: Mapping[str, Any] = field(default_factory=_no_extra)


@dataclass(frozen=True)
class Segment(_Record):
    """One segment of a simulated run re-posed along the way.

    Parameters
    ----------
    t0 : float, optional
        Start time of the segment in the run [s].
    released_constraints : tuple of str, optional
        Labels of the rows released as redundant in it (``"J4.tz"``).
    extra : mapping of str to Any, optional
        Other entries, kept as read.
    """

    t0: float | None = _entry(_read_float)
    released_constraints: tuple[str, ...] | None = _entry(_read_strs)
    extra: Mapping[str, Any] = field(default_factory=_no_extra)


@dataclass(frozen=True)
class Recording(_Record):
    """How a user's Exudyn run was sampled (:mod:`workbench.bridge.recorder`).

    Parameters
    ----------
    samples : int, optional
        Number of samples M.
    sample_period : float, optional
        Median time between samples [s].
    write_period : float, optional
        The sensors' (or the solution file's) write period [s].
    solver_step : float, optional
        The solver's step [s]; None: unknown.
    adaptive_step : bool, optional
        Whether the solver's step was adaptive.
    sparse : bool, optional
        The samples are sparser than the solver's steps; None: unknown.
    note : str, optional
        Why something is unknown.
    file : str, optional
        Name of the solution file read.
    solver : str, optional
        The solver of the run, as Exudyn names it (``GetSolverName()``).
    partial : bool, optional
        The user's model was imported in part (``unsupported="skip"``): the trajectory's
        mechanism, and every analysis of it, are of the imported part.
    left_out : tuple of str, optional
        What a partial import left out, each with its reason (also in ``skipped``).
    extra : mapping of str to Any, optional
        Other entries, kept as read.

    The first seven are written as null when None (the recorder always states them).
    """

    samples: int | None = _entry(_read_int, omit_none=False)
    sample_period: float | None = _entry(_read_float, omit_none=False)
    write_period: float | None = _entry(_read_float, omit_none=False)
    solver_step: float | None = _entry(_read_float, omit_none=False)
    adaptive_step: bool | None = _entry(_read_bool, omit_none=False)
    sparse: bool | None = _entry(_read_bool, omit_none=False)
    note: str | None = _entry(_read_str, omit_none=False)
    file: str | None = _entry(_read_str)
    solver: str | None = _entry(_read_str)
    partial: bool | None = _entry(_read_bool)
    left_out: tuple[str, ...] | None = _entry(_read_strs)
    extra: Mapping[str, Any] = field(default_factory=_no_extra)


@dataclass(frozen=True)
class Measured(_Record):
    """How measured data became a motion (:mod:`workbench.measure.fitting`).

    Parameters
    ----------
    source : str, optional
        ``"markers"`` or ``"poses"``.
    fit_residual : mapping of str to mapping, optional
        Markers: per segment, its ``markers`` (names), ``rms``, ``median``, ``max`` fit
        residual [m] and ``frames_without_pose``.
    frames_without_pose : mapping of str to int, optional
        Poses: per segment, the frames without a pose.
    filter : mapping of str to Any, optional
        The filter (``kind`` and its parameters, :func:`workbench.measure.filters.parse_filter`).
    min_rate : float, optional
        Fraction of the peak rotation rate below which validation excludes steps.
    frames : mapping of str to int, optional
        ``given``, ``used`` and ``excluded`` frames.
    gaps : mapping of str to tuple, optional
        Per segment, its gaps ``(t_first, t_last, frames)``.
    pieces : tuple of tuple, optional
        The contiguous pieces smoothed separately, ``(t_first, t_last, frames)`` each.
    piece_starts : tuple of int, optional
        Step of the trajectory at which each piece starts.
    dropped_pieces : tuple of tuple, optional
        Pieces too short for the filter, as ``pieces``.
    smoothing : mapping of str to tuple of mapping, optional
        Per segment and piece, the filter's parameters (empty without smoothing).
    marker_gaps : mapping of str to mapping, optional
        Markers: per segment and marker not always seen, its gaps ``(t_first, t_last,
        frames)`` (a pose may remain where three others are seen).
    clusters : mapping of str to mapping, optional
        Markers: per segment, the conditioning of its cluster and the rotation error it
        implies (:attr:`workbench.measure.PoseFit.clusters`).
    shared_markers : mapping of str to tuple of str, optional
        Markers named in more than one segment, and those segments.
    reading : mapping of str to Any, optional
        What the marker file's reader reported: ``file``, ``units``, ``notes``, and per
        marker its frames not seen by reason (:meth:`workbench.measure.MarkerData.reading`).
    warnings : tuple of str, optional
        The measurement warnings issued by the fit.
    extra : mapping of str to Any, optional
        Other entries, kept as read.
    """

    source: str | None = _entry(_read_str)
    fit_residual: Mapping[str, Any] | None = _entry(_read_object)
    frames_without_pose: Mapping[str, int] | None = _entry(_read_object)
    filter: Mapping[str, Any] | None = _entry(_read_object)
    min_rate: float | None = _entry(_read_float)
    frames: Mapping[str, int] | None = _entry(_read_object)
    gaps: Mapping[str, Any] | None = _entry(_read_object)
    pieces: tuple[Any, ...] | None = _entry(_read_json)
    piece_starts: tuple[int, ...] | None = _entry(_read_json)
    dropped_pieces: tuple[Any, ...] | None = _entry(_read_json)
    smoothing: Mapping[str, Any] | None = _entry(_read_object)
    marker_gaps: Mapping[str, Any] | None = _entry(_read_object)
    clusters: Mapping[str, Any] | None = _entry(_read_object)
    shared_markers: Mapping[str, Any] | None = _entry(_read_object)
    reading: Mapping[str, Any] | None = _entry(_read_object)
    warnings: tuple[str, ...] | None = _entry(_read_strs)
    extra: Mapping[str, Any] = field(default_factory=_no_extra)


#: The keys of the dict that are fields of :class:`Provenance` (or of its :class:`Loads`).
_KEYS = frozenset({
    "starts_at_assembly", "solver", "drive", "released_constraints", "exudyn_version",
    "segments", "gravity", "forces", "measured", "source", "recorded_by", "recording",
    "skipped", "integrity"})

#: The record fields of :class:`Provenance` and their types.
_RECORDS: tuple[tuple[str, Any], ...] = (
    ("drive", (SmoothStroke, FreeMotion)), ("loads", Loads), ("measured", Measured),
    ("solver", Solver), ("recording", Recording),
)


@dataclass(frozen=True)
class Provenance:
    """Where a trajectory comes from (module docstring: its dict).

    Parameters
    ----------
    starts_at_assembly : bool, default False
        Step 0 is the mechanism's assembled configuration (then checked by
        :class:`~workbench.motion.Trajectory`).
    drive : SmoothStroke or FreeMotion, optional
        The drive of a simulated run (:mod:`workbench.model.drives`); None: not known (a
        recorded, measured or hand-made motion).
    loads : Loads, optional
        Gravity and the names of the applied forces of a simulated run; None: not stored.
    measured : Measured, optional
        The fit and the filter of measured data; None: not measured.
    solver : Solver, optional
        Exudyn's settings of a simulated run.
    released_constraints : tuple of str, optional
        Rows released as redundant (of the first segment), ``"J4.tz"``.
    segments : tuple of Segment, optional
        The segments of a run re-posed along the way (None: one segment).
    exudyn_version : str, optional
    source : str, optional
        ``"exudyn user model"`` for a user's recorded run.
    recorded_by : str, optional
        How a user's run was recorded (``"sensors"``, ``"solution file"``).
    recording : Recording, optional
        How a user's run was sampled.
    skipped : tuple of str, optional
        Items of a user's Exudyn model skipped on import (loads, springs, ...).
    integrity : str, optional
        A note on what was not checked on reading (a format-version-1 file).
    extra : mapping of str to Any, optional
        Other entries, kept as given (JSON values).

    Raises
    ------
    TrajectoryError
        A field of the wrong type (the message names it).
    """

    starts_at_assembly: bool = False
    drive: SmoothStroke | FreeMotion | None = None
    loads: Loads | None = None
    measured: Measured | None = None
    solver: Solver | None = None
    released_constraints: tuple[str, ...] | None = None
    segments: tuple[Segment, ...] | None = None
    exudyn_version: str | None = None
    source: str | None = None
    recorded_by: str | None = None
    recording: Recording | None = None
    skipped: tuple[str, ...] | None = None
    integrity: str | None = None
    extra: Mapping[str, Any] = field(default_factory=_no_extra)

    def __post_init__(self) -> None:
        _read_bool(self.starts_at_assembly, "provenance.starts_at_assembly")
        for name, kind in _RECORDS:
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise _expected(f"provenance.{name}", _kind_name(kind), value)
        for name in ("released_constraints", "skipped"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _read_strs(value, f"provenance.{name}"))
        for name in ("exudyn_version", "source", "recorded_by", "integrity"):
            value = getattr(self, name)
            if value is not None:
                _read_str(value, f"provenance.{name}")
        if self.segments is not None:
            segments = tuple(self.segments)
            for k, s in enumerate(segments):
                if not isinstance(s, Segment):
                    raise _expected(f"provenance.segments[{k}]", "a Segment", s)
            object.__setattr__(self, "segments", segments)
        extra = frozen(dict(self.extra))
        reserved = sorted(set(extra) & (_KEYS - ({"forces"} if self.loads is None else set())))
        if reserved:
            raise TrajectoryError(
                f"provenance.extra: {reserved[0]!r} is a field of its own, not an extra entry")
        object.__setattr__(self, "extra", extra)

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready dict (module docstring), the ``metadata`` of the NPZ file.

        Returns
        -------
        dict of str to Any
        """
        out: dict[str, Any] = {"starts_at_assembly": self.starts_at_assembly}
        if self.solver is not None:
            out["solver"] = self.solver.to_dict()
        if self.drive is not None:
            out["drive"] = self.drive.to_dict()
        for name in ("released_constraints", "exudyn_version", "segments"):
            value = getattr(self, name)
            if value is not None:
                out[name] = plain(value)
        if self.loads is not None:
            out.update(self.loads.to_dict())
        if self.measured is not None:
            out["measured"] = self.measured.to_dict()
        for name in ("source", "recorded_by", "recording", "skipped", "integrity"):
            value = getattr(self, name)
            if value is not None:
                out[name] = plain(value)
        out.update(plain(self.extra))
        return out

    @classmethod
    def from_dict(cls, data: Any, where: str = "metadata") -> Provenance:
        """The provenance of a dict written by :meth:`to_dict` (or by an earlier version).

        Parameters
        ----------
        data : mapping of str to Any
            JSON values.
        where : str, default "metadata"
            Its place, for messages.

        Returns
        -------
        Provenance
            Keys it does not know in :attr:`extra`; ``forces`` without ``gravity`` too (no
            loads stored).

        Raises
        ------
        TrajectoryError
            Not an object, or an entry of the wrong type or structure (the message names
            ``where`` and the key, e.g. ``metadata.drive.duration: must be positive``).
        """
        if not isinstance(data, Mapping):
            raise _expected(where, "an object", data)
        rest = dict(data)
        values: dict[str, Any] = {}

        def take(key: str, read: Callable[[Any, str], Any]) -> None:
            value = rest.pop(key, None)  # null: as absent
            if value is not None:
                values[key] = read(value, f"{where}.{key}")

        if "starts_at_assembly" in rest:
            values["starts_at_assembly"] = _read_bool(rest.pop("starts_at_assembly"),
                                                      f"{where}.starts_at_assembly")
        try:
            take("drive", drive_from_dict)
        except TrajectoryError:
            raise
        except WorkbenchError as exc:
            raise TrajectoryError(str(exc)) from None
        if "gravity" in rest:
            values["loads"] = Loads.from_dict(
                {"gravity": rest.pop("gravity"), "forces": rest.pop("forces", None)}, where)
        take("measured", Measured.from_dict)
        take("solver", Solver.from_dict)
        take("recording", Recording.from_dict)
        take("segments", _read_segments)
        for key in ("released_constraints", "skipped"):
            take(key, _read_strs)
        for key in ("exudyn_version", "source", "recorded_by", "integrity"):
            take(key, _read_str)
        return cls(**values, extra=rest)


def _read_segments(value: Any, where: str) -> tuple[Segment, ...]:
    if not isinstance(value, list | tuple):
        raise _expected(where, "a list of segments", value)
    return tuple(Segment.from_dict(s, f"{where}[{k}]") for k, s in enumerate(value))


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(f"a {k.__name__}" for k in kinds)
