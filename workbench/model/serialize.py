"""A mechanism as plain JSON data: the versioned description format (docs/description-format.md).

:func:`mechanism_to_dict` writes it (also inside every saved trajectory),
:func:`mechanism_from_dict` reads it strictly: an unknown key, a missing one or a value of
the wrong kind or shape is a :class:`~workbench.errors.DescriptionError` whose message names
the place, e.g. ``bodies[2].points: expected shape (K>=3, 3), got (2, 3)``. Every number is
within ±:data:`MAX_NUMBER` (an integer of 401 digits is refused, not overflowed; the
directions ``axis``, ``axis2`` only finite), the free
``parameters`` record is JSON data nested at most :data:`MAX_NESTING` deep
(:func:`check_parameters`), and a joint carries only the keys its kind uses (its record in
:mod:`workbench.model.joints`).

The top level::

    {"format": "workbench-mechanism", "version": 1, "name": ..., "input": ...,
     "input_range": [lo, hi], "input_value": ..., "parameters": {...}, "allow_free": false,
     "bodies": [...], "joints": [...]}

SI units throughout (m, kg, kg m², rad); every vector in the global frame of the assembled
configuration.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from workbench.checks import short_repr
from workbench.errors import DescriptionError, MechanismError
from workbench.model.joints import GENERIC, KINDS, ROLLING
from workbench.model.mechanism import MAX_BODIES, Body, Joint, Mechanism
from workbench.model.shape import DEFAULT_DENSITY, MAX_POLYGON_VERTICES, Shape

__all__ = ["FORMAT", "FORMAT_VERSION", "MAX_NUMBER", "MAX_NESTING", "mechanism_to_dict",
           "mechanism_from_dict", "check_parameters", "joint_keys"]

FORMAT = "workbench-mechanism"
"""The ``format`` field of a mechanism description."""

FORMAT_VERSION = 1
"""The ``version`` this code writes and the newest it reads."""

MAX_NUMBER = 1e150
"""Largest magnitude of a number in a description (docs/description-format.md, Limits), but
for the directions ``axis`` and ``axis2`` (only finite: they are normalised) and the free
``parameters`` (only finite): far beyond any quantity of a mechanism, and small enough that
sums, products and squares of two stay finite (an inertia tensor symmetrised, its norm taken
by the Exudyn model, a mass times a squared length)."""

MAX_NESTING = 20
"""Deepest nesting of lists and objects in the ``parameters`` record (docs/description-format.md,
Limits): the record is information only, and a bound keeps writing it (``export``, every saved
trajectory) away from the recursion limit."""

#: keys of each object: required ones first (True), then optional (False)
_TOP = {"format": False, "version": False, "name": False, "input": False,
        "input_range": False, "input_value": False, "parameters": False, "allow_free": False,
        "bodies": True, "joints": True}
_BODY = {"name": True, "points": True, "mass": False, "center_of_mass": False,
         "inertia": False, "shape": False, "density": False}
_JOINT = {"name": True, "kind": True, "parent": True, "child": True, "point": True,
          "axis": False, "axis2": False, "lead": False, "locked": False, "orientation": False,
          "radius": False}
#: shape kind -> (its constructor's fields, required ones)
_SHAPES: dict[str, dict[str, bool]] = {
    "polygon": {"vertices": True, "thickness": True},
    "box": {"centre": True, "size": True, "rotation": False},
    "cylinder": {"start": True, "end": True, "radius": True},
    "sphere": {"centre": True, "radius": True},
}


def joint_keys(kind: str) -> frozenset[str]:
    """The description keys a joint of ``kind`` uses, from its record.

    Parameters
    ----------
    kind : str
        A joint kind (:data:`~workbench.model.joints.KINDS`, or
        :data:`~workbench.model.joints.GENERIC`).

    Returns
    -------
    frozenset of str
        ``name kind parent child point axis locked`` for every kind; ``axis2`` for a kind
        whose frame is a cross (``frame_rule == "cross"``), ``lead`` for one with the helical
        row (``special_row == "helix"``), ``orientation`` for a generic joint, ``axis2``
        and ``radius`` for a rolling disc. An unknown
        kind uses all the keys (the joint refuses the kind itself).
    """
    keys = {"name", "kind", "parent", "child", "point", "axis", "locked"}
    record = KINDS.get(kind)
    if kind == GENERIC:
        keys.add("orientation")
    elif kind == ROLLING:
        keys.update(("axis2", "radius"))
    elif record is None:
        keys.update(_JOINT)
    else:
        if record.frame_rule == "cross":
            keys.add("axis2")
        if record.special_row == "helix":
            keys.add("lead")
    return frozenset(keys)


def _users_of(key: str) -> str:
    """The kinds that use ``key`` (for a message), e.g. ``"helical"``."""
    kinds = [k for k in (*KINDS, GENERIC) if key in joint_keys(k)]
    return " or ".join(kinds)


def check_parameters(value: Any, where: str = "parameters") -> None:
    """Refuse a ``parameters`` record that is not plain JSON data, without recursion.

    Parameters
    ----------
    value : object
        The record: objects with string keys, lists, strings, booleans, null and finite
        numbers (Python ints, floats and numpy scalars or arrays of them), nested at most
        :data:`MAX_NESTING` deep.
    where : str, default "parameters"
        The key path for the message.

    Raises
    ------
    DescriptionError
        The first value that breaks the rule, its key path named
        (``parameters.a[0]: nested deeper than 20 levels (MAX_NESTING)``).
    """
    stack: list[tuple[Any, str, int]] = [(value, where, 0)]
    while stack:
        item, at, depth = stack.pop()
        if isinstance(item, np.ndarray):
            if item.ndim + depth > MAX_NESTING:
                raise _fail(at, f"nested deeper than {MAX_NESTING} levels (MAX_NESTING)")
            if item.dtype.kind not in "biuf":
                raise _fail(at, f"expected JSON data, got an array of dtype {item.dtype}")
            if item.dtype.kind == "f" and not np.all(np.isfinite(item)):
                raise _fail(at, "numbers must be finite")
            continue
        if isinstance(item, (Mapping, list, tuple)):
            if depth >= MAX_NESTING:
                raise _fail(at, f"nested deeper than {MAX_NESTING} levels (MAX_NESTING)")
            if isinstance(item, Mapping):
                children = []
                for key, child in item.items():
                    if not isinstance(key, str):
                        raise _fail(at, f"keys must be strings, got {_shown(key)}")
                    label = f".{key}" if key.isidentifier() else f"[{_shown(key)}]"
                    children.append((child, at + label))
            else:
                children = [(child, f"{at}[{i}]") for i, child in enumerate(item)]
            stack.extend((c, a, depth + 1) for c, a in reversed(children))
        elif item is None or isinstance(item, (str, bool, np.bool_)):
            continue
        elif isinstance(item, (int, np.integer)):
            continue  # exact in JSON, whatever its size
        elif isinstance(item, (float, np.floating)):
            if not math.isfinite(float(item)):
                raise _fail(at, f"expected a finite number, got {_shown(item)}")
        else:
            raise _fail(at, f"expected JSON data (object, list, string, number, true, false "
                            f"or null), got {_type(item)}")


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _shape_to_dict(shape: Shape | None) -> dict[str, Any] | None:
    if shape is None:
        return None
    out: dict[str, Any] = {"kind": shape.kind}
    for name in _SHAPES[shape.kind]:
        value = getattr(shape, name, None)
        if value is not None:
            out[name] = _plain(value)
    return out


def mechanism_to_dict(mechanism: Mechanism) -> dict[str, Any]:
    """JSON-ready description of a mechanism, in the versioned format.

    Parameters
    ----------
    mechanism : Mechanism
        Any mechanism.

    Returns
    -------
    data : dict
        ``format``, ``version``, ``name``, ``input``, ``parameters``, ``bodies``,
        ``joints`` and, where set, ``input_range``, ``input_value``, ``allow_free``.
        Kinematic bodies (no masses) carry no ``mass`` / ``inertia``; a joint carries
        ``axis2``, ``lead``, ``locked`` and ``orientation`` only where its kind uses them
        (:func:`joint_keys`: a ``lead`` given to a revolute joint, which no row reads, is
        not written).
    """
    bodies = []
    for b in mechanism.bodies:
        entry: dict[str, Any] = {"name": b.name, "points": _plain(b.points)}
        if b.has_mass_properties:
            entry.update(mass=b.mass, center_of_mass=_plain(b.center_of_mass),
                         inertia=_plain(b.inertia))
        else:
            entry["center_of_mass"] = _plain(b.center_of_mass)
        if b.shape is not None:
            entry["shape"] = _shape_to_dict(b.shape)
            entry["density"] = b.density
        bodies.append(entry)
    joints = []
    for j in mechanism.joints:
        entry = {"name": j.name, "kind": j.kind, "parent": j.parent, "child": j.child,
                 "point": _plain(j.point), "axis": _plain(j.axis)}
        uses = joint_keys(j.kind)
        if j.axis2 is not None and "axis2" in uses:
            entry["axis2"] = _plain(j.axis2)
        if j.lead is not None and "lead" in uses:  # a lead given to another kind is unused
            entry["lead"] = j.lead
        if j.kind == ROLLING:
            entry["locked"] = list(j.locked)
            entry["radius"] = j.radius
        if j.kind == GENERIC:
            entry["locked"] = list(j.locked)
            entry["orientation"] = _plain(j.frame)
            del entry["axis"]  # the orientation's z column
        joints.append(entry)
    out: dict[str, Any] = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "name": mechanism.name,
        "input": mechanism.input,
        "parameters": _plain(mechanism.parameters),
        "bodies": bodies,
        "joints": joints,
    }
    if mechanism.input_range is not None:
        out["input_range"] = list(mechanism.input_range)
    if mechanism.input_value is not None:
        out["input_value"] = mechanism.input_value
    if mechanism.allow_free:
        out["allow_free"] = True
    return out


# ------------------------------------------------------------------------------ reading
def _fail(where: str, message: str) -> DescriptionError:
    return DescriptionError(f"{where}: {message}" if where else message)


def _shown(value: Any, limit: int = 60) -> str:
    """``short_repr`` that also shows an integer too long for ``repr`` (over 4300 digits)."""
    try:
        return short_repr(value, limit)
    except ValueError:
        return f"an integer of {int(value.bit_length() * math.log10(2)) + 1} digits"


def _type(value: Any) -> str:
    """The JSON name of a value's type, for a message."""
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
             int: "a number", float: "a number", type(None): "null"}
    return names.get(type(value), type(value).__name__)


def _object(data: Any, where: str, keys: Mapping[str, bool]) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise _fail(where, f"expected an object with keys {', '.join(keys)}, "
                           f"got {type(data).__name__}")
    unknown = [k for k in data if k not in keys]
    if unknown:
        raise _fail(where, f"unknown key {unknown[0]!r} (expected some of {', '.join(keys)})")
    for key, required in keys.items():
        if required and key not in data:
            raise _fail(where, f"missing key {key!r}")
    return dict(data)


def _text(value: Any, where: str, *, optional: bool = False) -> str | None:
    if value is None and optional:
        return None
    if not isinstance(value, str) or not value:
        raise _fail(where, f"expected a non-empty string, got {_shown(value)}")
    return value


def _name(value: Any) -> str:
    if not isinstance(value, str):
        raise _fail("name", f"expected a string, got {_shown(value)}")
    return value


def _number(value: Any, where: str, *, optional: bool = False) -> float | None:
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, f"expected a number, got {_shown(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the floats (e.g. 401 digits)
        number = math.inf
    if not abs(number) <= MAX_NUMBER:
        raise _fail(where, f"expected a finite number within ±{MAX_NUMBER:g}, got "
                           f"{_shown(value)}")
    return number


def _array(value: Any, where: str, shape: tuple[int | None, ...], text: str,
           *, min_rows: int = 0, optional: bool = False, bounded: bool = True
           ) -> np.ndarray | None:
    """A float array of ``shape`` (None: any length, at least ``min_rows``), entries finite
    and (``bounded``) within ±:data:`MAX_NUMBER`."""
    if value is None and optional:
        return None
    try:
        arr = np.array(value, dtype=float)
    except OverflowError:  # an integer beyond the floats (e.g. 401 digits)
        raise _fail(where, "numbers must be finite (an integer too large for a float)"
                    ) from None
    except (TypeError, ValueError):
        shown = _shown(value)
        raise _fail(where, f"expected numbers of shape {text}, got {shown}") from None
    ok = arr.ndim == len(shape) and all(
        s is None or n == s for n, s in zip(arr.shape, shape, strict=True)
    ) and (arr.ndim == 0 or arr.shape[0] >= min_rows)
    if not ok:
        raise _fail(where, f"expected shape {text}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise _fail(where, "values must be finite")
    if bounded and arr.size and float(np.abs(arr).max()) > MAX_NUMBER:
        raise _fail(where, f"numbers must be finite and within ±{MAX_NUMBER:g}")
    return arr


def _shape_from_dict(data: Any, where: str, body: str) -> Shape | None:
    """The shape at ``where`` of the body named ``body`` (named in a shape's own errors)."""
    if data is None:
        return None
    if not isinstance(data, Mapping) or "kind" not in data:
        raise _fail(where, f"expected an object with a 'kind' (one of {', '.join(_SHAPES)})")
    kind = data["kind"]
    if not isinstance(kind, str) or kind not in _SHAPES:
        raise _fail(f"{where}.kind", f"unknown shape kind {kind!r} (expected one of "
                                     f"{', '.join(_SHAPES)})")
    fields = _object(data, where, {"kind": True, **_SHAPES[kind]})
    kw: dict[str, Any] = {}
    for key in _SHAPES[kind]:
        if key not in fields:
            continue
        at = f"{where}.{key}"
        if key in ("thickness", "radius"):
            kw[key] = _number(fields[key], at)
        elif key == "vertices":
            count = len(fields[key]) if isinstance(fields[key], list) else 0
            if count > MAX_POLYGON_VERTICES:  # before converting a huge list
                raise _fail(at, f"body {body!r}: {count} vertices, more than a polygon shape "
                                f"may have ({MAX_POLYGON_VERTICES}, MAX_POLYGON_VERTICES)")
            kw[key] = _array(fields[key], at, (None, 3), "(P>=3, 3)", min_rows=3)
        elif key == "rotation":
            kw[key] = _array(fields[key], at, (3, 3), "(3, 3)", optional=True)
        else:
            kw[key] = _array(fields[key], at, (3,), "(3,)")
    try:
        return getattr(Shape, kind)(**kw)
    except MechanismError as exc:
        raise _fail(where, f"body {body!r}: {exc}") from None


def _body_from_dict(data: Any, where: str) -> Body:
    d = _object(data, where, _BODY)
    name = _text(d["name"], f"{where}.name")
    kw: dict[str, Any] = {
        "points": _array(d["points"], f"{where}.points", (None, 3), "(K>=3, 3)", min_rows=3),
        "mass": _number(d.get("mass"), f"{where}.mass", optional=True),
        "center_of_mass": _array(d.get("center_of_mass"), f"{where}.center_of_mass", (3,),
                                 "(3,)", optional=True),
        "inertia": _array(d.get("inertia"), f"{where}.inertia", (3, 3), "(3, 3)",
                          optional=True),
        "shape": _shape_from_dict(d.get("shape"), f"{where}.shape", name),
    }
    density = d.get("density")
    kw["density"] = DEFAULT_DENSITY if density is None else _number(density, f"{where}.density")
    try:
        return Body(name, **kw)
    except MechanismError as exc:
        raise _fail(where, str(exc)) from None


def _joint_from_dict(data: Any, where: str) -> Joint:
    d = _object(data, where, _JOINT)
    kw: dict[str, Any] = {
        key: _text(d[key], f"{where}.{key}") for key in ("name", "kind", "parent", "child")
    }
    uses = joint_keys(kw["kind"])
    for key, value in d.items():  # null stands for an absent key (files of older writers)
        if key not in uses and value is not None:
            raise _fail(f"{where}.{key}", f"joint {kw['name']!r}: a {kw['kind']} joint has no "
                                          f"{key} (only a {_users_of(key)} joint has)")
    kw["point"] = _array(d["point"], f"{where}.point", (3,), "(3,)")
    for key in ("axis", "axis2"):  # directions: any finite length, normalised by the joint
        kw[key] = _array(d.get(key), f"{where}.{key}", (3,), "(3,)", optional=True,
                         bounded=False)
    kw["lead"] = _number(d.get("lead"), f"{where}.lead", optional=True)
    kw["radius"] = _number(d.get("radius"), f"{where}.radius", optional=True)
    kw["orientation"] = _array(d.get("orientation"), f"{where}.orientation", (3, 3), "(3, 3)",
                               optional=True)
    if kw["orientation"] is not None and float(np.abs(kw["orientation"]).max()) > 1.0 + 1e-6:
        raise _fail(f"{where}.orientation", "not a rotation matrix (an entry beyond ±1)")
    locked = d.get("locked")
    if locked is not None:
        if not isinstance(locked, list) or not all(isinstance(x, str) for x in locked):
            raise _fail(f"{where}.locked", f"expected a list of component labels, got "
                                           f"{_shown(locked)}")
        kw["locked"] = tuple(locked)
    try:
        return Joint(**kw)
    except MechanismError as exc:
        raise _fail(where, str(exc)) from None


def mechanism_from_dict(data: Any) -> Mechanism:
    """Read a mechanism description (the versioned format of :func:`mechanism_to_dict`).

    Parameters
    ----------
    data : dict
        The parsed JSON. ``format`` and ``version`` may be omitted (then it is read as
        version 1); given, they must be ``FORMAT`` and at most ``FORMAT_VERSION``.

    Returns
    -------
    mechanism : Mechanism
        The mechanism, checked like one built in Python.

    Raises
    ------
    DescriptionError
        Unknown or missing keys, a key the joint's kind does not use (given, not null),
        values of the wrong kind, shape or range (numbers beyond ±:data:`MAX_NUMBER`, a
        polygon of more than :data:`~workbench.model.shape.MAX_POLYGON_VERTICES` vertices),
        ``parameters`` that are not JSON data or nested deeper than :data:`MAX_NESTING`, or
        a mechanism that does not hold together; the message names the place
        (``bodies[2].points: ...``, ``joints[0]: joint 'A': ...``).
    """
    d = _object(data, "", _TOP)
    fmt = d.get("format", FORMAT)
    if fmt != FORMAT:
        raise _fail("format", f"expected {FORMAT!r}, got {_shown(fmt)}")
    version = d.get("version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _fail("version", f"expected a positive integer, got {_shown(version)}")
    if version > FORMAT_VERSION:
        raise _fail("version", f"{_shown(version)} is newer than this workbench reads "
                               f"({FORMAT_VERSION}); update the workbench")
    for key in ("bodies", "joints"):
        if not isinstance(d[key], list):
            raise _fail(key, f"expected a list, got {type(d[key]).__name__}")
    if len(d["bodies"]) > MAX_BODIES or len(d["joints"]) > 4 * MAX_BODIES:
        raise _fail("bodies", f"{len(d['bodies'])} bodies and {len(d['joints'])} joints: more "
                              f"than a mechanism may have (MAX_BODIES = {MAX_BODIES})")
    bodies = [_body_from_dict(b, f"bodies[{i}]") for i, b in enumerate(d["bodies"])]
    joints = [_joint_from_dict(j, f"joints[{i}]") for i, j in enumerate(d["joints"])]
    params = d.get("parameters") or {}
    if not isinstance(params, Mapping):
        raise _fail("parameters", f"expected an object, got {type(params).__name__}")
    check_parameters(params)
    allow_free = d.get("allow_free", False)
    if not isinstance(allow_free, bool):
        raise _fail("allow_free", f"expected true or false, got {_shown(allow_free)}")
    input_range = d.get("input_range")
    if input_range is not None:
        input_range = tuple(_array(input_range, "input_range", (2,), "(2,)").tolist())
    try:
        return Mechanism(
            bodies, joints,
            input=_text(d.get("input"), "input", optional=True),
            name=_name(d.get("name", "")),
            parameters=params,
            input_range=input_range,
            input_value=_number(d.get("input_value"), "input_value", optional=True),
            allow_free=allow_free,
        )
    except MechanismError as exc:
        raise _fail("", str(exc)) from None
