"""Throughput of the screw-axis core against the memory-bandwidth limit of this machine.

The strict limit (issue 13): an axis needs at least 104 bytes of traffic (48 in: ω and v;
56 out: direction, point, pitch), and a plain numpy copy of those 104 bytes moves them twice
(read and write), so

    ratio = copy time of N·104 bytes / (2 × function time for N axes)

is the share of the copy's bandwidth a function reaches (1 = as fast as memory allows for
the bytes it must move; the functions really move more: magnitude, the point per sample of
``relative_axis``'s two input axes, its branch codes). The copy goes into a warm
destination, and each function is timed twice: returning fresh arrays (what a plain call
pays, first-touch page faults of the new outputs included) and with ``out=``, preallocated
buffers filled in place. Copy and function are timed alternately in one run (best of
``REPEAT`` each), so the ratios are comparable across machines and loads.

Run: ``python studies/benchmarks/screw_throughput.py [N]`` (N axes, default 2·10⁶). Goals:
``axis_from_twist`` with ``out=`` >= 0.25, ``relative_axis`` with ``out=`` >= 0.15.

Measured on the development machine (2 shared cores, other jobs running; ranges over
several runs): with ``out=`` ``axis_from_twist`` 0.28–0.45 and ``relative_axis``
0.18–0.22; with fresh outputs 0.12–0.23 and 0.13–0.15. Before the ``out=`` buffers and the
kernel rework (fresh outputs only): 0.14–0.17 and 0.04. What limited them: for
``axis_from_twist`` the first touch of the fresh outputs (the kernel itself, on warm
buffers, was at 0.25: four divisions per axis in the scaled formulas,
now one of each on the direct path); for ``relative_axis`` arithmetic (atan2, sin and cos
per axis, now none, and a choice of row per input field and sample, now none).

Issue 14 (thin triangles, scaling, far axes) added to the hot loops only range tests and,
in ``relative_axis``'s general branch, one distance comparison; the scaled and far samples
are flagged and redone off the loop. Measured alternately with the previous version under a
load average of 7 on the 2 cores: ``relative_axis`` with ``out=`` 0.13–0.155 before and
0.13–0.154 after, ``axis_from_twist`` 0.31–0.42 and 0.29–0.39 (its kernel is unchanged);
in cache, the general branch of ``relative_axis`` costs ~15 % more compute (the distance
comparison).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from workbench import screw

#: Timed repetitions of each function and of its copy baseline (alternating).
REPEAT = 9
#: Bytes per axis of the strict limit: 48 in (ω, v) and 56 out (direction, point, pitch).
BYTES_PER_AXIS = 48 + 56
#: The goals of issue 13 (with ``out=``).
GOALS = {"axis_from_twist": 0.25, "relative_axis": 0.15}


def ratio(fn: Callable[[], object], n: int, repeat: int = REPEAT) -> tuple[float, float]:
    """(axes per second, strict ratio) of ``fn`` on ``n`` axes, copy timed alternately."""
    src = np.ones(n * BYTES_PER_AXIS // 8)
    dst = np.zeros_like(src)
    fn()
    np.copyto(dst, src)
    t_copy = t_fn = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        np.copyto(dst, src)
        t1 = time.perf_counter()
        fn()
        t2 = time.perf_counter()
        t_copy = min(t_copy, t1 - t0)
        t_fn = min(t_fn, t2 - t1)
    return n / t_fn, t_copy / (2.0 * t_fn)


def _buffers(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Warm ``out=`` buffers for ``n`` axes (touched once, as a reused buffer is)."""
    return np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n)


def main(n: int = 2_000_000) -> None:
    rng = np.random.default_rng(0)
    omega, velocity = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    omega2, velocity2 = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    origin = np.zeros(3)
    ai = screw.axis_from_twist(omega, velocity, origin)
    aj = screw.axis_from_twist(omega2, velocity2, origin)
    points = rng.normal(size=(n, 3, 3))
    speeds = velocity[:, None, :] + np.cross(omega[:, None, :], points)  # rigid: v + ω × X
    buf = _buffers(n)

    # plain numpy reference of axis_from_twist (what a straightforward version does)
    def numpy_axis() -> tuple[np.ndarray, ...]:
        s = np.einsum("ij,ij->i", omega, omega)
        mag = np.sqrt(s)
        d = omega / mag[:, None]
        p = np.cross(omega, velocity) / s[:, None]
        h = np.einsum("ij,ij->i", omega, velocity) / s
        return d, p, h, mag

    cases: list[tuple[str, str, Callable[[], object]]] = [
        ("axis_from_twist", "fresh", lambda: screw.axis_from_twist(omega, velocity, origin)),
        ("axis_from_twist", "out=",
         lambda: screw.axis_from_twist(omega, velocity, origin, out=buf)),
        ("relative_axis", "fresh", lambda: screw.relative_axis(ai, aj)),
        ("relative_axis", "out=", lambda: screw.relative_axis(ai, aj, out=buf)),
        ("relative_axis_from_twists", "fresh",
         lambda: screw.relative_axis_from_twists(omega, velocity, omega2, velocity2, origin)),
        ("relative_axis_from_twists", "out=",
         lambda: screw.relative_axis_from_twists(
             omega, velocity, omega2, velocity2, origin, out=buf)),
        ("axis_from_point_velocities", "fresh",
         lambda: screw.axis_from_point_velocities(points, speeds)),
        ("axis_from_point_velocities", "out=",
         lambda: screw.axis_from_point_velocities(points, speeds, out=buf)),
        ("numpy axis_from_twist", "fresh", numpy_axis),
    ]

    print(f"screw throughput, N = {n:,} axes; best of {REPEAT}, each alternating with a copy "
          f"of N·{BYTES_PER_AXIS} bytes into a warm buffer (this run)")
    print("ratio = copy time / (2 × function time): share of the strict bandwidth limit")
    print(f"{'function':<28}{'outputs':<8}{'axes/s':>12}{'ratio':>9}{'goal':>7}")
    for name, mode, fn in cases:
        rate, r = ratio(fn, n)
        goal = GOALS.get(name) if mode == "out=" else None
        mark = "" if goal is None else f"{goal:>7.2f} {'ok' if r >= goal else 'MISSED'}"
        print(f"{name:<28}{mode:<8}{rate:>12.3e}{r:>9.3f}{mark}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2_000_000)
