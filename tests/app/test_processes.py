"""Work forked off to a second process (workbench.app.processes.call_meanwhile): the value
or the error comes back, the warnings are given again, a child that dies or cannot answer
is one clear error, and nothing is forked where it is not allowed. The main job's solve in
a second process gives the trajectory of the solve in the job's own process, bit for bit."""

from __future__ import annotations

import os
import pickle
import signal
import sys
import warnings

import numpy as np
import pytest

from workbench.app import main_job, processes
from workbench.app.sources import load_mechanism
from workbench.bridge import simulate
from workbench.errors import SimulationError

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux") or len(os.sched_getaffinity(0)) < 2,
    reason="work is forked off only on Linux with two cores")


class Died(Exception):
    pass


@pytest.fixture
def forking(monkeypatch):
    monkeypatch.delenv(processes.PARALLEL_FIGURES_VARIABLE, raising=False)  # the default
    assert processes.fork_allowed()


def test_the_value_comes_from_another_process_while_this_one_works(forking):
    here = os.getpid()
    calls = []
    value = processes.call_meanwhile(lambda: (os.getpid(), np.arange(5.0)),
                                     lambda: calls.append(os.getpid()), Died)
    assert calls == [here]
    assert value[0] != here
    np.testing.assert_array_equal(value[1], np.arange(5.0))


def test_a_large_value_comes_back_whole(forking):
    big = np.random.default_rng(3).random((400_000, 3))  # 9.6 MB: many pipe buffers
    value = processes.call_meanwhile(lambda: big * 2.0, lambda: None, Died)
    np.testing.assert_array_equal(value, big * 2.0)


def test_the_error_of_the_child_is_raised_here(forking):
    def fails():
        raise SimulationError("Exudyn solver failed at t = 0.5 s")

    with pytest.raises(SimulationError, match="failed at t = 0.5 s"):
        processes.call_meanwhile(fails, lambda: None, Died)


def test_the_warnings_of_the_child_are_given_here(forking):
    def warns():
        warnings.warn("the stroke passes a dead point", UserWarning, stacklevel=1)
        return 1

    with pytest.warns(UserWarning, match="dead point"):
        assert processes.call_meanwhile(warns, lambda: None, Died) == 1


def test_a_killed_child_is_the_callers_error(forking):
    def killed():
        os.kill(os.getpid(), signal.SIGKILL)

    with pytest.raises(Died, match="was killed by SIGKILL"):
        processes.call_meanwhile(killed, lambda: None, Died)


def test_a_value_that_does_not_pickle_is_named(forking):
    with pytest.raises(RuntimeError, match="could not be handed back"):
        processes.call_meanwhile(lambda: (lambda: 1), lambda: None, Died)


def test_a_failure_here_ends_the_child(forking, tmp_path):
    mark = tmp_path / "child-finished"

    def slow():
        import time

        time.sleep(5)
        mark.write_text("done")

    def fails_here():
        raise KeyError("meanwhile")

    with pytest.raises(KeyError, match="meanwhile"):
        processes.call_meanwhile(slow, fails_here, Died)
    assert not mark.exists()  # killed and reaped, not left running


def test_nothing_is_forked_where_it_is_not_allowed(monkeypatch):
    monkeypatch.setenv(processes.PARALLEL_FIGURES_VARIABLE, "0")
    assert not processes.fork_allowed()
    order = []
    value = processes.call_meanwhile(lambda: order.append("fn") or os.getpid(),
                                     lambda: order.append("meanwhile"), Died)
    assert value == os.getpid()
    assert order == ["meanwhile", "fn"]


def test_a_child_wait_status_in_words():
    assert processes.how_it_ended(signal.SIGKILL) == "was killed by SIGKILL"
    assert processes.how_it_ended(3 << 8) == "ended with status 3"


def _door():
    merged, _, step = main_job.job_settings("evolution_door")
    return load_mechanism("evolution_door", **merged), step


def test_a_trajectory_survives_the_hand_over():
    mech, step = _door()
    traj = simulate(mech, t_end=0.05, step=step)
    back = pickle.loads(pickle.dumps(traj, protocol=pickle.HIGHEST_PROTOCOL))
    assert back.provenance == traj.provenance
    assert back.body_names == traj.body_names
    for name in ("time", "positions", "rotations", "velocities", "angular_velocities"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    with pytest.raises((AttributeError, TypeError)):
        back.provenance.extra["new"] = 1  # still read-only


def test_the_main_jobs_solve_elsewhere_is_the_solve_here(forking, monkeypatch):
    mech, step = _door()

    def solve():
        return simulate(mech, t_end=0.1, step=step), os.getpid()

    # a fresh command's process: nothing drawn yet (else the fork would buy nothing)
    monkeypatch.delitem(sys.modules, "workbench.draw", raising=False)
    forked, pid = main_job._solve_meanwhile(solve, lambda: None, 1000)
    assert pid != os.getpid()
    monkeypatch.setenv(processes.PARALLEL_FIGURES_VARIABLE, "0")
    here, pid_here = main_job._solve_meanwhile(solve, lambda: None, 1000)
    assert pid_here == os.getpid()
    for name in ("time", "positions", "rotations", "velocities", "angular_velocities"):
        np.testing.assert_array_equal(getattr(forked, name), getattr(here, name))
    assert forked.provenance == here.provenance
    # a run above the hand-over bound is solved here
    monkeypatch.delenv(processes.PARALLEL_FIGURES_VARIABLE)
    _, pid_big = main_job._solve_meanwhile(solve, lambda: None,
                                           main_job.FORKED_SOLVE_BODY_STEPS + 1)
    assert pid_big == os.getpid()
    # and so is a second job's, the drawing modules imported already
    monkeypatch.setitem(sys.modules, "workbench.draw", object())
    _, pid_second = main_job._solve_meanwhile(solve, lambda: None, 1000)
    assert pid_second == os.getpid()


def test_an_inner_freeze_leaves_the_outer_one_in_place():
    import gc

    gc.unfreeze()
    with processes.frozen_heap():
        frozen = gc.get_freeze_count()
        assert frozen > 0
        inner = processes.freeze_heap()  # e.g. before the figures' fork, inside the job
        assert not inner
        processes.thaw_heap(inner)
        assert gc.get_freeze_count() >= frozen  # the job's freeze holds
    assert gc.get_freeze_count() == 0  # and is undone after it


def test_waiting_runs_while_the_child_works_and_sees_its_answer(forking, tmp_path):
    go = tmp_path / "go"
    seen = []

    def child():
        while not go.exists():  # answers only once the parent has looked
            pass
        return "value"

    def waiting(answered):
        seen.append(("before", answered()))
        go.touch()
        for _ in range(2000):  # at most about 2 s
            if answered():
                break
            os.sched_yield()
            import time
            time.sleep(0.001)
        seen.append(("after", answered()))

    assert processes.call_meanwhile(child, lambda: seen.append("meanwhile"), Died,
                                    waiting) == "value"
    assert seen == ["meanwhile", ("before", False), ("after", True)]


def test_waiting_is_not_run_where_nothing_is_forked(monkeypatch):
    monkeypatch.setenv(processes.PARALLEL_FIGURES_VARIABLE, "0")
    calls = []
    assert processes.call_meanwhile(lambda: 1, lambda: None, Died,
                                    lambda answered: calls.append(answered)) == 1
    assert calls == []


def test_the_warm_up_loads_the_validations_kernels(tmp_path):
    """In a fresh process: after _warm_kernels the run's validation loads no kernel."""
    import subprocess
    import textwrap

    script = textwrap.dedent("""
        import numba.core.dispatcher as d
        from workbench.app import main_job
        from workbench.app.sources import load_mechanism
        from workbench.bridge import simulate
        from workbench.motion.tables import second_order_geometry
        from workbench.motion.validation import validate

        merged, t_end, step = main_job.job_settings("evolution_door")
        mech = load_mechanism("evolution_door", **merged)
        traj = simulate(mech, t_end=0.05, step=step)
        main_job._warm_kernels(mech, None, t_end, step, None, lambda: False)
        loaded = []
        original = d.Dispatcher._compile_for_args
        def spy(self, *args, **kwargs):
            loaded.append(self.py_func.__name__)
            return original(self, *args, **kwargs)
        d.Dispatcher._compile_for_args = spy
        validate(traj)
        second_order_geometry(traj)
        print("loaded", loaded)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "loaded []" in out.stdout, out.stdout


def test_the_warm_up_stops_when_answered_and_drops_its_errors(monkeypatch):
    mech, step = _door()
    calls = []
    monkeypatch.setattr(main_job, "validate", lambda traj: calls.append("validate"))
    main_job._warm_kernels(mech, None, 2.0, step, None, lambda: True)
    assert calls == []  # answered after the short run: nothing more

    def fails(*args, **kwargs):
        warnings.warn("not for the user", RuntimeWarning, stacklevel=2)
        raise SimulationError("the short run failed")

    monkeypatch.setattr(main_job, "simulate", fails)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        main_job._warm_kernels(mech, None, 2.0, step, None, lambda: False)  # no error


def test_the_main_jobs_solve_does_not_start_numba(tmp_path):
    """In a fresh command's process, the forked solve builds the door's model and integrates
    without numba's start-up (its rows at assembly interpreted, the checks left to the job's
    process): Exudyn starts at once. The checked trajectory is what simulate gives."""
    import json
    import subprocess
    import textwrap

    script = textwrap.dedent(f"""
        import json, os
        from workbench.app import main_job
        from workbench.jit import numba_started

        original = main_job.integrate
        def spy(*args, **kwargs):
            run = original(*args, **kwargs)
            with open({str(tmp_path / "solve.json")!r}, "w") as f:
                json.dump({{"pid": os.getpid(), "started": numba_started()}}, f)
            return run
        main_job.integrate = spy
        main_job.run(out={str(tmp_path / "out")!r}, t_end=0.1, progress=False,
                     animation=False)
        print("job", os.getpid())
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr
    solve = json.loads((tmp_path / "solve.json").read_text())
    assert f"job {solve['pid']}" not in out.stdout  # solved by the second process
    assert solve["started"] is False
    from workbench.motion.trajectory import Trajectory

    mech, step = _door()
    saved = Trajectory.load(tmp_path / "out" / "trajectory.npz")
    np.testing.assert_array_equal(saved.positions,
                                  simulate(mech, t_end=0.1, step=step).positions)
