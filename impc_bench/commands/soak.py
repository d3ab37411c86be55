"""Soak: long episodes in bounded memory. Peak resident memory, step-time drift and wall time.

    impc-bench soak            # TDC 1 h (every step recorded) and 2 h, IMPC 10 min (~8 min)
    impc-bench soak --quick    # TDC 13 s: three 6 s chunks (the test suite)

Each episode runs as its own CLI process (``os.wait4`` gives that process's peak RSS). Drift is
the median step time of the last 60 s chunk over that of the first (summary.json's
``step_time_p50_per_chunk_us``). Writes results/soak.csv; the runs' folders (a 1 h episode's
timeseries.csv is ~1.5 GB) are deleted afterwards unless --keep.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from impc_bench.study.multirun import SINGLE_THREADED
from impc_bench.util import interrupts
from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.files import write_csv
from impc_bench.util.paths import work_dir

FULL = [("tdc", 3600.0, 1), ("tdc", 7200.0, 10), ("impc", 600.0, 1)]
QUICK = [("tdc", 13.0, 1)]
#: --quick checks memory and files over three chunks, not physics: a 1 ms physics step and 6 s chunks keep it
#: short (the full soak's chunks are the default 60 s)
QUICK_OVERRIDES = ("plant.physics_dt=0.001", "output.chunk_seconds=6")


def soak(controller: str, duration: float, record_every: int, runs_dir: Path, extra: tuple[str, ...] = ()) -> dict:
    run_dir = runs_dir / f"{controller}_{duration:g}s"
    cmd = [sys.executable, "-m", "impc_bench", f"controller={controller}", f"duration={duration}",
           f"output.record_every={record_every}", "output.plots=false", "output.progress=false",
           f"hydra.run.dir={run_dir}", *extra]
    start = time.time()
    with open(runs_dir / f"{run_dir.name}.log", "w") as log:
        proc = subprocess.Popen(cmd, env=dict(os.environ, **SINGLE_THREADED), stdout=log,
                                stderr=subprocess.STDOUT)
        try:
            _, status, usage = os.wait4(proc.pid, 0)
        except KeyboardInterrupt as exc:  # Ctrl-C / SIGTERM: the episode stops and keeps its record, then soak
            signum = getattr(exc, "signum", None) or signal.SIGINT
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signum)
            with contextlib.suppress(KeyboardInterrupt, subprocess.TimeoutExpired), interrupts.held():
                proc.wait(timeout=interrupts.FORWARD_WAIT_S)
            raise
    wall = time.time() - start
    summary = json.loads((run_dir / "summary.json").read_text())
    chunks = summary.get("step_time_p50_per_chunk_us") or [summary["step_time_us"]["p50"]]
    csv = run_dir / "timeseries.csv"
    return {"controller": controller, "duration_s": duration, "record_every": record_every,
            "exit_code": os.waitstatus_to_exitcode(status), "completed": summary["completed"],
            "diverged": summary["diverged"], "wall_time_s": round(wall, 1),
            "real_time_factor": round(summary["real_time_factor"], 2),
            "peak_rss_mb": round(usage.ru_maxrss / 1024, 1),  # ru_maxrss is in KiB on Linux
            "timeseries_mb": round(csv.stat().st_size / 1e6, 1), "chunks": len(chunks),
            "step_p50_first_chunk_us": round(chunks[0], 2), "step_p50_last_chunk_us": round(chunks[-1], 2),
            "step_p50_drift": round(chunks[-1] / chunks[0], 3), "step_p99_us": summary["step_time_us"]["p99"],
            "cost_J": summary["cost_J"]}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench soak", description=describe(__doc__))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--runs-dir", type=Path, default=work_dir() / "outputs" / "soak")
    parser.add_argument("--results", type=Path, default=work_dir() / "results")
    parser.add_argument("--keep", action="store_true", help="keep the runs' folders")
    args = parser.parse_args(argv)
    args.runs_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for controller, duration, every in QUICK if args.quick else FULL:
        print(f"soak: {controller}, {duration:g} s simulated, record_every={every} ...", flush=True)
        row = soak(controller, duration, every, args.runs_dir, QUICK_OVERRIDES if args.quick else ())
        print(f"  peak RSS {row['peak_rss_mb']} MB, wall {row['wall_time_s']} s ({row['real_time_factor']}x real "
              f"time), timeseries.csv {row['timeseries_mb']} MB, step p50 drift x{row['step_p50_drift']}", flush=True)
        rows.append(row)
        if not args.keep:
            shutil.rmtree(args.runs_dir / f"{controller}_{duration:g}s", ignore_errors=True)
    write_csv(args.results / "soak.csv", pd.DataFrame(rows))
    return 0 if all(r["exit_code"] == 0 and r["completed"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
