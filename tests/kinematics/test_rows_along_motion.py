"""The joint rows of :mod:`workbench.kinematics.rows` along EXACT joint motions, every kind
in every role.

Every motion here is built from the joint's own coordinates, in closed form, by this file
(no integrator, no workbench code): the child's marker frame is the parent's moved by the
joint's relative motion ``J(q)`` in the joint frame at the joint point,
``H_c(t) = H_p(t) · M · J(q(t)) · M⁻¹`` with ``M = (F, P)`` (``F`` the joint frame of
``docs/conventions.md``, computed here from the stated convention):

=============  =========================================================================
kind           ``J(q)``
=============  =========================================================================
revolute       ``Rot_z(θ)``
prismatic      ``Trans_z(s)``
cylindrical    ``Rot_z(θ) Trans_z(s)``
helical        ``Rot_z(θ) Trans_z(p θ)``, ``p = Joint.pitch``
spherical      ``Rot_z(a) Rot_y(b) Rot_x(c)``
universal      ``Rot_x(α) Rot_y(β)`` (x = axis on the parent, y = axis2 on the child)
planar         ``Rot_z(θ) Trans(x, y)``
fixed          identity
generic        the free components: translations, then the free rotations (one locked
               rotation ``i``: ``Rot_k Rot_j`` with ``k < j`` the free axes, the smaller
               carried by the parent, as Exudyn's generic joint)
=============  =========================================================================

Time derivatives are exact: poses are written with forward-mode dual numbers (value and
derivative, analytic formulas) whose entries are complex, and evaluated at ``t + i h`` with
``h = 1e-30``: the real parts are the pose and the twist, ``Im(·)/h`` of the twist is the
acceleration (the complex step of the exact twist function), both to rounding.

Roles: to the ground (as child, and as parent with the ground as child), between two moving
bodies with the parent on an arbitrary smooth motion, as the driven input of a mechanism
whose parent turns on an oblique revolute, and closing a loop (a chain of revolutes and
prismatics realising the joint's factors, plus three closed-form loops: an oblique four-bar
closed by a revolute, a slider-crank closed by a prismatic, an RSSR closed by a spherical).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pytransform3d.rotations import matrix_from_axis_angle
from scipy.spatial.transform import Rotation

from workbench.errors import MechanismError
from workbench.kinematics.constraints import joint_matrix
from workbench.kinematics.rows import (
    ConstraintRow,
    constraint_rows,
    free_rate_rows,
    row_bias,
    row_blocks,
    row_residuals,
    row_table,
)
from workbench.model import GROUND, Body, Joint, Mechanism
from workbench.motion.twist_constraints import position_residual_parts

H = 1e-30  # complex step
TOL = 1e-12  # relative
TIMES = np.linspace(0.1, 3.0, 24)  # ≥ 20 instants, in time order (turns are unwrapped)
FD_STEPS = (2e-3, 1e-3)


# ============================================================================ dual numbers
class Dual:
    """Forward-mode dual number ``v + d ε`` over complex numpy arrays (batched)."""

    __slots__ = ("v", "d")
    __array_ufunc__ = None  # ndarray ⊕ Dual defers to Dual's reflected operators

    def __init__(self, v, d=None):
        v = np.asarray(v, dtype=complex)
        d = np.zeros_like(v) if d is None else np.asarray(d, dtype=complex)
        self.v, self.d = (np.array(a) for a in np.broadcast_arrays(v, d))

    @staticmethod
    def of(x) -> Dual:
        return x if isinstance(x, Dual) else Dual(x)

    def __add__(self, o):
        o = Dual.of(o)
        return Dual(self.v + o.v, self.d + o.d)

    __radd__ = __add__

    def __sub__(self, o):
        o = Dual.of(o)
        return Dual(self.v - o.v, self.d - o.d)

    def __rsub__(self, o):
        return Dual.of(o) - self

    def __neg__(self):
        return Dual(-self.v, -self.d)

    def __mul__(self, o):
        o = Dual.of(o)
        return Dual(self.v * o.v, self.d * o.v + self.v * o.d)

    __rmul__ = __mul__

    def __truediv__(self, o):
        o = Dual.of(o)
        return Dual(self.v / o.v, (self.d * o.v - self.v * o.d) / (o.v * o.v))

    def __rtruediv__(self, o):
        return Dual.of(o) / self

    def __matmul__(self, o):
        o = Dual.of(o)
        return Dual(self.v @ o.v, self.d @ o.v + self.v @ o.d)

    def __rmatmul__(self, o):
        return Dual.of(o) @ self

    def __getitem__(self, i):
        return Dual(self.v[i], self.d[i])

    @property
    def T(self) -> Dual:
        return Dual(np.swapaxes(self.v, -1, -2), np.swapaxes(self.d, -1, -2))

    def ex(self, n: int) -> Dual:
        """n trailing unit axes (a batch of scalars against vectors or matrices)."""
        idx = (...,) + (None,) * n
        return Dual(self.v[idx], self.d[idx])


def dsin(x: Dual) -> Dual:
    return Dual(np.sin(x.v), np.cos(x.v) * x.d)


def dcos(x: Dual) -> Dual:
    return Dual(np.cos(x.v), -np.sin(x.v) * x.d)


def dsqrt(x: Dual) -> Dual:
    r = np.sqrt(x.v)
    return Dual(r, x.d / (2 * r))


def darctan(x: Dual) -> Dual:
    return Dual(np.arctan(x.v), x.d / (1 + x.v * x.v))


def dstack(xs, axis: int = -1) -> Dual:
    xs = [Dual.of(x) for x in xs]
    shape = np.broadcast_shapes(*(x.v.shape for x in xs))
    return Dual(np.stack([np.broadcast_to(x.v, shape) for x in xs], axis=axis),
                np.stack([np.broadcast_to(x.d, shape) for x in xs], axis=axis))


def dsum(x: Dual, axis: int = -1) -> Dual:
    return Dual(x.v.sum(axis=axis), x.d.sum(axis=axis))


def mv(a, x) -> Dual:
    a, x = Dual.of(a), Dual.of(x)
    e = "...ij,...j->...i"
    return Dual(np.einsum(e, a.v, x.v), np.einsum(e, a.d, x.v) + np.einsum(e, a.v, x.d))


def ddot(a, b) -> Dual:
    return dsum(Dual.of(a) * Dual.of(b))


def dcross(a, b) -> Dual:
    a, b = Dual.of(a), Dual.of(b)
    return dstack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                   a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                   a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]])


def dhat(a) -> Dual:
    a = Dual.of(a)
    z = 0 * a[..., 0]
    return dstack([dstack([z, -a[..., 2], a[..., 1]]),
                   dstack([a[..., 2], z, -a[..., 0]]),
                   dstack([-a[..., 1], a[..., 0], z])], axis=-2)


def hat(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], dtype=float)


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


# ============================================================================ rigid poses
# A pose (R, t) maps assembled coordinates to current ones: x ↦ R x + t (Duals).
Pose = tuple


def compose(a: Pose, b: Pose) -> Pose:
    return (Dual.of(a[0]) @ b[0], mv(a[0], b[1]) + a[1])


def inverse(a: Pose) -> Pose:
    rt = Dual.of(a[0]).T
    return (rt, -mv(rt, a[1]))


def chain(*poses: Pose) -> Pose:
    out = poses[0]
    for p in poses[1:]:
        out = compose(out, p)
    return out


def rot_cs(axis, c: Dual, s: Dual, center=None) -> Pose:
    """Rotation about the unit ``axis`` (constant or Dual) with cos c and sin s."""
    k = dhat(axis) if isinstance(axis, Dual) else Dual(hat(axis))
    r = np.eye(3) + s.ex(2) * k + (1 - c).ex(2) * (k @ k)
    t = Dual(np.zeros(3)) if center is None else center - mv(r, center)
    return (r, t)


def rot(axis, angle: Dual, center=None) -> Pose:
    return rot_cs(axis, dcos(angle), dsin(angle), center)


def trans(vector) -> Pose:
    return (Dual(np.eye(3)), Dual.of(vector))


def const(rotation: np.ndarray, translation: np.ndarray) -> Pose:
    return (Dual(rotation), Dual(translation))


def conv_frame(axis: np.ndarray) -> np.ndarray:
    """The joint frame of docs/conventions.md: z = axis, x = normalize(e_k × z) with
    k = argmin |z_k|, y = z × x."""
    z = unit(axis)
    x = unit(np.cross(np.eye(3)[int(np.argmin(np.abs(z)))], z))
    return np.column_stack([x, np.cross(z, x), z])


def sines(rng: np.random.Generator, amplitude: float, n: int = 2) -> Callable[[Dual], Dual]:
    """A smooth coordinate: a sum of n sines, |q| ≤ n · amplitude."""
    amp = amplitude * rng.uniform(0.5, 1.0, n) * rng.choice([-1.0, 1.0], n)
    w = rng.uniform(0.6, 1.8, n)
    ph = rng.uniform(0.0, 2 * np.pi, n)
    return lambda t: sum(float(amp[k]) * dsin(t * float(w[k]) + float(ph[k])) for k in range(n))


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.from_quat(rng.normal(size=4)).as_matrix()


def smooth_motion(rng: np.random.Generator) -> Callable[[Dual], Pose]:
    """An arbitrary smooth rigid motion: a translation r(t) (~10 cm) after two turns about
    oblique axes through random points."""
    r = [sines(rng, 0.06) for _ in range(3)]
    n1, n2 = unit(rng.normal(size=3)), unit(rng.normal(size=3))
    c1, c2 = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
    f1, f2 = sines(rng, 0.5), sines(rng, 0.4)
    return lambda t: chain(trans(dstack([q(t) for q in r])), rot(n1, f1(t), Dual(c1)),
                           rot(n2, f2(t), Dual(c2)))


def random_body(rng: np.random.Generator, name: str, center: np.ndarray) -> Body:
    base = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.3, 1.0, 0.0], [0.4, 0.3, 0.9]])
    pts = center + 0.1 * rng.normal(size=3) + 0.3 * base @ random_rotation(rng).T
    com = pts.mean(axis=0) + 0.1 * rng.normal(size=3)
    return Body(name, pts, center_of_mass=com)


# ============================================================================ joint specs
@dataclass(frozen=True)
class Spec:
    """A joint kind with the factors of its relative motion, ``(type, column)`` with type
    "R" (rotation about frame column), "T" (translation along it) or "H" (the helical
    advance ``p · θ`` of the preceding rotation)."""

    kind: str
    factors: tuple
    locked: tuple | None = None
    driven: int | None = None  # the component a drive prescribes (the joint table)


SPECS = {
    "revolute": Spec("revolute", (("R", 2),), driven=5),
    "prismatic": Spec("prismatic", (("T", 2),), driven=2),
    "cylindrical": Spec("cylindrical", (("R", 2), ("T", 2)), driven=5),
    "helical": Spec("helical", (("R", 2), ("H", 2)), driven=5),
    "spherical": Spec("spherical", (("R", 2), ("R", 1), ("R", 0))),
    "universal": Spec("universal", (("R", 0), ("R", 1))),
    "planar": Spec("planar", (("R", 2), ("T", 0), ("T", 1))),
    "fixed": Spec("fixed", ()),
    "generic-tx.ty.rx.ry.rz": Spec("generic", (("T", 2),), ("tx", "ty", "rx", "ry", "rz"), 2),
    "generic-tz.rz": Spec("generic", (("T", 0), ("T", 1), ("R", 0), ("R", 1)), ("tz", "rz")),
    "generic-tx.ty.tz.rx": Spec("generic", (("R", 1), ("R", 2)), ("tx", "ty", "tz", "rx")),
    "generic-rx": Spec("generic", (("T", 0), ("T", 1), ("T", 2), ("R", 1), ("R", 2)),
                       ("rx",)),
    "generic-tx.ty.tz.rx.ry": Spec("generic", (("R", 2),), ("tx", "ty", "tz", "rx", "ry"), 5),
    "generic-ty.rx.rz": Spec("generic", (("T", 0), ("T", 2), ("R", 1)), ("ty", "rx", "rz")),
}
ROLES = ("ground_parent", "ground_child", "moving_parent", "input", "loop")


@dataclass
class JointMotion:
    """A joint's geometry and its relative motion ``D(t) = M J(q(t)) M⁻¹`` (global)."""

    spec: Spec
    point: np.ndarray
    frame: np.ndarray
    kwargs: dict
    factors: list  # (type, column, coordinate function)
    pitch: float = 0.0

    def relative(self, t: Dual, factors=None) -> Pose:
        m = const(self.frame, self.point)
        j = [(Dual(np.eye(3)), Dual(np.zeros(3)))]
        for typ, col, q in (self.factors if factors is None else factors):
            e = np.eye(3)[col]
            j.append(rot(e, q(t)) if typ == "R" else trans(q(t).ex(1) * e))
        return chain(m, *j, inverse(m))

    def coordinate(self, t: Dual) -> Dual | None:
        """The driven coordinate (turn or slide), None if the kind has none."""
        c = self.spec.driven
        if c is None:
            return None
        want = ("R", c - 3) if c >= 3 else ("T", c)
        return next(q(t) for typ, col, q in self.factors if (typ, col) == want)

    def chain_factors(self) -> list:
        """Factors for a chain of revolutes and prismatics (at least two links)."""
        out = [(("T" if typ == "H" else typ), col, q) for typ, col, q in self.factors]
        if not out:  # fixed: a turn and its inverse
            b = lambda t: 0.7 * dsin(1.3 * t + 0.4)  # noqa: E731
            return [("R", 2, b), ("R", 2, lambda t: -b(t))]
        if len(out) == 1:  # split the one factor in two
            typ, col, q = out[0]
            amp = 0.3 if typ == "R" else 0.03
            q1 = lambda t: amp * dsin(1.1 * t + 0.2)  # noqa: E731
            return [(typ, col, q1), (typ, col, lambda t: q(t) - q1(t))]
        return out


def joint_motion(spec: Spec, rng: np.random.Generator, point: np.ndarray) -> JointMotion:
    axis = unit(rng.normal(size=3))
    kwargs: dict = {}
    if spec.kind == "universal":
        axis2 = unit(np.cross(axis, rng.normal(size=3)))
        kwargs = {"axis": axis, "axis2": axis2}
        frame = np.column_stack([axis, axis2, np.cross(axis, axis2)])
    elif spec.kind == "generic":
        frame = random_rotation(rng)
        kwargs = {"locked": list(spec.locked), "orientation": frame}
    else:
        kwargs = {"axis": axis}
        frame = conv_frame(axis)
    pitch = 0.0
    if spec.kind == "helical":
        lead = float(rng.uniform(0.05, 0.3) * rng.choice([-1.0, 1.0]))
        kwargs["lead"] = lead
        pitch = lead / (2 * np.pi)
    factors = []
    for typ, col in spec.factors:
        if typ == "H":
            q_rot = factors[-1][2]
            factors.append(("H", col, lambda t, q=q_rot: pitch * q(t)))
        else:
            factors.append((typ, col, sines(rng, 0.6 if typ == "R" else 0.06)))
    return JointMotion(spec, point, frame, kwargs, factors, pitch)


# ============================================================================ cases
@dataclass
class Case:
    """A mechanism, the rows under test and the exact motion.

    ``motion(t)`` returns the body poses (in body order) and, per row index, the exact
    coordinate that row's residual gives and whose rate the row gives (drive rows)."""

    mechanism: Mechanism
    rows: list
    motion: Callable[[Dual], tuple[list, dict]]
    joint: str = "K"
    free_rows: list = field(default_factory=list)

    @property
    def size(self) -> float:
        pts = [b.points for b in self.mechanism.bodies]
        pts += [np.asarray(j.point)[None] for j in self.mechanism.joints]
        return max(1.0, float(np.abs(np.concatenate(pts)).max()))


def _drive_rows(jm: JointMotion, name: str = "K") -> list:
    return [] if jm.spec.driven is None else [ConstraintRow(name, jm.spec.driven)]


def build_case(spec_name: str, role: str, seed: int) -> Case:
    spec = SPECS[spec_name]
    rng = np.random.default_rng(seed)
    point = rng.uniform(-0.5, 0.5, 3)
    jm = joint_motion(spec, rng, point)

    def joint(parent, child, name="K"):
        return Joint(name, spec.kind, parent, child, point, **jm.kwargs)

    if role == "ground_parent":
        mech = Mechanism([random_body(rng, "c", point)], [joint(GROUND, "c")])
        rows = constraint_rows(mech) + _drive_rows(jm)

        def motion(t):
            coords = {} if spec.driven is None else {len(rows) - 1: jm.coordinate(t)}
            return [jm.relative(t)], coords

    elif role == "ground_child":
        mech = Mechanism([random_body(rng, "a", point)], [joint("a", GROUND)])
        rows = constraint_rows(mech) + _drive_rows(jm)

        def motion(t):
            coords = {} if spec.driven is None else {len(rows) - 1: jm.coordinate(t)}
            return [inverse(jm.relative(t))], coords

    elif role == "moving_parent":  # child first in body order; the parent moves freely
        bodies = [random_body(rng, "c", point), random_body(rng, "a", point)]
        mech = Mechanism(bodies, [joint("a", "c")], allow_free=True)
        rows = constraint_rows(mech) + _drive_rows(jm)
        parent = smooth_motion(rng)

        def motion(t):
            hp = parent(t)
            coords = {} if spec.driven is None else {len(rows) - 1: jm.coordinate(t)}
            return [compose(hp, jm.relative(t)), hp], coords

    elif role == "input":  # K drives; its parent turns on an oblique revolute
        n, o = unit(rng.normal(size=3)), rng.uniform(-0.5, 0.5, 3)
        bodies = [random_body(rng, "a", o), random_body(rng, "c", point)]
        joints = [Joint("R0", "revolute", GROUND, "a", o, n), joint("a", "c")]
        drivable = spec.driven is not None
        mech = Mechanism(bodies, joints, input="K" if drivable else None)
        if drivable:
            rows = constraint_rows(mech, drive_input=True)
        else:
            with pytest.raises(MechanismError):
                constraint_rows(Mechanism(bodies, joints, input="K"), drive_input=True)
            rows = constraint_rows(mech)
        rows = rows + [ConstraintRow("R0", 5)]
        phi = sines(rng, 0.7)

        def motion(t):
            hp = rot(n, phi(t), Dual(o))
            coords = {len(rows) - 1: phi(t)}
            if drivable:
                coords[0] = jm.coordinate(t)
            return [hp, compose(hp, jm.relative(t))], coords

    elif role == "loop":  # a chain realising K's factors; K closes the loop, last
        n, o = unit(rng.normal(size=3)), rng.uniform(-0.5, 0.5, 3)
        factors = jm.chain_factors()
        names = ["a"] + [f"b{i}" for i in range(1, len(factors))] + ["c"]
        bodies = [random_body(rng, nm, point) for nm in names]
        joints = [Joint("R0", "revolute", GROUND, "a", o, n)]
        for i, (typ, col, _) in enumerate(factors):
            joints.append(Joint(f"C{i}", "revolute" if typ == "R" else "prismatic",
                                names[i], names[i + 1], point, jm.frame[:, col]))
        joints.append(joint("a", "c"))
        mech = Mechanism(bodies, joints)
        rows = _drive_rows(jm) + constraint_rows(mech) + [ConstraintRow("R0", 5)]
        rows += [ConstraintRow(f"C{i}", 5 if typ == "R" else 2)
                 for i, (typ, _, _) in enumerate(factors)]
        phi = sines(rng, 0.7)
        first_chain = len(rows) - len(factors)

        def motion(t):
            hp = rot(n, phi(t), Dual(o))
            poses = [hp] + [compose(hp, jm.relative(t, factors[: i + 1]))
                            for i in range(len(factors))]
            coords = {first_chain - 1: phi(t)}
            coords.update({first_chain + i: f[2](t) for i, f in enumerate(factors)})
            if spec.driven is not None:
                coords[0] = jm.coordinate(t)
            return poses, coords

    else:  # pragma: no cover
        raise ValueError(role)
    return Case(mech, rows, motion, free_rows=free_rate_rows(mech, "K")[0])


# ============================================================================ evaluation
@dataclass
class States:
    pos: np.ndarray  # (M, B, 3)
    rot: np.ndarray  # (M, B, 3, 3)
    omega: np.ndarray
    vel: np.ndarray
    alpha: np.ndarray
    acc: np.ndarray
    coords: dict  # row -> (q, q̇, q̈)

    @property
    def twists(self) -> np.ndarray:
        return np.concatenate([self.omega, self.vel], axis=-1)

    @property
    def accelerations(self) -> np.ndarray:
        return np.concatenate([self.alpha, self.acc], axis=-1)


def reference_points(mech: Mechanism, reference: str) -> np.ndarray:
    if reference == "com":
        return np.array([b.center_of_mass for b in mech.bodies])
    return np.array([b.points[0] for b in mech.bodies])


def evaluate(case: Case, times: np.ndarray, reference: str) -> States:
    m = len(times)
    td = Dual(np.asarray(times, dtype=complex) + 1j * H, np.ones(m))
    poses, coords = case.motion(td)
    x0 = reference_points(case.mechanism, reference)
    r = np.stack([np.broadcast_to(p[0].v, (m, 3, 3)) for p in poses], axis=1)
    rd = np.stack([np.broadcast_to(p[0].d, (m, 3, 3)) for p in poses], axis=1)
    tr = np.stack([np.broadcast_to(p[1].v, (m, 3)) for p in poses], axis=1)
    trd = np.stack([np.broadcast_to(p[1].d, (m, 3)) for p in poses], axis=1)
    x = np.einsum("mbij,bj->mbi", r, x0) + tr
    xd = np.einsum("mbij,bj->mbi", rd, x0) + trd
    w = rd @ np.swapaxes(r, -1, -2)  # Ṙ Rᵀ (transpose, not conjugate: analytic in t)
    om = 0.5 * np.stack([w[..., 2, 1] - w[..., 1, 2], w[..., 0, 2] - w[..., 2, 0],
                         w[..., 1, 0] - w[..., 0, 1]], axis=-1)
    cs = {k: (np.broadcast_to(q.v.real, (m,)), np.broadcast_to(q.d.real, (m,)),
              np.broadcast_to(q.d.imag / H, (m,))) for k, q in coords.items()}
    return States(x.real, r.real, om.real, xd.real, om.imag / H, xd.imag / H, cs)


def _expected(states: States, n_rows: int, which: int) -> np.ndarray:
    out = np.zeros((len(states.pos), n_rows))
    for k, c in states.coords.items():
        out[:, k] = c[which]
    return out


def _order(errors: list[float], steps=FD_STEPS) -> float:
    return float(np.log(errors[0] / errors[1]) / np.log(steps[0] / steps[1]))


def check_case(case: Case, times: np.ndarray = TIMES, *, joint_matrix_every: int = 3) -> dict:
    """Every check of the module docstring; returns the worst relative errors."""
    mech, rows = case.mechanism, case.rows
    size = case.size
    worst: dict = {}

    def note(key: str, value: float) -> None:  # the worst over both references
        worst[key] = max(worst.get(key, 0.0), value) if key != "order" else min(
            worst.get(key, np.inf), value)

    locked_rows = np.array([r.component in mech.joint(r.joint).locked_components
                            for r in rows])
    for reference in ("com", "node1"):
        s = evaluate(case, times, reference)
        x, xdot = s.twists, s.accelerations
        table = row_table(mech, rows, reference=reference)
        blocks = row_blocks(table, s.pos, s.rot)
        dense = blocks.dense()
        jmax = np.abs(dense).max(axis=(1, 2))
        xmax = np.abs(x).max(axis=(1, 2))
        # -- the rows on the exact twists: 0, the coordinate's rate for a drive row
        jx = blocks.apply(x)
        np.testing.assert_allclose(jx, np.einsum("mrc,mc->mr", dense, x.reshape(len(x), -1)),
                                   rtol=0, atol=1e-13 * size * (1 + xmax.max()))
        err = np.abs(jx - _expected(s, len(rows), 1)) / np.maximum(
            (jmax * xmax)[:, None], 1e-300)
        note("rows", float(err.max()))
        assert err.max() <= TOL, (reference, np.unravel_index(err.argmax(), err.shape),
                                  err.max())
        # -- position residuals: locked rows vanish, a drive row gives the coordinate
        g = row_residuals(table, s.pos, s.rot)
        exp_g = _expected(s, len(rows), 0)
        err = np.abs(g - exp_g) / np.maximum(size, np.abs(exp_g))
        note("residuals", float(err[:, locked_rows].max()) if locked_rows.any() else 0.0)
        note("coordinate", float(err[:, ~locked_rows].max()) if (~locked_rows).any() else 0.0)
        assert err.max() <= TOL, (reference, np.unravel_index(err.argmax(), err.shape),
                                  g, exp_g)
        # -- the bias with the exact accelerations: J ẋ + γ = q̈ (0 for locked rows)
        gamma = row_bias(table, s.pos, s.rot, s.omega, s.vel)
        acc_scale = (jmax * np.abs(xdot).max(axis=(1, 2)) + xmax**2 * size)[:, None]
        qdd = _expected(s, len(rows), 2)
        err = np.abs(blocks.apply(xdot) + gamma - qdd) / np.maximum(acc_scale, 1e-300)
        note("bias", float(err.max()))
        assert err.max() <= TOL, (reference, np.unravel_index(err.argmax(), err.shape),
                                  err.max())
        # -- and with ẋ by central differences of the exact twists: order 2
        fd_err = []
        for dt in FD_STEPS:
            xp = evaluate(case, times + dt, reference).twists
            xm = evaluate(case, times - dt, reference).twists
            fd = blocks.apply((xp - xm) / (2 * dt)) + gamma - qdd
            fd_err.append(float((np.abs(fd) / np.maximum(acc_scale, 1e-300)).max()))
        if fd_err[0] > 1e-10:  # else the motion is exactly polynomial (at rest)
            note("order", _order(fd_err))
            assert _order(fd_err) >= 1.8, (reference, fd_err)
        else:
            assert fd_err[1] <= 1e-10
        if reference == "com":
            # -- the per-joint position residuals of a recorded motion
            parts = position_residual_parts(mech, s.pos, s.rot)
            assert list(parts) == list(mech.joint_names)
            w = max(max(float(a.max()), float(b.max())) for a, b in parts.values()) / size
            note("residual_parts", w)
            assert w <= TOL, parts
        else:
            # -- tie: the nodal assembler at the configuration, against the rows
            nodes = np.concatenate(
                [np.einsum("mij,kj->mki", s.rot[:, b], body.points - body.points[0])
                 + s.pos[:, b, None] for b, body in enumerate(mech.bodies)], axis=1)
            locked_table = row_table(mech, reference="node1")
            ref_dense = row_blocks(locked_table, s.pos, s.rot).dense()
            tie = nodal = 0.0
            for k in range(0, len(times), joint_matrix_every):
                jn = joint_matrix(mech, nodes[k])[0].toarray()
                sc = np.abs(ref_dense[k]).max()
                tie = max(tie, float(np.abs(jn - ref_dense[k]).max() / sc))
                nodal = max(nodal, float(np.abs(jn @ x[k].ravel()).max()
                                         / max(sc * np.abs(x[k]).max(), 1e-300)))
            note("joint_matrix_tie", tie)
            note("joint_matrix_rows", nodal)
            assert tie <= TOL and nodal <= TOL, (tie, nodal)
    return worst


# ============================================================================ tests
def _seed(*names: str) -> int:
    return sum((i + 1) * ord(c) for name in names for i, c in enumerate(name))


def test_the_motion_oracle_is_exact():
    """Self-check of this file's motion code: the rotations against pytransform3d, the dual
    derivative against the complex step of the pose, the frames against the workbench's
    stated convention, the chain of revolutes against the joint's own motion."""
    rng = np.random.default_rng(5)
    n = unit(rng.normal(size=3))
    t = Dual(np.array([0.3, 1.1]) + 0j, np.ones(2))
    r = rot(n, 0.7 * t)[0].v
    for k, tk in enumerate((0.3, 1.1)):
        np.testing.assert_allclose(r[k].real, matrix_from_axis_angle([*n, 0.7 * tk]),
                                   atol=1e-15)
    case = build_case("spherical", "moving_parent", 3)
    ts = TIMES[:5]
    pose_c = case.motion(Dual(ts + 1j * H, np.ones(5)))[0][0]
    pose_r = case.motion(Dual(ts + 0j, np.ones(5)))[0][0]
    np.testing.assert_allclose(pose_c[0].v.imag / H, pose_r[0].d.real, atol=1e-14)
    np.testing.assert_allclose(pose_c[1].v.imag / H, pose_r[1].d.real, atol=1e-14)
    for name, spec in SPECS.items():
        jm = joint_motion(spec, np.random.default_rng(1), np.zeros(3))
        j = Joint("K", spec.kind, GROUND, "c", np.zeros(3), **jm.kwargs)
        np.testing.assert_allclose(j.frame, jm.frame, atol=1e-15, err_msg=name)
        assert j.driven_component == spec.driven, name
        assert j.pitch == pytest.approx(jm.pitch, rel=1e-15)
        chained = jm.relative(t, jm.chain_factors())
        direct = jm.relative(t)
        for k in range(2):
            assert np.abs(chained[k].v - direct[k].v).max() < 1e-14, name


@pytest.mark.parametrize("role", ROLES)
@pytest.mark.parametrize("spec", list(SPECS))
def test_rows_vanish_along_the_exact_joint_motion(spec, role):
    check_case(build_case(spec, role, _seed(spec, role)))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), spec=st.sampled_from(list(SPECS)),
       role=st.sampled_from(ROLES))
def test_rows_along_random_joint_motions(seed, spec, role):
    """Random axes, points, frames, leads, parent motions and coordinates."""
    check_case(build_case(spec, role, seed), TIMES[::2], joint_matrix_every=4)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), spec=st.sampled_from(list(SPECS)))
def test_rows_and_bias_are_time_derivatives_off_the_joint_motion(seed, spec):
    """Both bodies on unrelated smooth motions (the joint broken). Every row (locked, helix,
    free rates) satisfies d/dt (J x) = J ẋ + γ; the locked rotation rows are d g/dt of
    their residuals, and a translation row is d g/dt less the locked separation's turn
    with the parent, ``dg/dt = J x + (ω_p × p_i) · (d − d_f)`` (``d_f`` the part of ``d``
    along the free translations, the helix's axis among them: the rows' stated
    definition off the motion). Central differences converge at order 2."""
    case = build_case(spec, "moving_parent", seed)
    rng = np.random.default_rng(seed + 1)
    ma, mc = smooth_motion(rng), smooth_motion(rng)
    case.motion = lambda t: ([mc(t), ma(t)], {})
    mech = case.mechanism
    joint = mech.joint("K")
    rows = constraint_rows(mech) + case.free_rows
    derivable = [i for i, r in enumerate(rows)
                 if r.component < 3 or (r.component in joint.locked_components
                                        and r.component != 6)]
    free_t = [c for c in range(3) if c not in joint.locked_components]
    frame, point = np.asarray(joint.frame), np.asarray(joint.point)
    t = TIMES[::3]
    for reference in ("com", "node1"):
        table = row_table(mech, rows, reference=reference)
        x0 = reference_points(mech, reference)
        s = evaluate(case, t, reference)
        blocks = row_blocks(table, s.pos, s.rot)
        jx = blocks.apply(s.twists)
        exact = blocks.apply(s.accelerations) + row_bias(table, s.pos, s.rot, s.omega, s.vel)
        # dg/dt of the translation rows: J x + (ω_p × p_i) · (d − d_f), from the poses
        p = np.einsum("mij,jk->mik", s.rot[:, 1], frame)  # parent-carried frame (body 1)
        d = (s.pos[:, 0] + np.einsum("mij,j->mi", s.rot[:, 0], point - x0[0])
             - s.pos[:, 1] - np.einsum("mij,j->mi", s.rot[:, 1], point - x0[1]))
        d_locked = d - sum(np.einsum("mi,mi->m", p[:, :, c], d)[:, None] * p[:, :, c]
                           for c in free_t)
        dg = jx.copy()
        for i, r in enumerate(rows):
            if r.component < 3:
                dg[:, i] += np.einsum("mi,mi->m", np.cross(s.omega[:, 1], p[:, :, r.component]),
                                      d_locked)
        scale = np.abs(jx).max() + np.abs(exact).max() + 1e-300
        err_g, err_b = [], []
        for dt in FD_STEPS:
            sp, sm = evaluate(case, t + dt, reference), evaluate(case, t - dt, reference)
            gp, gm = (row_residuals(table, q.pos, q.rot) for q in (sp, sm))
            err_g.append(float(np.abs((gp - gm)[:, derivable] / (2 * dt)
                                      - dg[:, derivable]).max() / scale))
            jxp = row_blocks(table, sp.pos, sp.rot).apply(sp.twists)
            jxm = row_blocks(table, sm.pos, sm.rot).apply(sm.twists)
            err_b.append(float(np.abs((jxp - jxm) / (2 * dt) - exact).max() / scale))
        assert err_b[1] < 1e-5 and _order(err_b) >= 1.8, err_b
        if derivable:
            assert err_g[1] < 1e-5 and _order(err_g) >= 1.8, err_g


# ---------------------------------------------------------------- closed-form loops
def _plane(seed: int):
    rng = np.random.default_rng(seed)
    q = random_rotation(rng)
    o = rng.uniform(-0.3, 0.3, 3)
    n = q[:, 2]

    def to3(x, y):
        return o + mv(q, dstack([x, y, 0 * x]))

    def p3(x, y):
        return o + q @ np.array([x, y, 0.0])

    return q, o, n, to3, p3


def _link_body(name, a, b, n, rng):
    pts = np.array([a, b, a + 0.1 * n + 0.2 * (b - a), a - 0.05 * n + 0.7 * (b - a)])
    return Body(name, pts, center_of_mass=0.5 * (a + b) + 0.03 * rng.normal(size=3))


def _planar_pose(n, c, s, x0: np.ndarray, x: Dual) -> Pose:
    """Rotation about n by (c, s) taking the assembled point x0 to x(t)."""
    r, _ = rot_cs(n, c, s)
    return (r, x - mv(r, Dual(x0)))


def _half_angle(c: Dual, s: Dual) -> Dual:
    return 2 * darctan(s / (1 + c))


def four_bar_case() -> Case:
    """An oblique four-bar (crank a, coupler b, rocker c, ground d) closed by the
    coupler-rocker revolute RC, the last joint; the crank RA is the input."""
    a, b, c, d = 0.3, 0.9, 0.7, 1.0
    theta_a = 0.9
    rng = np.random.default_rng(11)
    q, o, n, to3, p3 = _plane(7)

    def points2(theta):
        bx, by = a * dcos(theta), a * dsin(theta)
        ux, uy = d - bx, 0 * bx - by
        l2 = ux * ux + uy * uy
        k = (b * b - c * c + l2) / (2 * l2)
        h = dsqrt(b * b / l2 - k * k)
        return bx, by, bx + k * ux - h * uy, by + k * uy + h * ux

    one = Dual(np.array([theta_a + 0j]))
    b0x, b0y, c0x, c0y = (float(z.v.real[0]) for z in points2(one))
    A0, B0, C0, D0 = p3(0, 0), p3(b0x, b0y), p3(c0x, c0y), p3(d, 0)
    bodies = [_link_body("crank", A0, B0, n, rng), _link_body("coupler", B0, C0, n, rng),
              _link_body("rocker", D0, C0, n, rng)]
    joints = [Joint("RA", "revolute", GROUND, "crank", A0, n),
              Joint("RB", "revolute", "crank", "coupler", B0, n),
              Joint("RD", "revolute", GROUND, "rocker", D0, n),
              Joint("RC", "revolute", "coupler", "rocker", C0, n)]
    mech = Mechanism(bodies, joints, input="RA")
    rows = constraint_rows(mech, drive_input=True) + [ConstraintRow("RC", 5)]

    def motion(t):
        delta = 1.2 * dsin(0.9 * t) + 0.4 * dsin(1.7 * t + 0.3)
        bx, by, cx, cy = points2(theta_a + delta)
        u0 = np.array([c0x - b0x, c0y - b0y]) / b
        ux, uy = (cx - bx) / b, (cy - by) / b
        cc, sc = u0[0] * ux + u0[1] * uy, u0[0] * uy - u0[1] * ux
        w0 = np.array([c0x - d, c0y]) / c
        wx, wy = (cx - d) / c, cy / c
        cr, sr = w0[0] * wx + w0[1] * wy, w0[0] * wy - w0[1] * wx
        poses = [rot(n, delta, Dual(A0)), _planar_pose(n, cc, sc, B0, to3(bx, by)),
                 rot_cs(n, cr, sr, Dual(D0))]
        rel = _half_angle(cc * cr + sc * sr, cc * sr - sc * cr)
        return poses, {0: delta, len(rows) - 1: rel}

    return Case(mech, rows, motion, joint="RC")


def slider_crank_case() -> Case:
    """An oblique offset slider-crank closed by the ground-slider prismatic PS, last."""
    r, ln, e = 0.25, 0.8, 0.06
    theta_a = 0.4
    rng = np.random.default_rng(12)
    q, o, n, to3, p3 = _plane(8)

    def points2(theta):
        bx, by = r * dcos(theta), r * dsin(theta)
        return bx, by, bx + dsqrt(ln * ln - (e - by) * (e - by))

    one = Dual(np.array([theta_a + 0j]))
    b0x, b0y, s0 = (float(z.v.real[0]) for z in points2(one))
    O, B0, S0 = p3(0, 0), p3(b0x, b0y), p3(s0, e)
    slide = q[:, 0]
    bodies = [_link_body("crank", O, B0, n, rng), _link_body("rod", B0, S0, n, rng),
              _link_body("slider", S0, S0 + 0.2 * slide, n, rng)]
    joints = [Joint("RO", "revolute", GROUND, "crank", O, n),
              Joint("RB", "revolute", "crank", "rod", B0, n),
              Joint("RS", "revolute", "rod", "slider", S0, n),
              Joint("PS", "prismatic", GROUND, "slider", S0, slide)]
    mech = Mechanism(bodies, joints, input="RO")
    rows = constraint_rows(mech, drive_input=True) + [ConstraintRow("PS", 2)]

    def motion(t):
        delta = 1.3 * dsin(0.8 * t) + 0.5 * dsin(2.1 * t + 1.0)
        bx, by, sx = points2(theta_a + delta)
        u0 = np.array([s0 - b0x, e - b0y]) / ln
        ux, uy = (sx - bx) / ln, (e - by) / ln
        cr, sr = u0[0] * ux + u0[1] * uy, u0[0] * uy - u0[1] * ux
        poses = [rot(n, delta, Dual(O)), _planar_pose(n, cr, sr, B0, to3(bx, by)),
                 trans((sx - s0).ex(1) * slide)]
        return poses, {0: delta, len(rows) - 1: sx - s0}

    return Case(mech, rows, motion, joint="PS")


def rssr_case() -> Case:
    """A spatial RSSR: crank RA (oblique axis n1, input), coupler between spherical joints
    SA and SB (with a spin about its own line), rocker RD (skew axis n2); SB, last,
    closes the loop."""
    rng = np.random.default_rng(13)
    n1, n2 = unit([0.2, 0.1, 1.0]), unit([0.1, 1.0, 0.3])
    A0, D0 = np.array([0.0, 0.0, 0.0]), np.array([0.9, 0.1, 0.2])
    Aa = A0 + 0.2 * unit(np.cross(n1, [1.0, 0.0, 0.0]))
    Ba = D0 + 0.5 * unit(np.cross(n2, [0.3, 0.2, 1.0]))
    L = float(np.linalg.norm(Ba - Aa))
    w = Ba - D0
    w_par = (n2 @ w) * n2
    w_perp = w - w_par
    w_side = np.cross(n2, w_perp)

    def rocker_cs(a_tip: Dual):
        g = D0 + w_par - a_tip
        ca, cb = 2 * ddot(g, w_perp), 2 * ddot(g, w_side)
        cc = L * L - ddot(g, g) - float(w_perp @ w_perp)
        r2 = ca * ca + cb * cb
        root = dsqrt(r2 - cc * cc)
        return (ca * cc + sigma * cb * root) / r2, (cb * cc - sigma * ca * root) / r2, \
            (r2 - cc * cc)

    g0 = D0 + w_par - Aa
    sigma = 1.0 if g0 @ w_side > 0 else -1.0  # the branch through φ = 0 at assembly
    bodies = [_link_body("crank", A0, Aa, n1, rng),
              _link_body("coupler", Aa, Ba, unit(np.cross(Ba - Aa, n1)), rng),
              _link_body("rocker", D0, Ba, n2, rng)]
    joints = [Joint("RA", "revolute", GROUND, "crank", A0, n1),
              Joint("SA", "spherical", "crank", "coupler", Aa),
              Joint("RD", "revolute", GROUND, "rocker", D0, n2),
              Joint("SB", "spherical", "coupler", "rocker", Ba)]
    mech = Mechanism(bodies, joints, input="RA")
    rows = constraint_rows(mech, drive_input=True) + [ConstraintRow("RD", 5)]
    u0 = (Ba - Aa) / L

    def motion(t):
        delta = 0.9 * dsin(0.9 * t) + 0.3 * dsin(1.9 * t + 0.5)
        crank = rot(n1, delta, Dual(A0))
        a_tip = mv(crank[0], Dual(Aa)) + crank[1]
        c, s, margin = rocker_cs(a_tip)
        assert np.all(margin.v.real > 1e-3)  # away from the dead points
        rocker = rot_cs(n2, c, s, Dual(D0))
        b_tip = mv(rocker[0], Dual(Ba)) + rocker[1]
        u = (b_tip - a_tip) / L
        k = dcross(u0, u)
        kk = dhat(k)
        rmin = np.eye(3) + kk + (kk @ kk) / (1 + ddot(u0, u)).ex(2)
        spin = rot(u, 0.4 * dsin(t))[0]
        rc = spin @ rmin
        coupler = (rc, a_tip - mv(rc, Dual(Aa)))
        return [crank, coupler, rocker], {0: delta, len(rows) - 1: _half_angle(c, s)}

    return Case(mech, rows, motion, joint="SB")


@pytest.mark.parametrize("build", [four_bar_case, slider_crank_case, rssr_case],
                         ids=["four_bar-revolute", "slider_crank-prismatic", "rssr-spherical"])
def test_closed_form_loops(build):
    """The closing joint (last) and every other row vanish along the exact loop motion;
    the input's and the closing joint's coordinates are the residuals of their rows."""
    case = build()
    check_case(case)


# ---------------------------------------------------------------- the old bug
def test_slider_on_a_turning_rod_rows_vanish_at_a_long_slide():
    """A rod turning about an oblique revolute to the ground, a slider on a prismatic along
    the rod, slid 0.3 m: the rows vanish on the exact twists. The old rows took the
    parent's lever at the joint point carried by the parent, not at the child's marker:
    they were off by (d × e) · ω_rod, here ≈ 0.1–0.3 m × ω, 10¹¹ times the tolerance."""
    n = unit([0.3, -0.5, 0.8])
    o = np.array([0.1, 0.2, -0.1])
    d = unit([1.0, 0.4, -0.2])
    p = o + 0.2 * d
    rng = np.random.default_rng(2)
    rod = _link_body("rod", o, o + 0.8 * d, n, rng)
    slider = _link_body("slider", p, p + 0.1 * d, unit(np.cross(n, d)), rng)
    mech = Mechanism([rod, slider],
                     [Joint("R", "revolute", GROUND, "rod", o, n),
                      Joint("P", "prismatic", "rod", "slider", p, d)], input="P")
    rows = constraint_rows(mech, drive_input=True)
    t_top = 2.0

    def motion(t):
        phi = 0.8 * dsin(1.1 * t) + 0.6 * t
        s = 0.15 * (1 - dcos(np.pi * t / t_top))  # 0.3 m at t_top
        hr = rot(n, phi, Dual(o))
        return [hr, compose(hr, trans(s.ex(1) * d))], {0: s}

    case = Case(mech, rows, motion, joint="P")
    times = np.linspace(1.0, t_top, 21)
    worst = check_case(case, times)
    assert worst["rows"] <= TOL
    s = evaluate(case, times, "com")
    assert s.coords[0][0][-1] == pytest.approx(0.3, abs=1e-15)
    # what the old rows would have added on the parent side: ((P_c − P_p) × e) · ω_rod
    frame = conv_frame(d)
    rows_t = [r for r in rows if r.joint == "P" and r.component < 3 and r.component != 2]
    old = []
    for r in rows_t:
        e = np.einsum("mij,j->mi", s.rot[:, 0], frame[:, r.component])
        sep = s.coords[0][0][:, None] * np.einsum("mij,j->mi", s.rot[:, 0], d)
        old.append(np.abs(np.einsum("mi,mi->m", np.cross(sep, e), s.omega[:, 0])))
    old = np.max(old, axis=0)
    scale = np.abs(s.twists).max(axis=(1, 2))
    assert old[-1] / scale[-1] > 0.05  # the old error: far above the tolerance
