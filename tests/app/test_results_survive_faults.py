"""Outputs that survive faults: written whole or not at all, committed together with a
manifest, one run per folder, SIGTERM like Ctrl-C, output paths checked before a run."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from workbench.app import figures, outputs
from workbench.app.cli import main
from workbench.errors import ResultFileError, WorkbenchError

RUN = ["simulate", "four_bar", "--t-end", "0.5"]


def _digests(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}


def _cli(*args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "workbench", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_a_complete_run_writes_a_manifest_of_its_files(tmp_path):
    assert main([*RUN, "--out", str(tmp_path)]) == 0
    doc = outputs.read_manifest(tmp_path)
    listed = {v["file"]: v for v in doc["files"].values()}
    assert set(listed) == {"trajectory.npz", "axes.csv", "validation.json", "scene.html"}
    for name, entry in listed.items():
        data = (tmp_path / name).read_bytes()
        assert entry["bytes"] == len(data)
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
    assert not [p for p in tmp_path.iterdir() if ".partial" in p.name or p.name.endswith(".lock")]


def test_a_failing_job_leaves_the_previous_result_as_it_was(tmp_path, monkeypatch):
    folder = tmp_path / "run"
    assert main(["run", "four_bar", "--t-end", "0.5", "--no-animation", "--quiet",
                 "--out", str(folder)]) == 0
    before = _digests(folder)

    def broken(results, path):
        Path(path).write_bytes(b"half a figure")
        raise OSError(28, "No space left on device")

    monkeypatch.setitem(figures.FIGURES, "axodes",
                        figures.Figure("axodes.png", broken))
    assert main(["run", "four_bar", "--t-end", "0.4", "--no-animation", "--quiet",
                 "--out", str(folder)]) == 2
    assert _digests(folder) == before  # the new trajectory, csv and scene were not committed


def test_a_killed_run_leaves_the_previous_result_intact(tmp_path):
    folder = tmp_path / "run"
    assert main([*RUN, "--out", str(folder)]) == 0
    before = _digests(folder)
    proc = _cli("simulate", "four_bar", "--t-end", "3", "--step", "2e-4", "--out", str(folder))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if any(".partial" in p.name for p in folder.iterdir()):
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    after = {k: v for k, v in _digests(folder).items()
             if ".partial" not in k and not k.endswith(".lock")}
    assert after == before
    # the kept result still reads as one run
    outputs.check_against_manifest(folder / "trajectory.npz")


def test_sigterm_ends_a_run_like_an_interrupt(tmp_path):
    proc = _cli("simulate", "four_bar", "--t-end", "3", "--step", "2e-4",
                "--out", str(tmp_path / "x"))
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the run ended before the signal")
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "workbench: interrupted"
    leftovers = [p.name for p in (tmp_path / "x").glob("*")] if (tmp_path / "x").exists() else []
    assert not [n for n in leftovers if ".partial" in n], leftovers


def test_one_run_writes_a_folder_at_a_time(tmp_path):
    import fcntl

    tmp_path.mkdir(exist_ok=True)
    fd = os.open(tmp_path / outputs.FOLDER_LOCK, os.O_RDWR | os.O_CREAT)
    os.write(fd, b"4242")
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        proc = _cli(*RUN, "--out", str(tmp_path))
        _, err = proc.communicate(timeout=300)
    finally:
        os.close(fd)
    assert proc.returncode == 2
    assert "another run is writing this folder (pid 4242)" in err
    assert len(err.strip().splitlines()) == 1


def test_an_output_path_through_a_file_is_refused_before_the_run(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    for argv in ([*RUN, "--out", str(tmp_path / "afile" / "sub")],
                 ["export", "four_bar", "--out", str(tmp_path / "afile" / "x.json")],
                 [*RUN, "--out", str(tmp_path / ("d" * 300))],
                 [*RUN, "--out", "/".join(["d"] * 3000)]):
        start = time.perf_counter()
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("workbench: error: --out") and "\n" not in err, err
        assert time.perf_counter() - start < 5.0  # refused before anything runs
    with pytest.raises(WorkbenchError, match="is a file, not a folder"):
        outputs.check_output_folder(tmp_path / "afile" / "sub")


def test_a_folder_mixing_two_runs_is_refused_by_plot(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*RUN, "--out", str(a)]) == 0
    assert main(["simulate", "four_bar", "--t-end", "0.4", "--out", str(b)]) == 0
    (a / "trajectory.npz").write_bytes((b / "trajectory.npz").read_bytes())
    with pytest.raises(ResultFileError, match="not the file of the run recorded"):
        outputs.check_against_manifest(a / "trajectory.npz")
    assert main(["plot", str(a / "trajectory.npz"), "--out", str(tmp_path / "p"),
                 "--no-animation"]) == 2
    assert "mixes" in capsys.readouterr().err
    # a folder without a manifest (written by hand, or by an earlier version) is taken as is
    (a / "manifest.json").unlink()
    outputs.check_against_manifest(a / "trajectory.npz")
    doc = json.loads((b / "manifest.json").read_text())
    assert doc["format"] == "workbench-manifest"


def test_figures_drawn_in_a_second_process_are_the_same_files(tmp_path, monkeypatch):
    run = tmp_path / "run"
    assert main([*RUN, "--out", str(run)]) == 0
    monkeypatch.setenv(outputs.PARALLEL_FIGURES_VARIABLE, "0")
    assert outputs._figures_elsewhere(["scene", "axodes"]) == ([], ["scene", "axodes"])
    monkeypatch.delenv(outputs.PARALLEL_FIGURES_VARIABLE)  # the default: shared by cost
    forked, here = outputs._figures_elsewhere(["scene", "axodes", "validation", "animation"])
    if sys.platform.startswith("linux") and len(os.sched_getaffinity(0)) >= 2:
        assert forked == ["axodes", "validation"] and here == ["scene", "animation"]
    digests = {}
    for flag in ("1", "0"):
        monkeypatch.setenv(outputs.PARALLEL_FIGURES_VARIABLE, flag)
        out = tmp_path / f"plot{flag}"
        assert main(["plot", str(run / "trajectory.npz"), "--out", str(out), "--frames", "3"]) == 0
        digests[flag] = _digests(out)
    assert digests["1"] == digests["0"]
    assert {"scene.png", "axodes.png", "validation.png", "animation.gif"} <= set(digests["1"])


def test_a_figure_failing_in_the_second_process_fails_the_job_in_one_line(tmp_path, monkeypatch,
                                                                         capsys):
    run = tmp_path / "run"
    assert main([*RUN, "--out", str(run)]) == 0
    monkeypatch.setenv(outputs.PARALLEL_FIGURES_VARIABLE, "1")

    def broken(results, path):
        raise ValueError("no room for the axodes")

    monkeypatch.setitem(figures.FIGURES, "axodes", figures.Figure("axodes.png", broken))
    out = tmp_path / "plot"
    assert main(["plot", str(run / "trajectory.npz"), "--out", str(out), "--no-animation"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("workbench: error: "), err
    assert "no room for the axodes" in err[0], err
    assert not out.exists() or not [p for p in out.iterdir() if p.is_file()]


def test_an_interrupt_wrapped_by_compiled_code_still_ends_as_an_interrupt(monkeypatch, capsys):
    """A KeyboardInterrupt raised while numba loads a kernel comes back as a SystemError."""
    from workbench.app import cli

    def wrapped(args):
        cli._INTERRUPTED.append(signal.SIGTERM)
        raise SystemError("CPUDispatcher(...) returned a result with an exception set")

    monkeypatch.setattr(cli, "_cmd_list", wrapped)
    assert cli.main(["list"]) == 130
    assert capsys.readouterr().err.strip() == "workbench: interrupted"


def test_a_wrapped_error_without_an_interrupt_is_not_hidden(monkeypatch):
    from workbench.app import cli

    def broken(args):
        raise SystemError("a real fault")

    monkeypatch.setattr(cli, "_cmd_list", broken)
    with pytest.raises(SystemError, match="a real fault"):
        cli.main(["list"])


def test_an_output_path_2000_folders_deep_is_refused_before_anything_runs(tmp_path, capsys):
    deep = tmp_path.joinpath(*["d"] * 2000)
    for argv in (["export", "four_bar", "--out", str(deep / "x.json")],
                 ["simulate", "four_bar", "--out", str(deep)],
                 ["run", "four_bar", "--out", str(deep)]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "folders deep" in err[0] and "MAX_PATH_DEPTH" in err[0], err
    assert list(tmp_path.iterdir()) == []
    shallow = tmp_path.joinpath(*["d"] * (outputs.MAX_PATH_DEPTH - len(tmp_path.parts) - 1))
    assert main(["export", "four_bar", "--out", str(shallow / "x.json")]) == 0
    assert (shallow / "x.json").is_file()


_SWALLOWED = """
import os, signal, sys
from workbench.app import cli

def swallowing(args):  # as an Exudyn user function can: the interrupt caught and dropped
    try:
        os.kill(os.getpid(), signal.SIGTERM)
        for _ in range(10**7):
            pass
    except KeyboardInterrupt:
        pass
    print("went on to the end")
    return 0

def late(args):  # the signal comes as the command's handlers are put back
    real = signal.signal
    def put_back(sig, handler):
        old = real(sig, handler)
        if sig == signal.SIGTERM:
            os.kill(os.getpid(), signal.SIGTERM)
        return old
    signal.signal = put_back
    return 0

cli._cmd_list = {"swallowing": swallowing, "late": late}[sys.argv[1]]
sys.argv = ["workbench", "list"]
raise SystemExit(cli.main())
"""


@pytest.mark.parametrize("case", ["swallowing", "late"])
def test_a_signal_the_command_could_not_act_on_still_ends_it_with_130(case):
    """A SIGTERM swallowed where it was raised (inside a solver's user function) or arriving
    while the command's handlers are put back: the process exits 130, saying so once."""
    done = subprocess.run([sys.executable, "-c", _SWALLOWED, case], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 130, (done.returncode, done.stderr)
    assert done.stderr.strip().splitlines() == ["workbench: interrupted"], done.stderr


_EXEC_INTERRUPTED = """
import os, runpy, signal, sys
from workbench.app import cli

def interrupted_in_exec(args):  # as numba's code built by exec(): the interrupt ends it
    try:
        exec("import os, signal\\nos.kill(os.getpid(), signal.SIGTERM)\\n"
             "for _ in range(10**7):\\n    pass\\n")
    except KeyboardInterrupt:
        return cli._interrupted()
    return 0

cli._cmd_list = interrupted_in_exec
sys.argv = ["workbench", "list"]
runpy.run_module("workbench", run_name="__main__", alter_sys=True)
"""


def test_python_m_workbench_exits_130_after_an_interrupt_inside_exec(tmp_path):
    """CPython's -m exits by SIGINT (-2) when a KeyboardInterrupt once ended exec'd string
    code, even if caught; ``python -m workbench`` exits 130 all the same."""
    runner = tmp_path / "run_interrupted.py"
    runner.write_text(_EXEC_INTERRUPTED)
    done = subprocess.run([sys.executable, "-m", "run_interrupted"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 130, (done.returncode, done.stderr)
    assert done.stderr.strip().splitlines() == ["workbench: interrupted"], done.stderr


def test_only_our_own_dropped_interrupt_goes_unprinted(monkeypatch):
    from types import SimpleNamespace

    from workbench.app import cli

    printed = []
    monkeypatch.setattr(cli._quiet_unraisable, "previous", printed.append)
    monkeypatch.setattr(cli, "_INTERRUPTED", [signal.SIGTERM])
    ours = SimpleNamespace(exc_value=KeyboardInterrupt())
    other = SimpleNamespace(exc_value=ValueError("a real fault in a finalizer"))
    cli._quiet_unraisable(ours)
    cli._quiet_unraisable(other)
    assert printed == [other]
    monkeypatch.setattr(cli, "_INTERRUPTED", [])  # a KeyboardInterrupt no signal explains
    cli._quiet_unraisable(ours)
    assert printed == [other, ours]
