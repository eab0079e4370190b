"""The validation report and the batched views it is computed from."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mechanisms
from workbench.errors import WorkbenchError
from workbench.simulate import simulate
from workbench.validation import ValidationReport, validate


@pytest.fixture(scope="module")
def four_bar_run():
    return simulate(mechanisms.build("four_bar"), t_end=0.3, step=1e-3, stroke=(0.0, 0.3))


def test_batched_axes_are_the_per_body_axes(four_bar_run):
    traj = four_bar_run
    for source, per_body in (("closed", traj.body_axes()), ("numerical", traj.numerical_axes()),
                             ("modes", traj.mode_axes())):
        batched = traj.batched_axes(source)
        assert batched.shape == (traj.n_steps, len(traj.body_names))
        for b, name in enumerate(traj.body_names):
            np.testing.assert_array_equal(batched.direction[:, b], per_body[name].direction)
            np.testing.assert_array_equal(batched.pitch[:, b], per_body[name].pitch)
    with pytest.raises(WorkbenchError, match="source"):
        traj.batched_axes("exudyn")


def test_report_is_the_same_from_the_function_and_the_method(four_bar_run):
    a = validate(four_bar_run, min_rate=1e-2)
    b = four_bar_run.validate(min_rate=1e-2)
    assert isinstance(a, ValidationReport)
    assert a.to_dict() == b.to_dict()
    assert a.settings["min_rate"] == 1e-2
    text = json.dumps(a.to_dict())  # JSON-ready, energy arrays summarised
    assert "kinetic" not in text
    # every body is reported against both references, with step counts that add up
    for rec in a.bodies.values():
        for against in ("numerical", "modes"):
            r = rec[against]
            assert r["compared"] + r["excluded"] == four_bar_run.n_steps
    # the crank turns at every interior step: nothing excluded but the stencil ends
    assert a.bodies["crank"]["numerical"]["excluded"] == 2
