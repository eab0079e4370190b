"""Exudyn's joint objects of a user's model, read as joints of the mechanism.

:func:`read_joint` reads an ``ObjectJointRevoluteZ``, ``ObjectJointPrismaticX``,
``ObjectJointSpherical`` or ``ObjectJointGeneric`` (markers, frames, locked axes, an offset
user function that drives one component, a constant offset Exudyn holds:
:func:`offset_point`) into a :class:`~workbench.bridge.import_records.RawJoint`;
:func:`classify` and :func:`make_joint` decide its kind from the locked set and the frames
(the table in :mod:`workbench.bridge.importer`) and build the
:class:`~workbench.model.Joint`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from workbench.bridge.import_rates import RATE_STEP, RateFunction
from workbench.bridge.import_reader import ImportState
from workbench.bridge.import_records import (
    POSITION_RTOL,
    PROBE_TIMES,
    ROTATION_TOL,
    End,
    RawJoint,
    default_name,
    fail,
    item_label,
    rotation_3x3,
    unique_name,
    user_function,
)
from workbench.errors import ExudynImportError, MechanismError
from workbench.model import COMPONENTS, GENERIC, GROUND, Joint
from workbench.model.joints import KINDS, helical_kind, match_locked

__all__ = ["read_joint", "offset_point", "classify", "make_joint", "evaluate"]


def marker_frames(number: int, otype: str, obj: dict, ends: tuple[End, End],
                  need_frames: bool) -> tuple[np.ndarray, np.ndarray]:
    """The joint frame ``F0`` (marker 0's frame times ``rotationMarker0``) and marker 1's
    ``F1``, global_from_marker (identity for position markers unless frames are needed)."""
    if ends[0].frame is None or ends[1].frame is None:
        if need_frames:
            raise fail(number, otype, "needs rigid markers (position and orientation), got a "
                       "position marker")
        return np.eye(3), np.eye(3)
    f0 = ends[0].frame @ rotation_3x3(obj.get("rotationMarker0", np.eye(3)))
    f1 = ends[1].frame @ rotation_3x3(obj.get("rotationMarker1", np.eye(3)))
    return f0, f1


def evaluate(fn: Any, mbs: Any, number: int, otype: str, key: str, params: Any, size: int
              ) -> np.ndarray:
    """A user function's values at :data:`PROBE_TIMES`, shape (len(PROBE_TIMES), size)."""
    if not callable(fn):
        raise fail(number, otype, f"its {key} is not a Python function; it cannot be evaluated "
                   "to find what it moves")
    try:
        return np.array([np.asarray(fn(mbs, t, number, params), dtype=float).reshape(size)
                         for t in PROBE_TIMES])
    except Exception as exc:  # a user function we cannot evaluate here
        raise fail(number, otype, f"its {key} cannot be evaluated ({exc})") from None


def offset_driven(mbs: Any, number: int, otype: str, obj: dict) -> tuple[np.ndarray, int | None]:
    """Offset of a generic joint's user function at t = 0 and the component it moves."""
    fn = user_function(obj.get("offsetUserFunction", 0))
    if fn is None:
        return np.zeros(6), None
    params = np.asarray(obj.get("offsetUserFunctionParameters", np.zeros(6)), dtype=float)
    values = evaluate(fn, mbs, number, otype, "offsetUserFunction", params, 6)
    moving = np.flatnonzero(np.abs(values - values[0]).max(axis=0) > 0)
    if len(moving) > 1:
        raise fail(number, otype, "its offsetUserFunction moves several components "
                   f"({' '.join(COMPONENTS[c] for c in moving)}); one drive only")
    return values[0], (int(moving[0]) if len(moving) else None)


def rotation_residuals(locked: set[int], f0: np.ndarray, f1: np.ndarray) -> list[float]:
    """Exudyn's rotation constraints of a generic joint at assembly (0 when assembled)."""
    rot = sorted(c - 3 for c in locked if c >= 3)
    if len(rot) == 3:
        return [f0[:, 2] @ f1[:, 1], f0[:, 2] @ f1[:, 0], f0[:, 0] @ f1[:, 1]]
    if len(rot) == 2:
        (free,) = {0, 1, 2} - set(rot)
        return [f0[:, free] @ f1[:, k] for k in rot]
    if len(rot) == 1:
        a, b = sorted({0, 1, 2} - set(rot))
        return [f0[:, a] @ f1[:, b]]
    return []


def xyz_rotation(angles: np.ndarray) -> np.ndarray:
    """Exudyn's ``RotXYZ2RotationMatrix`` of Tait-Bryan angles (3,), shape (3, 3)."""
    from exudyn import rigidBodyUtilities as rbu

    return np.asarray(rbu.RotXYZ2RotationMatrix(angles), dtype=float)


def read_joint(state: ImportState, i: int, otype: str, obj: dict, markers: list[int]) -> None:
    """A joint object of the system as a raw joint (:attr:`ImportState.raw`)."""
    r = state.r
    if len(markers) != 2:
        raise fail(i, otype, f"expected 2 markers, got {markers}")
    ends = (r.end(markers[0], i, otype), r.end(markers[1], i, otype))
    if ends[0].body == ends[1].body:
        raise fail(i, otype, f"both markers are on the same body {ends[0].body!r}")
    axes = [int(a) for a in obj.get("constrainedAxes", [])]
    if otype == "JointRevoluteZ":
        locked = {0, 1, 2, 3, 4}
    elif otype == "JointPrismaticX":
        locked = {1, 2, 3, 4, 5}
    elif otype == "JointSpherical":
        locked = {k for k in range(3) if (axes + [1, 1, 1])[k]}
    else:
        if len(axes) != 6:
            raise fail(i, otype, f"constrainedAxes must have 6 flags, got {axes}")
        locked = {k for k in range(6) if axes[k]}
    if not locked:
        r.skipped.append(item_label(i, otype) + " locks nothing")
        return
    spherical = otype == "JointSpherical"
    f0, f1 = (np.eye(3), np.eye(3)) if spherical else marker_frames(
        i, otype, obj, ends, need_frames=True)
    offset, driven, rates = np.zeros(6), None, None
    if otype == "JointGeneric":
        offset, driven = offset_driven(state.mbs, i, otype, obj)
        if np.any(offset[3:] != 0.0):
            f0 = f0 @ xyz_rotation(offset[3:])
        if driven is not None and driven not in locked:
            driven = None  # moves a free component: no effect
        if driven is not None:
            rates = _generic_rates(state, i, obj, driven)
    point = offset_point(state, i, otype, obj, ends, locked, f0, f1, offset)
    name = obj["name"] if not default_name(obj, i) else f"joint{i}"
    state.raw.append(RawJoint(i, otype, unique_name(name, i, state.joint_names), ends, locked,
                              f0, f1, driven=driven, point=point, rate_function=rates))


def _generic_rates(state: ImportState, i: int, obj: dict, driven: int) -> RateFunction:
    """The rate of the component a generic joint's offsetUserFunction moves."""
    params = np.asarray(obj.get("offsetUserFunctionParameters", np.zeros(6)), dtype=float)
    fn_t = user_function(obj.get("offsetUserFunction_t", 0))
    if fn_t is not None:
        return RateFunction(fn_t, state.mbs, i, params, driven, 1.0, True,
                            "offsetUserFunction_t")
    return RateFunction(user_function(obj.get("offsetUserFunction", 0)), state.mbs, i, params,
                        driven, 1.0, False,
                        f"central difference of offsetUserFunction (h = {RATE_STEP:g} s)")

def offset_point(state: ImportState, i: int, otype: str, obj: dict, ends: tuple[End, End],
                 locked: set[int], f0: np.ndarray, f1: np.ndarray, offset: np.ndarray
                  ) -> np.ndarray:
    """The joint point, and the note of a joint held at an offset (module docstring)."""
    in_global = otype == "JointSpherical" or {0, 1, 2} <= locked
    diff = ends[1].point - ends[0].point
    gap = diff if in_global else f0.T @ diff - offset[:3]
    scale = state.scale()
    bad = [f"{COMPONENTS[k]} {gap[k]:.3g} m" for k in sorted(locked)
           if k < 3 and abs(gap[k]) > POSITION_RTOL * scale]
    turned = [v for v in rotation_residuals(locked, f0, f1) if abs(v) > ROTATION_TOL]
    said = []
    point = ends[1].point
    if bad:
        if user_function(obj.get("offsetUserFunction", 0)) is not None:
            raise fail(i, otype, "its markers do not meet with its offsetUserFunction's "
                       "offset at t = 0 (" + ", ".join(bad) + "); assemble the model "
                       "consistently")
        size = float(np.linalg.norm(diff))
        which = "marker 1's point"
        if ends[1].body == GROUND:
            point, which = ends[0].point, "marker 0's point (on the moving body)"
        elif ends[0].body != GROUND:
            dirs = [np.eye(3)[k] if in_global else f0[:, k] for k in sorted(locked) if k < 3]
            along = [abs(abs(float(d @ diff)) - size) <= 1e-9 * size for d in dirs]
            if len(dirs) != 1 or not all(along):
                held = (f"Exudyn's index-2 solver keeps marker 1 at that offset from marker "
                        f"0 in fixed global directions (it does not turn with "
                        f"{ends[0].body!r}: the marker points' velocities are held equal), "
                        "its index-3 solver closes the gap in the first step; neither is a "
                        "joint at the initial configuration" if in_global else
                        "Exudyn keeps marker 1 at that offset from marker 0, which depends "
                        "on the parent's rotation and is no joint")
                raise fail(i, otype, f"its markers are {size:.3g} m apart ("
                           + ", ".join(bad) + f") on two moving bodies ({ends[0].body!r}, "
                           f"{ends[1].body!r}): {held}; let the markers meet")
        said.append(f"its markers are {size:.3g} m apart at the initial configuration ("
                    f"{', '.join(bad)}); imported as a joint at {which}")
    if turned:
        said.append(f"its markers' frames are turned against each other (rotation "
                    f"constraint {max(turned, key=abs):.3g}); imported with marker 0's frame")
    if said:
        state.notes.append(f"{item_label(i, otype)}: " + "; ".join(said) + " (Exudyn's index-2 "
                           "solver keeps this offset, its index-3 solver closes it in the "
                           "first step)")
    return point



def classify(raw: RawJoint) -> tuple[str, np.ndarray, np.ndarray | None]:
    """(kind, axis, axis2) of a raw joint from its locked set and frames (module table)."""
    f0, f1 = raw.frame0, raw.frame1
    locked = raw.locked - ({raw.driven} if raw.driven is not None else set())
    rot = {c - 3 for c in locked if c >= 3}
    if raw.otype == "JointSpherical":
        match = match_locked(locked)
        return (match[0] if match and not rot else GENERIC), f0[:, 2], None
    match = match_locked(locked)
    if match is None:
        return GENERIC, f0[:, 2], None
    kind, k = match
    if KINDS[kind].frame_rule == "cross":  # the free axes: the smaller on marker 0
        a, b = sorted({0, 1, 2} - rot)
        return kind, f0[:, a], f1[:, b]
    return kind, f0[:, k], None


def make_joint(raw: RawJoint) -> Joint:
    """The :class:`~workbench.model.Joint` of a raw joint (its kind from :func:`classify`;
    a helix coupling makes it helical); a refusal names the object."""
    kind, axis, axis2 = classify(raw)
    parent, child = raw.ends[0].body, raw.ends[1].body
    point = raw.point
    try:
        if raw.pitch is not None:
            helical = helical_kind(kind)
            if helical is None:
                raise ExudynImportError(
                    f"{raw.label}: a helix coupling on a {kind} joint; only a cylindrical "
                    "joint with a helix is a helical joint")
            return Joint(raw.name, helical, parent, child, point, axis=axis,
                         lead=2 * math.pi * raw.pitch)
        if kind in KINDS and KINDS[kind].frame_rule == "cross":
            axis2 = axis2 - axis * float(axis2 @ axis)
            return Joint(raw.name, kind, parent, child, point, axis=axis,
                         axis2=axis2 / np.linalg.norm(axis2))
        if kind == GENERIC:
            rot = sorted(c - 3 for c in raw.locked if c >= 3)
            if len(rot) == 1 and raw.otype != "JointSpherical":
                a, b = sorted({0, 1, 2} - set(rot))
                cross = np.cross(raw.frame0[:, a], raw.frame1[:, b])
                if abs(abs(float(cross @ raw.frame0[:, rot[0]])) - 1) > 1e-9:
                    raise ExudynImportError(
                        f"{raw.label}: its one locked rotation is about marker 0's and marker "
                        "1's free axes' normal, which is not a frame axis of marker 0 (the "
                        "markers' frames differ); give both markers the same frame")
            labels = tuple(COMPONENTS[c] for c in sorted(raw.locked))
            return Joint(raw.name, GENERIC, parent, child, point, locked=labels,
                         orientation=raw.frame0)
        return Joint(raw.name, kind, parent, child, point, axis=axis)
    except MechanismError as exc:
        if isinstance(exc, ExudynImportError):
            raise
        raise ExudynImportError(f"{raw.label}: {exc}") from None

