"""studies/exudyn_examples_survey.py on scripts written here the way Exudyn's examples are
written: a pendulum imports whole (mobility against Exudyn's DOF, axes against its sensors),
a mass point in a spherical joint imports in part, a script that raises fails on its own,
and nothing is written where the survey runs."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import pytest

SURVEY = Path(__file__).resolve().parents[2] / "studies" / "exudyn_examples_survey.py"

HEADER = """\
import exudyn as exu
from exudyn.utilities import *
import exudyn.graphics as graphics
import numpy as np

SC = exu.SystemContainer()
mbs = SC.AddSystem()
oGround = mbs.CreateGround(referencePosition=[0, 0, 0])
"""

#: a rigid arm on a revolute joint to the ground, as Exudyn's examples build one
ARM = """
inertia = InertiaCuboid(density=1000, sideLengths=[1, 0.1, 0.1])
bArm = mbs.CreateRigidBody(inertia=inertia, referencePosition=[0.5, 0, 0],
                           gravity=[0, -9.81, 0])
mbs.CreateRevoluteJoint(bodyNumbers=[oGround, bArm], position=[0, 0, 0],
                        axis=[0, 0, 1], axisRadius=0.02, axisLength=0.05)
"""

PENDULUM = HEADER + ARM + """
mbs.Assemble()
simulationSettings = exu.SimulationSettings()
simulationSettings.timeIntegration.numberOfSteps = 500
simulationSettings.timeIntegration.endTime = 0.5
exu.StartRenderer()
mbs.SolveDynamic(simulationSettings)
exu.StopRenderer()
"""

POINT_IN_SPHERICAL = HEADER + ARM + """
bBob = mbs.CreateMassPoint(referencePosition=[1, 0, 0], physicsMass=1, gravity=[0, -9.81, 0])
mbs.CreateSphericalJoint(bodyNumbers=[bArm, bBob], position=[1, 0, 0])
mbs.Assemble()
simulationSettings = exu.SimulationSettings()
simulationSettings.timeIntegration.numberOfSteps = 300
simulationSettings.timeIntegration.endTime = 0.3
mbs.SolveDynamic(simulationSettings)
"""

FAILS = "raise RuntimeError('this script needs a device that is not here')\n"


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scripts")
    for name, text in [("pendulum.py", PENDULUM), ("pointInSpherical.py", POINT_IN_SPHERICAL),
                       ("fails.py", FAILS)]:
        (folder / name).write_text(text)
    out = tmp_path_factory.mktemp("out") / "survey.json"
    before = sorted(p.name for p in folder.iterdir())
    argv = sys.argv
    try:
        sys.argv = [str(SURVEY), str(folder), "--json", str(out), "--timeout", "240"]
        with pytest.raises(SystemExit) as done:
            runpy.run_path(str(SURVEY), run_name="__main__")
    finally:
        sys.argv = argv
    assert done.value.code == 0
    assert sorted(p.name for p in folder.iterdir()) == before  # nothing left beside them
    return {row["script"]: row for row in json.loads(out.read_text())}


def test_a_pendulum_imports_whole_and_agrees_with_exudyn(rows):
    row = rows["pendulum.py"]
    assert row["status"] == "imported"
    assert row["mobility"] == 1
    assert row["dof"] == 1 and row["dof_agrees"] is True  # ComputeSystemDegreeOfFreedom
    assert str(row["axes"]).startswith("agree")


def test_a_mass_point_in_a_spherical_joint_imports_in_part(rows):
    row = rows["pointInSpherical.py"]
    assert row["status"] == "partial"
    assert "MassPoint" in row["reason"] or "mass point" in row["reason"]


def test_a_script_that_fails_on_its_own_is_named_so(rows):
    row = rows["fails.py"]
    assert row["status"] == "script failed"
    assert "device that is not here" in row["reason"]
