"""Ctrl-C at random times into long ``biped`` commands: is every interrupt honoured?

Each trial starts one command in a fresh process, sends SIGINT after a random delay and checks
what a user must see: exit status 130, ``biped: interrupted`` as the last line on stderr and no
other line but the command's progress lines (no warning, no traceback), no results file and no
temporary file in the folder (``biped calibrate`` keeps its last checkpoint: there a results
file is allowed if it loads whole). A trial whose command ended before the signal, or
whose signal came as the process exited after writing its whole file (exit status -2, Python's
default at exit), is reported apart (not an interrupt test).

    python benchmarks/interrupts.py                 # 20 trials over ga, reproduce, calibrate
    python benchmarks/interrupts.py --trials 60 --seed 1 --latest 20

A command's delay is drawn between ``--earliest`` and its share of ``--latest`` (LATEST: the GA
command is done in a few seconds, the others run longer).
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHECKPOINTED = {"calibrate"}
"""Commands that write checkpoints during the run: their last one stays after Ctrl-C."""

LATEST = {"ga": 0.25, "reproduce": 1.0, "calibrate": 1.0}
"""The part of ``--latest`` up to which each command's signal is drawn."""

COMMANDS = {
    "ga": ["ga", "--population", "1000", "--generations", "400", "--out", "{out}"],
    "reproduce": ["reproduce", "--no-sensitivity", "--no-consistent", "--out", "{out}",
                  "--figures", "{folder}/figures"],
    "calibrate": ["calibrate", "--budget", "3", "--out", "{out}"],
}


def _as_from_a_terminal() -> None:
    """SIGINT handled as in a shell's foreground job (a background job's children ignore it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _loads(path: Path) -> bool:
    """``biped show`` reads the file at ``path`` whole (exit status 0)."""
    shown = subprocess.run([sys.executable, "-m", "compare.cli", "show", str(path)],
                           capture_output=True, text=True, timeout=120)
    return shown.returncode == 0


def trial(name: str, delay: float) -> tuple[str, str]:
    """Run command ``name``, interrupt it after ``delay`` s; the verdict and a detail."""
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "out.h5"
        argv = [a.format(out=out, folder=folder) for a in COMMANDS[name]]
        child = subprocess.Popen([sys.executable, "-m", "compare.cli", *argv],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 preexec_fn=_as_from_a_terminal)
        time.sleep(delay)
        if child.poll() is not None:
            child.communicate()
            return "finished first", f"rc {child.returncode}"
        child.send_signal(signal.SIGINT)
        try:
            _, err = child.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()
            return "LOST", "still running 120 s after the signal"
        left = sorted(p.name for p in Path(folder).rglob("*") if p.is_file())
        if name in CHECKPOINTED and left == ["out.h5"] and _loads(out):
            left = []
        lines = err.splitlines()
        progress = all(line.startswith("[") for line in lines[:-1])   # "[   8.0 s] ga ..."
        if child.returncode == -signal.SIGINT and "out.h5" in left \
                and all(line.startswith("[") for line in lines) and _loads(out):
            return "finished first", "the signal came as the process exited, its file whole"
        if child.returncode == 130 and lines[-1:] == ["biped: interrupted"] and progress \
                and not left:
            return "honoured", ""
        return "LOST", f"rc {child.returncode}, stderr {lines[-3:]!r}, files {left!r}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--earliest", type=float, default=0.2, help="shortest delay [s]")
    parser.add_argument("--latest", type=float, default=12.0, help="longest delay [s]")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    names = list(COMMANDS)
    counts: dict[str, int] = {}
    os.environ.setdefault("MPLBACKEND", "Agg")
    for number in range(args.trials):
        name = names[number % len(names)]
        delay = rng.uniform(args.earliest, max(args.earliest, args.latest * LATEST[name]))
        verdict, detail = trial(name, delay)
        counts[verdict] = counts.get(verdict, 0) + 1
        print(f"{number + 1:3d}  biped {name:<10} SIGINT at {delay:5.2f} s: {verdict} {detail}",
              flush=True)
    interrupted = counts.get("honoured", 0) + counts.get("LOST", 0)
    print(f"\n{counts.get('honoured', 0)} of {interrupted} interrupts honoured"
          f" ({counts.get('finished first', 0)} commands finished before their signal)")


if __name__ == "__main__":
    main()
