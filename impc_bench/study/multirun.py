"""Run a Hydra multirun of the CLI in a subprocess and report each finished job as it lands.

Used by impc-bench reproduce and impc-bench tune: BLAS single-threaded (the jobs are the
parallelism), the sweep's log in a file, one progress line per summary.json written.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def _state(summary: dict) -> str:
    if "error" in summary:
        return "FAILED"
    if summary.get("diverged"):
        return "diverged"
    rejected = (summary.get("trial") or {}).get("rejected")
    if rejected:
        return f"rejected ({rejected})"
    return "ok (warning: constant torque)" if summary.get("warnings") else "ok"


def run_multirun(overrides: list[str], sweep_dir: Path, log_path: Path, expected: int,
                 quiet_every: int = 1) -> tuple[int, int]:
    """``python -m impc_bench -m <overrides> hydra.sweep.dir=<sweep_dir>``; returns (exit code, number of
    summary.json files written by it). Prints every ``quiet_every``-th finished job."""
    cmd = [sys.executable, "-m", "impc_bench", "-m", f"hydra.sweep.dir={sweep_dir}", *overrides]
    env = dict(os.environ, **SINGLE_THREADED)
    start = time.time()
    sweep_dir.mkdir(parents=True, exist_ok=True)
    # what was there before: reused (skip_existing) or another sweep's, not written by this one
    before = {path: path.stat().st_mtime_ns for path in sweep_dir.rglob("summary.json")}
    seen: set[Path] = set()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            _follow(proc, sweep_dir, before, seen, expected, quiet_every, start)
        except KeyboardInterrupt:  # this process was interrupted: the sweep writes its records and stops too
            proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=60)
            raise
    if proc.returncode != 0:
        print(f"sweep failed (exit {proc.returncode}); see {log_path}", file=sys.stderr)
    return proc.returncode, len(seen)


def _follow(proc: subprocess.Popen, sweep_dir: Path, before: dict, seen: set, expected: int, quiet_every: int,
            start: float) -> None:
    """Print each summary.json the sweep writes until it exits."""
    while True:
        done = proc.poll() is not None
        for path in sorted(sweep_dir.rglob("summary.json")):
            if path in seen or before.get(path) == path.stat().st_mtime_ns:
                continue
            try:
                summary = json.loads(path.read_text())
            except json.JSONDecodeError:
                continue  # being replaced: seen on the next pass
            seen.add(path)
            if len(seen) % quiet_every == 0 or len(seen) == expected:
                print(f"  [{len(seen)}/{expected}] {path.parent.relative_to(sweep_dir)}: {_state(summary)} "
                      f"({time.time() - start:.0f} s)", flush=True)
        if done:
            break
        with contextlib.suppress(subprocess.TimeoutExpired):  # (back at once when the sweep exits, not a second on)
            proc.wait(timeout=1.0)
