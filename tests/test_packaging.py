"""Packaging and house rules: strict Exudyn deprecations, the README commands, CI."""

from __future__ import annotations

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
    assert data["project"]["scripts"]["workbench"] == "workbench.cli:main"


def _loaded_packages(imports: str, packages: tuple[str, ...]) -> list[str]:
    """Top-level packages among ``packages`` that importing ``imports`` loads (fresh process)."""
    code = (f"import json, sys, {imports}; print(json.dumps(sorted("
            f"{{m.split('.')[0] for m in sys.modules}} & {set(packages)!r})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    return json.loads(out)


def test_screw_core_imports_neither_exudyn_nor_mechanism_types():
    assert _loaded_packages("workbench.screw, workbench.model.mechanism, workbench.kinematics",
                            ("exudyn",)) == []
    source = "".join(p.read_text() for p in (ROOT / "workbench" / "screw").glob("*.py"))
    assert "workbench.model.mechanism" not in source and "import exudyn" not in source


def test_scene_geometry_is_library_free_and_simulate_never_imports_plot():
    # arrows point down the list: the Exudyn view and the figures share workbench.motion.scene,
    # neither imports the other
    assert _loaded_packages("workbench.motion.scene, workbench.simulate, workbench.simulate.view",
                            ("matplotlib", "exudyn")) == []
    for path in (ROOT / "workbench" / "simulate").glob("*.py"):
        assert not re.search(r"^\s*(from|import) workbench\.plot", path.read_text(), re.M), (
            path.name)
