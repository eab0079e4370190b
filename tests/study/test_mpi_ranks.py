"""--mpi with one rank says that two are needed (issue 15)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path


def test_one_mpi_rank_is_refused_naming_the_rank_count(tmp_path):
    venv_bin = Path(sys.executable).parent
    mpiexec = shutil.which("mpiexec", path=str(venv_bin)) or shutil.which("mpiexec")
    assert mpiexec, "no mpiexec (the test extra installs mpich)"
    study = tmp_path / "s.py"
    study.write_text('parameters = {"a": [1, 2]}\n\ndef evaluate(p):\n    return {"b": p["a"]}\n')
    proc = subprocess.run(
        [mpiexec, "-n", "1", sys.executable, "-m", "mpi4py.futures", "-m", "workbench",
         "study", str(study), "--mpi", "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0
    assert "started with 1 MPI rank; at least two are needed" in proc.stderr
    assert "Traceback" not in proc.stderr
