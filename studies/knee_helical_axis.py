"""Screw axes of a knee from noisy markers: the whole measured-motion path, truth vs estimate.

A synthetic knee with a known answer (issue 16): the shank turns relative to the thigh
about a tilted axis (10° from the medio-lateral direction) through 0–90–0° of flexion in
2 s, sliding 5 mm/rad along it and rolling back 1 cm/rad (the axis moves posteriorly in
the thigh), while the thigh itself swings and the hip moves forward; 100 Hz; three markers
per segment at 5–10 cm from the axis with 0.5 mm Gaussian noise per coordinate. The path
a user copies:

1. ``from_markers(time, {"thigh": ..., "shank": ...}, filter="gcv")`` — pose fit (SVD),
   GCV smoothing spline, twists on SE(3): a :class:`workbench.motion.Trajectory`;
2. ``traj.relative_axes([("thigh", "shank")])`` — instantaneous helical axes (ISA) of the
   shank relative to the thigh; ``validate(traj)`` — fit residuals, smoothing, exclusions;
3. ``finite_helical_axes(traj, ("thigh", "shank"), step_deg=10)`` and its mean helical axis.

Run::

    python studies/knee_helical_axis.py [--out DIR] [--noise MM] [--filter gcv]

Outputs (default ``results/knee_helical_axis/``): ``truth_vs_estimate.png`` (direction
angle, distance at the knee centre and pitch of the ISA over time, for raw differences and
the chosen filter; the FHA windows), ``scene.png`` (the workbench's Fig.-1 scene of the
measured segments with the relative axis), ``summary.json``.

:func:`knee_motion` and :func:`true_relative_isa` / :func:`true_fha` are the synthetic
motion and its closed forms, also used by ``studies/benchmarks/marker_accuracy.py``.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.motion.helical import finite_helical_axes
from workbench.motion.validation import validate

#: Knee axis in the thigh frame (x lateral, y anterior, z up): 10° from x.
AXIS = np.array([math.cos(math.radians(10.0)), 0.0, math.sin(math.radians(10.0))])
#: A point of the axis at zero flexion (the knee centre, thigh frame) [m].
CENTRE = np.zeros(3)
#: Sliding along the axis [m/rad] (the pitch of the relative screw).
PITCH = 0.005
#: Roll-back: the axis moves posteriorly (−y, perpendicular to the axis) [m/rad].
ROLLBACK = 0.01


def _rollback_dir() -> np.ndarray:
    d = np.array([0.0, -1.0, 0.0])
    d -= (d @ AXIS) * AXIS
    return d / np.linalg.norm(d)


def _rot(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotations about a unit ``axis`` (3,) by ``angle`` (M,): (M, 3, 3)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    a = np.asarray(angle, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


@dataclass
class KneeMotion:
    """The synthetic knee (see the module docstring); all arrays over M frames."""

    time: np.ndarray  # (M,)
    flexion: np.ndarray  # (M,) θ [rad]
    rate: np.ndarray  # (M,) dθ/dt [rad/s]
    thigh_rot: np.ndarray  # (M, 3, 3) global_from_thigh
    thigh_pos: np.ndarray  # (M, 3) thigh frame origin (knee centre at θ = 0) in global
    thigh_markers: np.ndarray  # (K, 3) thigh frame
    shank_markers: np.ndarray  # (K, 3) thigh frame at θ = 0

    def relative(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shank pose in the thigh frame: x ↦ R x + t (rotations (M,3,3), t (M,3))."""
        r = _rot(AXIS, theta)
        t = (CENTRE - np.einsum("mij,j->mi", r, CENTRE) + PITCH * theta[:, None] * AXIS
             + ROLLBACK * theta[:, None] * _rollback_dir())
        return r, t

    def markers(self, noise: float = 0.0, seed: int | None = 0) -> dict[str, np.ndarray]:
        """Global marker trajectories ``{"thigh": (M, K, 3), "shank": (M, K, 3)}`` [m],
        Gaussian noise of ``noise`` [m] per coordinate."""
        rng = np.random.default_rng(seed)
        r, t = self.relative(self.flexion)
        shank_thigh = np.einsum("mij,kj->mki", r, self.shank_markers) + t[:, None]
        out = {}
        for name, local in (("thigh", self.thigh_markers[None]), ("shank", shank_thigh)):
            local = np.broadcast_to(local, (self.time.size, *local.shape[1:]))
            glob = np.einsum("mij,mkj->mki", self.thigh_rot, local) + self.thigh_pos[:, None]
            out[name] = glob + noise * rng.standard_normal(glob.shape)
        return out

    def knee_centre(self) -> np.ndarray:
        """The knee centre (the axis point at the current flexion) in global, (M, 3)."""
        c = CENTRE + PITCH * self.flexion[:, None] * AXIS \
            + ROLLBACK * self.flexion[:, None] * _rollback_dir()
        return np.einsum("mij,mj->mi", self.thigh_rot, c) + self.thigh_pos


def _cluster(k: int, side: float) -> np.ndarray:
    """K markers 5–10 cm from the axis, above (side +1) or below (−1) the knee."""
    u = np.array([0.0, 0.0, 1.0]) - AXIS[2] * AXIS
    u /= np.linalg.norm(u)
    w = np.cross(AXIS, u)
    r = np.linspace(0.05, 0.10, k)
    phi = np.radians(np.linspace(-50.0, 50.0, k)) + (0.0 if side > 0 else math.pi)
    along = np.linspace(-0.04, 0.04, k)[::-1 if k % 2 else 1]
    return (CENTRE + along[:, None] * AXIS + r[:, None] * (np.cos(phi)[:, None] * u
            + np.sin(phi)[:, None] * w))


def knee_motion(markers: int = 3, rate_hz: float = 100.0, duration: float = 2.0) -> KneeMotion:
    """The synthetic knee of issue 16 (module docstring) with ``markers`` per segment."""
    t = np.arange(0.0, duration + 0.5 / rate_hz, 1.0 / rate_hz)
    w = math.pi / duration * 2.0
    theta = 0.25 * math.pi * (1.0 - np.cos(w * t))  # 0 → 90° → 0
    rate = 0.25 * math.pi * w * np.sin(w * t)
    hip = np.array([0.0, 0.0, 0.45])
    swing = 0.35 * np.sin(0.5 * math.pi * t)  # thigh swing about the hip's lateral axis
    thigh_rot = _rot(np.array([1.0, 0.0, 0.0]), swing)
    thigh_pos = (hip + np.array([0.0, 0.3, 0.02]) * t[:, None]
                 - np.einsum("mij,j->mi", thigh_rot, hip))
    return KneeMotion(time=t, flexion=theta, rate=rate, thigh_rot=thigh_rot,
                      thigh_pos=thigh_pos, thigh_markers=_cluster(markers, 1.0),
                      shank_markers=_cluster(markers, -1.0))


def true_relative_isa(knee: KneeMotion) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form ISA of the shank relative to the thigh, global frame.

    With ω = θ̇ n and the axis point c(θ) = c₀ + hθ n + b θ moving with velocity
    (h n + b) θ̇: the ISA passes through ``c + n × b`` (thigh frame), direction
    ``sign(θ̇) n``, pitch ``h`` (b ⊥ n); then mapped to the global frame by the thigh pose.

    Returns
    -------
    direction, point : ndarray, shape (M, 3)
    pitch : ndarray, shape (M,)
    """
    b = ROLLBACK * _rollback_dir()
    c = CENTRE + PITCH * knee.flexion[:, None] * AXIS + b * knee.flexion[:, None]
    x = c + np.cross(AXIS, b)
    n = np.sign(knee.rate)[:, None] * AXIS
    direction = np.einsum("mij,mj->mi", knee.thigh_rot, n)
    point = np.einsum("mij,mj->mi", knee.thigh_rot, x) + knee.thigh_pos
    return direction, point, np.full(knee.time.size, PITCH)


def true_fha(knee: KneeMotion, start: np.ndarray, stop: np.ndarray, mid: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Finite helical axes of the shank relative to the thigh between steps ``start`` and
    ``stop``, in the global frame at step ``mid`` (each (W,) int).

    From the relative displacement D = G(θ_b) G(θ_a)⁻¹ in the thigh frame by the Rodrigues
    form: angle θ and direction n from tr R and its antisymmetric part, pitch n·t/θ, point
    ``(t⊥ + cot(θ/2) n × t⊥)/2`` (Spoor and Veldpaus 1980).

    Returns
    -------
    direction, point : ndarray, shape (W, 3)
    pitch, angle : ndarray, shape (W,)
    """
    ra, ta = knee.relative(knee.flexion[start])
    rb, tb = knee.relative(knee.flexion[stop])
    r = rb @ np.swapaxes(ra, -1, -2)
    t = tb - np.einsum("mij,mj->mi", r, ta)
    ang = np.arccos(np.clip(0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0))
    vee = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0],
                    r[:, 1, 0] - r[:, 0, 1]], axis=-1)
    n = vee / (2.0 * np.sin(ang))[:, None]
    along = np.sum(n * t, axis=-1)
    tp = t - along[:, None] * n
    c = 0.5 * (tp + np.cross(n, tp) / np.tan(0.5 * ang)[:, None])
    rot = knee.thigh_rot[mid]
    return (np.einsum("mij,mj->mi", rot, n), np.einsum("mij,mj->mi", rot, c)
            + knee.thigh_pos[mid], along / ang, ang)


def axis_errors(direction: np.ndarray, point: np.ndarray, pitch: np.ndarray,
                true_dir: np.ndarray, true_point: np.ndarray, true_pitch: np.ndarray,
                centre: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Direction angle [rad], distance at the joint centre [m], pitch error [m/rad].

    The distance is that of the true axis' point nearest ``centre`` from the estimated
    line (all arrays (..., 3) or (...)).
    """
    cos = np.clip(np.abs(np.sum(direction * true_dir, axis=-1)), 0.0, 1.0)
    angle = np.arccos(cos)
    q = true_point + np.sum((centre - true_point) * true_dir, axis=-1)[..., None] * true_dir
    d = q - point
    d = d - np.sum(d * direction, axis=-1)[..., None] * direction
    return angle, np.linalg.norm(d, axis=-1), np.abs(pitch - true_pitch)


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from workbench import draw
    from workbench.measure import from_markers

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/knee_helical_axis")
    parser.add_argument("--noise", type=float, default=0.5, help="marker noise [mm]")
    parser.add_argument("--filter", default="gcv")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    knee = knee_motion(3)
    markers = knee.markers(args.noise * 1e-3, seed=args.seed)
    pair = ("thigh", "shank")
    true_d, true_p, true_h = true_relative_isa(knee)
    centre = knee.knee_centre()
    fig = Figure(figsize=(9.0, 9.0), layout="constrained")
    axs = fig.subplots(4, 1, sharex=True)
    summary: dict[str, object] = {"noise_mm": args.noise, "filter": args.filter}
    for label, filt, color in (("raw differences", "none", "0.6"),
                               (args.filter, args.filter, "C0")):
        traj = from_markers(knee.time, markers, filter=filt, name="knee")
        ax = traj.relative_axes([pair])[pair]
        ang, dist, dh = axis_errors(ax.direction, ax.point, ax.pitch, true_d, true_p, true_h,
                                    centre)
        slow = np.abs(knee.rate) < 0.1 * np.abs(knee.rate).max()
        keep = ~slow
        for row, val, scale in ((0, ang, 180.0 / math.pi), (1, dist, 1e3), (2, dh, 1e3)):
            axs[row].semilogy(knee.time, np.where(keep, val * scale, np.nan), color=color,
                              label=label)
        summary[label] = {"isa_median_angle_deg": float(np.degrees(np.median(ang[keep]))),
                          "isa_median_distance_mm": float(1e3 * np.median(dist[keep])),
                          "isa_median_pitch_mm_per_rad": float(1e3 * np.median(dh[keep]))}
        if filt == args.filter:
            fha = finite_helical_axes(traj, pair, step_deg=10)
            td, tp, th, _ = true_fha(knee, fha.start, fha.stop, fha.middle)
            fa, fd, fh = axis_errors(fha.global_axes.direction, fha.global_axes.point,
                                     fha.global_axes.pitch, td, tp, th, centre[fha.middle])
            mid_t = knee.time[fha.middle]
            axs[3].plot(mid_t, np.degrees(fa), "o", color=color, label="FHA angle [deg]")
            axs[3].plot(mid_t, 1e3 * fd, "s", color="C1", label="FHA distance [mm]")
            mean = fha.mean()
            summary["fha"] = {"windows": int(fha.start.size),
                              "median_angle_deg": float(np.degrees(np.median(fa))),
                              "median_distance_mm": float(1e3 * np.median(fd)),
                              "mean_axis_direction_thigh": mean.direction.tolist(),
                              "true_axis_direction_thigh": AXIS.tolist()}
            report = validate(traj)
            summary["validation"] = report.to_dict().get("measured", {})
            draw.save_figure(draw.plot_scene(traj, relative=[pair]), out / "scene.png")
    axs[0].set_ylabel("ISA direction\nerror [deg]")
    axs[1].set_ylabel("ISA distance at the\nknee centre [mm]")
    axs[2].set_ylabel("ISA pitch error\n[mm/rad]")
    axs[3].set_ylabel("FHA (10°) errors")
    axs[3].set_xlabel("time [s]")
    for a in axs:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"knee: shank relative to thigh, {args.noise} mm marker noise, 3 markers "
                 "per segment\n(ISA: steps below 10 % of the peak relative rate left out)",
                 fontsize=11)
    draw.save_figure(fig, out / "truth_vs_estimate.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    print(json.dumps({k: v for k, v in summary.items() if k != "validation"}, indent=2))
    print(f"wrote {out}/truth_vs_estimate.png, scene.png, summary.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
