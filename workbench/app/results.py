"""What a job computed: the one record every output and figure writer reads."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from workbench.motion.second_order import SecondOrder
from workbench.motion.trajectory import Trajectory

__all__ = ["Deferred", "JobResults"]


@dataclass(repr=False)
class JobResults:
    """What a job computed, as the writers read it.

    Attributes
    ----------
    traj : Trajectory
        The motion.
    report : ValidationReport
        ``validate(traj)``; given as a :class:`Deferred`, computed where it is first read
        (the main job's: by its own process, while the second one draws the figures that do
        not need it).
    summary : dict
        The content of ``summary.json`` so far; writers add their entries (``axes_csv``,
        ``files``).
    geometry : SecondOrder or None
        The run's second-order geometry, where built (for ``axes.csv`` and the figures).
    second_order : bool or None
        The second-order columns of ``axes.csv`` (:func:`write_axes_csv`).
    csv_layout : {"long", "wide"}
        Layout of ``axes.csv``.
    fhas : sequence of FiniteHelicalAxes
        The finite helical axes of ``fha.csv``.
    figure_options : dict
        Of the figures (:mod:`workbench.app.figures`).
    pairs : None, "joined", "all" or sequence of (str, str)
        The relative axes of ``axes.csv`` (:func:`workbench.motion.tables.axes_csv_pairs`);
        None: the joined pairs and the figures' ``relative`` pairs.
    say : callable
        Progress messages.
    """

    traj: Trajectory
    report: Any
    summary: dict[str, Any] = field(default_factory=dict)
    geometry: SecondOrder | None = None
    second_order: bool | None = None
    csv_layout: str = "long"
    fhas: Sequence[Any] = ()
    figure_options: dict[str, Any] = field(default_factory=dict)
    pairs: Any = None
    say: Callable[[str], None] = field(default=lambda _m: None)

    def __getattribute__(self, name: str) -> Any:
        value = object.__getattribute__(self, name)
        if name == "report" and isinstance(value, Deferred):
            value = value.value()
            object.__setattr__(self, name, value)
        return value

    def __repr__(self) -> str:
        # the fields as they are: a Deferred report is shown, not computed
        shown = ", ".join(f"{f.name}={object.__getattribute__(self, f.name)!r}"
                          for f in fields(self))
        return f"JobResults({shown})"


class Deferred:
    """A value computed when it is first needed: ``Deferred(compute)``; :meth:`value` calls
    ``compute()`` the first time and returns that value every time."""

    def __init__(self, compute: Callable[[], Any]) -> None:
        self._compute: Callable[[], Any] | None = compute
        self._value: Any = None

    def value(self) -> Any:
        """The value (computed now if not yet)."""
        if self._compute is not None:
            self._value = self._compute()
            self._compute = None
        return self._value

    def __repr__(self) -> str:
        return f"Deferred({'computed' if self._compute is None else 'not computed'})"
