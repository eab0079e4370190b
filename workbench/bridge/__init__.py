"""The Exudyn bridge: time integration of a :class:`~workbench.model.mechanism.Mechanism`.

The only package that speaks Exudyn. :func:`build_model` turns a mechanism into an Exudyn
rigid-body model (one rigid body per body, each joint locking the components of the joint
table, :mod:`workbench.model.joints`, in its joint frame: Exudyn's own joint object where one
locks exactly those, a generic joint elsewhere), with the redundant
constraints of closed loops released so that Exudyn's linear solvers (which need a regular
system Jacobian) work; :func:`simulate` runs it with a fixed step, Exudyn's sparse solver
(``EigenSparse``; its dense one for the smallest systems, ``linear_solver="auto"``), and
returns a :class:`~workbench.motion.Trajectory`.

Rooms
-----
* :mod:`workbench.bridge.drive_functions` -- :class:`SmoothStroke`, :class:`FreeMotion` (the
  drive records of :mod:`workbench.model.drives`), :func:`default_stroke`,
  :func:`~workbench.bridge.drive_functions.stroke_user_functions` (no Exudyn import).
* :mod:`workbench.bridge.model` -- :class:`ExudynModel`, :func:`build_model`: bodies,
  joints, drive and helix constraints, the choice of redundant rows, one solver run and the
  trajectory read back from its sensors (the node and redundancy conventions are in its
  docstring).
* :mod:`workbench.bridge.run` -- :func:`simulate`: argument checks, initial twists from
  the modes, the segmented integration (re-posed where the released rows stop being
  redundant, :func:`reposed`) and the check that the reduced loops stayed closed;
  :func:`integrate`, Exudyn's part alone: an :class:`Integration` (plain data, for a solve
  in another process) whose :meth:`Integration.trajectory` checks and joins it.
* :mod:`workbench.bridge.importer` -- :func:`mechanism_from_exudyn`: a user's own Exudyn
  model (rigid bodies, ground, joints) read back as a mechanism; its rooms:
  :mod:`~workbench.bridge.import_records` (the records and messages),
  :mod:`~workbench.bridge.import_reader` (bodies, markers, coordinates),
  :mod:`~workbench.bridge.import_joints` (joint objects), :mod:`~workbench.bridge.import_planar`
  (2D bodies and joints), :mod:`~workbench.bridge.import_trees` (kinematic trees),
  :mod:`~workbench.bridge.import_constraints` (coordinate constraints, drives),
  :mod:`~workbench.bridge.import_rolling` (rolling discs),
  :mod:`~workbench.bridge.import_rates` (drive rates along time).
* :mod:`workbench.bridge.recorder` -- :func:`record` (sensors on a user's model, then
  :meth:`Recorder.trajectory` after the user's solve) and :func:`trajectory_from_solution`
  (an Exudyn solution file): the user's run as a :class:`~workbench.motion.Trajectory`.

Exudyn is imported lazily, at the first model built, so ``import workbench.bridge`` does
not load it. ``MAX_SEGMENTS`` and ``SWITCH_RATIO`` are re-exported for reading; to change
them, patch :mod:`workbench.bridge.run`, which reads them.
"""

from __future__ import annotations

from workbench.bridge.drive_functions import Drive as Drive
from workbench.bridge.drive_functions import FreeMotion, SmoothStroke, default_stroke
from workbench.bridge.importer import (
    ImportedDrive,
    ImportedModel,
    import_model,
    mechanism_from_exudyn,
)
from workbench.bridge.model import ExudynModel, build_model
from workbench.bridge.recorder import Recorder, record, trajectory_from_solution
from workbench.bridge.run import MAX_SEGMENTS as MAX_SEGMENTS
from workbench.bridge.run import SWITCH_RATIO as SWITCH_RATIO
from workbench.bridge.run import IntegratedSegment, Integration, integrate, simulate
from workbench.bridge.run import reposed as reposed
from workbench.bridge.view import render_image, show, view_model

__all__ = [
    "SmoothStroke",
    "FreeMotion",
    "ExudynModel",
    "build_model",
    "simulate",
    "integrate",
    "Integration",
    "IntegratedSegment",
    "default_stroke",
    "view_model",
    "render_image",
    "show",
    "mechanism_from_exudyn",
    "import_model",
    "ImportedModel",
    "ImportedDrive",
    "record",
    "Recorder",
    "trajectory_from_solution",
]
