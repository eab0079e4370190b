"""``python -m workbench``: the command line (also the entry point under MPI)."""

from workbench.cli import main

raise SystemExit(main())
