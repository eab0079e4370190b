"""Exudyn's rolling disc of a user's model, read as a rolling-disc joint of the mechanism.

:func:`read_rolling_disc` reads an ``ObjectJointRollingDisc`` (marker 0 on the ground,
marker 1 on the disc's body at the disc's centre, as ``mbs.AddObject(ObjectJointRollingDisc(
markerNumbers=[mGround, mDisc], constrainedAxes=[1, 1, 1], discRadius=r, ...))``) into a
joint of kind :data:`~workbench.model.joints.ROLLING` (its rows:
:mod:`workbench.kinematics.rows`, Rolling contact):

* the disc's centre is marker 1's position, its axis marker 1's frame times ``discAxis``
  (a unit vector, as Exudyn uses it), its radius ``discRadius``;
* the plane normal is marker 0's frame times ``planeNormal``; the joint frame has it as
  ``z`` (:func:`~workbench.model.joints.joint_frames`);
* Exudyn's rows are the velocity of the disc's contact point along the **global** axes
  flagged in ``constrainedAxes``, all at velocity level. ``[1, 1, 1]`` locks ``tx ty tz``
  of the joint frame (the same rows); a subset is imported when each flagged global axis is
  a column of the joint frame (the plane normal along a global axis): ``[1, 1, 0]`` with
  the normal along ``z`` is rolling without slip but free to lift off (``tx ty``), which
  adds one freedom to Exudyn's DOF count as to the mobility;
* Exudyn's rows never hold the disc on the plane at position level: a disc whose contact
  point is off marker 0's plane at the initial configuration rolls at that height
  (imported with the plane through its contact point, and a note in the warning).

Refused, naming the object and why: a plane on a moving body (Exudyn keeps its rows in
global axes whatever the plane body does, which no joint frame carried by that body
represents; Exudyn's own documentation marks the case untested), a disc axis parallel to
the plane normal, a non-unit ``discAxis`` or ``planeNormal``, a radius that is not positive,
a subset of ``constrainedAxes`` that mixes the contact's tangential and normal directions.
"""

from __future__ import annotations

import numpy as np

from workbench.bridge.import_reader import ImportState
from workbench.bridge.import_records import (
    POSITION_RTOL,
    End,
    RawJoint,
    default_name,
    fail,
    item_label,
    unique_name,
)
from workbench.errors import MechanismError
from workbench.model import GROUND, Joint
from workbench.model.joints import COMPONENTS, ROLLING, contact_point, joint_frames

__all__ = ["ROLLING_OBJECT", "read_rolling_disc"]

#: Exudyn's object type of a disc rolling without slip (``ObjectJointRollingDisc``).
ROLLING_OBJECT = "JointRollingDisc"


def _unit(value: object, i: int, key: str) -> np.ndarray:
    vec = np.asarray(value, dtype=float).ravel()
    if vec.shape != (3,) or not np.all(np.isfinite(vec)):
        raise fail(i, ROLLING_OBJECT, f"{key} must be 3 finite numbers, got {vec.tolist()}")
    if abs(float(np.linalg.norm(vec)) - 1.0) > 1e-9:
        raise fail(i, ROLLING_OBJECT, f"{key} {vec.tolist()} is not a unit vector (Exudyn "
                   "uses it as given)")
    return vec


def read_rolling_disc(state: ImportState, i: int, otype: str, obj: dict,
                      markers: list[int]) -> None:
    """An ``ObjectJointRollingDisc`` as a rolling-disc joint (module docstring).

    Parameters
    ----------
    state : ImportState
        The import: the raw joint, holding its made :class:`~workbench.model.Joint`, is
        appended to ``state.raw``; a note where the disc is off the plane; ``"... locks
        nothing"`` to the skipped items when no axis is constrained.
    i : int
        The object's number.
    otype : str
        :data:`ROLLING_OBJECT`.
    obj : dict
        The object's parameters (``mbs.GetObject(i)``).
    markers : list of int
        Its marker numbers.

    Raises
    ------
    ExudynImportError
        The cases of the module docstring, naming the object.
    """
    r = state.r
    if len(markers) != 2:
        raise fail(i, otype, f"expected 2 markers, got {markers}")
    ends = (r.end(markers[0], i, otype), r.end(markers[1], i, otype))
    plane, disc = ends
    if disc.body == GROUND:
        raise fail(i, otype, "marker 1 (the disc) is on the ground")
    if plane.body != GROUND:
        raise fail(i, otype, f"rolls on a moving body {plane.body!r} (marker 0): Exudyn keeps "
                   "a rolling disc's rows in global axes whatever the plane body does, which "
                   "no joint frame carried by that body represents; only a disc rolling on "
                   "the ground is imported")
    if disc.frame is None:
        raise fail(i, otype, "marker 1 must be a rigid marker (position and orientation)")
    axes = [int(a) for a in obj.get("constrainedAxes", [1, 1, 1])]
    if len(axes) != 3:
        raise fail(i, otype, f"constrainedAxes must have 3 flags, got {axes}")
    if not any(axes):
        r.skipped.append(item_label(i, otype) + " locks nothing")
        return
    radius = float(obj.get("discRadius", 0.0))
    if not np.isfinite(radius) or not radius > 0:
        raise fail(i, otype, f"discRadius must be positive, got {radius!r}")
    normal = (np.eye(3) if plane.frame is None else plane.frame) @ _unit(
        obj.get("planeNormal", [0.0, 0.0, 1.0]), i, "planeNormal")
    axis = disc.frame @ _unit(obj.get("discAxis", [1.0, 0.0, 0.0]), i, "discAxis")
    if abs(float(axis @ normal)) > 1 - 1e-9:
        raise fail(i, otype, f"its disc axis {np.round(axis, 12).tolist()} is parallel to the "
                   "plane normal: the disc has no contact point")
    frame = joint_frames(normal)
    if all(axes):
        locked = (0, 1, 2)
    else:  # each flagged global axis must be a column of the joint frame
        cols = []
        for k in (k for k in range(3) if axes[k]):
            match = [c for c in range(3) if abs(abs(float(frame[k, c])) - 1.0) <= 1e-12]
            if not match:
                raise fail(i, otype, f"constrainedAxes {axes} are global axes in Exudyn; with "
                           f"the plane normal {np.round(normal, 12).tolist()} along no global "
                           "axis they mix the contact's tangential and normal directions "
                           "(only [1, 1, 1] is imported then)")
            cols.append(match[0])
        locked = tuple(sorted(cols))
    point, _ = contact_point(disc.point, axis, normal, radius)
    height = float(normal @ (point - plane.point))
    if abs(height) > POSITION_RTOL * state.scale():
        state.notes.append(
            f"{item_label(i, otype)}: the disc's contact point is {height:.6g} m off the "
            "plane of marker 0 (Exudyn's velocity-level rows keep it there); imported with "
            "the plane through the contact point")
    name = obj["name"] if not default_name(obj, i) else f"joint{i}"
    name = unique_name(name, i, state.joint_names)
    try:
        joint = Joint(name, ROLLING, GROUND, disc.body, disc.point, axis=normal, axis2=axis,
                      radius=radius, locked=[COMPONENTS[c] for c in locked])
    except MechanismError as exc:
        raise fail(i, otype, str(exc)) from None
    raw_ends = (End(GROUND, point, frame), End(disc.body, disc.point, disc.frame))
    state.raw.append(RawJoint(i, otype, name, raw_ends, set(locked), frame, disc.frame,
                              point=disc.point, made=joint))
