"""Throughput of the screw-axis core against the memory-bandwidth limit of this machine.

Times ``axis_from_twist`` and ``relative_axis`` on 2·10⁶ inputs and, in the same run, a
contiguous memory copy of the same number of bytes into a warm destination (the strict
limit; the functions also pay for allocating their results) and, for information, into a
freshly allocated one. Prints axes per second and the ratio to the copy, for the
minimal byte counts (48 bytes in: ω and v; 56 out: direction, point, pitch) and for the
bytes the functions really move (``axis_from_twist``: ω and v in, 48 bytes; direction,
point, pitch, magnitude out, 64 bytes; ``relative_axis``: two axes of 64 bytes in, 64 out).

Run: ``python studies/benchmarks/screw_throughput.py [N]``. Best of 7 repetitions each.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from workbench import screw


def best_of(fn: Callable[[], object], repeat: int = 7) -> float:
    """Smallest wall time of ``repeat`` calls, seconds."""
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def copy_time(nbytes: int, allocate: bool) -> float:
    """Time of a contiguous copy of ``nbytes`` bytes (into a fresh or a warm destination)."""
    src = np.ones(nbytes // 8)
    if allocate:
        return best_of(lambda: src.copy())
    dst = np.zeros_like(src)
    return best_of(lambda: np.copyto(dst, src))


def main(n: int = 2_000_000) -> None:
    rng = np.random.default_rng(0)
    omega = rng.normal(size=(n, 3))
    velocity = rng.normal(size=(n, 3))
    omega2 = rng.normal(size=(n, 3))
    velocity2 = rng.normal(size=(n, 3))
    origin = np.zeros(3)

    # warm up (compilation is cached on disk after the first run)
    screw.axis_from_twist(omega[:10], velocity[:10])
    ai = screw.axis_from_twist(omega, velocity, origin)
    aj = screw.axis_from_twist(omega2, velocity2, origin)
    screw.relative_axis(ai[:10], aj[:10])

    t_twist = best_of(lambda: screw.axis_from_twist(omega, velocity, origin))
    t_rel = best_of(lambda: screw.relative_axis(ai, aj))

    # plain numpy reference of axis_from_twist (what a straightforward version does)
    def numpy_axis() -> tuple[np.ndarray, ...]:
        s = np.einsum("ij,ij->i", omega, omega)
        mag = np.sqrt(s)
        d = omega / mag[:, None]
        p = np.cross(omega, velocity) / s[:, None]
        h = np.einsum("ij,ij->i", omega, velocity) / s
        return d, p, h, mag

    t_numpy = best_of(numpy_axis, repeat=3)

    rows = []
    for name, t, b_issue, b_real in (
        ("axis_from_twist", t_twist, 48 + 56, 48 + 64),
        ("relative_axis", t_rel, 48 + 56, 128 + 64),
        ("numpy axis_from_twist", t_numpy, 48 + 56, 48 + 64),
    ):
        rows.append((
            name,
            n / t,
            copy_time(n * b_issue, allocate=False) / t,
            copy_time(n * b_real, allocate=False) / t,
            copy_time(n * b_real, allocate=True) / t,
        ))

    print(f"screw throughput, N = {n:,} inputs (best of 7; copy baseline measured in this run)")
    print("ratio = copy time / function time; copy into a warm buffer unless 'alloc'")
    head = ("function", "axes/s", "104 B/axis", "real bytes", "real, alloc")
    print(f"{head[0]:<24}{head[1]:>12}{head[2]:>13}{head[3]:>13}{head[4]:>13}")
    for name, rate, r_issue, r_real, r_alloc in rows:
        print(f"{name:<24}{rate:>12.3e}{r_issue:>13.3f}{r_real:>13.3f}{r_alloc:>13.3f}")
    print("goal: axis_from_twist >= 0.25, relative_axis >= 0.1 of the bandwidth limit")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2_000_000)
