"""What a notebook user waits for (issue 30, parts 3 and 4), measured in one run; results/bench_api.csv.

- ``simulate()``'s second call: its wall time minus its episode's (``summary["wall_time_s"]``), median of 20
  calls of a 10 ms TDC episode, after a first call (the composition cached);
- ``python -m impc_bench --help`` and ``impc-bench --help``: wall time of a fresh process, median of 5;
- IMPC's closed-loop step time p50 with ``impc.fast_path`` on and off, and the share of steps whose QP the fast
  path skipped, per scenario 1-5 (10 s episodes; Scenario 3's numbers on and off side by side). Each scenario
  runs the two paths ``--repeats`` times, alternating (off, on, off, on, ...), so a slow spell of the machine
  falls on both; a row per episode (``repeat``), and the printed ratio is of the medians of the p50s.

    python scripts/bench_api.py            # ~4 min; run it alone (timings)
    python scripts/bench_api.py --repeats 1
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def second_call_overhead(calls: int = 20) -> tuple[float, float]:
    from impc_bench import simulate

    simulate("tdc", duration=0.01)
    overheads, walls = [], []
    for _ in range(calls):
        t0 = time.perf_counter()
        result = simulate("tdc", duration=0.01)
        wall = time.perf_counter() - t0
        walls.append(wall)
        overheads.append(wall - result.summary["wall_time_s"])
    return statistics.median(overheads), statistics.median(walls)


def help_time(command: list[str], runs: int = 5) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(command, capture_output=True, check=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def impc_steps(scenario: str, duration: float = 10.0, repeats: int = 3) -> list[dict]:
    from impc_bench import simulate

    rows = []
    for repeat, fast in ((r, f) for r in range(repeats) for f in (False, True)):
        summary = simulate("impc", scenario=scenario, duration=duration,
                           overrides=[f"impc.fast_path={str(fast).lower()}"]).summary
        rows.append({"what": "impc_step", "scenario": scenario, "fast_path": fast, "repeat": repeat,
                     "p50_us": summary["step_time_us"]["p50"], "p99_us": summary["step_time_us"]["p99"],
                     "qp_skipped_fraction": summary.get("qp_skipped_fraction"),
                     "rms_error_deg": summary["rms_error_deg"], "cost_J": summary["cost_J"]})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="IMPC episodes per path and scenario (default 3)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats} is not allowed: expected an integer >= 1")
    rows = []
    overhead, wall = second_call_overhead()
    rows.append({"what": "simulate_second_call", "overhead_s": overhead, "wall_s": wall})
    print(f"simulate() second call: {1e3 * overhead:.1f} ms beyond its episode ({1e3 * wall:.1f} ms in all)")
    for name, command in (("python -m impc_bench --help", [sys.executable, "-m", "impc_bench", "--help"]),
                          ("impc-bench --help", [str(Path(sys.executable).parent / "impc-bench"), "--help"])):
        seconds = help_time(command)
        rows.append({"what": "help", "command": name, "wall_s": seconds})
        print(f"{name}: {seconds:.2f} s")
    for scenario in ("1", "2", "3", "4", "5"):  # (6 is a family of variants: its N = 8, 12, 15 runs)
        steps = impc_steps(scenario, repeats=args.repeats)
        for row in steps:
            rows.append(row)
            print(f"IMPC scenario {scenario} fast_path={row['fast_path']!s:5}: p50 {row['p50_us']:.1f} us, "
                  f"p99 {row['p99_us']:.1f} us, QPs skipped {row['qp_skipped_fraction']:.3f}, J {row['cost_J']:.6g}")
        medians = {fast: statistics.median(r["p50_us"] for r in steps if r["fast_path"] is fast)
                   for fast in (False, True)}
        print(f"IMPC scenario {scenario}: median p50 {medians[False]:.1f} -> {medians[True]:.1f} us, "
              f"{medians[False] / medians[True]:.2f}x lower with the fast path")
    out = ROOT / "results" / "bench_api.csv"
    pd.DataFrame(rows).to_csv(out, index=False)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
