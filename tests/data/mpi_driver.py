"""Run a study under MPI through ``run_study(..., mpi=True)`` (tests/study/test_study.py).

``mpiexec -n 2 python -m mpi4py.futures tests/data/mpi_driver.py STUDY OUT``
"""

from __future__ import annotations

import sys

from workbench.study import run_study

if __name__ == "__main__":
    run_study(sys.argv[1], mpi=True, out=sys.argv[2], progress=False)
