"""Shared test configuration: a seeded hypothesis profile and a headless environment."""

from __future__ import annotations

import matplotlib
from hypothesis import HealthCheck, settings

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
