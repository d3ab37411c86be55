"""Controller step times under timing=measured, with and without a concurrent CPU load: the CPU time of the
controller's thread (what timing=measured charges) against the wall time (what a loaded machine adds).

    impc-bench bench-timing                 # TDC and IMPC, 5 s episodes, a load of one busy process per core
    impc-bench bench-timing --controllers tdc --duration 2 --load 4

Writes ``<out>/bench_timing.csv``: per controller and load, the p50 / p99 / max step time in us by CPU
time (timing=measured) and by wall time (timing=ideal, the same episode), and the deadline misses each
clock would count. The claim it checks (issue 28): the CPU time under load stays within 2x of its unloaded
value, where the wall time need not.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import time
from pathlib import Path

import pandas as pd

from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.paths import work_dir


def _busy(stop: object) -> None:
    while not stop.is_set():  # type: ignore[attr-defined]
        pass


def step_times(controller: str, duration: float) -> dict[str, float]:
    """One episode per clock: p50 / p99 / max [us] and deadline misses by CPU time and by wall time."""
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    row: dict[str, float] = {}
    for clock, timing in (("cpu", "measured"), ("wall", "ideal")):
        cfg = make_cfg(f"controller={controller}", f"duration={duration}", f"timing={timing}")
        summary = run_or_stop(cfg, resolve_runs(cfg)[0]).summary
        stats = summary["step_time_us"]
        row.update({f"{clock}_p50_us": stats["p50"], f"{clock}_p99_us": stats["p99"], f"{clock}_max_us": stats["max"],
                    f"{clock}_deadline_misses": summary["deadline_misses"]})
    return row


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench bench-timing", description=describe(__doc__))
    parser.add_argument("--controllers", default="tdc,impc", help="built-in controllers, comma-separated")
    parser.add_argument("--duration", type=float, default=5.0, help="episode length [s]")
    parser.add_argument("--load", type=int, default=os.cpu_count() or 2,
                        help="busy processes during the loaded runs (default: one per core)")
    parser.add_argument("--out", type=Path, default=work_dir() / "results")
    args = parser.parse_args(argv)
    from impc_bench.controllers.registry import CONTROLLERS

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    wrong = [c for c in names if c not in CONTROLLERS]
    if wrong or not names:
        parser.error(f"--controllers {args.controllers} is not allowed: expected comma-separated names of "
                     f"{', '.join(CONTROLLERS)}")
    if not 0 < args.duration <= 600:
        parser.error(f"--duration {args.duration} is not allowed: expected a length in (0, 600] seconds")
    if not 1 <= args.load <= 64:
        parser.error(f"--load {args.load} is not allowed: expected 1 to 64 busy processes")
    parser.writable("--out", args.out, folder=True)
    rows = []
    for name in names:
        for load in (0, args.load):
            stop = multiprocessing.Event()
            workers = [multiprocessing.Process(target=_busy, args=(stop,), daemon=True) for _ in range(load)]
            for worker in workers:
                worker.start()
            try:
                time.sleep(0.2 if load else 0.0)  # (the load running before the episode starts)
                row = {"controller": name, "load_processes": load, **step_times(name, args.duration)}
            finally:
                stop.set()
                for worker in workers:
                    worker.join(timeout=5)
            rows.append(row)
            print(f"{name} load {load}: CPU p50 {row['cpu_p50_us']:.1f} us (p99 {row['cpu_p99_us']:.1f}), wall p50 "
                  f"{row['wall_p50_us']:.1f} us (p99 {row['wall_p99_us']:.1f}); misses by CPU "
                  f"{row['cpu_deadline_misses']}, by wall {row['wall_deadline_misses']}", flush=True)
    frame = pd.DataFrame(rows)
    for name in names:
        mine = frame[frame["controller"] == name]
        ratio = float(mine["cpu_p50_us"].iloc[1] / mine["cpu_p50_us"].iloc[0])
        wall = float(mine["wall_p99_us"].iloc[1] / mine["wall_p99_us"].iloc[0])
        print(f"{name}: CPU-time p50 loaded / unloaded = {ratio:.2f} (claim: within 2x); wall p99 ratio {wall:.2f}")
    from impc_bench.util.files import write_csv

    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "bench_timing.csv", frame, float_format="%.3f")
    print(f"-> {args.out / 'bench_timing.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
