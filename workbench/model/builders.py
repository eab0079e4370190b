"""Builders: functions ``build(**params) -> Mechanism`` and their parameter tables.

One rule for the library's registered builders (``mechanisms``) and for the ``build``
function of a user's Python description file (:mod:`workbench.model.description_files`):
every parameter is a keyword with a default; the default's type is the parameter's type (a
finite number, an integer, True/False or a string); the first line of its entry in the
numpydoc ``Parameters`` section of the docstring (which should name the unit) is its
documentation.
"""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Callable, Mapping
from typing import Any

from workbench.checks import short_repr
from workbench.errors import MechanismError
from workbench.model.mechanism import Mechanism

__all__ = ["Builder", "parameter_docs", "parameter_defaults", "check_parameter", "call_builder"]

Builder = Callable[..., Mechanism]

#: parameter values the command line and description files may pass: JSON-like scalars
MAX_INTEGER = 10**9


def parameter_docs(function: Callable[..., Any]) -> dict[str, str]:
    """First description line of each parameter in a numpydoc ``Parameters`` section.

    Parameters
    ----------
    function : callable
        A builder.

    Returns
    -------
    dict of str to str
        Parameter name to its first documentation line (empty dict without a section).
    """
    doc = inspect.getdoc(function) or ""
    match = re.search(r"^Parameters\n-+\n(.*?)(?:\n\n[A-Z][A-Za-z ]*\n-+\n|\Z)", doc, re.S | re.M)
    if not match:
        return {}
    docs: dict[str, str] = {}
    lines = match.group(1).splitlines()
    for i, line in enumerate(lines):
        head = re.match(r"^(\w+(?:\s*,\s*\w+)*)\s*:\s*(.*)$", line)
        if not head or line.startswith(" "):
            continue
        text = ""
        for follow in lines[i + 1 :]:
            if follow.startswith(" ") and follow.strip():
                text = follow.strip()
                break
            if follow.strip():
                break
        for pname in re.split(r"\s*,\s*", head.group(1)):
            docs[pname] = text or head.group(2).strip()
    return docs


def parameter_defaults(function: Callable[..., Any], label: str) -> dict[str, Any]:
    """The keyword parameters of a builder and their defaults.

    Parameters
    ----------
    function : callable
        A builder.
    label : str
        How messages name it (``"builder 'four_bar'"``, ``"rsur.py: build"``).

    Returns
    -------
    dict of str to object
        Parameter name to default, in signature order (``*args``/``**kwargs`` skipped).

    Raises
    ------
    MechanismError
        A parameter without a default, or a positional-only one.
    """
    defaults: dict[str, Any] = {}
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):
        raise MechanismError(f"{label}: not a function with a signature") from None
    for pname, param in signature.parameters.items():
        if param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        if param.kind == param.POSITIONAL_ONLY:
            raise MechanismError(f"{label}: parameter {pname!r} must be a keyword parameter")
        if param.default is inspect.Parameter.empty:
            raise MechanismError(f"{label}: parameter {pname!r} needs a default")
        defaults[pname] = param.default
    return defaults


def check_parameter(label: str, key: str, value: Any, default: Any) -> None:
    """A parameter must have the kind of its default: finite number, integer, bool, str.

    Parameters
    ----------
    label : str
        The builder, for the message (``"mechanism 'chain'"``).
    key : str
        Parameter name.
    value : object
        The value given.
    default : object
        The parameter's default.

    Raises
    ------
    MechanismError
        A value of another kind, a non-finite number, or an integer beyond ±10⁹.
    """

    shown = short_repr(value)

    def bad(kind: str) -> MechanismError:
        return MechanismError(f"{label}: parameter {key!r} must be {kind}, got {shown}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("True or False")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad("an integer")
        if isinstance(value, float) and not math.isfinite(value) or value != int(value):
            raise bad("an integer")
        if abs(int(value)) > MAX_INTEGER:
            raise bad(f"an integer within ±{MAX_INTEGER:.0e}")
    elif isinstance(default, float) or default is None and not isinstance(value, str):
        if value is None and default is None:
            return
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad("a number")
        try:
            finite = math.isfinite(float(value))
        except OverflowError:
            finite = False
        if not finite:
            raise bad("finite")
    elif isinstance(default, str) and not isinstance(value, str):
        raise bad("a string")


def call_builder(function: Builder, defaults: Mapping[str, Any], params: Mapping[str, Any],
                 label: str) -> tuple[Mechanism, dict[str, Any]]:
    """Call a builder with checked parameters.

    Parameters
    ----------
    function : callable
        The builder.
    defaults : mapping
        Its :func:`parameter_defaults`.
    params : mapping
        The parameters given (missing ones take their defaults).
    label : str
        How messages name the builder.

    Returns
    -------
    mechanism : Mechanism
        What it returned.
    full : dict
        The full parameter set it was called with.

    Raises
    ------
    MechanismError
        An unknown parameter, a value of the wrong kind, a geometry the builder cannot
        assemble (its TypeError/ValueError/ArithmeticError, with the message), or a return
        value that is no Mechanism.
    """
    unknown = [p for p in params if p not in defaults]
    if unknown:
        expected = ", ".join(defaults) if defaults else "none"
        raise MechanismError(
            f"{label}: unknown parameter {unknown[0]!r}; expected some of {expected}"
        )
    for key, value in params.items():
        check_parameter(label, key, value, defaults[key])
    full = {**defaults, **params}
    for key, value in full.items():  # an integer parameter given as 3.0 is passed as 3
        if isinstance(defaults[key], int) and not isinstance(defaults[key], bool):
            full[key] = int(value)
    try:
        mechanism = function(**full)
    except (TypeError, ValueError, ArithmeticError) as exc:
        if isinstance(exc, MechanismError):
            raise
        raise MechanismError(f"{label}: cannot assemble with {dict(params)}: {exc}") from exc
    if not isinstance(mechanism, Mechanism):
        raise MechanismError(
            f"{label} returned {type(mechanism).__name__}, not a Mechanism"
        )
    return mechanism, full
