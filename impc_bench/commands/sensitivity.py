"""Global sensitivity of every Table II quantity and every Scenario-1 claim to the plant: Morris screening
(SALib) over the plausible plant space of the paper's arm (impc_bench/study/plant_space.py: per-joint Coulomb,
viscous friction, rotor inertia, gear stiffness, current-loop bandwidth, I/O latency, encoder x1/x4, noise).

    impc-bench sensitivity                        # results/sensitivity.csv, sensitivity_runs.csv, fig17 (~20 min)
    impc-bench sensitivity --trajectories 2 --duration 2    # a quick look

Writes one row per factor x quantity (mu*, mu, sigma, confidence, rank) and every evaluated plant's numbers.
"""

from __future__ import annotations

import sys
from pathlib import Path

from impc_bench.util.arguments import ArgumentParser, describe, nonnegative_int, positive_float, positive_int
from impc_bench.util.paths import work_dir


def main(argv: list[str] | None = None) -> int:
    from impc_bench.results.sensitivity_figure import sensitivity_figure
    from impc_bench.study import sensitivity
    from impc_bench.util.files import write_csv

    parser = ArgumentParser(prog="impc-bench sensitivity", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results",
                        help="where sensitivity.csv, sensitivity_runs.csv and fig17_sensitivity.png go")
    parser.add_argument("--trajectories", type=positive_int, default=6, help="Morris trajectories r (r x 11 plants)")
    parser.add_argument("--levels", type=positive_int, default=4, help="Morris grid levels")
    parser.add_argument("--duration", type=positive_float, default=5.0,
                        help="episode length [s] per controller and plant (one reference period: 5 s)")
    parser.add_argument("--workers", type=positive_int, default=2, help="plants evaluated at once")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="the Morris design's seed")
    args = parser.parse_args(argv)
    if args.levels < 2:
        parser.error(f"--levels {args.levels} is not allowed: expected at least 2")
    points = sensitivity.design(args.trajectories, args.levels, args.seed)
    print(f"Morris: {args.trajectories} trajectories, {len(points)} plants x 4 controllers, {args.duration:g} s "
          "episodes", flush=True)
    frame = sensitivity.run_design(points, args.duration, args.workers,
                                   progress=lambda done, total: print(f"  {done}/{total} plants", flush=True))
    table = sensitivity.analyse(points, frame, args.levels)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "sensitivity_runs.csv", frame)
    write_csv(args.results / "sensitivity.csv", table)
    sensitivity_figure(table, args.results / "fig17_sensitivity.png")
    for quantity, top in sensitivity.top_factors(table).items():
        print(f"  {quantity:24s} " + ", ".join(f"{name} ({mu:.2g})" for name, mu in top))
    shares = sensitivity.verdict_shares(frame)
    print("claims hold on " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in shares.items()) + " of the plants")
    return 0


if __name__ == "__main__":
    sys.exit(main())
