"""Reading a user's Exudyn system: its bodies, markers and the coordinates markers measure.

:class:`SystemReader` reads the item dictionaries of a ``MainSystem`` (nothing is changed):
the ground objects and nodes, the rigid bodies with their nodes at the assembled
configuration (:class:`~workbench.bridge.import_records.ImportedNode`), mass points and
bodies it does not import; a joint's marker as an
:class:`~workbench.bridge.import_records.End`, a coordinate marker as the
:class:`~workbench.bridge.import_records.Coordinate` (a row of one body's twist) it measures.
:class:`ImportState` is one import's working state, shared by the joint
(:mod:`workbench.bridge.import_joints`) and constraint
(:mod:`workbench.bridge.import_constraints`) readers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from workbench.bridge.import_records import (
    EP_NORM_TOL,
    FLEXIBLE,
    PLANAR_NODE,
    POINT_BODIES,
    RIGID_NODES,
    TREE_NODE,
    Coordinate,
    CoordinateDrive,
    End,
    ImportedDrive,
    ImportedNode,
    RawJoint,
    default_name,
    fail,
    ht_rotation,
    inertia_tensor,
    item_label,
    ranges,
    rotation_3x3,
    rotation_of,
    unique_name,
    unit,
)
from workbench.bridge.import_trees import TreeSpec, read_tree, tree_motion
from workbench.errors import ExudynImportError
from workbench.model import GROUND

__all__ = ["SystemReader", "ImportState", "body_kind", "grouped", "POINT_KINDS", "FORCE_ALIASES"]

#: Force elements Exudyn reports under another type than their item's name (an
#: ``ObjectConnectorHydraulicActuatorSimple`` is ``"HydraulicActuatorSimple"`` in
#: ``mbs.GetObject``): skipped like those of
#: :data:`~workbench.bridge.import_records.FORCE_ELEMENTS`.
FORCE_ALIASES = ("HydraulicActuatorSimple",)
#: What the bodies of ``import_records.POINT_BODIES`` (objects on point nodes) are, for messages.
POINT_KINDS: dict[str, str] = {
    "MassPoint": "a mass point",
    "MassPoint2D": "a mass point",
    "Mass1D": "a 1D mass (one coordinate along a fixed axis)",
    "RotationalMass1D": "a 1D rotor (one rotation coordinate about a fixed axis)",
}


def body_kind(otype: str) -> str | None:
    """What an Exudyn body the importer does not read is (``"a mass point"``, ``"a flexible
    body"``, ...), for messages; None for other object types."""
    if otype in POINT_KINDS:
        return POINT_KINDS[otype]
    if otype.startswith("GenericODE2"):
        return "a generic ODE2 object (equations of the user's, not a rigid body)"
    if otype.startswith(FLEXIBLE):
        return "a flexible body (it deforms)"
    return None


def grouped(word: str, items: list[tuple[int, str]]) -> list[str]:
    """Item numbers with their types as message parts, a run of consecutive numbers of one
    type as one part: ``[(0, "LoadForceVector")]`` -> ``["load 0 (LoadForceVector)"]``,
    ``[(0, "LoadMassProportional"), (1, ...), (2, ...)]`` -> ``["loads 0-2
    (LoadMassProportional)"]`` (``word`` = ``"load"``)."""
    out: list[str] = []
    start = 0
    for k in range(1, len(items) + 1):
        if k == len(items) or items[k][1] != items[k - 1][1] or items[k][0] != items[k - 1][0] + 1:
            first, last, kind = items[start][0], items[k - 1][0], items[start][1]
            out.append(f"{word} {first} ({kind})" if first == last else
                       f"{word}s {first}-{last} ({kind})")
            start = k
    return out


class SystemReader:
    """Reads one MainSystem (item dictionaries only; nothing is changed)."""

    def __init__(self, mbs: Any) -> None:
        sd = mbs.systemData
        self.mbs = mbs
        self.objects = [mbs.GetObject(i) for i in range(sd.NumberOfObjects())]
        self.nodes = [mbs.GetNode(i) for i in range(sd.NumberOfNodes())]
        self.markers = [mbs.GetMarker(i) for i in range(sd.NumberOfMarkers())]
        self.loads = [mbs.GetLoad(i) for i in range(sd.NumberOfLoads())]
        self.sensors = [mbs.GetSensor(i) for i in range(sd.NumberOfSensors())]
        self.skipped: list[str] = []
        self.used_markers: set[int] = set()
        self.body_names: set[str] = set()
        self.bodies: dict[int, ImportedNode] = {}  # object number -> node info
        self.by_name: dict[str, ImportedNode] = {}
        self.node_body: dict[int, int] = {}  # rigid node -> object number
        self.grounds: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # object -> (R, p)
        self.point_bodies: dict[int, str] = {}  # mass points etc.: object -> type
        self.point_nodes: dict[int, int] = {}  # their nodes -> object
        self.other_bodies: dict[int, str] = {}  # bodies not imported: object -> type
        #: body -> (mass, centre of mass, inertia about it, global); None: a kinematic body
        self.mass: dict[str, tuple[float | None, np.ndarray, np.ndarray | None]] = {}
        self.planar: set[str] = set()  # the 2D bodies (they move in the xy plane)
        self.trees: dict[int, TreeSpec] = {}  # kinematic trees: object -> geometry
        self.links: dict[tuple[int, int], ImportedNode] = {}  # (tree object, link) -> link
        self.tree_nodes: dict[int, int] = {}  # a tree's NodeGenericODE2 -> its object
        self.tree_joints: list[RawJoint] = []  # the joints of the trees' links
        self._owners: dict[int, int] | None = None  # node -> first object on it (messages)
        #: whether the system is assembled (its initial state is Exudyn's, node_coordinates)
        self.assembled = bool(getattr(mbs, "systemIsConsistent", False))
        self.moved_nodes: list[int] = []  # nodes whose initial state differs from their items

    # ---------------------------------------------------------------- node states
    def node_coordinates(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(reference, initial) coordinates of node n.

        The initial coordinates are those Exudyn's solvers start from: of an assembled system
        (``mbs.systemIsConsistent``) its initial state (``systemData``, configuration
        ``Initial``), which a script may have set after ``Assemble()`` (a static pre-solve,
        an inverse-kinematics solution: ``SetODE2Coordinates(..., configuration=Initial)``);
        else the node's ``initialCoordinates``. Nodes whose two differ are listed in
        :attr:`moved_nodes`."""
        node = self.nodes[n]
        ref = np.asarray(node["referenceCoordinates"], dtype=float).ravel()
        init = np.broadcast_to(np.asarray(node.get("initialCoordinates", 0.0), dtype=float),
                               ref.shape).copy()
        if self.assembled and ref.size:
            import exudyn as exu

            try:
                state = np.asarray(self.mbs.GetNodeOutput(
                    n, variableType=exu.OutputVariableType.Coordinates,
                    configuration=exu.ConfigurationType.Initial), dtype=float).ravel()
            except Exception:  # a node without coordinates of its own
                state = None
            if state is not None and state.shape == ref.shape:
                if not np.array_equal(state, init) and n not in self.moved_nodes:
                    self.moved_nodes.append(n)
                init = state
        return ref, init

    # ---------------------------------------------------------------- bodies
    def read_bodies(self, refuse: Any) -> None:
        """Read every body; ``refuse(exc)`` is called with the refusal of a body not read
        (flexible bodies once per object type: ``objects 0-78 (ObjectANCFCable2D): ...``)."""
        flexible: dict[str, list[int]] = {}
        for i, obj in enumerate(self.objects):
            otype = obj["objectType"]
            try:
                if otype == "Ground":
                    rot = rotation_3x3(obj.get("referenceRotation", np.eye(3)))
                    pos = np.asarray(obj.get("referencePosition", np.zeros(3)), dtype=float)
                    self.grounds[i] = (rot, pos)
                elif otype == "RigidBody":
                    self._rigid_body(i, obj)
                elif otype == "RigidBody2D":
                    self._rigid_body_2d(i, obj)
                elif otype in POINT_BODIES:
                    self.point_bodies[i] = otype
                    self.point_nodes[int(obj["nodeNumber"])] = i
                elif otype == "KinematicTree":
                    self._kinematic_tree(i, obj)
                elif otype.startswith(FLEXIBLE):
                    self.other_bodies[i] = otype
                    flexible.setdefault(otype, []).append(i)
            except ExudynImportError as exc:
                refuse(exc)
        for otype, numbers in flexible.items():
            label = (item_label(numbers[0], otype) if len(numbers) == 1 else
                     f"objects {ranges(numbers)} (Object{otype})")
            refuse(ExudynImportError(f"{label}: flexible or generic bodies cannot be "
                                     f"represented as a rigid-body mechanism "
                                     f"({body_kind(otype)})"))

    def _node_of(self, i: int, n: int, otype: str, accepted: Any, what: str,
                 exclusive: bool = True) -> dict:
        """Node ``n`` of object ``i`` (an ``otype``), refused naming both unless its type is
        in ``accepted`` (``what`` says what it must be) and, with ``exclusive``, no other
        body sits on it."""
        node = self.nodes[n] if 0 <= n < len(self.nodes) else None
        if node is None or node["nodeType"] not in accepted:
            self.other_bodies[i] = otype
            kind = "none" if node is None else f"Node{node['nodeType']}"
            raise fail(i, otype, f"its node {n} ({kind}) is not {what}")
        if exclusive and n in self.node_body:
            self.other_bodies[i] = otype
            raise fail(i, otype, f"node {n} already carries object {self.node_body[n]}")
        return node

    def _body_name(self, obj: dict, i: int, default: str) -> str:
        """The object's own name, else ``default`` (with its number), made unique."""
        name = obj["name"] if not default_name(obj, i) else f"{default}{i}"
        return unique_name(name, i, self.body_names)

    def _add_body(self, info: ImportedNode) -> None:
        """Register a body read from its node."""
        self.bodies[info.object_number] = info
        self.by_name[info.body] = info
        self.node_body[info.node_number] = info.object_number

    def _rigid_body(self, i: int, obj: dict) -> None:
        otype = "RigidBody"
        n = int(obj["nodeNumber"])
        node = self._node_of(i, n, otype, RIGID_NODES, "a 3D rigid-body node")
        ref, init = self.node_coordinates(n)
        q = ref + init
        if node["nodeType"] == "RigidBodyEP" and abs(np.linalg.norm(q[3:]) - 1) > EP_NORM_TOL:
            self.other_bodies[i] = otype
            raise fail(i, otype, f"the Euler parameters of its node {n} (reference + initial "
                       f"coordinates) have norm {np.linalg.norm(q[3:]):.9g}, not 1: Exudyn "
                       "starts from a matrix that is no rotation; give initial coordinates "
                       "that keep the norm (e.g. CreateRigidBody(initialRotationMatrix=...))")
        name = self._body_name(obj, i, "body")
        pos, rot = q[:3].copy(), rotation_of(node["nodeType"], q[3:])
        com_local = np.asarray(obj.get("centerOfMass", np.zeros(3)), dtype=float).reshape(3)
        mass = float(obj["mass"])
        j_ref = inertia_tensor(obj["inertia"])
        c = com_local
        j_com = j_ref - mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
        inertia = rot @ j_com @ rot.T
        self.mass[name] = (mass, pos + rot @ c, 0.5 * (inertia + inertia.T))
        self._add_body(ImportedNode(name, i, n, node["nodeType"], com_local, pos, rot))

    def _rigid_body_2d(self, i: int, obj: dict) -> None:
        """A 2D rigid body: its node's ``x, y, phi`` (reference + initial) in the xy plane;
        a kinematic body (Exudyn gives its inertia about z only) with its centre of mass."""
        otype = "RigidBody2D"
        n = int(obj["nodeNumber"])
        self._node_of(i, n, otype, (PLANAR_NODE,), "a NodeRigidBody2D")
        ref, init = self.node_coordinates(n)
        x, y, phi = (float(v) for v in ref + init)
        c, s = np.cos(phi), np.sin(phi)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        pos = np.array([x, y, 0.0])
        com_local = np.zeros(3)
        com_local[:2] = np.asarray(obj.get("centerOfMass", np.zeros(2)), dtype=float).ravel()[:2]
        name = self._body_name(obj, i, "body")
        self.mass[name] = (None, pos + rot @ com_local, None)
        self._add_body(ImportedNode(name, i, n, PLANAR_NODE, com_local, pos, rot))
        self.planar.add(name)

    def _kinematic_tree(self, i: int, obj: dict) -> None:
        """A kinematic tree: one body per link at the assembled joint coordinates, one
        revolute or prismatic joint per link to its parent link (or the ground)."""
        otype = "KinematicTree"
        try:
            spec = read_tree(i, obj)
        except ExudynImportError:
            self.other_bodies[i] = otype
            raise
        n = spec.node_number
        self._node_of(i, n, otype, (TREE_NODE,), "a NodeGenericODE2", exclusive=False)
        ref, init = self.node_coordinates(n)
        if ref.size != spec.n_links:
            self.other_bodies[i] = otype
            raise fail(i, otype, f"its node {n} has {ref.size} coordinates for "
                       f"{spec.n_links} links")
        pos, rot, _, _ = tree_motion(spec, ref + init)
        base = obj["name"] if not default_name(obj, i) else f"tree{i}"
        names = []
        for k in range(spec.n_links):
            name = unique_name(f"{base}_link{k}", i, self.body_names)
            names.append(name)
            r_k = rot[0, k]
            com = pos[0, k] + r_k @ spec.coms[k]
            inertia = r_k @ spec.inertias[k] @ r_k.T
            self.mass[name] = (float(spec.masses[k]), com, 0.5 * (inertia + inertia.T))
            info = ImportedNode(name, i, n, TREE_NODE, spec.coms[k].copy(), pos[0, k].copy(),
                                r_k.copy(), link=k)
            self.links[i, k] = info
            self.by_name[name] = info
        for k in range(spec.n_links):
            p = spec.parents[k]
            parent = GROUND if p < 0 else names[p]
            frame = rot[0, k]
            a = spec.axes[k]
            locked = set(range(6)) - {3 + a if spec.revolute[k] else a}
            point = pos[0, k] if spec.revolute[k] else (
                pos[0, k] - float(ref[k] + init[k]) * frame[:, a])  # the joint frame's origin
            ends = (End(parent, point, frame), End(names[k], point, frame))
            self.tree_joints.append(RawJoint(
                i, otype, f"{base}_joint{k}", ends, locked, frame, frame, point=point,
                label=f"link {k} of {item_label(i, otype)}"))
        self.trees[i] = spec
        self.tree_nodes[n] = i

    def imported_nodes(self) -> list[ImportedNode]:
        """Every imported body's node (a tree's links in link order), by object number."""
        single = [(k, 0, info) for k, info in self.bodies.items()]
        links = [(k, link, info) for (k, link), info in self.links.items()]
        return [info for _, _, info in sorted(single + links, key=lambda x: x[:2])]

    # ---------------------------------------------------------------- markers
    def _body_pose(self, b: int, m: int, number: int, otype: str
                   ) -> tuple[str, np.ndarray, np.ndarray]:
        """(name, rotation, position) of the body (or ground object) b of marker m."""
        if b in self.grounds:
            rot, pos = self.grounds[b]
            return GROUND, rot, pos
        if b in self.bodies:
            info = self.bodies[b]
            return info.body, info.rotation, info.position
        raise fail(number, otype, f"marker {m} is on object {b} ({self.object_what(b)}), "
                   "which is not an imported rigid body or the ground")

    def object_what(self, b: int) -> str:
        """The type of object b and what it is (``"ObjectANCFCable2D: a flexible body
        (it deforms)"``), for messages."""
        if not 0 <= b < len(self.objects):
            return "missing"
        otype = self.objects[b]["objectType"]
        kind = body_kind(otype)
        if kind is None and b in self.other_bodies:
            kind = "refused on its own"
        return f"Object{otype}" + (f": {kind}" if kind else "")

    def end(self, m: int, number: int, otype: str) -> End:
        """The body, point and frame of marker m of joint ``number``."""
        if not 0 <= m < len(self.markers):
            raise fail(number, otype, f"marker {m} does not exist")
        self.used_markers.add(m)
        marker = self.markers[m]
        mtype = marker["markerType"]
        if mtype in ("BodyRigid", "BodyPosition"):
            b = int(marker["bodyNumber"])
            local = np.asarray(marker.get("localPosition", np.zeros(3)), dtype=float)
            rm = ht_rotation(marker) if mtype == "BodyRigid" else None
            name, rot, pos = self._body_pose(b, m, number, otype)
            frame = None if rm is None else rot @ rm
            return End(name, pos + rot @ local, frame)
        if mtype == "KinematicTreeRigid":
            b, link = int(marker["objectNumber"]), int(marker["linkNumber"])
            if (b, link) not in self.links:
                raise fail(number, otype, f"marker {m} is on link {link} of object {b}, which "
                           "is not a link of an imported kinematic tree")
            info = self.links[b, link]
            local = np.asarray(marker.get("localPosition", np.zeros(3)), dtype=float)
            return End(info.body, info.position + info.rotation @ local,
                       info.rotation @ ht_rotation(marker))
        if mtype in ("NodeRigid", "NodePosition"):
            n = int(marker["nodeNumber"])
            node = self.nodes[n] if 0 <= n < len(self.nodes) else None
            if node is not None and node["nodeType"] == "PointGround":
                pos = np.asarray(node["referenceCoordinates"], dtype=float)
                return End(GROUND, pos, np.eye(3) if mtype == "NodeRigid" else None)
            if n in self.node_body:
                info = self.bodies[self.node_body[n]]
                frame = info.rotation @ ht_rotation(marker) if mtype == "NodeRigid" else None
                return End(info.body, info.position.copy(), frame)
            raise fail(number, otype, f"marker {m} is on node {n} ({self.node_what(n)}), "
                       "which is not the node of an imported rigid body or the ground")
        on = ""
        if "bodyNumber" in marker:
            b = int(marker["bodyNumber"])
            on = f" on object {b} ({self.object_what(b)})"
        raise fail(number, otype, f"marker {m} (Marker{mtype}){on} is not supported for a "
                   "joint (a body or node marker of a rigid body or the ground)")

    def node_what(self, n: int) -> str:
        """The type of node n and the object it belongs to (a mass point, a flexible body,
        ...), for messages: ``"NodePoint2DSlope1 of object 3, ObjectANCFCable2D: a flexible
        body (it deforms)"``."""
        node = self.nodes[n] if 0 <= n < len(self.nodes) else None
        if node is None:
            return "missing"
        if self._owners is None:
            self._owners = {}
            for b, obj in enumerate(self.objects):
                numbers = ([obj["nodeNumber"]] if "nodeNumber" in obj else []) + list(
                    obj.get("nodeNumbers", []))
                for k in numbers:
                    self._owners.setdefault(int(k), b)
        b = self.point_nodes.get(n, self._owners.get(n))
        if b is None:
            return f"Node{node['nodeType']}"
        return f"Node{node['nodeType']} of object {b}, {self.object_what(b)}"

    def coordinate(self, m: int, number: int, otype: str) -> Coordinate:
        """What coordinate marker m of constraint ``number`` measures (module docstring)."""
        if not 0 <= m < len(self.markers):
            raise fail(number, otype, f"marker {m} does not exist")
        self.used_markers.add(m)
        marker = self.markers[m]
        mtype = marker["markerType"]
        zero = np.zeros(3)
        if mtype in ("NodeCoordinate", "NodeRotationCoordinate"):
            rotation = mtype == "NodeRotationCoordinate"
            n = int(marker["nodeNumber"])
            k = int(marker["rotationCoordinate" if rotation else "coordinate"])
            node = self.nodes[n] if 0 <= n < len(self.nodes) else None
            what = f"{'rotation ' if rotation else ''}coordinate {k} of node {n}"
            if node is not None and node["nodeType"] == "PointGround":
                return Coordinate(GROUND, GROUND, zero, zero, zero, 0.0, f"ground node {n}")
            if n in self.tree_nodes and not rotation:
                return self._tree_coordinate(n, k, m, number, otype, what)
            if n not in self.node_body:
                raise fail(number, otype, f"marker {m} measures {what} ({self.node_what(n)}), "
                           "which is not the node of an imported rigid body or the ground")
            info = self.bodies[self.node_body[n]]
            ref, init = self.node_coordinates(n)
            if rotation:
                from exudyn import rigidBodyUtilities as rbu

                if not 0 <= k < 3:
                    raise fail(number, otype, f"marker {m}: rotationCoordinate {k} is not 0, 1 "
                               "or 2")
                angle = float(np.asarray(rbu.RotationMatrix2RotXYZ(info.rotation))[k])
                return Coordinate(GROUND, info.body, unit(k), zero, info.position, angle,
                                  what)
            if node["nodeType"] == PLANAR_NODE and k == 2:  # phi: its rate is omega_z
                return Coordinate(GROUND, info.body, unit(2), zero, info.position,
                                  float(init[k]), what)
            if 0 <= k < 3:
                return Coordinate(GROUND, info.body, zero, unit(k), info.position,
                                  float(init[k]), what)
            ntype = node["nodeType"]
            if ntype == "RigidBodyRxyz" and 3 <= k < 6:
                from exudyn import rigidBodyUtilities as rbu

                g = np.asarray(rbu.RotXYZ2G(ref[3:] + init[3:]), dtype=float)
                return Coordinate(GROUND, info.body, np.linalg.inv(g)[k - 3], zero,
                                  info.position, float(init[k]), what)
            if ntype == "RigidBodyEP" and 3 <= k < 7:
                raise fail(number, otype, f"marker {m} measures {what}, an Euler parameter "
                           "(NodeRigidBodyEP), not an angle: a constraint on it couples all "
                           "rotations; use MarkerNodeRotationCoordinate for a rotation about "
                           "a global axis, or an Rxyz node")
            if ntype == "RigidBodyRotVecLG" and 3 <= k < 6:
                raise fail(number, otype, f"marker {m} measures {what}, a rotation-vector "
                           "component (NodeRigidBodyRotVecLG), not an angle about a fixed "
                           "axis; use MarkerNodeRotationCoordinate, or an Rxyz node")
            raise fail(number, otype, f"marker {m}: node {n} (Node{ntype}) has no coordinate "
                       f"{k}")
        if mtype == "BodiesRelativeTranslationCoordinate" and "nodeNumber" in marker:
            mtype = "BodiesRelativeRotationCoordinate"  # Exudyn 1.13 reports the other type
        if mtype in ("BodiesRelativeRotationCoordinate", "BodiesRelativeTranslationCoordinate"):
            b0, b1 = (int(b) for b in marker["bodyNumbers"])
            name0, rot0, _ = self._body_pose(b0, m, number, otype)
            name1, rot1, pos1 = self._body_pose(b1, m, number, otype)
            if name0 == name1:
                raise fail(number, otype, f"marker {m} relates body {name0!r} to itself")
            axis = rot0 @ np.asarray(marker.get("axis0", [1.0, 0.0, 0.0]), dtype=float)
            if not np.linalg.norm(axis) > 0:
                raise fail(number, otype, f"marker {m}: axis0 is zero")
            axis = axis / np.linalg.norm(axis)
            point = pos1 + rot1 @ np.asarray(marker.get("localPosition1", zero), dtype=float)
            if mtype == "BodiesRelativeRotationCoordinate":
                return Coordinate(name0, name1, axis, zero, point, None,
                                  f"the rotation of {name1!r} relative to {name0!r}")
            return Coordinate(name0, name1, zero, axis, point, None,
                              f"the translation of {name1!r} relative to {name0!r}")
        raise fail(number, otype, f"marker {m} (Marker{mtype}) is no coordinate marker the "
                   "importer reads (MarkerNodeCoordinate or MarkerNodeRotationCoordinate on a "
                   "rigid-body or ground node, MarkerBodiesRelativeRotationCoordinate, "
                   "MarkerBodiesRelativeTranslationCoordinate)")

    def _tree_coordinate(self, n: int, k: int, m: int, number: int, otype: str, what: str
                         ) -> Coordinate:
        """Joint coordinate k of a kinematic tree: link k's turn about (or slide along) its
        joint axis relative to its parent link."""
        tree = self.tree_nodes[n]
        spec = self.trees[tree]
        if not 0 <= k < spec.n_links:
            raise fail(number, otype, f"marker {m}: the tree's node {n} has no coordinate {k}")
        info = self.links[tree, k]
        p = spec.parents[k]
        base = GROUND if p < 0 else self.links[tree, p].body
        axis = info.rotation[:, spec.axes[k]]
        zero = np.zeros(3)
        _, init = self.node_coordinates(n)
        rho, tau = (axis, zero) if spec.revolute[k] else (zero, axis)
        return Coordinate(base, info.body, rho, tau, info.position, float(init[k]),
                          f"{what} (joint {k} of {item_label(tree, 'KinematicTree')})")

    def point_body_end(self, m: int) -> int | None:
        """Object number of the mass point a marker sits on, if it does."""
        marker = self.markers[m] if 0 <= m < len(self.markers) else {}
        bodies = [int(marker["bodyNumber"])] if "bodyNumber" in marker else []
        bodies += [int(b) for b in marker.get("bodyNumbers", [])]
        for b in bodies:
            if b in self.point_bodies:
                return b
        if "nodeNumber" in marker and int(marker["nodeNumber"]) in self.point_nodes:
            return self.point_nodes[int(marker["nodeNumber"])]
        return None


@dataclass
class ImportState:
    """One import's working state: the reader and what the object readers collected.

    Attributes
    ----------
    mbs : exudyn.MainSystem
        The user's system.
    name : str
        Name of the mechanism.
    unsupported : {"error", "skip"}
        Refuse the model or leave unsupported items out.
    r : SystemReader
        The reader of the system's items.
    raw : list of RawJoint
        Joints (joint objects and grouped locks) before their kind is decided.
    locks : list of tuple
        ``(number, type, object, Coordinate)`` of the coordinate constraints that lock.
    coordinate_drives : list of CoordinateDrive
        Coordinate constraints that move their coordinate.
    helices : list of tuple
        ``(object number, body object number, pitch)`` of helix couplings.
    joint_names : set of str
        Joint names given so far.
    refused : list of str
        The refusals, each naming the object and why.
    refused_points : set of int
        Mass points named by a refusal (not listed again as skipped).
    notes : list of str
        Items imported with a caveat (offsets).
    input_drives : list of ImportedDrive
        The input's drive (at most one).
    """

    mbs: Any
    name: str
    unsupported: str
    r: SystemReader
    raw: list[RawJoint] = field(default_factory=list)
    locks: list[tuple[int, str, dict, Coordinate]] = field(default_factory=list)
    coordinate_drives: list[CoordinateDrive] = field(default_factory=list)
    helices: list[tuple[int, int, float]] = field(default_factory=list)
    joint_names: set[str] = field(default_factory=set)
    refused: list[str] = field(default_factory=list)
    refused_points: set[int] = field(default_factory=set)
    notes: list[str] = field(default_factory=list)
    input_drives: list[ImportedDrive] = field(default_factory=list)
    model_size: float | None = None

    def refuse(self, exc: ExudynImportError) -> None:
        """Record the refusal of one item (its message names it and why)."""
        self.refused.append(str(exc))

    def scale(self) -> float:
        """The model's size: the diagonal of the box of its nodes and grounds [m] (1 if 0)."""
        if self.model_size is None:
            pts = [n.position for n in self.r.imported_nodes()]
            pts += [p for _, p in self.r.grounds.values()]
            ext = (np.linalg.norm(np.ptp(np.array(pts), axis=0)) if len(pts) > 1 else 0.0)
            self.model_size = float(ext) if ext > 0 else 1.0
        return self.model_size
