"""The elastic transmission against the rigid arm (issue 27): with the gear stiffness x1000 the elastic arm's
Table II (RMS error per joint and J of eq. (39), IMPC, TDC, TSMC and CTC at the paper presets, Scenario 1) must be
the rigid arm's within 5 %, each quantity the mean over sub-count starts, added in blocks until its standard error
is a third of the tolerance (impc_bench/study/stiff_check.py). 30 s episodes, a 15.6 us physics step and a 31 us
friction time constant.

    impc-bench elastic-check                                   # results/elastic_stiff_check.csv (~25 min on 2 cores)
    impc-bench elastic-check --duration 2 --controllers tdc     # a quick look

Exit 0 when every quantity is within 5 % and every standard error was pinned (the stopping rule met before
--max-starts), 1 when not (the table says which), 2 for bad flags.
"""

from __future__ import annotations

import sys
from pathlib import Path

from impc_bench.util.arguments import ArgumentParser, describe, positive_float, positive_int, word_list
from impc_bench.util.paths import work_dir

#: the longest episode the check runs [s] (Table II's is 30)
MAX_DURATION = 600.0


def main(argv: list[str] | None = None) -> int:
    from impc_bench.study import stiff_check
    from impc_bench.util.files import write_csv

    parser = ArgumentParser(prog="impc-bench elastic-check", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results",
                        help="where elastic_stiff_check.csv and elastic_stiff_episodes.csv go")
    parser.add_argument("--duration", type=positive_float, default=30.0, help="episode length [s] (Table II: 30)")
    parser.add_argument("--block", type=positive_int, default=4, help="starts added per arm and round")
    parser.add_argument("--max-starts", type=positive_int, default=32, help="starts per arm at most")
    parser.add_argument("--controllers", type=word_list(stiff_check.CONTROLLERS),
                        default=list(stiff_check.CONTROLLERS),
                        help=f"comma-separated, of {','.join(stiff_check.CONTROLLERS)}")
    parser.add_argument("--workers", type=positive_int, default=2, help="episodes run at once (processes)")
    args = parser.parse_args(argv)
    parser.distinct("--controllers", args.controllers)
    parser.writable("--results", args.results, folder=True)
    if args.duration > MAX_DURATION:
        parser.error(f"--duration {args.duration:g} is not allowed: expected at most {MAX_DURATION:g} s (at the "
                     "check's 15.6 us physics step an episode costs about 1.2 s per simulated second)")
    if args.max_starts < 2:
        parser.error("--max-starts must be at least 2 (a standard error needs two starts)")
    episodes, table = stiff_check.study(args.controllers, args.duration, args.block, args.max_starts, args.workers,
                                        progress=lambda line: print(line, flush=True))
    args.results.mkdir(parents=True, exist_ok=True)
    table.insert(len(table.columns), "duration", args.duration)
    write_csv(args.results / "elastic_stiff_check.csv", table)
    write_csv(args.results / "elastic_stiff_episodes.csv", episodes)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    pinned = table.groupby("controller", sort=False)["resolved"].first()
    print(f"within 5 %: {int(table['within'].sum())} of {len(table)}; standard errors pinned for "
          f"{int(pinned.sum())} of {len(pinned)} controllers ({args.results / 'elastic_stiff_check.csv'})")
    if not pinned.all():
        print(f"not decided: {', '.join(pinned.index[~pinned])} reached --max-starts {args.max_starts} before its "
              "standard errors were a third of the tolerance (more starts or longer episodes)", file=sys.stderr)
    return 0 if table["within"].all() and pinned.all() else 1


if __name__ == "__main__":
    sys.exit(main())
