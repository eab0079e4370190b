"""Drives of a simulation: what moves the mechanism (pure numpy, no Exudyn).

:class:`SmoothStroke` prescribes the input coordinate (a cosine ramp relative to the
assembled value), :class:`FreeMotion` lets the mechanism move freely from initial
velocities; :func:`default_stroke` is the stroke :func:`~workbench.simulate.simulate` uses
when none is given. ``_ShiftedStroke`` continues a stroke from a later time (the segments of
a run re-posed along the way start at their own t = 0) and ``_drive_meta`` is the drive's
entry in ``Trajectory.metadata``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import WorkbenchError
from workbench.model import Mechanism

__all__ = ["SmoothStroke", "FreeMotion", "Drive", "default_stroke"]


@dataclass(frozen=True)
class SmoothStroke:
    """Prescribed input: ``q(t) = start + (stop − start)(1 − cos(π t / duration))/2``.

    Relative to the assembled input coordinate (``start = 0`` begins where the mechanism was
    assembled); constant after ``duration``. Zero rate at both ends.

    Parameters
    ----------
    start, stop : float
        Input coordinate change at t = 0 and at t = duration [rad or m].
    duration : float
        Length of the stroke [s].
    """

    start: float
    stop: float
    duration: float

    def value(self, t: float) -> float:
        """q(t)."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        return self.start + (self.stop - self.start) * 0.5 * (1.0 - math.cos(math.pi * tau))

    def rate(self, t: float) -> float:
        """dq/dt."""
        if t < 0.0 or t > self.duration:
            return 0.0
        w = math.pi / self.duration
        return (self.stop - self.start) * 0.5 * w * math.sin(w * t)

    def acceleration(self, t: float) -> float:
        """d²q/dt² (jumps at both ends of the stroke; 0 outside)."""
        if t < 0.0 or t > self.duration:
            return 0.0
        w = math.pi / self.duration
        return (self.stop - self.start) * 0.5 * w * w * math.cos(w * t)


@dataclass(frozen=True)
class FreeMotion:
    """Free motion (no drive) from initial velocities consistent with the constraints.

    Parameters
    ----------
    input_rate : float, optional
        Initial rate of the designated input [rad/s or m/s]; the initial body velocities are
        the least-norm combination of the kinematic modes with this input rate.
    initial_twists_com : array-like, shape (B, 6), optional
        Instead: initial ``[ω, v_com]`` of every body (global frame); they are projected
        onto the mode space, so that they satisfy the velocity constraints.
    """

    input_rate: float | None = None
    initial_twists_com: Any = None

    def __post_init__(self) -> None:
        if (self.input_rate is None) == (self.initial_twists_com is None):
            raise WorkbenchError("FreeMotion: give exactly one of input_rate, initial_twists_com")
        if self.input_rate is not None and not math.isfinite(float(self.input_rate)):
            raise WorkbenchError(f"FreeMotion: input_rate must be finite, got {self.input_rate}")


Drive = SmoothStroke | FreeMotion


def default_stroke(mechanism: Mechanism) -> tuple[float, float]:
    """Default input stroke relative to the assembled input coordinate.

    Uses ``mechanism.input_range`` (absolute range of the input coordinate, as builders
    declare it) and ``mechanism.input_value`` (the assembled value) when present: the stroke
    runs from the assembled value to the farther end, kept ``5 %`` of the range away from
    it (dead points live at the ends). Otherwise a quarter turn.

    Parameters
    ----------
    mechanism : Mechanism

    Returns
    -------
    stroke : tuple of float
        (start, stop), start = 0.
    """
    rng = getattr(mechanism, "input_range", None)
    value = getattr(mechanism, "input_value", None)
    if rng is None or value is None:
        return (0.0, 0.5 * math.pi)
    lo, hi = float(rng[0]), float(rng[1])
    margin = 0.05 * (hi - lo)
    target = hi - margin if (hi - value) >= (value - lo) else lo + margin
    return (0.0, target - float(value))


@dataclass(frozen=True)
class _ShiftedStroke(SmoothStroke):
    """A stroke continued from time ``t0`` on, relative to its value there."""

    t0: float = 0.0

    def value(self, t: float) -> float:
        return SmoothStroke.value(self, t + self.t0) - SmoothStroke.value(self, self.t0)

    def rate(self, t: float) -> float:
        return SmoothStroke.rate(self, t + self.t0)

    def acceleration(self, t: float) -> float:
        return SmoothStroke.acceleration(self, t + self.t0)


def _stroke_functions(stroke: SmoothStroke, sign: float = 1.0):
    """``(value, rate)``: ``sign · stroke.value(t)`` and ``sign · stroke.rate(t)`` as closures.

    What Exudyn's user functions call at every Newton iteration: the constants are bound
    once and no method or builtin is looked up per call; the arithmetic is that of
    :meth:`SmoothStroke.value` and :meth:`SmoothStroke.rate` (and of ``_ShiftedStroke``),
    operation by operation, so the results are the same to the last bit.
    """
    start, stop, duration = stroke.start, stroke.stop, stroke.duration
    t0 = float(getattr(stroke, "t0", 0.0))
    amp = stop - start
    pi, cos, sin = math.pi, math.cos, math.sin
    w = math.pi / duration
    v0 = SmoothStroke.value(stroke, t0) if t0 != 0.0 else 0.0

    def value(t: float) -> float:
        tau = (t + t0) / duration
        tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
        v = start + amp * 0.5 * (1.0 - cos(pi * tau))
        return sign * (v - v0) if t0 != 0.0 else sign * v

    def rate(t: float) -> float:
        t = t + t0
        if t < 0.0 or t > duration:
            return 0.0 * sign
        return sign * (amp * 0.5 * w * sin(w * t))

    return value, rate


def _stroke_user_functions(stroke: SmoothStroke, sign: float = 1.0):
    """:func:`_stroke_functions` with Exudyn's user-function signature ``(mbs, t, item, v)``.

    The arithmetic inline (one Python call per evaluation, not two: Exudyn calls the offset
    and its derivative at every Newton iteration), operation by operation that of
    :func:`_stroke_functions`, so the same to the last bit.
    """
    start, stop, duration = stroke.start, stroke.stop, stroke.duration
    t0 = float(getattr(stroke, "t0", 0.0))
    amp = stop - start
    pi, cos, sin = math.pi, math.cos, math.sin
    w = math.pi / duration
    v0 = SmoothStroke.value(stroke, t0) if t0 != 0.0 else 0.0
    shifted = t0 != 0.0

    def offset(mbs, t, item_number, value):  # noqa: ARG001
        tau = (t + t0) / duration
        tau = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
        v = start + amp * 0.5 * (1.0 - cos(pi * tau))
        return sign * (v - v0) if shifted else sign * v

    def offset_t(mbs, t, item_number, value):  # noqa: ARG001
        t = t + t0
        if t < 0.0 or t > duration:
            return 0.0 * sign
        return sign * (amp * 0.5 * w * sin(w * t))

    return offset, offset_t


def _drive_meta(drive) -> dict[str, Any]:
    if isinstance(drive, SmoothStroke):
        return {"kind": "smooth_stroke", "start": drive.start, "stop": drive.stop,
                "duration": drive.duration}
    twists = drive.initial_twists_com
    twists = None if twists is None else np.asarray(twists).tolist()
    return {"kind": "free", "input_rate": drive.input_rate, "initial_twists_com": twists}
