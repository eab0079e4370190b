"""Scaling of the kinematic analysis: open chains and rotating-squares lattices.

Times :func:`workbench.kinematics.analyze` on chains of 100 ... 10^4 links and on
rotating-squares lattices up to 100 x 100, beside Exudyn's dense
``mbs.ComputeSystemDegreeOfFreedom`` on the same chains where it finishes in reasonable time
(``--exudyn-max`` links, default 400; Exudyn grows ~N^3, so 800 links is extrapolated from
the measured points by a fitted power law and marked as such). Prints a Markdown table
(size, DOF, redundant, time, peak memory) and the fitted exponent of our time vs. bodies.

Every case runs in a fresh Python process, so the peak resident memory reported (VmHWM)
is that case's own, imports included (~130 MB of it are numpy, scipy and Exudyn).

Run::

    python studies/benchmarks/kinematics_scaling.py                   # full study (~2 min)
    python studies/benchmarks/kinematics_scaling.py --exudyn-max 800  # measure Exudyn at 800
    python studies/benchmarks/kinematics_scaling.py --quick           # small sizes only

BLAS threads are limited to ``--threads`` (default 1) before numpy is imported: the
multifrontal QR works on many small dense fronts, where threading only adds overhead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes only")
    parser.add_argument("--exudyn-max", type=int, default=400, help="largest chain for Exudyn")
    parser.add_argument("--threads", default="1", help="BLAS threads (OPENBLAS_NUM_THREADS)")
    parser.add_argument("--output", type=Path, default=None, help="write the rows as JSON")
    parser.add_argument(
        "--worker", nargs=3, metavar=("TOOL", "SYSTEM", "SIZE"), help=argparse.SUPPRESS
    )
    return parser.parse_args()


ARGS = _parse() if __name__ == "__main__" else None
if ARGS is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, ARGS.threads)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import subprocess  # noqa: E402

import numpy as np  # noqa: E402

import mechanisms  # noqa: E402
from workbench.kinematics import analyze  # noqa: E402
from workbench.model import Mechanism  # noqa: E402


def _peak_mb() -> float:
    """Peak resident memory of this process [MB]."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def build(system: str, size: int) -> Mechanism:
    """The benchmark mechanism: ``chain`` of ``size`` links or ``squares`` size x size."""
    if system == "chain":
        return mechanisms.build("chain", links=size)
    return mechanisms.build("rotating_squares", rows=size, cols=size)


def time_analyze(mech: Mechanism) -> dict:
    """Wall time and result of one analysis (after a small warm-up analysis)."""
    analyze(mechanisms.build("chain", links=3))
    analyze(mechanisms.build("rotating_squares", rows=2, cols=3))
    start = time.perf_counter()
    analysis = analyze(mech)
    elapsed = time.perf_counter() - start
    return {
        "bodies": len(mech.bodies),
        "dof": analysis.mobility,
        "redundant": analysis.redundant,
        "method": analysis.method,
        "seconds": elapsed,
    }


def time_exudyn(mech: Mechanism) -> dict:
    """Wall time and result of Exudyn's ComputeSystemDegreeOfFreedom on the same chain."""
    import exudyn as exu
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    exu.config.printToConsole = False
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    objects = {"ground": mbs.CreateGround()}
    for body in mech.bodies:
        inertia = RigidBodyInertia(
            mass=body.mass, inertiaTensor=np.array(body.inertia), com=[0.0, 0.0, 0.0]
        )
        objects[body.name] = mbs.CreateRigidBody(
            inertia=inertia,
            referencePosition=list(body.center_of_mass),
            nodeType=exu.NodeType.RotationRotationVector,
        )
    for joint in mech.joints:
        mbs.CreateRevoluteJoint(
            itemNumbers=[objects[joint.parent], objects[joint.child]],
            position=list(joint.point),
            axis=list(joint.axis),
            useGlobalFrame=True,
            show=False,
        )
    mbs.Assemble()
    start = time.perf_counter()
    result = mbs.ComputeSystemDegreeOfFreedom()
    elapsed = time.perf_counter() - start
    return {
        "dof": int(result["degreeOfFreedom"]),
        "redundant": int(result["redundantConstraints"]),
        "seconds": elapsed,
    }


def run_case(tool: str, system: str, size: int) -> dict:
    """Run one case in a fresh interpreter; its result with the process's peak memory."""
    out = subprocess.run(
        [sys.executable, __file__, "--worker", tool, system, str(size)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def worker(tool: str, system: str, size: int) -> None:
    """Entry point of a case process: prints one JSON line."""
    mech = build(system, size)
    result = time_analyze(mech) if tool == "ours" else time_exudyn(mech)
    result["peak_mb"] = _peak_mb()
    print(json.dumps(result, default=lambda o: o.item()))


def fit_exponent(sizes: list[float], seconds: list[float]) -> float:
    """Slope of log(time) against log(size) (least squares)."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def main(args: argparse.Namespace) -> int:
    chain_sizes = [100, 200, 400, 800] if args.quick else [100, 200, 400, 800, 1600, 3200, 10_000]
    lattice_sizes = [10, 20] if args.quick else [10, 20, 40, 70, 100]
    rows = []
    print(
        "| system | bodies | DOF | redundant | analyze [s] | peak RSS [MB] | "
        "Exudyn DOF | Exudyn [s] | Exudyn RSS [MB] | speed-up |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    exudyn_points = []
    for n in chain_sizes:
        ours = run_case("ours", "chain", n)
        row = {"system": f"chain {n}", **ours}
        if n <= args.exudyn_max:
            theirs = run_case("exudyn", "chain", n)
            exudyn_points.append((n, theirs["seconds"]))
            row.update(
                exudyn_dof=theirs["dof"],
                exudyn_seconds=theirs["seconds"],
                exudyn_peak_mb=theirs["peak_mb"],
                exudyn_extrapolated=False,
            )
            assert theirs["dof"] == ours["dof"], (theirs, ours)
        elif len(exudyn_points) >= 2 and n <= 800:
            slope = fit_exponent([p[0] for p in exudyn_points], [p[1] for p in exudyn_points])
            n0, t0 = exudyn_points[-1]
            row.update(
                exudyn_dof=None,
                exudyn_seconds=t0 * (n / n0) ** slope,
                exudyn_extrapolated=True,
                exudyn_exponent=slope,
            )
        rows.append(row)
        _print_row(row)
    for side in lattice_sizes:
        row = {"system": f"squares {side}x{side}", **run_case("ours", "squares", side)}
        rows.append(row)
        _print_row(row)
    chains = [r for r in rows if r["system"].startswith("chain") and r["bodies"] >= 400]
    lattices = [r for r in rows if r["system"].startswith("squares") and r["bodies"] >= 400]
    print()
    for label, subset in (("chain", chains), ("rotating squares", lattices)):
        if len(subset) >= 2:
            slope = fit_exponent([r["bodies"] for r in subset], [r["seconds"] for r in subset])
            print(f"fitted exponent ({label}, >= 400 bodies): time ~ N^{slope:.2f}")
    if len(exudyn_points) >= 2:
        slope = fit_exponent([p[0] for p in exudyn_points], [p[1] for p in exudyn_points])
        print(
            f"fitted exponent (Exudyn ComputeSystemDegreeOfFreedom): time ~ N^{slope:.2f}"
            " (values marked * are extrapolated with it)"
        )
    if args.output:
        args.output.write_text(json.dumps(rows, indent=2, default=lambda o: o.item()))
    return 0


def _print_row(row: dict) -> None:
    ex_t = row.get("exudyn_seconds")
    ex_dof = row.get("exudyn_dof")
    star = "*" if row.get("exudyn_extrapolated") else ""
    ex_t_s = f"{ex_t:.3g}{star}" if ex_t is not None else "-"
    speed = f"{ex_t / row['seconds']:.0f}x{star}" if ex_t is not None else "-"
    ex_mb = row.get("exudyn_peak_mb")
    print(
        f"| {row['system']} | {row['bodies']} | {row['dof']} | {row['redundant']} | "
        f"{row['seconds']:.3f} | {row['peak_mb']:.0f} | "
        f"{ex_dof if ex_dof is not None else '-'} | {ex_t_s} | "
        f"{f'{ex_mb:.0f}' if ex_mb is not None else '-'} | {speed} |",
        flush=True,
    )


if __name__ == "__main__":
    if ARGS.worker:
        worker(ARGS.worker[0], ARGS.worker[1], int(ARGS.worker[2]))
        sys.exit(0)
    sys.exit(main(ARGS))
