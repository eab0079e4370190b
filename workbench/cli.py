"""The ``workbench`` command line.

Every failure caused by the user's input (unknown mechanism, malformed parameter, impossible
geometry) ends with a one-line ``workbench: error: ...`` on stderr and exit code 2, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from workbench import __version__
from workbench.errors import WorkbenchError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit code 2
        sys.stderr.write(f"workbench: error: {message}\n")
        raise SystemExit(2)


def _fmt(v: np.ndarray) -> str:
    vals = np.round(np.asarray(v, dtype=float), 4) + 0.0  # no "-0.0000"
    return "(" + ", ".join(f"{x: .4f}" for x in vals) + ")"


def _describe_axis(label: str, axis) -> str:
    if bool(axis.is_rest):
        return f"{label:<14} rest"
    if bool(axis.is_translation):
        speed = float(axis.magnitude)
        return f"{label:<14} translation  dir {_fmt(axis.direction)}  speed {speed:.4g}"
    return (
        f"{label:<14} dir {_fmt(axis.direction)}  point {_fmt(axis.point)}  "
        f"pitch {float(axis.pitch): .5f}  rate {float(axis.magnitude):.4g}"
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    """Screw axes of two bodies with known twists, by the closed form and the direct twist."""
    from workbench import screw

    # body i: screw about the z axis through (1, 0, 0), pitch 0.1 m/rad, 2 rad/s
    # body j: rotation about the x axis through (0, 0, 0.5), 1 rad/s
    wi = np.array([0.0, 0.0, 2.0])
    vi = np.cross(wi, np.zeros(3) - np.array([1.0, 0.0, 0.0])) + 0.1 * wi
    wj = np.array([1.0, 0.0, 0.0])
    vj = np.cross(wj, np.zeros(3) - np.array([0.0, 0.0, 0.5]))
    ai = screw.axis_from_twist(wi, vi)
    aj = screw.axis_from_twist(wj, vj)
    closed = screw.relative_axis(ai, aj)
    direct = screw.relative_axis_from_twists(wi, vi, wj, vj)
    print("Screw-axis demo: two bodies with known twists (velocities at the origin)")
    print(_describe_axis("body i", ai))
    print(_describe_axis("body j", aj))
    print(_describe_axis("j rel. i", closed))
    print(_describe_axis("direct twist", direct))
    ang = float(screw.axis_angle(closed, direct))
    dist = float(screw.axis_distance(closed, direct))
    dh = abs(float(closed.pitch - direct.pitch))
    print(f"closed form vs direct twist: angle {ang:.2e} rad, distance {dist:.2e} m, "
          f"pitch {dh:.2e} m/rad")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``workbench`` command."""
    parser = _Parser(prog="workbench", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"workbench {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    demo = sub.add_parser("demo", help="screw axes of two bodies with known twists")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except WorkbenchError as exc:
        sys.stderr.write(f"workbench: error: {exc}\n")
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
