"""A mechanism as plain JSON data, so that saved results carry their own description."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench.errors import MechanismError
from workbench.model.mechanism import Body, Joint, Mechanism, Shape

__all__ = ["mechanism_to_dict", "mechanism_from_dict"]

_SHAPE_FIELDS = ("vertices", "thickness", "centre", "rotation", "size", "start", "end", "radius")
_EXTRA = ("input_range", "input_value")


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _shape_to_dict(shape: Shape | None) -> dict[str, Any] | None:
    if shape is None:
        return None
    out: dict[str, Any] = {"kind": shape.kind}
    for name in _SHAPE_FIELDS:
        value = getattr(shape, name, None)
        if value is not None:
            out[name] = _plain(value)
    return out


def _shape_from_dict(data: dict[str, Any] | None) -> Shape | None:
    if data is None:
        return None
    kwargs = {k: (np.asarray(v, dtype=float) if isinstance(v, list) else v)
              for k, v in data.items() if k != "kind"}
    return Shape(kind=data["kind"], **kwargs)


def mechanism_to_dict(mechanism: Mechanism) -> dict[str, Any]:
    """JSON-ready description of a mechanism (bodies, joints, input, parameters).

    Parameters
    ----------
    mechanism : Mechanism

    Returns
    -------
    data : dict
    """
    bodies = [
        {
            "name": b.name,
            "points": _plain(b.points),
            "mass": b.mass,
            "center_of_mass": _plain(b.center_of_mass),
            "inertia": _plain(b.inertia),
            "shape": _shape_to_dict(b.shape),
            "density": b.density,
        }
        for b in mechanism.bodies
    ]
    joints = [
        {
            "name": j.name,
            "kind": j.kind,
            "parent": j.parent,
            "child": j.child,
            "point": _plain(j.point),
            "axis": _plain(j.axis),
            "axis2": _plain(j.axis2),
            "lead": j.lead,
        }
        for j in mechanism.joints
    ]
    out = {
        "name": mechanism.name,
        "input": mechanism.input,
        "parameters": _plain(mechanism.parameters),
        "bodies": bodies,
        "joints": joints,
    }
    for name in _EXTRA:
        value = getattr(mechanism, name, None)
        if value is not None:
            out[name] = _plain(value)
    return out


def mechanism_from_dict(data: dict[str, Any]) -> Mechanism:
    """Rebuild a mechanism written by :func:`mechanism_to_dict`.

    Parameters
    ----------
    data : dict

    Returns
    -------
    mechanism : Mechanism

    Raises
    ------
    MechanismError
        Missing or malformed entries.
    """
    try:
        bodies = [
            Body(
                name=b["name"],
                points=np.asarray(b["points"], dtype=float),
                mass=b["mass"],
                center_of_mass=np.asarray(b["center_of_mass"], dtype=float),
                inertia=np.asarray(b["inertia"], dtype=float),
                shape=_shape_from_dict(b.get("shape")),
                density=b.get("density", 1000.0),
            )
            for b in data["bodies"]
        ]
        joints = [
            Joint(
                name=j["name"],
                kind=j["kind"],
                parent=j["parent"],
                child=j["child"],
                point=np.asarray(j["point"], dtype=float),
                axis=None if j.get("axis") is None else np.asarray(j["axis"], dtype=float),
                axis2=None if j.get("axis2") is None else np.asarray(j["axis2"], dtype=float),
                lead=j.get("lead"),
            )
            for j in data["joints"]
        ]
        kwargs = {k: data[k] for k in _EXTRA if k in data}
        try:
            return Mechanism(bodies, joints, input=data.get("input"), name=data.get("name", ""),
                             parameters=data.get("parameters"), **kwargs)
        except TypeError:
            mech = Mechanism(bodies, joints, input=data.get("input"),
                             name=data.get("name", ""), parameters=data.get("parameters"))
            for k, v in kwargs.items():
                setattr(mech, k, tuple(v) if isinstance(v, list) else v)
            return mech
    except (KeyError, TypeError) as exc:
        raise MechanismError(f"malformed mechanism description: {exc}") from None
