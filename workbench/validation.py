"""Validation of a recorded motion: closed form vs numerical twists vs kinematic modes.

:func:`validate` (also :meth:`workbench.trajectory.Trajectory.validate`) compares, per body
and step, the closed-form screw axes of the integrated motion (paper eq. 3 from the node
velocities) with the axes of twists differentiated numerically from the stored poses and
with the axes of the twists projected onto the mode space at each stored configuration. It
reports the largest differences, the steps excluded and why, the constraint residuals and,
for conservative runs, the energy balance, in a :class:`ValidationReport`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench._trajectory_kernels import axis_differences_kernel, twist_errors_kernel
from workbench.joint_constraints import position_residual_parts

if TYPE_CHECKING:
    from workbench.trajectory import Trajectory

__all__ = ["ValidationReport", "validate"]


@dataclass
class ValidationReport:
    """Closed form vs numerical twists vs kinematic modes, per body.

    Attributes
    ----------
    bodies : dict of str to dict
        Per body: ``numerical`` and ``modes``, each a dict with ``twist`` (largest twist
        error ``‖Δω‖ L + ‖Δv‖`` at the centre of mass over the body's peak ``‖ω‖ L + ‖v‖``,
        L the mechanism size: well conditioned at every step; a body at rest over the whole
        run, below ``Trajectory.REST_RTOL`` of the largest peak, over that peak), ``angle``
        (largest axis direction angle [rad]), ``distance`` (largest axis distance [m]),
        ``pitch`` (largest pitch difference [m/rad]), ``compared`` and ``excluded`` (step
        counts for the axis comparisons) and ``singular`` (steps at configuration
        singularities, excluded from both).
    position_residual : float
        Largest joint position violation over the run [m] (translations).
    rotation_residual : float
        Largest joint orientation violation [rad].
    velocity_residual : float
        Largest velocity-constraint violation ‖J(q)·twist‖∞ [m/s or rad/s].
    energy : dict
        ``kinetic`` (M,) and ``potential`` (M,) energies [J] and ``relative_drift`` (largest
        change of the total over its initial value), for conservative (free) runs.
    settings : dict
        Thresholds used to exclude steps.
    """

    bodies: dict[str, dict[str, dict[str, float]]]
    position_residual: float
    rotation_residual: float
    velocity_residual: float
    energy: dict[str, Any] = field(default_factory=dict)
    settings: dict[str, float] = field(default_factory=dict)

    def worst(self, against: str = "numerical") -> dict[str, float]:
        """Largest angle, distance and pitch difference over all bodies."""
        keys = ("twist", "angle", "distance", "pitch")
        vals = {k: 0.0 for k in keys}
        for rec in self.bodies.values():
            for k in keys:
                vals[k] = max(vals[k], rec[against][k])
        return vals

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (energy arrays summarised)."""
        energy = {k: v for k, v in self.energy.items() if not isinstance(v, np.ndarray)}
        return {
            "bodies": self.bodies,
            "position_residual": self.position_residual,
            "rotation_residual": self.rotation_residual,
            "velocity_residual": self.velocity_residual,
            "energy": energy,
            "settings": self.settings,
        }

    def __str__(self) -> str:
        lines = [f"{'body':<10}{'vs':<11}{'twist':>10}{'angle':>10}{'distance':>10}"
                 f"{'pitch':>10}{'steps':>7}{'excl.':>7}{'sing.':>6}"]
        for name, rec in self.bodies.items():
            for against in ("numerical", "modes"):
                r = rec[against]
                lines.append(
                    f"{name:<10}{against:<11}{r['twist']:>10.2e}{r['angle']:>10.2e}"
                    f"{r['distance']:>10.2e}{r['pitch']:>10.2e}{r['compared']:>7d}"
                    f"{r['excluded']:>7d}{r['singular']:>6d}"
                )
        lines.append(
            f"constraint residuals: position {self.position_residual:.2e} m, rotation "
            f"{self.rotation_residual:.2e} rad, velocity {self.velocity_residual:.2e}"
        )
        if "relative_drift" in self.energy:
            lines.append(f"energy drift (free run): {self.energy['relative_drift']:.2e}")
        return "\n".join(lines)


def validate(
    traj: Trajectory, *, min_rate: float = 1e-3, far: float = 10.0, order: int = 2,
    gravity: Any = None,
) -> ValidationReport:
    """Compare closed-form axes with numerical twists and with the kinematic modes.

    Parameters
    ----------
    traj : Trajectory
    min_rate : float, default 1e-3
        Steps where a body's |ω| is below ``min_rate`` times its largest |ω| over the run
        (it barely turns: no meaningful axis point) are excluded and counted, as are the
        first and last steps (no central stencil) for the numerical comparison.
    far : float, default 10
        Steps where the closed-form axis lies farther than ``far`` times the mechanism
        size (:meth:`Trajectory.size`) from the body's centre of mass (a near-translation,
        whose axis position is ill-conditioned) are excluded and counted too.
    order : {2, 1}
        Order of the numerical differentiation.
    gravity : array-like, shape (3,), optional
        For the energy balance; default: the gravity recorded in the metadata.

    Returns
    -------
    report : ValidationReport
    """
    # batched over all bodies at once: (M, B)
    closed = traj.batched_axes("closed")
    numerical = traj.batched_axes("numerical", order)
    modes = traj.batched_axes("modes")
    size = traj.size()
    w_num, v_num, valid = traj.numerical_twists(order)
    w_mod, v_mod = traj.projected_twists()
    singular = traj.singular_steps()
    n_singular = int(singular.sum())
    regular = ~singular
    rotating = closed.is_rotation
    w = np.where(rotating, closed.magnitude, 0.0)  # (M, B)
    run_rate = float(w.max(initial=0.0))
    # turning: above min_rate of its own peak and not negligible against the run
    peak = np.maximum(w.max(axis=0, initial=0.0), 1e-300)
    turning = (w > min_rate * peak) & (w > traj.REST_RTOL * run_rate)
    # an axis far from the body (a near-translation) has an ill-conditioned position
    off = closed.point - traj.positions
    turning &= np.einsum("mbi,mbi->mb", off, off) <= (far * size) ** 2
    # pure translations are compared by their direction
    translating = closed.is_translation
    speed = np.where(translating, closed.magnitude, 0.0)
    sliding = translating & (
        speed > min_rate * np.maximum(speed.max(axis=0, initial=0.0), 1e-300)
    )
    results = {}
    for label, other, mask, (wo, vo) in (
        ("numerical", numerical, valid & regular, (w_num, v_num)),
        ("modes", modes, regular, (w_mod, v_mod)),
    ):
        mk = mask[:, None]
        rot = mk & turning & other.is_rotation
        both = rot | (mk & sliding & other.is_translation)
        angle, dist, dpitch = axis_differences_kernel(
            closed.direction, closed.point, closed.pitch,
            other.direction, other.point, other.pitch, both, rot,
        )
        # relative twist error at the centre of mass: well conditioned at every step
        err, twist_scale = twist_errors_kernel(
            traj.angular_velocities, traj.velocities, wo, vo, size
        )
        tpeak = twist_scale.max(axis=0, initial=0.0)  # (B,)
        # a body at rest over the whole run (e.g. fixed to the ground) is measured
        # against the run's largest twist, not its own round-off
        run_peak = float(tpeak.max(initial=0.0))
        tpeak = np.where(tpeak <= traj.REST_RTOL * run_peak, run_peak, tpeak)
        emax = np.where(mask[:, None], err, 0.0).max(axis=0, initial=0.0)
        twist = np.divide(emax, tpeak, out=np.zeros_like(emax), where=tpeak > 0.0)
        results[label] = (twist, angle, dist, dpitch, both.sum(axis=0))
    bodies = {}
    for b, name in enumerate(traj.body_names):
        rec = {}
        for label, (twist, angle, dist, dpitch, compared) in results.items():
            rec[label] = {
                "twist": float(twist[b]),
                "angle": float(angle[b]),
                "distance": float(dist[b]),
                "pitch": float(dpitch[b]),
                "compared": int(compared[b]),
                "excluded": int(traj.n_steps - compared[b]),
                "singular": n_singular,
            }
        bodies[name] = rec
    parts = position_residual_parts(traj.mechanism, traj.positions, traj.rotations)
    pos = max((float(dx.max(initial=0.0)) for dx, _ in parts.values()), default=0.0)
    rot = max((float(dp.max(initial=0.0)) for _, dp in parts.values()), default=0.0)
    energy: dict[str, Any] = {}
    if gravity is None:
        gravity = traj.metadata.get("gravity")
    ke, pe = traj.energies(gravity)
    total = ke + pe
    energy.update(kinetic=ke, potential=pe)
    # the balance is only a check for conservative runs: free, no applied forces
    if traj.metadata.get("drive", {}).get("kind") == "free" and not traj.metadata.get(
        "forces"
    ):
        scale = max(abs(float(total[0])), 1e-300)
        energy["relative_drift"] = float(np.max(np.abs(total - total[0])) / scale)
    return ValidationReport(
        bodies=bodies,
        position_residual=pos,
        rotation_residual=rot,
        velocity_residual=float(traj.velocity_residual().max(initial=0.0)),
        energy=energy,
        settings={"min_rate": min_rate, "far": far, "size": size, "order": order},
    )
