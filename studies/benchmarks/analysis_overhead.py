"""Cost of the per-step screw analysis relative to the Exudyn solve that produced it.

For the Evolution Door (10⁴ steps), a 50-link chain (2000 steps) and the rotating-squares
lattice 10 x 10 (1000 steps), measured in the same run: the Exudyn solve (``simulate``),
then on the trajectory ``body_axes``, ``relative_axes`` of all joined pairs,
``mode_axes`` (projection onto the mode space at every step) and ``validate`` (numerical
twists, residuals, energy, comparisons). Each analysis runs on a fresh copy of the
trajectory (no cached intermediate results). Prints each time (best of 3) as a fraction
of the solve time (best of 2); goal: <= 10 % together.

Second order (issue 17): the accelerations at every stored state
(``solve_accelerations``), the axis rates of every body, the relative rates of the joined
pairs and the fixed and moving axode invariants of both: alone on a fresh copy, and added
after the first-order pass on the same copy (what the goal is about: <= 5 % of the solve).
Wall and CPU times are both printed (the machine is shared). Measured for all three cases
(the per-step solve is the block sparse Cholesky of the mode projection).

Run: ``python studies/benchmarks/analysis_overhead.py``.
"""

from __future__ import annotations

import time

import mechanisms
from workbench.motion.trajectory import ARRAYS, Trajectory
from workbench.simulate import simulate


def fresh(traj: Trajectory) -> Trajectory:
    """A copy without cached analysis results.

    Made as ``Trajectory.slice`` makes one (the arrays were checked when ``simulate`` built
    the trajectory, inside the solve's time): the constructor's checks of user-given arrays
    are no part of the analysis.
    """
    return Trajectory._trusted(
        traj.mechanism, {name: getattr(traj, name) for name in ARRAYS}, dict(traj.metadata))


def timed(fn, repeat: int = 3, clock=time.perf_counter) -> float:
    """Best of ``repeat`` wall (or ``clock``) times [s] (the machine is shared and noisy)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return best


def case(label: str, mech, t_end: float, step: float, stroke: tuple[float, float],
         *, with_second_order: bool = False) -> None:
    solve = solve_cpu = float("inf")
    for _ in range(2):
        t0, c0 = time.perf_counter(), time.process_time()
        traj = simulate(mech, t_end=t_end, step=step, stroke=stroke)
        solve = min(solve, time.perf_counter() - t0)
        solve_cpu = min(solve_cpu, time.process_time() - c0)
    pairs = traj.joined_pairs()
    parts = {
        "body_axes": timed(lambda: fresh(traj).body_axes()),
        "relative_axes (joined)": timed(lambda: fresh(traj).relative_axes(pairs)),
        "mode_axes": timed(lambda: fresh(traj).mode_axes()),
        "validate": timed(lambda: fresh(traj).validate()),
    }
    # validate includes body and mode axes; together = one pass of everything
    def together() -> None:
        t = fresh(traj)
        t.body_axes()
        t.relative_axes(pairs)
        t.mode_axes()
        t.validate()

    total = timed(together)
    print(f"\n{label}: {traj.n_steps} steps, {len(traj.body_names)} bodies, "
          f"solve {solve:.3f} s")
    for name, t in parts.items():
        print(f"  {name:<24}{t:>9.3f} s {t / solve:>8.1%} of solve")
    print(f"  {'all (one pass)':<24}{total:>9.3f} s {total / solve:>8.1%} of solve  (goal <= 10%)")
    if with_second_order:
        second_order(traj, solve, solve_cpu)


def second_order(traj: Trajectory, solve: float, solve_cpu: float) -> None:
    """Time the second-order pass (accelerations, rates, axodes of bodies and joined pairs).

    Two figures: the pass alone on a fresh copy, and what it adds after the first-order
    pass (body, relative and mode axes, validate) on the same copy, which has already built
    what both share (the constraint Jacobian along the run, the joint residuals); the goal
    is on the latter.
    """
    pairs = traj.joined_pairs()

    def first_pass(t: Trajectory) -> None:
        t.body_axes()
        t.relative_axes(pairs)
        t.mode_axes()
        t.validate()

    def second_pass(t: Trajectory) -> None:
        t.solve_accelerations()
        t.axis_rates()
        t.relative_axis_rates(pairs)
        t.axode_invariants()
        t.axode_invariants(pairs)

    def added(clock) -> float:
        best = float("inf")
        for _ in range(5):
            t = fresh(traj)
            first_pass(t)
            t0 = clock()
            second_pass(t)
            best = min(best, clock() - t0)
        return best

    wall = timed(lambda: fresh(traj).solve_accelerations())
    cpu = timed(lambda: fresh(traj).solve_accelerations(), clock=time.process_time)
    print(f"  {'accelerations':<24}{wall:>9.3f} s {wall / solve:>8.1%} of solve "
          f"(CPU {cpu / solve_cpu:.1%})")
    wall = timed(lambda: second_pass(fresh(traj)))
    cpu = timed(lambda: second_pass(fresh(traj)), clock=time.process_time)
    print(f"  {'second order alone':<24}{wall:>9.3f} s {wall / solve:>8.1%} of solve "
          f"(CPU {cpu / solve_cpu:.1%})")
    wall, cpu = added(time.perf_counter), added(time.process_time)
    print(f"  {'second order added':<24}{wall:>9.3f} s {wall / solve:>8.1%} of solve "
          f"(CPU {cpu / solve_cpu:.1%})  (goal <= 5%)")


def main() -> None:
    door = mechanisms.build("evolution_door", opening=0.08)
    # warm up: load the compiled kernels once (numba caches them on disk)
    warm = fresh(simulate(door, t_end=0.01, step=1e-3, stroke=(0.0, 0.01)))
    warm.validate()
    warm.axode_invariants(warm.joined_pairs())
    case("Evolution Door", door, t_end=10.0, step=1e-3, stroke=(0.0, 1.3),
         with_second_order=True)
    chain = mechanisms.build("chain", links=50)
    case("chain, 50 links", chain, t_end=2.0, step=1e-3, stroke=(0.0, 0.5),
         with_second_order=True)
    lattice = mechanisms.build("rotating_squares", rows=10, cols=10)
    case("rotating squares 10 x 10", lattice, t_end=1.0, step=1e-3, stroke=(0.0, 0.5),
         with_second_order=True)


if __name__ == "__main__":
    main()
