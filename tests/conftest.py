"""Shared test configuration: a seeded hypothesis profile and a headless environment."""

from __future__ import annotations

import os
import tempfile

# hypothesis keeps a constants cache even without an example database: keep it out of the
# repository (read lazily by hypothesis, so setting it here is early enough)
os.environ.setdefault(
    "HYPOTHESIS_STORAGE_DIRECTORY", os.path.join(tempfile.gettempdir(), "workbench-hypothesis")
)

import matplotlib  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

matplotlib.use("Agg")

# Deterministic property tests: fixed seed (derandomize), no example database in the tree.
settings.register_profile(
    "workbench",
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("workbench")

# Exudyn's deprecation warnings (issued with the caller's module) are turned into errors by
# the ``filterwarnings`` setting in pyproject.toml; tests/test_packaging.py proves it.
