"""Kill a running study and count the worker processes it leaves behind (and check resume).

Each trial starts ``python -m workbench study SLEEPY --workers N --out DIR --quiet`` in a
subprocess (N drawn from 2..4), sends the main process one signal (SIGTERM, SIGKILL or
SIGINT) at a random moment, waits for it to end and then, for up to ``grace`` seconds, for its
workers to end too. The processes of a trial are found by a tag in their environment
(``/proc/PID/environ``: psutil is not needed); any still alive after the grace period is an
orphan (and is killed, by pid). Optionally the study is then resumed into the same folder and
its ``results.csv`` compared with a clean serial run's.

Run: ``python tests/study/orphan_check.py [--trials 15] [--seed 1] [--resume]
[--after-workers] [--min-delay S] [--max-delay S]``; the test suite runs a few trials per
signal through :func:`run_trials`.
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import random
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TAG = "WORKBENCH_ORPHAN_CHECK_TAG"

N_RUNS = 96
SLEEPY = textwrap.dedent(f"""
    import time
    parameters = {{"i": list(range({N_RUNS}))}}
    def evaluate(p):
        time.sleep(0.02 + 0.03 * (p["i"] % 4))
        return {{"sq": p["i"] ** 2}}
""")


@dataclass
class Trial:
    signal: str
    workers: int
    delay: float
    seen: int = 0  # worker processes alive when the signal was sent
    orphans: int = 0
    returncode: int | None = None
    stderr: str = ""
    resumed_ok: bool | None = None
    pids: list[int] = field(default_factory=list)


def tagged(tag: str) -> list[int]:
    """Pids of live (non-zombie) processes whose environment holds ``TAG=tag``."""
    needle = f"{TAG}={tag}".encode() + b"\0"
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as f:
                if needle not in f.read() + b"\0":
                    continue
            with open(f"/proc/{entry}/stat", "rb") as f:
                state = f.read().rsplit(b")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if state not in (b"Z", b"X"):
            found.append(int(entry))
    return found


def study_file(folder: Path) -> Path:
    path = folder / "sleepy_study.py"
    if not path.exists():
        path.write_text(SLEEPY)
    return path


def one_trial(folder: Path, sig: str, workers: int, delay: float, grace: float = 5.0,
              resume: bool = False, expected: str | None = None,
              after_workers: bool = False) -> Trial:
    """One trial: the signal ``delay`` s after the start (or after the first worker is up)."""
    trial = Trial(sig, workers, delay)
    tag = uuid.uuid4().hex
    out = folder / f"out-{tag[:8]}"
    env = {**os.environ, TAG: tag, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "workbench", "study", str(study_file(folder)),
           "--workers", str(workers), "--out", str(out), "--quiet"]
    err_path = folder / f"stderr-{tag[:8]}.txt"
    err_file = err_path.open("wb")  # a file, not a pipe: orphans would keep a pipe open
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=err_file,
                            start_new_session=True)
    err_file.close()
    if after_workers:
        deadline = time.monotonic() + 30
        while (proc.poll() is None and time.monotonic() < deadline
               and not [p for p in tagged(tag) if p != proc.pid]):
            time.sleep(0.02)
    time.sleep(delay)
    trial.seen = len([p for p in tagged(tag) if p != proc.pid])
    with_signal = getattr(signal, sig)
    try:
        os.kill(proc.pid, with_signal)
    except ProcessLookupError:  # already done
        pass
    note = ""
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:  # the main process hangs: a failure of its own
        proc.kill()
        proc.wait()
        note = "\n[main process did not end within 30 s]"
    trial.returncode = proc.returncode
    trial.stderr = err_path.read_text(errors="replace") + note
    deadline = time.monotonic() + grace
    left = tagged(tag)
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = tagged(tag)
    trial.orphans = len(left)
    trial.pids = left
    for pid in left:  # clean up what this trial started
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if resume:
        done = subprocess.run([*cmd[:5], "--workers", "2", "--out", str(out), "--quiet"],
                              env=env, capture_output=True, text=True, timeout=120)
        text = (out / "results.csv").read_text() if (out / "results.csv").exists() else ""
        trial.resumed_ok = done.returncode == 0 and (
            text == expected if expected is not None else complete(text))
    return trial


def complete(text: str) -> bool:
    """Whether ``text`` is a whole, sorted results.csv of the sleepy study."""
    rows = list(csv.DictReader(io.StringIO(text)))
    return ([r["run"] for r in rows] == [str(i) for i in range(N_RUNS)]
            and all(r["status"] == "ok" and r["sq"] == str(int(r["i"]) ** 2) for r in rows))


def serial_results(folder: Path) -> str:
    out = folder / "serial"
    subprocess.run([sys.executable, "-m", "workbench", "study", str(study_file(folder)),
                    "--out", str(out), "--quiet"], check=True, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    return (out / "results.csv").read_text()


def run_trials(folder: Path, trials: int, seed: int = 1,
               signals: tuple[str, ...] = ("SIGTERM", "SIGKILL", "SIGINT"),
               min_delay: float = 0.2, max_delay: float = 1.5, resume: bool = False,
               after_workers: bool = False) -> list[Trial]:
    """``trials`` trials per signal (seeded delays and worker counts); all of them."""
    rng = random.Random(seed)
    expected = serial_results(folder) if resume else None
    results = []
    for _ in range(trials):
        for sig in signals:
            results.append(one_trial(folder, sig, rng.randint(2, 4),
                                     rng.uniform(min_delay, max_delay), resume=resume,
                                     expected=expected, after_workers=after_workers))
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=15, help="trials per signal")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--min-delay", type=float, default=0.2)
    parser.add_argument("--max-delay", type=float, default=1.5)
    parser.add_argument("--after-workers", action="store_true",
                        help="count the delay from the first worker's start")
    parser.add_argument("--resume", action="store_true", help="resume and compare each trial")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        results = run_trials(Path(tmp), args.trials, args.seed, min_delay=args.min_delay,
                             max_delay=args.max_delay, resume=args.resume,
                             after_workers=args.after_workers)
    total = 0
    for sig in ("SIGTERM", "SIGKILL", "SIGINT"):
        mine = [t for t in results if t.signal == sig]
        orphans = sum(t.orphans for t in mine)
        total += orphans
        seen = sum(t.seen > 0 for t in mine)
        codes = sorted({t.returncode for t in mine}, key=str)
        tracebacks = sum("Traceback" in t.stderr for t in mine)
        in_study = sum("Traceback" in t.stderr and "workbench/study" in t.stderr for t in mine)
        line = (f"{sig}: {len(mine)} trials ({seen} with workers running at the signal), "
                f"{orphans} orphaned workers, exit codes {codes}, {tracebacks} tracebacks "
                f"({in_study} in workbench/study)")
        if args.resume:
            line += f", resumed exactly: {sum(bool(t.resumed_ok) for t in mine)}/{len(mine)}"
        print(line)
    print(f"total orphaned workers: {total}")
    return 0 if total == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
