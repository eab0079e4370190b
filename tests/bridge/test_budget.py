"""Bounded requests (issue 14): a run's memory is estimated and refused before it starts."""

from __future__ import annotations

import subprocess
import sys

import pytest

import mechanisms
from workbench.app.cli import main
from workbench.bridge import simulate
from workbench.bridge.budget import (
    BASE_MEMORY,
    BYTES_PER_BODY,
    BYTES_PER_BODY_STEP,
    BYTES_PER_PAIR_STEP,
    DEFAULT_MAX_MEMORY,
    MAX_STEPS,
    check_run_size,
    max_memory,
    mechanism_memory,
    parse_memory,
    run_memory,
)
from workbench.errors import WorkbenchError


@pytest.mark.parametrize(("text", "expected"), [
    ("4G", 4 * 2**30), ("512M", 512 * 2**20), ("1.5GiB", 3 * 2**29), ("2048", 2048),
    (" 1 kb ", 1024), (1e9, 10**9), ("1e3K", 1000 * 1024),
])
def test_sizes_are_parsed(text, expected):
    assert parse_memory(text) == expected


@pytest.mark.parametrize("bad", ["lots", "-1G", "0", "nan", "inf", "1Q", True, None, [1], "", 0.5])
def test_bad_sizes_are_named(bad):
    with pytest.raises(WorkbenchError, match="max_memory"):
        parse_memory(bad)


def test_the_limit_comes_from_the_argument_the_environment_or_the_default(monkeypatch):
    monkeypatch.delenv("WORKBENCH_MAX_MEMORY", raising=False)
    assert max_memory() == DEFAULT_MAX_MEMORY
    monkeypatch.setenv("WORKBENCH_MAX_MEMORY", "1G")
    assert max_memory() == 2**30 and max_memory("2G") == 2**31
    monkeypatch.setenv("WORKBENCH_MAX_MEMORY", "many")
    with pytest.raises(WorkbenchError, match="WORKBENCH_MAX_MEMORY"):
        max_memory()


def test_step_counts_and_estimates():
    assert check_run_size(4, 2.0, 2.5e-4) == 8000
    with pytest.raises(WorkbenchError, match="inf steps"):
        check_run_size(3, 1e300, 1e-300)
    with pytest.raises(WorkbenchError, match="more than a run may have"):
        check_run_size(3, 10.0 * MAX_STEPS, 1.0 - 1e-9)
    # the estimate: the process, per body, per body and step, per pair and step
    assert run_memory(100, 999, n_pairs=30) == (BASE_MEMORY + 100 * BYTES_PER_BODY + 1000 * (
        100 * BYTES_PER_BODY_STEP + 30 * BYTES_PER_PAIR_STEP))
    assert run_memory(100, 999) == run_memory(100, 999, n_pairs=200)  # default: 2 per body
    per_step = 100 * BYTES_PER_BODY_STEP + 30 * BYTES_PER_PAIR_STEP
    n = int((DEFAULT_MAX_MEMORY - BASE_MEMORY - 100 * BYTES_PER_BODY) // per_step) - 1
    assert check_run_size(100, n, 1.0, n_pairs=30) == n
    with pytest.raises(WorkbenchError, match=r"100 bodies and 30 pairs need about .* above "
                                             r"the limit of 4 GiB"):
        check_run_size(100, n + 2, 1.0, n_pairs=30)


def test_the_estimate_counts_the_pairs_axes_csv_writes():
    door = mechanisms.build("evolution_door")  # 4 bodies, 3 joined pairs, 6 in all
    assert mechanism_memory(door, 100) == run_memory(4, 100, n_pairs=3)
    assert mechanism_memory(door, 100, pairs="all") == run_memory(4, 100, n_pairs=6)
    assert mechanism_memory(door, 100, pairs=[("U1", "L1")]) == run_memory(4, 100, n_pairs=4)
    with pytest.raises(WorkbenchError, match="pairs"):
        mechanism_memory(door, 100, pairs="some")


#: Runs ``argv`` as a child and prints its peak resident memory (ru_maxrss), then its code.
_PEAK = """
import resource, subprocess, sys
done = subprocess.run(sys.argv[1:], capture_output=True, text=True)
sys.stderr.write(done.stderr)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, done.returncode)
"""


@pytest.mark.slow
@pytest.mark.parametrize(("name", "params"), [
    ("chain", {"links": 40}), ("chain", {"links": 80}),
    ("rotating_squares", {"rows": 10, "cols": 10}),
])
def test_the_estimate_bounds_the_peak_memory_of_simulate(tmp_path, name, params):
    pytest.importorskip("resource")  # POSIX
    t_end = 0.2
    n_steps = check_run_size(len(mechanisms.build(name, **params).bodies), t_end, 1e-3)
    estimate = mechanism_memory(mechanisms.build(name, **params), n_steps)
    args = [a for k, v in params.items() for a in ("--param", f"{k}={v}")]
    # a fresh process per case: its children's peak is this run's alone
    done = subprocess.run(
        [sys.executable, "-c", _PEAK, sys.executable, "-m", "workbench", "simulate", name,
         *args, "--t-end", str(t_end), "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600)
    maxrss, code = map(int, done.stdout.split())
    assert code == 0, done.stderr
    peak = maxrss * (1 if sys.platform == "darwin" else 1024)  # bytes on macOS, else KiB
    assert peak <= estimate <= 3 * peak, (peak / 2**20, estimate / 2**20)


#: Runs ``argv``; every 5 ms sums the proportional set size (PSS: shared pages counted once,
#: split between the processes sharing them) of its process tree, the forked solve and
#: figure processes included; prints the largest sum [KiB], then the exit code.
_TREE_PSS = """
import subprocess, sys, time

def tree(pid):
    try:
        kids = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        return [pid]
    return [pid] + [p for k in kids for p in tree(int(k))]

def pss(pid):
    try:
        for line in open(f"/proc/{pid}/smaps_rollup"):
            if line.startswith("Pss:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0

proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
peak = 0
while proc.poll() is None:
    peak = max(peak, sum(pss(p) for p in tree(proc.pid)))
    time.sleep(0.005)
sys.stderr.write(proc.stderr.read().decode())
print(peak, proc.returncode)
"""


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc (Linux)")
@pytest.mark.parametrize("argv", [
    ["run", "--no-animation"],
    ["simulate", "chain", "--param", "links=80", "--t-end", "0.2"],
])
def test_the_estimate_bounds_the_memory_of_all_the_jobs_processes(tmp_path, argv):
    """The job's own process and the ones it forks (the solve, a share of the figures),
    together: the summed PSS, sampled, stays below the estimate."""
    import os

    from workbench.app.main_job import job_settings
    from workbench.app.sources import load_mechanism

    if not os.path.exists(f"/proc/{os.getpid()}/smaps_rollup"):
        pytest.skip("no /proc/PID/smaps_rollup (Linux 4.14 or later)")
    if argv[0] == "run":
        merged, t_end, step = job_settings("evolution_door")
        mech = load_mechanism("evolution_door", **merged)
    else:
        mech, t_end, step = mechanisms.build("chain", links=80), 0.2, 1e-3
    estimate = mechanism_memory(mech, check_run_size(len(mech.bodies), t_end, step))
    env = {k: v for k, v in os.environ.items() if k != "WORKBENCH_PARALLEL_FIGURES"}
    done = subprocess.run(
        [sys.executable, "-c", _TREE_PSS, sys.executable, "-m", "workbench", *argv,
         "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=900, env=env)
    peak_kib, code = map(int, done.stdout.split())
    assert code == 0, done.stderr
    assert 0 < peak_kib * 1024 <= estimate, (peak_kib / 1024, estimate / 2**20)


def test_simulate_refuses_before_it_starts(capsys, tmp_path):
    mech = mechanisms.build("four_bar")
    with pytest.raises(WorkbenchError, match="1000000000 steps|1e\\+09 steps"):
        simulate(mech, t_end=1e6, step=1e-3)
    with pytest.raises(WorkbenchError, match="above the limit of 1 KiB"):
        simulate(mech, t_end=0.1, step=1e-3, max_memory="1K")
    assert main(["simulate", "four_bar", "--t-end", "0.1", "--max-memory", "1K",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--max-memory" in err
    assert not (tmp_path / "o").exists()  # refused: nothing written
    assert main(["run", "four_bar", "--t-end", "1e6", "--step", "1e-3",
                 "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and not (tmp_path / "r").exists()
