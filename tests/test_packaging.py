"""Packaging and house rules: strict Exudyn deprecations, the README commands, CI."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_exudyn_deprecation_warnings_are_errors_in_tests():
    import exudyn as exu

    settings = exu.SimulationSettings()
    with pytest.raises(DeprecationWarning, match="deprecated"):
        settings.solutionSettings.writeSolutionToFile = False


def test_readme_gives_exactly_the_two_commands_and_ci_runs_the_test_one():
    readme = (ROOT / "README.md").read_text()
    blocks = {}
    for marker in ("main-command", "test-command"):
        match = re.search(rf"<!-- {marker} -->\s*```bash\n(.+?)\n```", readme)
        assert match, marker
        blocks[marker] = match.group(1)
    assert blocks["main-command"].endswith("workbench run")
    assert "pytest" in blocks["test-command"] and '".[test]"' in blocks["test-command"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert "test-command" in ci  # .ci/run executes the README's test command verbatim


def test_pyproject_declares_the_dependencies_and_the_console_script():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    deps = " ".join(data["project"]["dependencies"])
    for pkg in ("exudyn>=1.13.6", "numpy", "scipy", "matplotlib"):
        assert pkg in deps
    test = " ".join(data["project"]["optional-dependencies"]["test"])
    for pkg in ("pytest", "hypothesis", "pytransform3d", "mpi4py", "mpich"):
        assert pkg in test
    assert data["project"]["scripts"]["workbench"] == "workbench.app.cli:main"


def _loaded_packages(imports: str, packages: tuple[str, ...]) -> list[str]:
    """Top-level packages among ``packages`` that importing ``imports`` loads (fresh process)."""
    code = (f"import json, sys, {imports}; print(json.dumps(sorted("
            f"{{m.split('.')[0] for m in sys.modules}} & {set(packages)!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    return json.loads(out)


#: The rooms of the house, in pipeline order: a module may import only rooms of a lower rank
#: (and its own room). ``screw`` and ``model`` are independent of each other, as are
#: ``bridge`` and ``draw``; ``measure`` (measured motion) sits on ``motion``, under both.
RANK = {
    "errors": 0,
    "checks": 1, "jit": 1,
    "screw": 2, "model": 2,
    "kinematics": 3,
    "motion": 4,
    "measure": 5,
    "bridge": 6, "draw": 6,
    "study": 7,
    "app": 8, "__main__": 8, "__init__": 8,
}
APPLICATION = {"app", "__main__", "__init__"}


def _room(module: str) -> str:
    """``workbench.motion.scene`` -> ``motion``; ``workbench`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _imports(path: Path) -> set[str]:
    """Every workbench or mechanisms module a file imports, at any depth of the file."""
    import ast

    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "workbench":  # from workbench import screw; __version__: no room
                out.update(f"workbench.{a.name}" for a in node.names if a.name in RANK)
            else:
                out.add(node.module)
    return {m for m in out if m.split(".")[0] in ("workbench", "mechanisms")}


def _house() -> dict[str, set[str]]:
    """Room -> rooms (and ``mechanisms``) it imports."""
    graph: dict[str, set[str]] = {}
    for path in sorted((ROOT / "workbench").rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        module = ".".join(rel.parts)
        room = "__init__" if module == "workbench.__init__" else _room(module)
        targets = graph.setdefault(room, set())
        for imported in _imports(path):
            if imported.split(".")[0] == "mechanisms":
                targets.add("mechanisms")
            else:
                targets.add(_room(imported))
    for room, targets in graph.items():
        targets.discard(room)
    return graph


def test_every_room_of_the_house_has_a_rank():
    assert set(_house()) == set(RANK)


def test_imports_point_down_the_pipeline_only():
    graph = _house()
    for room, targets in graph.items():
        for target in targets - {"mechanisms"}:
            within_application = room in APPLICATION and target in APPLICATION
            assert RANK[target] < RANK[room] or within_application, (room, target)
    # hence no cycle; and the library of builders is the application's alone
    users = {room for room, targets in graph.items() if "mechanisms" in targets}
    assert users <= APPLICATION and users, users


def test_screw_core_imports_neither_exudyn_nor_the_rest_of_the_house():
    assert _loaded_packages("workbench.screw, workbench.model, workbench.kinematics",
                            ("exudyn",)) == []
    assert _house()["screw"] <= {"errors", "checks"}
    source = "".join(p.read_text() for p in (ROOT / "workbench" / "screw").glob("*.py"))
    assert "import exudyn" not in source


def test_only_the_bridge_imports_exudyn():
    for path in (ROOT / "workbench").rglob("*.py"):
        if path.parent.name == "bridge":
            continue
        assert not re.search(r"^\s*(from|import) exudyn", path.read_text(), re.M), path


def test_the_public_face_exports_what_a_user_needs():
    import workbench

    for name in ("Mechanism", "Body", "Joint", "Shape", "GROUND", "analyze", "simulate",
                 "SmoothStroke", "FreeMotion", "Trajectory", "ScrewAxis", "WorkbenchError",
                 "MechanismError", "ScrewInputError", "SimulationError", "PlotError",
                 "ViewError"):
        assert name in workbench.__all__ and getattr(workbench, name) is not None, name
    from workbench.kinematics import analyze
    from workbench.model import Mechanism
    from workbench.motion import Trajectory

    assert workbench.analyze is analyze and workbench.Mechanism is Mechanism
    assert workbench.Trajectory is Trajectory
    with pytest.raises(AttributeError):
        workbench.no_such_name  # noqa: B018
    # importing the screw core stays light: the face loads nothing on its own
    assert _loaded_packages("workbench.screw", ("exudyn", "matplotlib", "mechanisms")) == []


def test_every_exception_type_lives_in_errors():
    import inspect

    import workbench.errors as errors

    for path in (ROOT / "workbench").rglob("*.py"):
        if path.name == "errors.py":
            continue
        source = path.read_text()
        for match in re.finditer(r"^class (\w+)\((\w*(Error|Exception|Warning))\)", source, re.M):
            pytest.fail(f"{path.relative_to(ROOT)} defines exception {match.group(1)}")
    names = [n for n, obj in inspect.getmembers(errors, inspect.isclass)
             if issubclass(obj, BaseException) and obj.__module__ == errors.__name__]
    assert set(names) == set(errors.__all__)


def _module_imports() -> dict[str, set[str]]:
    """Module -> the workbench modules it imports anywhere in it (at module level, inside
    functions, under ``TYPE_CHECKING``); packages' ``__init__`` faces left out."""
    import ast

    mods = {}
    for path in (ROOT / "workbench").rglob("*.py"):
        if path.name == "__init__.py":
            continue
        mods[".".join(path.relative_to(ROOT).with_suffix("").parts)] = path
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            graph[m].update(t for t in targets if t in mods and t != m)
    return graph


def test_no_import_circles_counting_imports_inside_functions():
    graph = _module_imports()
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycle = path[path.index(t):] + [t]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_joint_kinds_are_compared_only_in_the_model():
    # the joint records of workbench/model/joints.py are the one place that knows a kind by
    # its name: elsewhere a kind name in a string literal is a second joint table
    from workbench.model.joints import KINDS

    names = "|".join(sorted(KINDS))
    literal = re.compile(rf"""["']({names})["']""")
    allowed = {("draw", "axodes.py"), ("motion", "tables.py")}  # axode kinds, not joints
    for path in (ROOT / "workbench").rglob("*.py"):
        rel = path.relative_to(ROOT / "workbench")
        if rel.parts[0] == "model" or tuple(rel.parts[-2:]) in allowed:
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if literal.search(code) and not code.lstrip().startswith(("f\"", "\"")):
                pytest.fail(f"{path.relative_to(ROOT)}:{number} names a joint kind: {line.strip()}")


def test_every_joint_row_comes_from_the_rows_home():
    # the rows of the joint records are written once (workbench/kinematics/rows.py): no
    # other module reads a joint's frame columns or pitch to build rows of its own
    for path in (ROOT / "workbench").rglob("*.py"):
        rel = path.relative_to(ROOT)
        if rel.parts[1] == "model" or rel.name == "rows.py":
            continue
        source = path.read_text()
        for needle in ("frame_column(", "rotation_row_axes(", "_row_table", "_blocks_kernel"):
            assert needle not in source, f"{rel} builds joint rows ({needle})"


def test_scene_geometry_is_library_free_and_simulate_never_imports_draw():
    # arrows point down the list: the Exudyn view and the figures share workbench.motion.scene,
    # neither imports the other
    assert _loaded_packages("workbench.motion.scene, workbench.bridge, workbench.bridge.view",
                            ("matplotlib", "exudyn")) == []
    assert "draw" not in _house()["bridge"] and "bridge" not in _house()["draw"]


def test_public_simulate_is_the_function_whichever_import_came_first():
    code = ("import workbench.bridge, mechanisms\n"
            "from workbench import simulate\n"
            "t = simulate(mechanisms.build('four_bar'), t_end=0.2, step=1e-2)\n"
            "print(t.n_steps)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out.splitlines()[-1] == "21"  # (Exudyn may print a note first, e.g. under CI)


def test_the_mpi_extra_names_what_the_readme_mpi_line_needs():
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    mpi = " ".join(data["project"]["optional-dependencies"]["mpi"])
    assert "mpi4py" in mpi and "mpich" in mpi
    assert '-e ".[mpi]"' in (ROOT / "README.md").read_text()


#: Private names of other libraries the house may use: ``os._exit`` ends a worker process
#: without running the parent's exit handlers (the documented use).
FOREIGN_PRIVATE = {("os", "_exit")}


def test_no_module_reaches_into_another_modules_private_names():
    # a module may use its own _names (on self, cls, or objects of its own classes), never
    # another module's: no `from x import _name`, no `from x._private import ...`, no
    # `obj._name` for a name the module does not define itself
    import ast

    found = []
    for path in sorted((ROOT / "workbench").rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        own: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                own.add(node.name)
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                    and node.value.id in ("self", "cls"):
                own.add(node.attr)
            elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
                own.add(node.id)
            elif isinstance(node, ast.arg):
                own.add(node.arg)
        rel = path.relative_to(ROOT)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                parts = node.module.split(".")
                if any(p.startswith("_") and not p.startswith("__") for p in parts):
                    found.append(f"{rel}:{node.lineno} imports private module {node.module}")
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.append(f"{rel}:{node.lineno} imports {node.module}.{alias.name}")
            elif isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                    and not node.attr.startswith("__"):
                owner = node.value
                if isinstance(owner, ast.Name) and (owner.id in ("self", "cls")
                                                    or (owner.id, node.attr) in FOREIGN_PRIVATE):
                    continue
                if node.attr not in own:
                    found.append(f"{rel}:{node.lineno} reads {ast.unparse(owner)}.{node.attr}")
    assert found == [], "\n".join(found)


def test_the_trajectory_holds_data_and_its_analyses_are_functions_of_it():
    # the data (7 attributes) and at most 9 members of the class; the module <= 650 lines
    import numpy as np

    import mechanisms
    from workbench.bridge import simulate
    from workbench.motion.trajectory import Trajectory

    source = ROOT / "workbench" / "motion" / "trajectory.py"
    assert len(source.read_text().splitlines()) <= 650
    traj = simulate(mechanisms.build("four_bar"), t_end=0.2, step=1e-2)
    public = {n for n in dir(traj) if not n.startswith("_")}
    assert public == {"mechanism", "time", "positions", "rotations", "velocities",
                      "angular_velocities", "provenance", "n_steps", "body_names", "slice",
                      "save", "load", "derived", "body_points", "body_axes",
                      "relative_axes"}, sorted(public)
    assert len(public) <= 16
    # a trajectory does not change, so neither do the values derived from it
    for name in ("time", "positions", "rotations", "velocities", "angular_velocities"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(traj, name)[...] = 0.0
    axes = traj.body_axes()
    with pytest.raises(ValueError, match="read-only"):
        next(iter(axes.values())).pitch[...] = np.inf
    assert isinstance(traj, Trajectory)


def _code_strings(path: Path) -> list[tuple[int, str, ast.AST]]:
    """String constants of a module that are code: not docstrings, not argparse help."""
    tree = ast.parse(path.read_text(), filename=str(path))
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                skip.add(id(body[0].value))
        if isinstance(node, ast.keyword) and node.arg in ("help", "description", "epilog"):
            skip.update(id(sub) for sub in ast.walk(node.value))
    parents = {id(child): node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    return [(node.lineno, node.value, parents.get(id(node)))
            for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and id(node) not in skip]


def test_the_house_counts_in_the_readme_hold_in_the_tree():
    # README, "Adding to the house": a joint kind in 1 file, a figure in 2, an output format
    # in 2, a filter in 1. Each claim is checked here by where the names live.
    from workbench.app.figures import FIGURES
    from workbench.app.outputs import OUTPUTS
    from workbench.measure.filters import FILTERS

    readme = (ROOT / "README.md").read_text()
    table = readme.split("<!-- house-counts -->", 1)[1].split("\n\n", 1)[0]
    counts = {row.split("|")[1].strip(): row.split("|")[2].strip()
              for row in [r for r in table.splitlines() if r.startswith("|")][2:]}
    assert {k: v.split(":")[0] for k, v in counts.items()} == {
        "a joint kind": "1", "a figure": "2", "an output format": "2", "a filter": "1"}
    for text in counts.values():
        for path in re.findall(r"`(workbench/[^`]+)`", text):
            assert (ROOT / path).exists(), path

    # a filter: its name is dispatched on nowhere but in the registry's module
    names = set(FILTERS)
    for path in (ROOT / "workbench").rglob("*.py"):
        if path.relative_to(ROOT).as_posix() == "workbench/measure/filters.py":
            continue
        for line, value, parent in _code_strings(path):
            if value in names and isinstance(parent, (ast.Compare, ast.Dict)):
                pytest.fail(f"{path.relative_to(ROOT)}:{line} dispatches on filter {value!r}")

    # a figure, an output: their file names are written only in the app's two registries
    files = {f.filename: "figures.py" for f in FIGURES.values()}
    files.update({o.filename: "outputs.py" for o in OUTPUTS.values()})
    for path in (ROOT / "workbench").rglob("*.py"):
        for line, value, _ in _code_strings(path):
            if value in files:
                assert path.relative_to(ROOT).as_posix() == f"workbench/app/{files[value]}", (
                    f"{path.relative_to(ROOT)}:{line} names the output file {value!r}")
    # every figure is drawn by a function of workbench.draw (the other file to edit)
    import workbench.draw as draw

    source = (ROOT / "workbench/app/figures.py").read_text()
    for name in re.findall(r"draw\.(\w+)\(", source):
        assert hasattr(draw, name), name


def test_module_names_are_unique_in_the_tree():
    seen: dict[str, Path] = {}
    for path in sorted((ROOT / "workbench").rglob("*.py")):
        if path.name == "__init__.py":
            continue
        assert path.name not in seen, f"{path.relative_to(ROOT)} and {seen[path.name]}"
        seen[path.name] = path.relative_to(ROOT)


def test_the_package_ships_its_licence_types_citation_and_changelog():
    import tomllib

    import workbench

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    assert "BSD 3-Clause License" in (ROOT / "LICENSE").read_text()
    assert "Typing :: Typed" in project["classifiers"] and project["keywords"]
    assert (ROOT / "workbench" / "py.typed").exists()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "py.typed" in data["package-data"]["workbench"]
    citation = (ROOT / "CITATION.cff").read_text()
    assert "doi: 10.1002/pamm.202000103" in citation
    assert f"version: {workbench.__version__}" in citation
    assert f"## {workbench.__version__} " in (ROOT / "CHANGELOG.md").read_text()


def test_no_command_is_an_error_with_the_usage():
    proc = subprocess.run([sys.executable, "-m", "workbench"], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("workbench: error: a command is required")
    assert "usage: workbench" in lines[0] and "simulate" in lines[0]
    help_text = subprocess.run([sys.executable, "-m", "workbench", "--help"],
                               capture_output=True, text=True, check=True).stdout
    assert "``" not in help_text and ":mod:" not in help_text
