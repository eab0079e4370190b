"""The records of an Exudyn import and the vocabulary its modules share.

Public records of what :func:`~workbench.bridge.importer.import_model` read
(:class:`ImportedNode`, :class:`ImportedDrive`, :class:`ImportedModel`), the object types
the importer knows and its tolerances, the working records of the import (a marker's
:class:`End`, a :class:`RawJoint` before its kind is decided, the :class:`Coordinate` a
coordinate marker measures, a :class:`CoordinateDrive`) and the message helpers (every
refusal names the object: :func:`item_label`, :func:`fail`). Exudyn is imported lazily.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.bridge.import_rates import RateFunction
from workbench.errors import ExudynImportError
from workbench.model import GROUND, Joint, Mechanism

__all__ = [
    "ImportedNode", "ImportedDrive", "ImportedModel", "RECORDER_SENSOR_PREFIX", "UNSUPPORTED",
    "RIGID_NODES",
]

#: Exudyn node types of 3D rigid bodies -> the rotation parametrisation's name.
RIGID_NODES: dict[str, str] = {
    "RigidBodyEP": "euler-parameters",
    "RigidBodyRxyz": "rxyz",
    "RigidBodyRotVecLG": "rotation-vector",
}
#: Exudyn's node type of 2D rigid bodies (``NodeRigidBody2D``: ``x, y, phi`` in the xy plane).
PLANAR_NODE = "RigidBody2D"
#: Node type of a kinematic tree's coordinates (``NodeGenericODE2``).
TREE_NODE = "GenericODE2"
#: Name prefix of the sensors :func:`workbench.bridge.record` adds (never listed as skipped).
RECORDER_SENSOR_PREFIX = "workbench-recorder:"
#: The values of ``unsupported``: refuse the model, or import the part that is understood.
UNSUPPORTED = ("error", "skip")
JOINT_OBJECTS = ("JointGeneric", "JointRevoluteZ", "JointPrismaticX", "JointSpherical")
POINT_BODIES = ("MassPoint", "MassPoint2D", "Mass1D", "RotationalMass1D")
#: Objects that exert forces but constrain nothing: skipped with the warning.
FORCE_ELEMENTS = (
    "ConnectorSpringDamper", "ConnectorCartesianSpringDamper", "ConnectorRigidBodySpringDamper",
    "ConnectorLinearSpringDamper", "ConnectorTorsionalSpringDamper",
    "ConnectorCoordinateSpringDamper", "ConnectorCoordinateSpringDamperExt",
    "ConnectorGravity", "ConnectorHydraulicActuatorSimple", "ConnectorReevingSystemSprings",
    "ConnectorRollingDiscPenalty", "GenericODE1",
)
FLEXIBLE = ("ANCF", "ALEANCF", "Beam", "FFRF", "GenericODE2")
#: Why known objects are refused (the real reason, for the message).
REASONS: dict[str, str] = {
    "ConnectorDistance": "a distance constraint between two points is no joint of the "
                         "workbench (it is a massless rod with spherical joints at both ends: "
                         "model the rod as a body)",
    "JointSliding2D": "a sliding joint along a flexible cable (no flexible bodies)",
    "JointSliding": "a sliding joint along a flexible beam (no flexible bodies)",
    "JointALEMoving2D": "a sliding joint along an ALE cable (no flexible bodies)",
}
#: Residual of a locked rotation (a cosine) above which the joint is held at an offset.
ROTATION_TOL = 1e-6
#: Residual of a locked translation, relative to the model's size.
POSITION_RTOL = 1e-6
#: Largest deviation from 1 of the norm of an Euler-parameter node's total parameters.
EP_NORM_TOL = 1e-8
#: Times at which offset user functions are evaluated to see whether they move [s].
PROBE_TIMES = (0.0, 0.13, 0.5, 1.0, 2.7)


@dataclass(frozen=True)
class ImportedNode:
    """The Exudyn node (or kinematic-tree link) of one imported body and its assembled state.

    Attributes
    ----------
    body : str
        The workbench body's name.
    object_number : int
        The ``ObjectRigidBody`` or ``ObjectRigidBody2D`` (or the ``ObjectKinematicTree``)'s
        number.
    node_number : int
        Its node's number (a tree's: its ``NodeGenericODE2``).
    node_type : str
        Exudyn's node type: a key of :data:`RIGID_NODES`, :data:`PLANAR_NODE` or
        :data:`TREE_NODE`.
    com_local : ndarray, shape (3,)
        Centre of mass in the node frame (a link's: in the link frame) [m].
    position : ndarray, shape (3,)
        Node position (a link's frame origin) at assembly (reference + initial coordinates)
        [m].
    rotation : ndarray, shape (3, 3)
        Node (link frame) rotation at assembly, global_from_node.
    link : int or None
        The link's number in its kinematic tree (None: a body on its own node).
    """

    body: str
    object_number: int
    node_number: int
    node_type: str
    com_local: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    link: int | None = None


@dataclass(frozen=True)
class ImportedDrive:
    """A drive of the user's model and the mechanism's input joint it moves.

    Attributes
    ----------
    object_number : int
        The driving object (an ``ObjectConnectorCoordinate`` or ``ObjectJointGeneric``).
    label : str
        ``"object 7 (ObjectConnectorCoordinate)"``.
    joint : str
        The host joint: the mechanism's ``input``.
    component : str
        The joint's driven component (``"rz"``, ``"tz"``, ...; a label of ``COMPONENTS``).
    rate : float or None
        The driven coordinate's constant rate [rad/s or m/s] (a velocity-level constraint
        with a constant ``offset``), in the joint's frame (child relative to parent); None
        when a user function prescribes it.
    velocity_level : bool
        Exudyn's ``velocityLevel`` of the constraint.
    rate_function : RateFunction or None
        The driven coordinate's rate at time ``t`` [rad/s or m/s], in the joint's frame, for
        every drive (constant, from the user's ``offsetUserFunction_t`` or the numerical
        derivative of its ``offsetUserFunction``; :mod:`workbench.bridge.import_rates`:
        ``rate_function.source`` says which, the module its accuracy).
    """

    object_number: int
    label: str
    joint: str
    component: str
    rate: float | None
    velocity_level: bool
    rate_function: RateFunction | None = None


@dataclass(frozen=True)
class ImportedModel:
    """What :func:`import_model` read.

    Attributes
    ----------
    mechanism : Mechanism
        The imported mechanism (of the imported part, if :attr:`partial`).
    nodes : tuple of ImportedNode
        One per body, in the mechanism's body order.
    skipped : tuple of str
        Items skipped because they do not constrain the kinematics, e.g.
        ``"object 5 (ObjectConnectorSpringDamper)"``.
    left_out : tuple of str
        Items that constrain the motion but were not imported (``unsupported="skip"``), each
        with its reason, e.g. ``"object 6 (ObjectConnectorDistance): a distance ..."``.
    notes : tuple of str
        Items imported with a caveat (a joint held at an offset), for the warning.
    drives : tuple of ImportedDrive
        The drive of the input (at most one).
    """

    mechanism: Mechanism
    nodes: tuple[ImportedNode, ...]
    skipped: tuple[str, ...] = field(default=())
    left_out: tuple[str, ...] = field(default=())
    notes: tuple[str, ...] = field(default=())
    drives: tuple[ImportedDrive, ...] = field(default=())

    @property
    def partial(self) -> bool:
        """Whether items that constrain the motion were left out (the mechanism, and its
        mobility, are those of the imported part)."""
        return bool(self.left_out)


@dataclass
class End:
    """One marker of a joint: the body it is on, its point and its frame (global)."""

    body: str
    point: np.ndarray
    frame: np.ndarray | None  # global_from_marker, None for a position marker


@dataclass
class RawJoint:
    """A joint as Exudyn defines it, before its kind is decided."""

    number: int
    otype: str
    name: str
    ends: tuple[End, End]
    locked: set[int]  # component indices 0-5
    frame0: np.ndarray  # joint frame F0 (global_from_joint)
    frame1: np.ndarray  # marker 1's frame F1
    driven: int | None = None  # component moved by an offset user function
    rate_function: RateFunction | None = None  # the driven component's rate at time t
    pitch: float | None = None  # helix coupling from a coordinate-vector constraint
    label: str = ""  # the objects it comes from, for messages
    point: np.ndarray | None = None  # joint point (default: marker 1's)
    made: Joint | None = None  # the joint itself, where its reader made it (a rolling disc)

    def __post_init__(self) -> None:
        self.label = self.label or item_label(self.number, self.otype)
        if self.point is None:
            self.point = self.ends[1].point


@dataclass
class Coordinate:
    """A scalar a coordinate marker measures, linearised at assembly: its rate is
    ``rho · omega_r + tau · v_r(point)``, the twist of ``body`` relative to ``base``."""

    base: str
    body: str  # GROUND: a ground coordinate (constant)
    rho: np.ndarray
    tau: np.ndarray
    point: np.ndarray
    value: float | None  # its value at assembly (position level), None: not read
    what: str  # e.g. "coordinate 0 of node 3", for messages


@dataclass
class CoordinateDrive:
    """A coordinate constraint that moves its coordinate (a motor or a prescribed motion)."""

    number: int
    otype: str
    coordinate: Coordinate
    rate: float | None  # rate of the measured coordinate (constant), None: a user function
    velocity_level: bool
    rate_function: RateFunction | None = None  # its rate at time t


def item_label(number: int, otype: str) -> str:
    """``"object 4 (ObjectJointGeneric)"``: how every message names an object."""
    return f"object {number} (Object{otype})"


def fail(number: int, otype: str, why: str) -> ExudynImportError:
    """The :class:`~workbench.errors.ExudynImportError` refusing object ``number``, why."""
    return ExudynImportError(f"{item_label(number, otype)}: {why}")


def rotation_of(node_type: str, params: np.ndarray) -> np.ndarray:
    """global_from_node of a rigid node from its total rotation parameters."""
    from exudyn import rigidBodyUtilities as rbu

    if node_type == "RigidBodyEP":
        ep = params / np.linalg.norm(params)
        return np.asarray(rbu.EulerParameters2RotationMatrix(ep), dtype=float)
    if node_type == "RigidBodyRxyz":
        return np.asarray(rbu.RotXYZ2RotationMatrix(params), dtype=float)
    return np.asarray(rbu.RotationVector2RotationMatrix(params), dtype=float)


def rotation_3x3(value: Any) -> np.ndarray:
    """A rotation (3, 3) from a 3x3 or 4x4 (homogeneous) array."""
    rot = np.asarray(value, dtype=float)
    if rot.shape == (4, 4):
        rot = rot[:3, :3]
    return rot.reshape(3, 3)


def ht_rotation(marker: dict) -> np.ndarray:
    """The rotation of a marker's ``localHT`` (identity if it has none), shape (3, 3)."""
    ht = marker.get("localHT")
    if ht is None:
        return np.eye(3)
    ht = np.asarray(ht, dtype=float)
    if ht.size == 0:
        return np.eye(3)
    return ht.reshape(4, 4)[:3, :3] if ht.size == 16 else np.eye(3)


def inertia_tensor(six: Any) -> np.ndarray:
    """Exudyn's ``[Jxx, Jyy, Jzz, Jyz, Jxz, Jxy]`` as a 3x3 tensor."""
    jxx, jyy, jzz, jyz, jxz, jxy = (float(v) for v in np.asarray(six, dtype=float).ravel())
    return np.array([[jxx, jxy, jxz], [jxy, jyy, jyz], [jxz, jyz, jzz]])


def user_function(value: Any) -> Any:
    """A user function as Exudyn reports it (0, a callable or ``{"function": f, ...}``), as
    a callable ``f(mbs, t, itemNumber, parameters)``, or None if there is none. An Exudyn
    symbolic user function (``exudyn.symbolic.UserFunction``, ``{"type": "Symbolic"}``) is
    called through its ``Evaluate``."""
    if isinstance(value, dict):
        value = value.get("function", 0)
    if value is None:
        return None
    if not callable(value) and callable(getattr(value, "Evaluate", None)):
        symbolic = value

        def evaluate(*args: Any) -> Any:
            return symbolic.Evaluate(*args)
        return evaluate
    if not callable(value) and not value:
        return None
    return value


def default_name(item: dict, number: int) -> bool:
    """Whether an item has Exudyn's default name (``""`` or ``object<N>``)."""
    name = item.get("name", "")
    return not name or name == f"object{number}"


def unique_name(name: str, number: int, used: set[str]) -> str:
    """``name``, or ``name_<number>`` (``..._<k>``) if it is taken or ``"ground"``; added to
    ``used``."""
    out = name
    if out == GROUND or out in used:
        out = f"{name}_{number}"
    k = 2
    while out in used or out == GROUND:
        out = f"{name}_{number}_{k}"
        k += 1
    used.add(out)
    return out


def ranges(numbers: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2, 5"``."""
    parts, start = [], None
    prev = None
    for n in sorted(numbers) + [None]:
        if start is None:
            start = prev = n
            continue
        if n is not None and n == prev + 1:
            prev = n
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        start = prev = n
    return ", ".join(parts)


def unit(k: int) -> np.ndarray:
    """The unit vector ``e_k``, shape (3,)."""
    e = np.zeros(3)
    e[k] = 1.0
    return e
