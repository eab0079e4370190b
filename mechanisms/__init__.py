"""Library of mechanism builders, by name.

>>> import mechanisms
>>> four_bar = mechanisms.build("four_bar", crank_angle=0.3)
>>> "four_bar" in mechanisms.names()
True

A builder is a function with keyword parameters (each with a default) that returns a
:class:`workbench.model.mechanism.Mechanism` assembled at its input coordinate. It is registered
with the :func:`register` decorator, in any submodule of this package (every submodule is
imported when the package is, so a new file ``mechanisms/foo.py`` needs no edit here).
Its numpydoc ``Parameters`` section documents each parameter; the first line of a
parameter's description (which should name the unit) is what :func:`describe` reports.

Example of a builder::

    from mechanisms import register

    @register("pendulum", "A single pendulum on a revolute joint")
    def pendulum(*, length: float = 1.0, angle: float = 0.0) -> Mechanism:
        '''...

        Parameters
        ----------
        length : float
            Pendulum length [m].
        angle : float
            Initial angle from the vertical [rad].
        '''
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import MechanismError
from workbench.model import DEFAULT_DENSITY, Body, Mechanism, Shape
from workbench.model.builders import call_builder, parameter_defaults, parameter_docs

__all__ = ["register", "build", "names", "describe", "builder", "rod_body"]

Builder = Callable[..., Mechanism]


@dataclass(frozen=True)
class _Entry:
    name: str
    description: str
    function: Builder
    defaults: dict[str, Any]
    docs: dict[str, str]


_REGISTRY: dict[str, _Entry] = {}


def register(name: str, description: str) -> Callable[[Builder], Builder]:
    """Decorator registering a builder under ``name``.

    Parameters
    ----------
    name : str
        Registry name (unique).
    description : str
        One-line description.

    Returns
    -------
    callable
        The decorator; it returns the builder unchanged.

    Raises
    ------
    MechanismError
        ``name`` already registered, or a builder parameter without a default.
    """

    def decorator(function: Builder) -> Builder:
        if name in _REGISTRY and _REGISTRY[name].function is not function:
            raise MechanismError(f"mechanism {name!r} is registered twice")
        defaults = parameter_defaults(function, f"builder {name!r}")
        _REGISTRY[name] = _Entry(
            name,
            description.strip().splitlines()[0],
            function,
            defaults,
            parameter_docs(function),
        )
        return function

    return decorator


def _entry(name: str) -> _Entry:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise MechanismError(
            f"unknown mechanism {name!r}; known: {', '.join(sorted(_REGISTRY))}"
        ) from None


def names() -> list[str]:
    """Names of all registered mechanisms, sorted.

    Returns
    -------
    list of str
        The names.
    """
    return sorted(_REGISTRY)


def describe(name: str) -> dict[str, Any]:
    """Description and parameters of a registered mechanism.

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    dict
        ``{"description": str (one line), "parameters": {param: (default, doc)}}`` where
        ``doc`` is the first line of the parameter's docstring entry (with its unit).

    Raises
    ------
    MechanismError
        Unknown name.
    """
    entry = _entry(name)
    return {
        "description": entry.description,
        "parameters": {p: (d, entry.docs.get(p, "")) for p, d in entry.defaults.items()},
    }


def builder(name: str) -> Builder:
    """The builder function registered as ``name``.

    Parameters
    ----------
    name : str
        Registry name.

    Returns
    -------
    callable
        The builder (keyword parameters, returns a Mechanism); MechanismError if unknown.
    """
    return _entry(name).function


def build(name: str, **params: Any) -> Mechanism:
    """Build the mechanism ``name`` assembled at its input coordinate.

    Parameters
    ----------
    name : str
        Registry name (see :func:`names`).
    **params
        Builder parameters (see :func:`describe`); missing ones take their defaults.

    Returns
    -------
    Mechanism
        The mechanism, with ``.name == name`` and ``.parameters`` the full parameter set.

    Raises
    ------
    MechanismError
        Unknown name, unknown parameter, or a geometry the builder cannot assemble.
    """
    entry = _entry(name)
    mechanism, full = call_builder(entry.function, entry.defaults, params, f"mechanism {name!r}")
    return mechanism.renamed(name, full)


def rod_body(
    name: str,
    start: Any,
    end: Any,
    *,
    radius: float,
    side: Any = (0.0, 0.0, 1.0),
    density: float = DEFAULT_DENSITY,
) -> Body:
    """A slender link drawn as a cylinder from ``start`` to ``end`` (helper for builders).

    Parameters
    ----------
    name : str
        Body name.
    start, end : array_like, shape (3,)
        The link's two joint points [m]; they are its characteristic points 1 and 2.
    radius : float
        Cylinder radius [m].
    side : array_like, shape (3,)
        Direction in which the third characteristic point is placed, at a quarter of the
        link length from ``start`` (a joint axis is a good choice); if it is parallel to the
        link, a perpendicular direction is used instead.
    density : float
        Density [kg/m^3].

    Returns
    -------
    Body
        Points ``[start, end, start + length/4 * side_perp]``, cylinder shape.
    """
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    length = float(np.linalg.norm(b - a))
    if length <= 0:
        raise MechanismError(f"body {name!r}: link start and end coincide")
    d = (b - a) / length
    s = np.asarray(side, dtype=float)
    s = s - d * (s @ d)
    if np.linalg.norm(s) < 1e-6:
        s = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    s = s / np.linalg.norm(s)
    third = a + 0.25 * length * s
    return Body(name, np.array([a, b, third]), shape=Shape.cylinder(a, b, radius), density=density)


def _import_submodules() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


_import_submodules()
