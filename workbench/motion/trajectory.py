"""A recorded motion and its screw axes: closed form, numerical twists, kinematic modes.

:class:`Trajectory` holds the state of every moving body at every step (no Exudyn types),
so it can be saved, loaded and analysed anywhere. Its screw-analysis layer:

* :meth:`Trajectory.body_axes` — closed form, paper eq. 3 from the velocities of each body's
  three characteristic points computed from the node state;
* :meth:`Trajectory.relative_axes` — closed form, eqs. 4–10;
* :meth:`Trajectory.numerical_axes` — twists differentiated numerically from the stored
  poses (central differences on SE(3), second order; first order for comparison);
* :meth:`Trajectory.mode_axes` — the velocity projected onto the mode space (null space of
  the constraint Jacobian) at each stored configuration, then eq. 3;
* :meth:`Trajectory.validate` — the report comparing them.
"""

from __future__ import annotations

import csv
import io
import json
import os
from typing import Any

import numpy as np

from workbench import screw
from workbench.errors import WorkbenchError
from workbench.kinematics import analyze
from workbench.model import GROUND, Mechanism, mechanism_from_dict, mechanism_to_dict
from workbench.motion._kernels import (
    body_points_kernel,
    energies_kernel,
    se3_difference_kernel,
)
from workbench.motion.projection import DENSE_PROJECTION_ROWS, mode_projection
from workbench.motion.twist_constraints import jacobian_blocks, mode_row_indices
from workbench.motion.validation import ValidationReport, validate

__all__ = ["Trajectory"]

FORMAT_VERSION = 1


class _ReadOnlyCache(dict):
    """The analysis cache of a :class:`Trajectory`: what is stored becomes read-only.

    Results are returned from the cache without copies; a caller writing into one would
    silently change every later result (``validate()`` included), so numpy raises instead.
    """

    def __setitem__(self, key: Any, value: Any) -> None:
        _freeze(value)
        super().__setitem__(key, value)


def _freeze(value: Any) -> None:
    """Make the arrays in ``value`` (arrays, ScrewAxis, blocks, tuples of them) read-only."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, screw.ScrewAxis):
        for arr in (value.direction, value.point, value.pitch, value.magnitude):
            _freeze(arr)
    elif isinstance(value, tuple | list):
        for item in value:
            _freeze(item)
    elif hasattr(value, "coeffs") and hasattr(value, "bodies"):  # JacobianBlocks
        _freeze(value.coeffs)
        _freeze(value.bodies)


# --------------------------------------------------------------------------- Trajectory
class Trajectory:
    """The recorded motion of a mechanism.

    Parameters
    ----------
    mechanism : Mechanism
    time : ndarray, shape (M,)
    positions : ndarray, shape (M, B, 3)
        Centre-of-mass position of each moving body (its reference point) [m].
    rotations : ndarray, shape (M, B, 3, 3)
        Rotation of each body's reference frame (global axes at the assembled
        configuration) relative to that configuration: global_from_body.
    velocities : ndarray, shape (M, B, 3)
        Velocity of the reference point [m/s].
    angular_velocities : ndarray, shape (M, B, 3)
        Angular velocity, global frame [rad/s].
    metadata : dict, optional
        Solver settings, drive, versions (JSON-serialisable).
    """

    def __init__(
        self,
        mechanism: Mechanism,
        *,
        time: np.ndarray,
        positions: np.ndarray,
        rotations: np.ndarray,
        velocities: np.ndarray,
        angular_velocities: np.ndarray,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        self.mechanism = mechanism
        self.time = np.asarray(time, dtype=float)
        m, nb = self.time.shape[0], len(mechanism.bodies)
        for name, arr, shape in (
            ("positions", positions, (m, nb, 3)),
            ("rotations", rotations, (m, nb, 3, 3)),
            ("velocities", velocities, (m, nb, 3)),
            ("angular_velocities", angular_velocities, (m, nb, 3)),
        ):
            a = np.asarray(arr, dtype=float)
            if a.shape != shape:
                raise WorkbenchError(f"{name}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise WorkbenchError(f"{name}: non-finite values")
            setattr(self, name, a)
        self.metadata = dict(metadata or {})
        self._cache: dict[Any, Any] = _ReadOnlyCache()

    @property
    def mobility(self) -> int:
        """Mobility of the mechanism at its assembled configuration (the kinematic analysis')."""
        if "mobility" not in self._cache:
            self._cache["mobility"] = analyze(self.mechanism).mobility
        return self._cache["mobility"]

    def slice(self, start: int, stop: int) -> Trajectory:
        """Steps ``start:stop`` as a new trajectory (same mechanism and metadata)."""
        sl = slice(int(start), int(stop))
        return Trajectory(
            self.mechanism, time=self.time[sl], positions=self.positions[sl],
            rotations=self.rotations[sl], velocities=self.velocities[sl],
            angular_velocities=self.angular_velocities[sl], metadata=self.metadata,
        )

    # ----------------------------------------------------------------- basic views
    @property
    def body_names(self) -> tuple[str, ...]:
        """Names of the B moving bodies, in array order."""
        return self.mechanism.body_names

    @property
    def n_steps(self) -> int:
        """M."""
        return int(self.time.shape[0])

    def _index(self, body: str) -> int:
        if body not in self.body_names:
            raise WorkbenchError(f"unknown body {body!r}; bodies are {self.body_names}")
        return self.body_names.index(body)

    def _point_kinematics(
        self, twists: tuple[np.ndarray, np.ndarray] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points (M, B, 3, 3), their velocities (M, B, 3, 3) and largest speed (M, B).

        With ``twists`` = (ω, v), each (M, B, 3), the velocities are those of that motion
        (not cached); default: the recorded one (cached).
        """
        if twists is None and "points" in self._cache:
            return self._cache["points"]
        arms = np.array(
            [np.asarray(b.points[:3]) - b.center_of_mass for b in self.mechanism.bodies]
        ).reshape(len(self.body_names), 3, 3)
        w, v = (self.angular_velocities, self.velocities) if twists is None else twists
        out = body_points_kernel(
            self.positions, self.rotations, arms,
            np.ascontiguousarray(w, dtype=float), np.ascontiguousarray(v, dtype=float),
        )
        if twists is None:
            self._cache["points"] = out
        return out

    def characteristic_points(self) -> np.ndarray:
        """Positions of each body's first three characteristic points, shape (M, B, 3, 3)."""
        return self._point_kinematics()[0]

    def point_velocities(self, twists: tuple[np.ndarray, np.ndarray] | None = None):
        """Velocities of the characteristic points, shape (M, B, 3, 3).

        Parameters
        ----------
        twists : (ndarray (M, B, 3), ndarray (M, B, 3)), optional
            (ω, v) to use instead of the recorded ones (then not cached).
        """
        return self._point_kinematics(twists)[1]

    def joint_coordinates(self) -> dict[str, np.ndarray]:
        """Relative coordinate of each 1-DOF joint along the motion, relative to assembly.

        Returns
        -------
        coordinates : dict of str to ndarray, shape (M,)
            Revolute/helical: rotation angle of the child relative to the parent about the
            joint axis [rad]; prismatic: slide [m]. Other kinds are omitted.
        """
        out = {}
        eye = np.broadcast_to(np.eye(3), (self.n_steps, 3, 3))
        for joint in self.mechanism.joints:
            if joint.kind not in ("revolute", "helical", "prismatic"):
                continue
            frame = joint.frame

            def pose(name: str):
                if name == GROUND:
                    return eye, np.zeros((self.n_steps, 3)), np.zeros(3)
                b = self._index(name)
                return (self.rotations[:, b], self.positions[:, b],
                        np.asarray(self.mechanism.bodies[b].center_of_mass))

            rp, xp, cp = pose(joint.parent)
            rc, xc, cc = pose(joint.child)
            if joint.kind == "prismatic":
                p0 = np.asarray(joint.point)
                pp = xp + np.einsum("mij,j->mi", rp, p0 - cp)
                pc = xc + np.einsum("mij,j->mi", rc, p0 - cc)
                out[joint.name] = np.einsum("mi,mi->m", rp @ frame[:, 2], pc - pp)
            else:
                rel = np.einsum("mji,mjk->mik", rp @ frame, rc @ frame)
                ang = np.arctan2(rel[:, 1, 0] - rel[:, 0, 1], rel[:, 0, 0] + rel[:, 1, 1])
                out[joint.name] = np.unwrap(ang)
        return out

    # ----------------------------------------------------------------- screw axes
    def body_axes(self) -> dict[str, screw.ScrewAxis]:
        """Closed-form ISA of every body at every step (eq. 3 from point velocities).

        Returns
        -------
        axes : dict of str to ScrewAxis, each of batch shape (M,)
        """
        if "body_axes" not in self._cache:
            axes = screw.axis_from_point_velocities(
                self.characteristic_points(), self._at_rest_to_zero(*self._point_kinematics()[1:])
            )
            self._cache["body_axes"] = axes
        axes = self._cache["body_axes"]
        return {name: axes[:, b] for b, name in enumerate(self.body_names)}

    #: A body whose point speeds are below this fraction of the largest point speed of the
    #: whole run is at rest (its velocities are round-off, e.g. at the ends of a stroke).
    REST_RTOL = 1e-10

    def _at_rest_to_zero(self, u: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Zero the point velocities u (M, B, 3, 3) of bodies at rest relative to the run.

        ``speed`` (M, B) is the largest point speed of each body.
        """
        scale = float(speed.max(initial=0.0))
        rest = speed <= self.REST_RTOL * scale
        if not rest.any():
            return u
        return np.where(rest[..., None, None], 0.0, u)

    def _pairs(self, pairs) -> list[tuple[str, str]]:
        if pairs is None:
            names = self.body_names
            return [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]
        out = []
        for pair in pairs:
            if len(pair) != 2:
                raise WorkbenchError(f"pairs: expected (body_i, body_j), got {pair!r}")
            for name in pair:
                if name != GROUND:
                    self._index(name)
            out.append((pair[0], pair[1]))
        return out

    def joined_pairs(self) -> list[tuple[str, str]]:
        """(parent, child) of every joint."""
        return [(j.parent, j.child) for j in self.mechanism.joints]

    def relative_axes(self, pairs=None) -> dict[tuple[str, str], screw.ScrewAxis]:
        """Closed-form relative ISA (eqs. 4–10) of body j w.r.t. body i at every step.

        Parameters
        ----------
        pairs : iterable of (str, str), optional
            Default: all pairs of moving bodies. ``"ground"`` is allowed.

        Returns
        -------
        axes : dict of (str, str) to ScrewAxis, each of batch shape (M,)
        """
        plist = self._pairs(pairs)
        done = self._cache.setdefault("relative_axes", {})  # pair -> ScrewAxis (M,)
        todo = list(dict.fromkeys(p for p in plist if p not in done))
        if todo:
            body = self.body_axes()
            rest = screw.ScrewAxis._trusted(
                np.zeros((self.n_steps, 3)), np.zeros((self.n_steps, 3)),
                np.zeros(self.n_steps), np.zeros(self.n_steps),
            )
            ai = screw.ScrewAxis.stack([rest if a == GROUND else body[a] for a, _ in todo],
                                       axis=1)
            aj = screw.ScrewAxis.stack([rest if b == GROUND else body[b] for _, b in todo],
                                       axis=1)
            rel = screw.relative_axis(ai, aj)
            # bodies moving together leave round-off relative translations
            scale = float(self._point_kinematics()[2].max(initial=0.0))
            rel = screw.rest_below(rel, self.REST_RTOL * scale)
            _freeze(rel)
            done.update({pair: rel[:, k] for k, pair in enumerate(todo)})
        return {pair: done[pair] for pair in plist}

    def numerical_twists(self, order: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Twists differentiated from the stored poses on SE(3).

        Parameters
        ----------
        order : {2, 1}
            2: central ``log(H(t−h)⁻¹ H(t+h)) / 2h`` (second order; one-sided at the ends);
            1: forward ``log(H(t)⁻¹ H(t+h)) / h``.

        Returns
        -------
        omega : ndarray, shape (M, B, 3)
            Angular velocity, global frame.
        velocity : ndarray, shape (M, B, 3)
            Velocity of the reference point, global frame.
        valid : ndarray of bool, shape (M,)
            Steps where the stencil has the requested order (interior steps).
        """
        if order not in (1, 2):
            raise WorkbenchError(f"order: expected 1 or 2, got {order!r}")
        key = ("numerical_twists", order)
        if key not in self._cache:
            self._cache[key] = self._numerical_twists(order)
        return self._cache[key]

    def _numerical_twists(self, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r, x, t = self.rotations, self.positions, self.time
        m = self.n_steps
        if m < (3 if order == 2 else 2):
            raise WorkbenchError(
                f"numerical twists of order {order} need at least {3 if order == 2 else 2} "
                f"steps, got {m}")
        k = np.arange(m)
        lo = np.clip(k - (1 if order == 2 else 0), 0, m - 2)
        hi = np.clip(k + 1, 1, m - 1)
        valid = np.ones(m, dtype=bool)
        if order == 2:
            valid[[0, -1]] = False
        else:
            valid[-1] = False
        # relative motion in the frame at t_lo: H_lo^{-1} H_hi = exp(2hξ + O(h³)) by BCH for
        # H(t±h) = H(t) exp(±hξ + h²ξ'/2 + …): the body twist at t itself, mapped to the
        # global frame with R(t) (compiled: lie.se3_log per step and body)
        omega, velocity = se3_difference_kernel(r, x, t, lo.astype(np.int64), hi.astype(np.int64))
        return omega, velocity, valid

    def numerical_axes(self, order: int = 2) -> dict[str, screw.ScrewAxis]:
        """ISAs of the numerically differentiated twists (see :meth:`numerical_twists`).

        Returns
        -------
        axes : dict of str to ScrewAxis, each of batch shape (M,)
        """
        key = ("numerical_axes", order)
        if key not in self._cache:
            w, v, _ = self.numerical_twists(order)
            # differentiated rotations of a translating body are round-off, not rotation:
            # |ω|·size below 1e-9 |v| counts as ω = 0 (as eq. 3 does with its rtol)
            size = self.size()
            still = np.linalg.norm(w, axis=-1) * size <= 1e-9 * np.linalg.norm(v, axis=-1)
            w = np.where(still[..., None], 0.0, w)
            self._cache[key] = screw.axis_from_twist(w, v, self.positions)
        axes = self._cache[key]
        return {name: axes[:, b] for b, name in enumerate(self.body_names)}

    def projected_twists(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocities projected onto the mode space at each stored configuration.

        Returns
        -------
        omega, velocity : ndarray, shape (M, B, 3)
            The orthogonal projection of the integrated twist onto the null space of the
            constraint Jacobian ``J(q)`` (all joint constraints, redundant ones included).
        """
        if "projected" not in self._cache:
            x = np.concatenate([self.angular_velocities, self.velocities], axis=-1)
            every = self._blocks()
            if every.coeffs.shape[1] <= DENSE_PROJECTION_ROWS:
                # all rows, the best 6B − mobility of them at every step (pivoted Cholesky):
                # redundancies that move between joint components along the run are fine
                rank = 6 * len(self.body_names) - self.mobility
                res = mode_projection(every, x, rank=rank)
                self._cache["velocity_residual"] = res.residual  # over all rows
            else:
                rows = every.select(mode_row_indices(self.mechanism))
                res = mode_projection(rows, x)
                if rows is every:  # no redundant rows: the residual is over all of them
                    self._cache["velocity_residual"] = res.residual
            self._cache["projected"] = (res.twists_com[..., :3], res.twists_com[..., 3:])
            self._cache["conditioning"] = res.conditioning
        return self._cache["projected"]

    #: Steps where (smallest / largest pivot of J Jᵀ)² is below this are singular
    #: configurations (σ_min/σ_max of the independent constraint rows below 1e-4).
    SINGULAR_RATIO = 1e-8

    def singular_steps(self) -> np.ndarray:
        """Bool per step, shape (M,): configuration singular (rows of J lose rank).

        Independent constraint rows at assembly that become (nearly) dependent mark a
        configuration singularity along the run (the mobility rises there): the smallest
        Cholesky pivot of ``J Jᵀ`` collapses (see
        :class:`workbench.motion.projection.ModeProjection`). Small systems re-pivot at every
        step; large ones (sparse path) keep one elimination order, where
        the last row of a dependent set gets the vanishing pivot.
        """
        self.projected_twists()
        return self._cache["conditioning"] < self.SINGULAR_RATIO

    def mode_axes(self) -> dict[str, screw.ScrewAxis]:
        """Kinematic-mode ISAs at each stored configuration (projected velocity, eq. 3).

        Returns
        -------
        axes : dict of str to ScrewAxis, each of batch shape (M,)
        """
        if "mode_axes" not in self._cache:
            w, v = self.projected_twists()
            self._cache["mode_axes"] = screw.axis_from_point_velocities(
                self.characteristic_points(),
                self._at_rest_to_zero(*self._point_kinematics((w, v))[1:]),
            )
        axes = self._cache["mode_axes"]
        return {name: axes[:, b] for b, name in enumerate(self.body_names)}

    def batched_axes(self, source: str = "closed", order: int = 2) -> screw.ScrewAxis:
        """The axes of all bodies at once, batch shape (M, B) (bodies in array order).

        Parameters
        ----------
        source : {"closed", "numerical", "modes"}
            :meth:`body_axes`, :meth:`numerical_axes` (with ``order``) or :meth:`mode_axes`.
        order : {2, 1}
            Only for ``"numerical"``.

        Returns
        -------
        axes : ScrewAxis, batch shape (M, B)
        """
        if source == "closed":
            self.body_axes()
            return self._cache["body_axes"]
        if source == "numerical":
            self.numerical_axes(order)
            return self._cache[("numerical_axes", order)]
        if source == "modes":
            self.mode_axes()
            return self._cache["mode_axes"]
        raise WorkbenchError(
            f"source: expected 'closed', 'numerical' or 'modes', got {source!r}")

    # ----------------------------------------------------------------- validation
    def velocity_residual(self) -> np.ndarray:
        """‖J(q)·twist‖∞ per step over all joint constraints, shape (M,)."""
        if "velocity_residual" not in self._cache:
            x = np.concatenate([self.angular_velocities, self.velocities], axis=-1)
            self._cache["velocity_residual"] = np.abs(self._blocks().apply(x)).max(
                axis=1, initial=0.0)
        return self._cache["velocity_residual"]

    def _blocks(self):
        """Twist Jacobian of all joint constraints along the run (cached)."""
        if "blocks" not in self._cache:
            self._cache["blocks"] = jacobian_blocks(
                self.mechanism, self.positions, self.rotations
            )
        return self._cache["blocks"]

    def energies(self, gravity: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic and potential energy per step [J], shape (M,) each.

        MechanismError if a body has no mass properties (a kinematic body).
        """
        g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise WorkbenchError(f"gravity: expected 3 finite values, got {gravity!r}")
        bodies = self.mechanism.bodies
        for body in bodies:
            body.require_mass_properties("an energy weighs motion")
        ke, pe = energies_kernel(
            self.positions, self.rotations, self.velocities, self.angular_velocities,
            np.array([b.mass for b in bodies], dtype=float),
            np.array([np.asarray(b.inertia, dtype=float) for b in bodies]).reshape(-1, 3, 3),
            g,
        )
        return ke, pe

    def size(self) -> float:
        """Size of the mechanism: diagonal of the box around all characteristic points [m]."""
        pts = np.concatenate([b.points for b in self.mechanism.bodies])
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))) or 1.0

    def validate(
        self, *, min_rate: float = 1e-3, far: float = 10.0, order: int = 2, gravity: Any = None
    ) -> ValidationReport:
        """Compare closed-form axes with numerical twists and with the kinematic modes.

        The same as :func:`workbench.motion.validation.validate` ``(self, ...)``, which documents
        the parameters and the exclusions.

        Returns
        -------
        report : ValidationReport
        """
        return validate(self, min_rate=min_rate, far=far, order=order, gravity=gravity)

    # ----------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike) -> None:
        """Save as NPZ with a JSON metadata block (mechanism description included)."""
        meta = {
            "format_version": FORMAT_VERSION,
            "mechanism": mechanism_to_dict(self.mechanism),
            "metadata": self.metadata,
            "versions": _versions(),
        }
        np.savez_compressed(
            os.fspath(path),
            time=self.time,
            positions=self.positions,
            rotations=self.rotations,
            velocities=self.velocities,
            angular_velocities=self.angular_velocities,
            metadata=np.array(json.dumps(meta)),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> Trajectory:
        """Load a trajectory written by :meth:`save`."""
        try:
            with np.load(os.fspath(path), allow_pickle=False) as data:
                meta = json.loads(str(data["metadata"]))
                arrays = {k: data[k] for k in (
                    "time", "positions", "rotations", "velocities", "angular_velocities")}
        except (OSError, KeyError, ValueError) as exc:
            raise WorkbenchError(f"{os.fspath(path)}: not a workbench trajectory ({exc})") from None
        if meta.get("format_version") != FORMAT_VERSION:
            raise WorkbenchError(f"{os.fspath(path)}: unsupported format version")
        mech = mechanism_from_dict(meta["mechanism"])
        return cls(mech, metadata=meta.get("metadata", {}), **arrays)

    def axes_csv(self, path: str | os.PathLike | None = None, *, relative: bool = True) -> str:
        """Per-step axes as CSV (one row per step and axis); returns the text.

        Columns: ``time, kind, body_i, body_j, dx, dy, dz, px, py, pz, pitch, magnitude``;
        ``kind`` is ``body`` or ``relative`` (body_i = ``ground`` for body axes).
        """
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["time", "kind", "body_i", "body_j", "dx", "dy", "dz",
                         "px", "py", "pz", "pitch", "magnitude"])
        groups = [("body", (GROUND, n), a) for n, a in self.body_axes().items()]
        if relative:
            groups += [("relative", p, a) for p, a in self.relative_axes().items()]
        for k in range(self.n_steps):
            for kind, (bi, bj), ax in groups:
                writer.writerow([f"{self.time[k]:.9g}", kind, bi, bj,
                                 *(f"{x:.12g}" for x in ax.direction[k]),
                                 *(f"{x:.12g}" for x in ax.point[k]),
                                 f"{ax.pitch[k]:.12g}", f"{ax.magnitude[k]:.12g}"])
        text = buf.getvalue()
        if path is not None:
            with open(path, "w", encoding="utf-8") as fh:
                fh.write(text)
        return text


def _versions() -> dict[str, str]:
    import platform

    import scipy

    from workbench import __version__

    out = {"workbench": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
           "python": platform.python_version()}
    try:  # from the package metadata: only workbench.simulate imports Exudyn
        from importlib.metadata import version

        out["exudyn"] = version("exudyn")
    except Exception:  # pragma: no cover - exudyn is a dependency
        pass
    return out
