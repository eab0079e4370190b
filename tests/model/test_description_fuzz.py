"""Fuzzing the description classes and the description format (issue 14).

Whatever the arguments, ``Body``, ``Joint``, ``Shape``, ``Mechanism`` and
``mechanism_from_dict`` either succeed or raise a named ``WorkbenchError`` (a ValueError
subclass) whose message names the place; what they accept, ``analyze`` analyses without any
other exception and without NaN. Hypothesis draws with a fixed seed;
``WORKBENCH_FUZZ_EXAMPLES`` scales the number of descriptions (the closing note's counts come
from 2,500).
"""

from __future__ import annotations

import copy
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

import mechanisms
from workbench.errors import WorkbenchError
from workbench.kinematics import analyze
from workbench.model import Body, Joint, Mechanism, Shape, mechanism_from_dict, mechanism_to_dict

EXAMPLES = int(os.environ.get("WORKBENCH_FUZZ_EXAMPLES", "300"))
DATA = Path(__file__).resolve().parents[1] / "data"

HOSTILE = [None, True, False, 0, -1, 1, 2**70, -(2**70), 1e308, -1e308, 1e-320, float("nan"),
           float("inf"), "", "x", "1", [], [1], [1, 2], [[1, 2, 3]], [0, 0, 0], [1, 0, 0],
           [[0, 0, 0], [1, 0, 0]], [[0, 0, 0], [1, 0, 0], [2, 0, 0]], {}, {"kind": "box"},
           [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [[1, 0, 0], [0, 1, 0], [0, 0, -1]], 1e200,
           [1e200, 0, 0], ["tx"], ["tx", "tx"], ["helix"], "revolute", "generic", "ground",
           [float("nan"), 0, 0], 0.5, -0.0, [[0.0] * 3] * 3, "crank", "coupler", "R1"]


def _bases() -> list[dict]:
    bases = [json.loads((DATA / "rsur.json").read_text())]
    for name in ("four_bar", "helical", "evolution_door", "sarrus"):
        bases.append(json.loads(json.dumps(mechanism_to_dict(mechanisms.build(name)))))
    return bases


BASES = _bases()


def _paths(data, prefix=()):
    """Every (path, value) of a nested dict/list, leaves and containers."""
    yield prefix, data
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list) and len(data) < 12:
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))


def _set(data, path, value):
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


def _delete(data, path):
    for key in path[:-1]:
        data = data[key]
    del data[path[-1]]


def _check_analysis(mech: Mechanism) -> None:
    try:
        ana = analyze(mech)
    except WorkbenchError:
        return
    assert ana.mobility >= 0 and ana.redundant >= 0
    for k in range(min(ana.mobility, 2)):
        for axis in ana.body_axes(k).values():
            assert np.all(np.isfinite(axis.direction)) and np.isfinite(axis.magnitude)


@pytest.mark.slow
def test_mutated_descriptions_are_read_or_refused_by_name():
    counts = {"descriptions": 0, "read": 0, "refused": 0}

    @seed(20261214)
    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def one(data):
        desc = copy.deepcopy(data.draw(st.sampled_from(BASES)))
        for _ in range(data.draw(st.integers(1, 3))):
            paths = [p for p, _ in _paths(desc) if p]
            path = data.draw(st.sampled_from(paths))
            action = data.draw(st.sampled_from(["set", "set", "set", "delete", "key"]))
            try:
                if action == "set":
                    _set(desc, path, copy.deepcopy(data.draw(st.sampled_from(HOSTILE))))
                elif action == "delete":
                    _delete(desc, path)
                elif isinstance(desc.get(path[0]), dict):
                    desc[path[0]][data.draw(st.sampled_from(["mas", "axis3", "x"]))] = 1
            except (KeyError, IndexError, TypeError):
                pass  # the path went away with an earlier mutation
        counts["descriptions"] += 1
        try:
            mech = mechanism_from_dict(desc)
        except WorkbenchError as exc:
            counts["refused"] += 1
            text = str(exc)
            assert text and "\n" not in text
            return
        counts["read"] += 1
        _check_analysis(mech)

    one()
    assert counts["refused"] > counts["descriptions"] // 4 and counts["read"] > 0
    print(f"\ndescription fuzz: {counts}")


_ANY = st.sampled_from(HOSTILE)


@pytest.mark.slow
def test_constructors_raise_only_named_errors():
    counts = {"calls": 0, "built": 0, "refused": 0}

    @seed(20261215)
    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.data())
    def one(data):
        kind = data.draw(st.sampled_from(["body", "joint", "shape", "mechanism"]))
        counts["calls"] += 1
        try:
            if kind == "body":
                kw = {k: data.draw(_ANY) for k in data.draw(st.sets(st.sampled_from(
                    ["mass", "center_of_mass", "inertia", "density", "shape"])))}
                if "shape" in kw and data.draw(st.booleans()):
                    kw["shape"] = Shape.sphere([0, 0, 0], 0.1)
                Body(data.draw(st.sampled_from(["b", "", 5, "ground"])),
                     data.draw(st.sampled_from([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], *HOSTILE])),
                     **kw)
            elif kind == "joint":
                kw = {k: data.draw(_ANY) for k in data.draw(st.sets(st.sampled_from(
                    ["axis", "axis2", "lead", "locked", "orientation"])))}
                Joint(data.draw(st.sampled_from(["j", "", None])),
                      data.draw(st.sampled_from(["revolute", "universal", "helical", "generic",
                                                 "spherical", "hinge", 3])),
                      data.draw(st.sampled_from(["ground", "b", ""])),
                      data.draw(st.sampled_from(["b", "ground", 7])),
                      data.draw(st.sampled_from([[0, 0, 0], *HOSTILE])), **kw)
            elif kind == "shape":
                name = data.draw(st.sampled_from(["polygon", "box", "cylinder", "sphere"]))
                maker = getattr(Shape, name)
                n = {"polygon": 2, "box": 3, "cylinder": 3, "sphere": 2}[name]
                shape = maker(*[data.draw(_ANY) for _ in range(n)])
                shape.inertia(data.draw(st.sampled_from([1000.0, *HOSTILE])))
            else:
                body = Body("b", [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
                joint = Joint("j", "revolute", "ground", "b", [0, 0, 0], [0, 0, 1])
                kw = {k: data.draw(_ANY) for k in data.draw(st.sets(st.sampled_from(
                    ["input", "name", "parameters", "input_range", "input_value"])))}
                mech = Mechanism(data.draw(st.sampled_from([[body], [], [5], 5, "b"])),
                                 data.draw(st.sampled_from([[joint], [], [joint, joint], 5])),
                                 **kw)
                _check_analysis(mech)
        except WorkbenchError as exc:
            counts["refused"] += 1
            assert str(exc) and "\n" not in str(exc)
            return
        counts["built"] += 1

    one()
    assert counts["refused"] > 0 and counts["built"] > 0
    print(f"\nconstructor fuzz: {counts}")


def test_huge_and_tiny_sizes_are_refused_not_overflowed():
    with pytest.raises(WorkbenchError, match="sphere radius must lie within"):
        Shape.sphere([0, 0, 0], 1e200)
    with pytest.raises(WorkbenchError, match="mass properties"):  # r⁵ overflows
        Body("b", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], shape=Shape.sphere([0, 0, 0], 1e90))
    with pytest.raises(WorkbenchError, match="mass properties"):
        Body("b", [[0, 0, 0], [1, 0, 0], [0, 1, 0]], shape=Shape.sphere([0, 0, 0], 1e-200))
    assert math.isfinite(Shape.sphere([0, 0, 0], 1e50).inertia(1.0)[0])
