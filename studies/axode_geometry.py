"""Second-order screw geometry: the axodes of the Evolution Door's handle panel and of the
Bennett coupler.

For each body, from one simulated stroke: the accelerations at every stored state (solved
from the acceleration-level constraints, :meth:`Trajectory.solve_accelerations`), the rates
of its instantaneous screw axis (direction rate, foot-point velocity, pitch rate) and the
invariants of its fixed and moving axode per step: striction point, central tangent and
distribution parameter (docs/second-order.md). The two axodes touch along the ISA, so the
table checks that they share the invariants; the striction curve is the path of the
striction point.

* Evolution Door, upper handle panel ``U2`` (opening 0.08 → 1.38 rad): the panel both
  folds and turns, its axodes are skew ruled surfaces (distribution parameter ≠ 0).
* Bennett linkage, coupler ``link2`` (the body opposite the ground link): the classical
  spatial 4R whose coupler axodes are hyperboloid-like skew surfaces.

Outputs (folder ``results/axode_geometry/``, or ``--out DIR``, or ``$WORKBENCH_OUT``):
``<case>.csv`` per case (time; ISA direction and point; direction rate, foot-point
velocity, pitch rate; striction point, central tangent and distribution parameter of the
fixed axode; the moving axode's distribution parameter) and ``axode_geometry.png`` (the
striction curves drawn with the ISA rulings at a few steps, and the distribution
parameters over the stroke).

Run: ``python studies/axode_geometry.py [--out DIR] [--step H]``.
"""

from __future__ import annotations

import argparse
import csv
import os

import numpy as np

import mechanisms
from workbench.simulate import simulate

CASES = {
    "door_handle_panel": ("evolution_door", {"opening": 0.08}, (0.0, 1.3), "U2"),
    "bennett_coupler": ("bennett", {}, None, "link2"),
}


def analyse(name: str, params: dict, stroke, body: str, step: float) -> dict:
    """Simulate one stroke and collect the body's second-order geometry per step."""
    mech = mechanisms.build(name, **params)
    traj = simulate(mech, t_end=1.0, step=step, stroke=stroke)
    res = traj.solve_accelerations()
    rate = traj.axis_rates()[body]
    axodes = traj.axode_invariants()[body]
    return {"traj": traj, "residual": float(res.residual.max()), "rate": rate,
            "fixed": axodes.fixed, "moving": axodes.moving}


def write_csv(path: str, data: dict) -> None:
    """Per-step table of one case."""
    traj, rate, fixed, moving = data["traj"], data["rate"], data["fixed"], data["moving"]
    head = (["time"] + [f"n{c}" for c in "xyz"] + [f"p{c}" for c in "xyz"]
            + [f"ndot{c}" for c in "xyz"] + [f"pdot{c}" for c in "xyz"] + ["pitch_rate"]
            + [f"striction{c}" for c in "xyz"] + [f"tangent{c}" for c in "xyz"]
            + ["distribution_parameter", "distribution_parameter_moving", "defined"])
    with open(path, "w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh)
        out.writerow(head)
        for k in range(traj.n_steps):
            out.writerow([f"{traj.time[k]:.6g}"]
                         + [f"{x:.9g}" for x in rate.axis.direction[k]]
                         + [f"{x:.9g}" for x in rate.axis.point[k]]
                         + [f"{x:.9g}" for x in rate.direction_rate[k]]
                         + [f"{x:.9g}" for x in rate.point_velocity[k]]
                         + [f"{rate.pitch_rate[k]:.9g}"]
                         + [f"{x:.9g}" for x in fixed.striction_point[k]]
                         + [f"{x:.9g}" for x in fixed.central_tangent[k]]
                         + [f"{fixed.distribution_parameter[k]:.9g}",
                            f"{moving.distribution_parameter[k]:.9g}",
                            int(rate.defined[k])])


def summary(label: str, data: dict) -> None:
    """Print the case's ranges and the contact check of the two axodes."""
    fixed, moving, rate = data["fixed"], data["moving"], data["rate"]
    ok = rate.defined & ~fixed.cylindrical
    n = len(ok)
    inner = np.zeros(n, dtype=bool)
    inner[n // 10: n - n // 10] = True
    sel = ok & inner
    gap = np.linalg.norm(fixed.striction_point - moving.striction_point, axis=-1)[sel]
    dgap = np.abs(fixed.distribution_parameter - moving.distribution_parameter)[sel]
    dp = fixed.distribution_parameter[sel]
    print(f"{label}: {n} steps, acceleration rows satisfied to {data['residual']:.2e}")
    print(f"  ruled steps (interior) {sel.sum()}, cylindrical {int(fixed.cylindrical.sum())}")
    print(f"  distribution parameter [m/rad]: {dp.min():+.4f} .. {dp.max():+.4f}")
    print(f"  fixed vs moving axode: striction points {gap.max():.1e} m apart, "
          f"distribution parameters {dgap.max():.1e}")
    print(f"  |direction rate| up to {np.linalg.norm(rate.direction_rate, axis=-1).max():.3f} "
          f"1/s, |pitch rate| up to {np.abs(rate.pitch_rate).max():.3f} m/(rad s)")


def figure(path: str, results: dict) -> None:
    """Striction curves with some rulings, and the distribution parameters."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(12, 8))
    for i, (label, data) in enumerate(results.items()):
        fixed, rate = data["fixed"], data["rate"]
        n = len(rate.defined)
        keep = rate.defined & ~fixed.cylindrical
        keep[: n // 20] = keep[n - n // 20:] = False
        ax = fig.add_subplot(2, 2, 1 + i, projection="3d")
        s = np.where(keep[:, None], fixed.striction_point, np.nan)
        ax.plot(*s.T, color="C3", label="striction curve (fixed axode)")
        for k in np.nonzero(keep)[0][:: max(1, keep.sum() // 12)]:
            p, d = fixed.striction_point[k], rate.axis.direction[k]
            seg = np.array([p - 0.3 * d, p + 0.3 * d])
            ax.plot(*seg.T, color="0.5", lw=0.8)
        ax.set_title(f"{label}: ISA rulings at the striction points")
        ax.legend(loc="upper left", fontsize=8)
        ax2 = fig.add_subplot(2, 2, 3 + i)
        t = data["traj"].time
        ax2.plot(t, np.where(keep, fixed.distribution_parameter, np.nan), label="fixed")
        ax2.plot(t, np.where(keep, data["moving"].distribution_parameter, np.nan), "--",
                 label="moving")
        ax2.set_xlabel("time [s]")
        ax2.set_ylabel("distribution parameter [m/rad]")
        ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=os.environ.get("WORKBENCH_OUT",
                                                        "results/axode_geometry"))
    parser.add_argument("--step", type=float, default=1e-3, help="time step [s]")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    results = {}
    for label, (name, params, stroke, body) in CASES.items():
        results[label] = data = analyse(name, params, stroke, body, args.step)
        summary(label, data)
        write_csv(os.path.join(args.out, f"{label}.csv"), data)
    figure(os.path.join(args.out, "axode_geometry.png"), results)
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()
