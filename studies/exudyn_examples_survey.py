"""How many of Exudyn's own example and test scripts the importer reads, and how well.

Runs every ``*.py`` of a folder headless and unchanged, each in its own process and
temporary working directory (whatever a script writes lands there and is deleted), captures
the ``MainSystem`` it builds and

1. imports it with :func:`workbench.bridge.mechanism_from_exudyn` (and, if refused, with
   ``unsupported="skip"``);
2. compares the mobility of the imported mechanism with Exudyn's own
   ``mbs.ComputeSystemDegreeOfFreedom()`` (its ``degreeOfFreedom``: Exudyn locks a drive's
   coordinate, the workbench frees it as the input, and a mass point joined to nothing has
   freedoms the workbench does not import, so the expected Exudyn DOF is
   ``mobility - drives + free point coordinates``);
3. where it imports, runs the script's own first ``SolveDynamic`` (shortened to
   ``--max-steps`` steps of the script's step size, sensors written every step, no solution
   file) with :func:`workbench.bridge.record` and, beside it, independent Exudyn sensors
   (``SensorBody`` / ``SensorKinematicTree``: position, velocity and angular velocity of a
   point off the node of every imported body), and compares every body's screw axis from
   the recording with the axis of the sensors' twist (direction ``w/|w|``, pitch
   ``w.v/|w|^2``, line through ``p + w x v/|w|^2``), at the samples where the body turns;
   where it only translates (``|w| L <= 1e-12 |v|``), the direction ``v/|v|`` and an
   infinite pitch.

What runs headless: Exudyn's renderer is never started (``exu.StartRenderer``,
``SC.renderer.Start`` and the other renderer calls are replaced by functions that do
nothing: a renderer without a display aborts the process), ``mbs.WaitForUserToContinue``
returns at once, ``SolutionViewer`` / ``AnimateModes`` do nothing, matplotlib draws with
Agg; a ``modelUnitTests`` module with ``exudynTestGlobals.useGraphics = False`` is on the
path, as when Exudyn's test suite runs its test models. The script ends after its first
``SolveDynamic`` (a script that never calls it is imported at its end, from the last system
it assembled).

Results: imported (the whole model), partial (only with ``unsupported="skip"``; the items
left out and why), refused (the reason), script failed (the script raised or crashed on its
own, before it built a model the survey could read), timeout. A model refused or partial
only because of ``ObjectJointRollingDisc`` is counted as such.

Fetching the scripts (they are Exudyn's code: keep them outside this repository): copy
files of ``main/pythonDev/TestModels/`` and ``main/pythonDev/Examples/`` from
https://github.com/jgerstmayr/EXUDYN that build rigid-body models (``ObjectRigidBody``,
``ObjectRigidBody2D``, ``ObjectKinematicTree``, ``mbs.CreateRigidBody``,
``exudyn.robotics``, ...) into one folder, e.g. ``/tmp/exudyn_examples/``, for example with
``git clone --depth 1 https://github.com/jgerstmayr/EXUDYN`` and ``cp``. Then::

    .venv/bin/python studies/exudyn_examples_survey.py /tmp/exudyn_examples [--timeout 300]
        [--max-steps 200] [--json survey.json] [--legacy-names]

The table goes to stdout (``--json`` writes every row in full). Scripts written for another
Exudyn version than the one installed may fail on their own: many of Exudyn's older examples
use names the installed version no longer exports (``VAdd``, ``GraphicsDataOrthoCubePoint``,
``color4red``, ``np`` from ``exudyn.utilities``, ``bodyList=``); ``--legacy-names`` gives
them those names (:func:`_legacy_names`), the scripts themselves unchanged.
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import re
import subprocess
import sys
import tempfile
import textwrap
import time
import traceback
import warnings
from pathlib import Path
from typing import Any

import numpy as np

#: A stand-in for Exudyn's ``TestModels/modelUnitTests.py`` (what its test suite sets).
MODEL_UNIT_TESTS = textwrap.dedent('''
    """Stand-in for Exudyn's test-suite globals: no graphics, as in its test suite."""


    class ExudynTestStructure:
        def __init__(self):
            self.useGraphics = False
            self.performTests = True
            self.testError = -1
            self.testResult = 0


    exudynTestGlobals = ExudynTestStructure()
''')

ROLLING = "JointRollingDisc"
#: Exudyn object types of rigid bodies: a system with one of them is surveyed.
RIGID_OBJECTS = ("RigidBody", "RigidBody2D", "KinematicTree")


# --------------------------------------------------------------------------- child process
class _Capture:
    """The systems a script builds and the survey's result (written as JSON)."""

    def __init__(self, script: Path, out: Path, max_steps: int) -> None:
        self.script, self.out, self.max_steps = script, out, max_steps
        self.systems: list[Any] = []
        self.assembled: list[Any] = []
        self.done = False
        self.result: dict[str, Any] = {"script": script.name}

    def save(self) -> None:
        self.out.write_text(json.dumps(self.result, default=str))


def _noop(*args: Any, **kwargs: Any) -> None:
    return None


def _patch_exudyn(cap: _Capture) -> None:
    """Headless Exudyn: no renderer, no waiting; capture systems and the first solve."""
    import exudyn as exu
    import exudyn.solver as solver

    exu.config.printToConsole = False
    for name in ("StartRenderer", "StopRenderer", "DoRendererIdleTasks"):
        setattr(exu, name, lambda *a, **k: False)
    exu.IsRendererActive = lambda *a, **k: False
    for name in ("WaitForRenderEngineStopFlag", "RenderEngineZoomAll", "AttachToRenderEngine",
                 "DetachFromRenderEngine", "SendRedrawSignal", "RedrawAndSaveImage"):
        setattr(exu.SystemContainer, name, _noop)
    for name in ("Start", "Stop", "DoIdleTasks", "ZoomAll", "SendRedrawSignal",
                 "RedrawAndSaveImage", "Attach", "Detach"):
        setattr(exu.Renderer, name, _noop)
    exu.Renderer.IsActive = lambda *a, **k: False
    exu.MainSystem.WaitForUserToContinue = _noop
    exu.MainSystem.SolutionViewer = _noop
    exu.MainSystem.GetRenderEngineStopFlag = lambda *a, **k: True
    try:
        import exudyn.interactive as interactive

        for name in ("SolutionViewer", "AnimateModes", "InteractiveDialog"):
            if hasattr(interactive, name):
                setattr(interactive, name, _noop)
    except Exception:  # interactive needs tkinter; without it the scripts cannot use it
        pass

    add_system = exu.SystemContainer.AddSystem
    assemble = exu.MainSystem.Assemble
    solve = solver.SolveDynamic

    def add(sc: Any, *args: Any, **kwargs: Any) -> Any:
        mbs = add_system(sc, *args, **kwargs)
        cap.systems.append(mbs)
        return mbs

    def assemble_and_note(mbs: Any, *args: Any, **kwargs: Any) -> Any:
        out = assemble(mbs, *args, **kwargs)
        if not any(m is mbs for m in cap.assembled):
            cap.assembled.append(mbs)
        return out

    def solve_and_survey(mbs: Any, simulationSettings: Any = None, *args: Any,
                         **kwargs: Any) -> Any:
        if cap.done or not _has_rigid_body(mbs):
            return solve(mbs, simulationSettings, *args, **kwargs)
        cap.done = True
        settings = exu.SimulationSettings() if simulationSettings is None else simulationSettings
        _survey(cap, mbs, lambda: solve(mbs, settings, *args, **kwargs), settings)
        cap.save()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)

    exu.SystemContainer.AddSystem = add
    exu.MainSystem.Assemble = assemble_and_note
    for module in [m for k, m in list(sys.modules.items()) if k.startswith("exudyn")]:
        for key, value in list(vars(module).items()):
            if value is solve:
                setattr(module, key, solve_and_survey)
    exu.MainSystem.SolveDynamic = solve_and_survey


#: Legacy names of older Exudyn versions (``--legacy-names``): graphics functions renamed in
#: ``exudyn.graphics`` (``GraphicsDataX`` is ``graphics.X`` but for these) ...
LEGACY_GRAPHICS = {"OrthoCubePoint": "Brick", "OrthoCube": "BrickXYZ", "Line": "Lines"}
#: ... and keyword arguments renamed in the ``mbs.CreateX`` functions.
LEGACY_ARGUMENTS = ("bodyList", "bodyOrNodeList")


def _legacy_names() -> None:
    """Give the installed Exudyn the names older scripts use, without changing a script.

    Older Exudyn versions exported with ``from exudyn.utilities import *`` also ``np``,
    ``exudyn``, ``math``'s functions, the vector helpers ``VAdd``, ``VSub``, ``VMult``,
    ``ScalarMult``, ``NormL2``, ``Vec2Tilde``, the ``color4...`` colors and the
    ``GraphicsData...`` functions (now ``exudyn.graphics``), ``mbs.CreateX`` took
    ``bodyList`` / ``bodyOrNodeList`` where it now takes ``bodyNumbers`` / ``itemNumbers``,
    and ``mbs.CreateX`` of a joint returned ``[oJoint, mBody0, mBody1]``.
    The names are added only where the installed version lacks them.
    """
    import importlib
    import math

    import exudyn
    import exudyn.graphics as graphics
    import exudyn.graphicsDataUtilities as gdu

    def norm(v: Any) -> float:
        return float(np.linalg.norm(np.asarray(v, dtype=float)))

    names: dict[str, Any] = {k: getattr(math, k) for k in dir(math) if not k.startswith("_")}
    names.update(
        np=np, exudyn=exudyn,
        VAdd=lambda a, b: [x + y for x, y in zip(a, b, strict=True)],
        VSub=lambda a, b: [x - y for x, y in zip(a, b, strict=True)],
        VMult=lambda a, b: sum(x * y for x, y in zip(a, b, strict=True)),
        ScalarMult=lambda c, v: [c * x for x in v], NormL2=norm,
        Vec2Tilde=lambda v: np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]),
        MoveGraphicsData=graphics.Move, MergeGraphicsDataTriangleList=graphics.MergeTriangleLists)
    names.update({k: getattr(gdu, k) for k in gdu.__all__})
    for key in graphics.__all__:
        if key[:1].isupper() and callable(getattr(graphics, key)):
            names["GraphicsData" + key] = getattr(graphics, key)
    for old, new in LEGACY_GRAPHICS.items():
        names["GraphicsData" + old] = getattr(graphics, new)
    for module_name in ("utilities", "basicUtilities", "rigidBodyUtilities",
                        "graphicsDataUtilities", "advancedUtilities"):
        module = importlib.import_module(f"exudyn.{module_name}")
        missing = {k: v for k, v in names.items() if not hasattr(module, k)}
        for key, value in missing.items():
            setattr(module, key, value)
        if hasattr(module, "__all__"):
            module.__all__ = [*module.__all__, *missing]
    for key in [k for k in vars(exudyn.MainSystem) if k.startswith("Create")]:
        function = getattr(exudyn.MainSystem, key)
        if not inspect.isfunction(function):
            continue
        accepted = inspect.signature(function).parameters

        def renamed(*args: Any, _f: Any = function, _ok: Any = accepted, **kwargs: Any) -> Any:
            for name in LEGACY_ARGUMENTS:
                if name in kwargs:
                    target = next((t for t in ("itemNumbers", "bodyNumbers")
                                   if t in _ok and t not in kwargs), None)
                    if target is not None:
                        kwargs[target] = kwargs.pop(name)
            out = _f(*args, **kwargs)
            if isinstance(out, exudyn.ObjectIndex) and args:  # a joint: [joint, markers]
                markers = args[0].GetObject(out).get("markerNumbers", [])
                joints[int(out)] = [out, *markers]
            return out

        setattr(exudyn.MainSystem, key, renamed)
    # older mbs.CreateX of a joint returned [oJoint, mBody0, mBody1]
    joints: dict[int, list[Any]] = {}
    exudyn.ObjectIndex.__getitem__ = lambda self, i: joints.get(int(self), [self])[i]


def _has_rigid_body(mbs: Any) -> bool:
    """Whether the system holds a rigid body (3D, 2D or a kinematic tree)."""
    return any(mbs.GetObject(i)["objectType"] in RIGID_OBJECTS
               for i in range(mbs.systemData.NumberOfObjects()))


def _free_point_coordinates(mbs: Any, skipped: tuple[str, ...]) -> int:
    """ODE2 coordinates of the mass points the import skipped as joined to nothing."""
    count = 0
    for item in skipped:
        match = re.match(r"object (\d+) \(Object\w+\) not joined by constraints", item)
        if match:
            node = mbs.GetNode(int(mbs.GetObject(int(match.group(1)))["nodeNumber"]))
            count += int(np.asarray(node["referenceCoordinates"]).size)
    return count


def _import(cap: _Capture, mbs: Any) -> Any:
    """Import, mobility and Exudyn's DOF; returns the imported model (or None)."""
    import exudyn as exu

    from workbench import analyze
    from workbench.bridge import mechanism_from_exudyn
    from workbench.bridge.importer import import_model
    from workbench.errors import ExudynImportError, ExudynImportWarning

    res = cap.result
    try:
        # at the configuration the importer reads (the initial one): a script may have moved
        # the current state (a static solve, an inverse-kinematics iteration) since Assemble
        initial = exu.ConfigurationType.Initial
        sd = mbs.systemData
        if mbs.systemIsConsistent and sd.GetODE2Coordinates(configuration=initial).size:
            sd.SetODE2Coordinates(sd.GetODE2Coordinates(configuration=initial))
            sd.SetODE2Coordinates_t(sd.GetODE2Coordinates_t(configuration=initial))
        dof = mbs.ComputeSystemDegreeOfFreedom()
        res["dof"] = int(dof["degreeOfFreedom"])
        res["exudyn_redundant"] = int(dof["redundantConstraints"])
    except Exception as exc:  # Exudyn's solvers raise their own types
        res["dof_error"] = f"{type(exc).__name__}: {exc}"
    mode = "error"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ExudynImportWarning)
        try:
            mechanism_from_exudyn(mbs)
            res["status"] = "imported"
        except ExudynImportError as exc:
            res["refusal"] = str(exc)
            try:
                mechanism_from_exudyn(mbs, unsupported="skip")
                res["status"], mode = "partial", "skip"
            except ExudynImportError as exc2:
                res["status"], res["reason"] = "refused", str(exc2)
                return None
    res["import_warnings"] = sum(issubclass(w.category, ExudynImportWarning) for w in caught)
    model = import_model(mbs, unsupported=mode)
    res["mode"] = mode
    res["left_out"] = list(model.left_out)
    res["skipped"] = list(model.skipped)
    res["notes"] = list(model.notes)
    res["bodies"] = len(model.mechanism.bodies)
    res["joints"] = len(model.mechanism.joints)
    res["drives"] = len(model.drives)
    if model.left_out:
        res["reason"] = "; ".join(model.left_out)
    try:
        ana = analyze(model.mechanism)
        res["mobility"], res["redundant"] = int(ana.mobility), int(ana.redundant)
    except Exception as exc:  # the analysis of an imported mechanism should not fail
        res["analysis_error"] = f"{type(exc).__name__}: {exc}"
    res["free_point_coordinates"] = _free_point_coordinates(mbs, model.skipped)
    if "dof" in res and "mobility" in res and not model.left_out:
        expected = res["mobility"] - res["drives"] + res["free_point_coordinates"]
        res["dof_agrees"] = expected == res["dof"]
    return model


def _sensor_point(node: Any, size: float) -> list[float]:
    """A local point off the node (and off the centre of mass) of an imported body."""
    offset = np.array([0.31, -0.17, 0.23]) * size
    if node.node_type == "RigidBody2D":
        offset[2] = 0.0
    return (np.asarray(node.com_local, dtype=float) + offset).tolist()


def _axes_check(cap: _Capture, mbs: Any, run: Any, settings: Any, mode: str) -> None:
    """Run the script's solve with the recorder and independent sensors; compare axes."""
    import exudyn as exu
    from exudyn.itemInterface import SensorBody, SensorKinematicTree

    from workbench.bridge import record

    res = cap.result
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        recorder = record(mbs, unsupported=mode)
    nodes = recorder.imported.nodes
    pts = [n.position for n in nodes]
    size = float(np.linalg.norm(np.ptp(np.array(pts), axis=0))) if len(pts) > 1 else 1.0
    size = size if size > 0 else 1.0
    sensors = []
    for node in nodes:
        local = _sensor_point(node, 0.1 * size)
        row = []
        for key in ("Position", "Velocity", "AngularVelocity"):
            ovt = getattr(exu.OutputVariableType, key)
            if node.link is None:
                item = SensorBody(bodyNumber=node.object_number, localPosition=local,
                                  storeInternal=True, writeToFile=False, outputVariableType=ovt)
            else:
                item = SensorKinematicTree(objectNumber=node.object_number, linkNumber=node.link,
                                           localPosition=local, storeInternal=True,
                                           writeToFile=False, outputVariableType=ovt)
            row.append(int(mbs.AddSensor(item)))
        sensors.append(row)
    # the sensors need another Assemble, which resets the initial state to the items': keep
    # the state the script set (a static pre-solve, inverse kinematics) for its run
    initial = exu.ConfigurationType.Initial
    sd = mbs.systemData
    state = ((sd.GetODE2Coordinates(configuration=initial),
              sd.GetODE2Coordinates_t(configuration=initial))
             if mbs.systemIsConsistent else None)
    mbs.Assemble()
    if state is not None and state[0].size == sd.GetODE2Coordinates().size:
        sd.SetODE2Coordinates(state[0], configuration=initial)
        sd.SetODE2Coordinates_t(state[1], configuration=initial)
    ti = settings.timeIntegration
    steps = int(ti.numberOfSteps)
    h = (float(ti.endTime) - float(ti.startTime)) / max(steps, 1)
    if steps > cap.max_steps:
        res["shortened"] = f"{steps} -> {cap.max_steps} steps (h = {h:.3g} s)"
        ti.numberOfSteps = cap.max_steps
        ti.endTime = float(ti.startTime) + cap.max_steps * h
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = h
    try:
        run()
    except Exception as exc:  # SolverError and friends
        res["axes"] = f"solve failed: {type(exc).__name__}: {str(exc)[:200]}"
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = recorder.trajectory(settings=settings)
        axes = traj.body_axes()
    worst = {"direction": 0.0, "line": 0.0, "pitch": 0.0}
    compared = 0
    for node, (sp, sv, sw) in zip(nodes, sensors, strict=True):
        p = np.asarray(mbs.GetSensorStoredData(sp), dtype=float)
        v = np.asarray(mbs.GetSensorStoredData(sv), dtype=float)[:, 1:4]
        w = np.asarray(mbs.GetSensorStoredData(sw), dtype=float)[:, 1:4]
        p = p[:, 1:4]
        ax = axes[node.body]
        n = min(len(w), len(ax.pitch))
        p, v, w = p[:n], v[:n], w[:n]
        wn = np.linalg.norm(w, axis=1)
        turning = wn > 1e-6 * max(float(wn.max(initial=0.0)), 1e-300)
        turning &= wn > 1e-9
        vn = np.linalg.norm(v, axis=1)
        moving = ~turning & (vn > 1e-9 * max(float(vn.max(initial=0.0)), 1e-300)) & (vn > 1e-12)
        moving &= wn * size <= 1e-12 * vn  # clearly translating (the workbench: 1e-10)
        if np.any(moving):  # pure translations: the direction of v, pitch infinite
            dv = v[moving] / vn[moving][:, None]
            d_tr = np.asarray(ax.direction)[:n][moving]
            err = (np.linalg.norm(np.cross(dv, d_tr), axis=1)
                   + np.maximum(0.0, -np.einsum("ij,ij->i", dv, d_tr)))
            err[~np.isinf(np.asarray(ax.pitch)[:n][moving])] = 1.0
            worst["direction"] = max(worst["direction"], float(np.max(err)))
            res["translation_samples"] = res.get("translation_samples", 0) + int(moving.sum())
            if not np.any(turning):
                compared += 1
                continue
        if not np.any(turning):
            continue
        p, v, w, wn = p[turning], v[turning], w[turning], wn[turning]
        d = w / wn[:, None]
        pitch = np.einsum("ij,ij->i", w, v) / wn**2
        line = p + np.cross(w, v) / wn[:, None] ** 2
        d_wb = np.asarray(ax.direction)[:n][turning]
        pt_wb = np.asarray(ax.point)[:n][turning]
        h_wb = np.asarray(ax.pitch)[:n][turning]
        # errors scaled to the twist: |w| x (m of line) and (m/rad of pitch) against |v| + |w| L
        ref = np.linalg.norm(v, axis=1) + wn * size
        worst["direction"] = max(worst["direction"], float(np.max(
            np.linalg.norm(np.cross(d, d_wb), axis=1) + np.maximum(0.0, -np.einsum(
                "ij,ij->i", d, d_wb)))))
        worst["line"] = max(worst["line"], float(np.max(
            np.linalg.norm(np.cross(line - pt_wb, d), axis=1) * wn / ref)))
        worst["pitch"] = max(worst["pitch"], float(np.max(np.abs(pitch - h_wb) * wn / ref)))
        compared += 1
    res["axes_bodies"] = compared
    res["axes_samples"] = int(len(traj.time))
    res["axes_error"] = worst
    res["axes"] = ("agree" if compared and max(worst.values()) <= 1e-8 else
                   "no body turns" if not compared else "DIFFER")
    drift = _euler_parameter_drift(mbs, nodes)
    if drift > 1e-9:
        res["ep_drift"] = drift


def _euler_parameter_drift(mbs: Any, nodes: Any) -> float:
    """The largest ``| |ep| - 1 |`` of the imported Euler-parameter nodes after the run.

    Exudyn's index-2 solver keeps the Euler parameters' unit length only at velocity level;
    with ``|ep| != 1`` its rotation matrix is no rotation and a body sensor's point velocity
    is no rigid motion, so the axes differ by about this drift (the recorder's own sensors
    are at the node).
    """
    import exudyn as exu

    worst = 0.0
    for node in nodes:
        if node.link is not None or node.node_type != "RigidBodyEP":
            continue
        n = node.node_number
        q = (np.asarray(mbs.GetNodeOutput(n, exu.OutputVariableType.Coordinates), dtype=float)
             + np.asarray(mbs.GetNode(n)["referenceCoordinates"], dtype=float))
        worst = max(worst, abs(float(np.linalg.norm(q[3:7])) - 1.0))
    return worst


def _survey(cap: _Capture, mbs: Any, run: Any, settings: Any) -> None:
    res = cap.result
    res["captured"] = "first SolveDynamic" if settings is not None else "end of script"
    try:
        model = _import(cap, mbs)
    except Exception as exc:  # a crash of the importer is a finding, not a refusal
        res["status"] = "importer crashed"
        res["reason"] = f"{type(exc).__name__}: {exc}"
        res["traceback"] = traceback.format_exc()[-2000:]
        return
    if model is None or run is None:
        if model is not None:
            res["axes"] = "n/a (no SolveDynamic)"
        return
    try:
        _axes_check(cap, mbs, run, settings, res["mode"])
    except Exception as exc:  # report what went wrong in the check itself
        res["axes"] = f"check failed: {type(exc).__name__}: {exc}"
        res["traceback"] = traceback.format_exc()[-2000:]


def child(script: Path, out: Path, max_steps: int, legacy: bool = False) -> None:
    """Run one script (in the current directory) and write its survey row to ``out``."""
    import runpy

    os.environ.setdefault("MPLBACKEND", "Agg")
    cap = _Capture(script, out, max_steps)
    if legacy:
        _legacy_names()
    _patch_exudyn(cap)
    sys.path[:0] = [str(script.parent), os.getcwd()]
    sys.argv = [str(script)]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit:
        pass
    except BaseException as exc:  # the script's own failure
        error = f"{type(exc).__name__}: {str(exc)[:300]}"
        built = [m for m in cap.assembled if _has_rigid_body(m)]
        if built:  # the model was built and assembled before the script failed
            _survey(cap, built[-1], None, None)
            cap.result["captured"] = "last Assemble before the script failed"
            cap.result["script_error"] = error
        else:
            cap.result["status"] = "script failed"
            cap.result["reason"] = error
        cap.result["traceback"] = traceback.format_exc()[-1500:]
        cap.save()
        return
    systems = ([m for m in cap.assembled if _has_rigid_body(m)]
               or [m for m in cap.systems if _has_rigid_body(m)])
    if not systems:
        cap.result["status"] = "script failed"
        cap.result["reason"] = "built no system with a rigid body"
        cap.save()
        return
    _survey(cap, systems[-1], None, None)
    cap.result["captured"] = "end of script (no SolveDynamic)"
    cap.save()


# --------------------------------------------------------------------------- parent
def run_one(script: Path, timeout: float, max_steps: int,
            legacy: bool = False) -> dict[str, Any]:
    """Survey one script in a fresh process and temporary directory."""
    with tempfile.TemporaryDirectory(prefix="exudyn_survey_") as tmp:
        Path(tmp, "modelUnitTests.py").write_text(MODEL_UNIT_TESTS)
        Path(tmp, "solution").mkdir()  # Exudyn's example folders have one
        out = Path(tmp, "_survey_result.json")
        env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
        env.pop("DISPLAY", None)
        start = time.perf_counter()
        try:
            proc = subprocess.run(
                [sys.executable, str(Path(__file__).resolve()), "--child", str(script.resolve()),
                 str(out), "--max-steps", str(max_steps)]
                + (["--legacy-names"] if legacy else []),
                cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"script": script.name, "status": "timeout",
                    "reason": f"no result within {timeout:g} s", "seconds": timeout}
        seconds = time.perf_counter() - start
        if out.exists():
            row = json.loads(out.read_text())
        else:
            tail = (proc.stderr or proc.stdout or "").strip().splitlines()[-3:]
            row = {"script": script.name, "status": "script failed",
                   "reason": f"process ended with code {proc.returncode}: " + " | ".join(tail)}
        row["seconds"] = round(seconds, 2)
        return row


def category(row: dict[str, Any]) -> str:
    """The row's category in the summary (rolling disc counted on its own)."""
    status = row.get("status", "script failed")
    text = row.get("reason", "") + row.get("refusal", "")
    if status in ("partial", "refused") and text:
        items = [s for s in re.split(r";\s*(?=object \d+)", text) if s.strip()]
        if items and all(ROLLING in s for s in items):
            status = f"{status} (rolling disc only)"
    if status != "script failed" and (row.get("script_error") or str(
            row.get("axes", "")).startswith("solve failed")):
        return f"script failed; import: {status}"
    return status


def _short(text: str, n: int) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= n else text[: n - 3] + "..."


def print_table(rows: list[dict[str, Any]]) -> None:
    """The table and the summary."""
    head = (f"{'script':34s} {'result':26s} {'bod':>4s} {'mob':>4s} {'drv':>3s} {'dof':>4s} "
            f"{'agree':>5s} {'red':>7s}  {'axes':12s} reason / left out")
    print(head)
    print("-" * len(head))
    for row in rows:
        agree = row.get("dof_agrees")
        agree_s = "n/a" if agree is None else ("yes" if agree else "NO")
        red = (f"{row.get('redundant', '-')}/{row.get('exudyn_redundant', '-')}"
               if "mobility" in row else "")
        axes = row.get("axes", "")
        if axes.startswith("agree"):
            axes = f"agree {max(row['axes_error'].values()):.0e}"
        reason = row.get("reason", "")
        if row.get("script_error"):
            reason = f"script: {row['script_error']}" + (f" | import: {reason}" if reason else "")
        if row.get("ep_drift"):
            reason = (reason + " " if reason else "") + (
                f"[Euler parameters off unit length by {row['ep_drift']:.1e} after the run "
                "(Exudyn's index-2 solver): Exudyn's body sensors are then no rigid motion]")
        if row.get("shortened"):
            reason = (reason + " " if reason else "") + f"[run shortened {row['shortened']}]"
        print(f"{row['script'][:34]:34s} {category(row)[:26]:26s} "
              f"{row.get('bodies', ''):>4} {row.get('mobility', ''):>4} {row.get('drives', ''):>3} "
              f"{row.get('dof', ''):>4} {agree_s:>5s} {red:>7s}  {_short(axes, 12):12s} "
              f"{_short(reason, 160)}")
    counts: dict[str, int] = {}
    for row in rows:
        counts[category(row)] = counts.get(category(row), 0) + 1
    print()
    print(f"{len(rows)} scripts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    checked = [r for r in rows if r.get("dof_agrees") is not None]
    print(f"mobility vs Exudyn's DOF (full imports): {sum(r['dof_agrees'] for r in checked)} of "
          f"{len(checked)} agree")
    axed = [r for r in rows if str(r.get("axes", "")).startswith(("agree", "DIFFER"))]
    differ = [r for r in axed if r["axes"] != "agree"]
    drift = [r for r in differ if r.get("ep_drift", 0.0) > 0.1 * max(r["axes_error"].values())]
    print(f"body axes vs independent Exudyn sensors: {len(axed) - len(differ)} of "
          f"{len(axed)} agree to 1e-8 (relative to the twist)"
          + (f"; of the {len(differ)} that differ, {len(drift)} have Euler parameters off unit "
             "length by at least a tenth of the difference" if differ else ""))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("folder", type=Path, nargs="?", help="folder of Exudyn scripts (*.py)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per script")
    parser.add_argument("--max-steps", type=int, default=200,
                        help="steps of the surveyed SolveDynamic (longer runs are shortened)")
    parser.add_argument("--json", type=Path, help="write every row in full to this file")
    parser.add_argument("--only", nargs="*", help="only these script names")
    parser.add_argument("--legacy-names", action="store_true",
                        help="give the installed Exudyn the names of older versions the scripts "
                             "use (VAdd, GraphicsData..., np from exudyn.utilities, bodyList=)")
    parser.add_argument("--child", nargs=2, metavar=("SCRIPT", "RESULT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        child(Path(args.child[0]), Path(args.child[1]), args.max_steps, args.legacy_names)
        return 0
    if args.folder is None or not args.folder.is_dir():
        parser.error(f"{args.folder}: not a folder")
    scripts = sorted(p for p in args.folder.glob("*.py")
                     if not args.only or p.name in args.only or p.stem in args.only)
    rows = []
    for script in scripts:
        rows.append(run_one(script, args.timeout, args.max_steps, args.legacy_names))
        print(f"[{len(rows)}/{len(scripts)}] {script.name}: {category(rows[-1])} "
              f"({rows[-1].get('seconds', 0):.1f} s)", file=sys.stderr, flush=True)
    print_table(rows)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
