"""The main job's validation report computed where it is first read, once
(workbench.app.results.Deferred): by the job's own process after the figure process is
forked, or before the fork when a forked figure draws it."""

from __future__ import annotations

import json
import os
import sys

import pytest

from workbench.app import outputs, processes
from workbench.app.main_job import job_outputs
from workbench.app.results import Deferred, JobResults
from workbench.app.sources import load_mechanism
from workbench.bridge import simulate
from workbench.motion.validation import validate


def test_a_deferred_value_is_computed_once_at_its_first_read():
    calls = []
    value = Deferred(lambda: calls.append(1) or "report")
    results = JobResults(traj=None, report=value)
    assert calls == [] and "not computed" in repr(value)
    assert "report=Deferred(not computed)" in repr(results) and calls == []  # shown as is
    assert results.report == "report" and results.report == "report"
    assert calls == [1] and value.value() == "report" and "computed" in repr(value)
    assert "report='report'" in repr(results)


@pytest.fixture(scope="module")
def run():
    mech = load_mechanism("four_bar")
    return simulate(mech, t_end=0.4, step=4e-3)


@pytest.mark.skipif(not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
                    reason="figures are forked off only on Linux with two cores")
@pytest.mark.parametrize("animation", [True, False])
def test_the_report_is_computed_once_by_the_jobs_process(run, tmp_path, monkeypatch,
                                                          animation):
    monkeypatch.delenv(processes.PARALLEL_FIGURES_VARIABLE, raising=False)
    names = job_outputs(animation=animation)
    forked, _ = outputs._figures_elsewhere(names)
    assert forked  # a share of the figures goes to the second process
    log = tmp_path / "computed"

    def compute():
        with open(log, "a") as fh:  # the child's calls land here too
            fh.write(f"{os.getpid()}\n")
        return validate(run)

    report = Deferred(compute)
    summary = outputs.main_summary(run, report, _Analysis())
    results = JobResults(run, report, summary=summary, figure_options={"frames": 3})
    folder = tmp_path / "out"
    folder.mkdir()
    files = outputs.write_outputs(names, results, folder)
    assert log.read_text().split() == [str(os.getpid())]
    doc = json.loads(files["summary"].read_text())
    assert doc["validation"] == json.loads(json.dumps(validate(run).to_dict(),
                                                      default=outputs.json_default))
    assert (folder / "validation.png").stat().st_size > 0


class _Analysis:
    mobility, redundant, singular, input_singular = 1, 0, False, False
