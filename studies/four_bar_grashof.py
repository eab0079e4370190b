"""Planar four-bar across the Grashof classes: change points, limit positions, centrodes.

Link lengths ``ground`` g (A–D), ``crank`` a (A–B), ``coupler`` b (B–C), ``rocker`` c (D–C);
with s, l the shortest and longest and p, q the others, Grashof's condition ``s + l <= p + q``
decides whether a link turns fully: crank-rocker (s = crank), double-crank (s = ground),
double-rocker (s = coupler); non-Grashof (``s + l > p + q``) linkages are triple-rockers;
``s + l = p + q`` linkages have a *change point* (all four joints on one line, mobility 2).

Per parameter set (grid over ``ground``, ``crank``, ``rocker``; coupler ``COUPLER``), from the
closure geometry (``mechanisms.planar.four_bar_points``) over the crank angle φ, one assembly
circuit (branch +1 over a full turn when the crank turns fully, else branch +1 forward and
branch −1 back), cross-checked with ``workbench.kinematics.analyze``:

* the class, ``s + l − (p + q)``, whether the crank turns fully, its limit angles otherwise
  (the ends of the crank's arc, unwrapped: ``crank_max_deg`` may exceed 180);
* whether the rocker turns fully, else its limit positions (crank and coupler collinear):
  the extreme rocker angles over the circuit [deg, unwrapped], and at one
  of them the kinematic analysis with the rocker as input: regular (``singular`` False) but
  ``input_singular`` True (the rocker rate vanishes);
* the change point when ``s + l = p + q``: the folded configuration's mobility (expected 2)
  and ``singular`` (expected True), and the mobility next to it (expected 1);
* the smallest transmission angle over the circuit [deg];
* the coupler's centrodes (planar axodes): its instant centre I13 by Kennedy's theorem
  (``line(A, B) ∩ line(D, C)``) in the ground frame (fixed centrode) and in the coupler frame
  (moving centrode), checked against the coupler's screw axis from the kinematic modes at 8
  configurations (largest distance [m]; the axis is normal to the plane with pitch 0).

Outputs (folder ``results/four_bar_grashof/``, or ``--out DIR``, or ``$WORKBENCH_OUT``):
``results.csv`` (via :func:`workbench.study.run_study`), ``grashof_centrodes.png`` (one
representative linkage per class: the linkage at one configuration with the fixed centrode
and the moving centrode placed there, touching at I13), ``grashof_centrodes.csv`` (the
representatives' centrode points) and ``grashof_map.png`` (the classes over the grid).
Near a change point the branch +1 of the closure switches circuits at the flat
configuration, so the rocker range reported there belongs to the path through it.

Run: ``python studies/four_bar_grashof.py [--workers N] [--out DIR]``; as a study file:
``workbench study studies/four_bar_grashof.py --workers 2``.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

import mechanisms
from mechanisms.planar import four_bar_points
from workbench.errors import MechanismError
from workbench.kinematics import analyze

COUPLER = 0.9
SAMPLES = 720  # crank angles over a full turn
TOL = 1e-9
OUTPUT = "results/four_bar_grashof"

parameters = {
    "ground": [1.0, 0.35],
    "crank": [0.3, 0.5, 0.8, 1.1, 1.4],
    "rocker": [0.4, 0.6, 0.9, 1.2],
}
RESULTS = [
    "grashof_class", "change_point", "grashof_margin", "crank_full_turn", "crank_min_deg",
    "crank_max_deg", "rocker_full_turn", "rocker_min_deg", "rocker_max_deg",
    "rocker_limit_singular", "rocker_limit_input_singular", "change_point_mobility",
    "change_point_singular",
    "near_change_point_mobility", "min_transmission_deg", "centrode_check",
]

REPRESENTATIVES: dict[str, tuple[float, float, float, float]] = {
    # name: (ground, crank, coupler, rocker)
    "crank-rocker": (1.0, 0.4, 1.0, 0.8),
    "double-crank": (0.4, 1.0, 0.9, 0.8),
    "double-rocker (Grashof)": (1.0, 0.8, 0.4, 0.9),
    "triple-rocker (non-Grashof)": (1.0, 0.8, 0.9, 0.85),
    "change point": (1.0, 0.4, 0.9, 0.5),
}


# --------------------------------------------------------------------------- geometry
def grashof(g: float, a: float, b: float, c: float) -> tuple[str, bool, float]:
    """(class, change point, s + l − (p + q))."""
    links = sorted([(g, "ground"), (a, "crank"), (b, "coupler"), (c, "rocker")])
    margin = links[0][0] + links[3][0] - links[1][0] - links[2][0]
    change = abs(margin) <= TOL * max(g, a, b, c)
    if margin > TOL * max(g, a, b, c):
        return "triple-rocker", False, margin
    shortest = links[0][1]
    kind = {"crank": "crank-rocker", "ground": "double-crank", "coupler": "double-rocker",
            "rocker": "rocker-crank"}[shortest]
    return kind, change, margin


def _points(phi: float, g: float, a: float, b: float, c: float, branch: int):
    try:
        return four_bar_points(phi, g, a, b, c, branch)
    except MechanismError:
        return None


def circuit(g: float, a: float, b: float, c: float, n: int = SAMPLES) -> dict[str, np.ndarray]:
    """One assembly circuit over the crank angle: φ, branch and the joint points."""
    phis = np.linspace(-math.pi, math.pi, n, endpoint=False)
    plus = [(p, 1, _points(p, g, a, b, c, 1)) for p in phis]
    plus = [x for x in plus if x[2] is not None]
    if not plus:
        raise MechanismError(f"the loop closes at no crank angle (g={g}, a={a}, b={b}, c={c})")
    full = len(plus) == n
    samples = plus
    if not full:
        # the crank oscillates: continue on the other branch, back (one closed circuit);
        # start at the gap so the circuit is contiguous in φ
        ok = np.array([_points(p, g, a, b, c, 1) is not None for p in phis])
        start = int(np.argmax(ok & ~np.roll(ok, 1)))
        order = [(start + k) % n for k in range(n) if ok[(start + k) % n]]
        fwd = [(phis[i], 1, _points(phis[i], g, a, b, c, 1)) for i in order]
        back = [(phis[i], -1, _points(phis[i], g, a, b, c, -1)) for i in reversed(order)]
        samples = fwd + back
    pts = np.array([[*s[2]] for s in samples])  # (M, 4 points A B C D, 3)
    return {"phi": np.array([s[0] for s in samples]), "branch": np.array([s[1] for s in samples]),
            "points": pts, "full_turn": np.array(full)}


def _intersect(p1, d1, p2, d2) -> np.ndarray:
    """Intersection of two lines in the plane (NaN when parallel)."""
    m = np.array([[d1[0], -d2[0]], [d1[1], -d2[1]]])
    if abs(np.linalg.det(m)) < 1e-12 * np.linalg.norm(d1) * np.linalg.norm(d2):
        return np.full(3, np.nan)
    s = np.linalg.solve(m, (p2 - p1)[:2])[0]
    return p1 + s * d1


def instant_centre(pts: np.ndarray) -> np.ndarray:
    """I13 (coupler w.r.t. ground) by Kennedy: line(A, B) ∩ line(D, C); pts (4, 3)."""
    a, b, c, d = pts
    return _intersect(a, b - a, d, c - d)


def coupler_frame(pts: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Coordinates of global point(s) ``x`` in the coupler frame (origin B, x axis to C)."""
    b, c = pts[1], pts[2]
    ex = (c - b) / np.linalg.norm(c - b)
    ey = np.cross([0.0, 0.0, 1.0], ex)
    rel = np.asarray(x) - b
    return np.stack([rel @ ex, rel @ ey], axis=-1)


def centrodes(circ: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Fixed centrode (M, 2) in the ground frame and moving centrode (M, 2) in the coupler's."""
    fixed = np.array([instant_centre(p) for p in circ["points"]])
    moving = np.array([coupler_frame(p, x) for p, x in zip(circ["points"], fixed, strict=True)])
    return fixed[:, :2], moving


def _angle(v: np.ndarray) -> float:
    return math.degrees(math.atan2(v[1], v[0]))


def _analyze(g, a, b, c, phi, branch, input_joint="A"):
    mech = mechanisms.build("four_bar", crank_angle=float(phi), ground=g, crank=a, coupler=b,
                            rocker=c, branch=int(branch), input_joint=input_joint)
    return analyze(mech)


def rocker_limit(g: float, a: float, b: float, c: float) -> tuple[float, int] | None:
    """(crank angle, branch) of a rocker limit position: A, B, C collinear, C above A–D.

    Crank and coupler stretched out (|AC| = a + b) or folded (|AC| = |a − b|); None if the
    rocker has no limit position (it turns fully) or only a degenerate one.
    """
    for ac, sign in ((a + b, 1.0), (abs(a - b), 1.0 if a > b else -1.0)):
        if ac <= 1e-9 * max(g, a, b, c):
            continue
        cos_a = (g**2 + ac**2 - c**2) / (2 * g * ac)
        if abs(cos_a) > 1:
            continue
        phi = math.acos(cos_a)  # direction of C from A, above the ground line
        if sign < 0:
            phi -= math.pi  # folded with a < b: B lies on the other side of A
        for branch in (1, -1):
            pts = _points(phi, g, a, b, c, branch)
            if pts is None:
                continue
            cross = np.cross(pts[1] - pts[0], pts[2] - pts[0])[2]
            if abs(cross) < 1e-9 * max(g, a, b, c) ** 2:
                return phi, branch
    return None


# --------------------------------------------------------------------------- evaluate
def evaluate(params: dict) -> dict:
    """Classify one linkage and trace its circuit, limit positions and centrodes."""
    g, a, c = params["ground"], params["crank"], params["rocker"]
    b = COUPLER
    kind, change, margin = grashof(g, a, b, c)
    circ = circuit(g, a, b, c)
    pts = circ["points"]
    out: dict[str, Any] = {"grashof_class": kind, "change_point": change,
                           "grashof_margin": margin, "crank_full_turn": bool(circ["full_turn"])}
    # crank limit angles: the forward half of the circuit is one contiguous arc of φ
    half = len(circ["phi"]) // 2
    arc = np.degrees(np.unwrap(circ["phi"][:half]))
    out["crank_min_deg"] = math.nan if circ["full_turn"] else float(arc[0])
    out["crank_max_deg"] = math.nan if circ["full_turn"] else float(arc[-1])
    psi = np.degrees(np.unwrap(np.radians([_angle(p[2] - p[3]) for p in pts])))
    rocker_turns = bool(psi.max() - psi.min() > 359.0)
    out["rocker_full_turn"] = rocker_turns
    out["rocker_min_deg"] = math.nan if rocker_turns else float(psi.min())
    out["rocker_max_deg"] = math.nan if rocker_turns else float(psi.max())
    bc = pts[:, 2] - pts[:, 1]
    dc = pts[:, 2] - pts[:, 3]
    cos_mu = np.einsum("ij,ij->i", bc, dc) / (b * c)
    mu = np.degrees(np.arccos(np.clip(np.abs(cos_mu), 0.0, 1.0)))
    out["min_transmission_deg"] = float(mu.min())

    limit = rocker_limit(g, a, b, c)
    if limit is not None and not change:
        ka = _analyze(g, a, b, c, *limit, input_joint="D")
        out["rocker_limit_singular"] = bool(ka.singular)
        out["rocker_limit_input_singular"] = bool(ka.input_singular)
    if change:  # folded flat at φ = 0 or π
        for flat in (0.0, math.pi):
            flat_pts = _points(flat, g, a, b, c, 1)
            if flat_pts is None:
                continue
            spread = abs(float(np.cross(flat_pts[2] - flat_pts[0], flat_pts[3] - flat_pts[0])[2]))
            if spread < 1e-9:
                ka = _analyze(g, a, b, c, flat, 1)
                out["change_point_mobility"] = int(ka.mobility)
                out["change_point_singular"] = bool(ka.singular)
                out["near_change_point_mobility"] = int(_analyze(g, a, b, c, flat + 0.05,
                                                                 1).mobility)
                break

    fixed, _ = centrodes(circ)
    worst = 0.0
    for i in np.linspace(0, len(pts) - 1, 8).astype(int):
        if not np.all(np.isfinite(fixed[i])):
            continue
        try:
            ka = _analyze(g, a, b, c, circ["phi"][i], circ["branch"][i])
        except MechanismError:
            continue
        if ka.singular or ka.input_singular:
            continue
        axis = ka.body_axes(0)["coupler"]
        point = np.asarray(axis.point)
        worst = max(worst, float(np.linalg.norm(point[:2] - fixed[i])),
                    float(abs(abs(axis.direction[2]) - 1.0)), abs(float(axis.pitch)))
    out["centrode_check"] = worst
    return out


# --------------------------------------------------------------------------- report
def _clip(points: np.ndarray, span: float) -> np.ndarray:
    """Points farther than ``span`` (centrode branches through infinity) set to NaN."""
    far = np.any(np.abs(points) >= span, axis=-1, keepdims=True)
    return np.where(far, np.nan, points)


def figures(results_csv: Path, out: Path) -> list[Path]:
    """``grashof_centrodes.png`` (+ CSV) and ``grashof_map.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, axes = plt.subplots(1, len(REPRESENTATIVES), figsize=(4.2 * len(REPRESENTATIVES), 4.6))
    rows = []
    for ax, (name, (g, a, b, c)) in zip(axes, REPRESENTATIVES.items(), strict=True):
        circ = circuit(g, a, b, c)
        fixed, moving = centrodes(circ)
        for k, ((fx, fy), (mx, my)) in enumerate(zip(fixed, moving, strict=True)):
            rows.append([name, k, circ["phi"][k], circ["branch"][k], fx, fy, mx, my])
        k = len(fixed) // 5
        while not np.all(np.isfinite(fixed[k])):
            k += 1
        pts = circ["points"][k]
        bb, cc = pts[1], pts[2]
        ex = (cc - bb) / np.linalg.norm(cc - bb)
        ey = np.cross([0.0, 0.0, 1.0], ex)
        placed = bb[:2] + moving[:, :1] * ex[:2] + moving[:, 1:] * ey[:2]
        span = 3.0 * max(g, a, b, c)
        ax.plot(*_clip(fixed, span).T, "-", color="C0", lw=1.2, label="fixed centrode")
        ax.plot(*_clip(placed, span).T, "-", color="C3", lw=1.2, label="moving centrode")
        ax.plot(pts[[0, 1, 2, 3], 0], pts[[0, 1, 2, 3], 1], "k-o", ms=3, lw=2)
        ax.plot(*fixed[k], "k*", ms=10, label="I13")
        ax.set_title(f"{name}\ng={g:g} a={a:g} b={b:g} c={c:g}", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(-1.3 * max(g, a, b, c), 2.2 * max(g, a, b, c))
        ax.set_ylim(-1.6 * max(g, a, b, c), 1.6 * max(g, a, b, c))
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Coupler centrodes (planar axodes) across the Grashof classes")
    fig.tight_layout()
    paths.append(out / "grashof_centrodes.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    with open(out / "grashof_centrodes.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["linkage", "sample", "crank_angle", "branch", "fixed_x", "fixed_y",
                         "moving_x", "moving_y"])
        writer.writerows(rows)

    with open(results_csv, newline="") as f:
        res = [r for r in csv.DictReader(f)]
    fig, axes = plt.subplots(1, len(parameters["ground"]), figsize=(11, 4.5))
    colors = {"crank-rocker": "C0", "double-crank": "C1", "double-rocker": "C2",
              "rocker-crank": "C4", "triple-rocker": "C3"}
    for ax, g in zip(np.atleast_1d(axes), parameters["ground"], strict=True):
        for r in (r for r in res if float(r["ground"]) == g):
            x, y = float(r["crank"]), float(r["rocker"])
            if r["status"] != "ok":
                ax.plot(x, y, "kx")
                continue
            ax.plot(x, y, "s", ms=14, color=colors.get(r["grashof_class"], "k"))
            if r["change_point"] == "True":
                ax.plot(x, y, "w*", ms=8)
        ax.set_title(f"ground {g:g}, coupler {COUPLER:g}")
        ax.set_xlabel("crank a [m]")
        ax.set_ylabel("rocker c [m]")
        ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], marker="s", ls="", color=v, label=k) for k, v in colors.items()]
    handles.append(plt.Line2D([], [], marker="*", ls="", color="k", label="change point"))
    np.atleast_1d(axes)[-1].legend(handles=handles, fontsize=7)
    fig.tight_layout()
    paths.append(out / "grashof_map.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> None:
    """Run the study and draw the figures."""
    from workbench.study import run_script

    results, out = run_script(__file__, OUTPUT, argv, __doc__.splitlines()[0])
    for path in figures(results, out):
        print(f"figure {path}")


if __name__ == "__main__":
    main()
