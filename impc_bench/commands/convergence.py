"""Numerical convergence of the plant: every Table II quantity (RMS error per joint and J, for IMPC, TDC,
TSMC and CTC at the paper presets, Scenario 1) at physics steps 1, 0.5, 0.25 and 0.125 ms and friction
regularisation x1, x0.5, x0.25, each the mean over sub-count starts (impc_bench/study/convergence.py).

    impc-bench convergence                       # results/convergence.csv, results/fig16_convergence.png (~15 min)
    impc-bench convergence --duration 5 --starts 2 --controllers tdc,impc   # a quick look

Exit 0 when the default setting is within 5 % (or 0.002 deg) of the finest for every quantity, 1 when not
(the table says which), 2 for bad flags.
"""

from __future__ import annotations

import sys
from pathlib import Path

from impc_bench.util.arguments import ArgumentParser, describe, positive_float, positive_int, word_list
from impc_bench.util.paths import work_dir


def main(argv: list[str] | None = None) -> int:
    from impc_bench.results.convergence_figure import convergence_figure
    from impc_bench.study import convergence
    from impc_bench.util.files import write_csv

    parser = ArgumentParser(prog="impc-bench convergence", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results",
                        help="where convergence.csv and fig16_convergence.png go")
    parser.add_argument("--duration", type=positive_float, default=30.0, help="episode length [s] (Table II: 30)")
    parser.add_argument("--starts", type=positive_int, default=5, help="sub-count start poses per setting")
    parser.add_argument("--controllers", type=word_list(convergence.CONTROLLERS), default=list(convergence.CONTROLLERS),
                        help=f"comma-separated, of {','.join(convergence.CONTROLLERS)}")
    parser.add_argument("--physics-dts", type=lambda s: [positive_float(v) for v in s.split(",")],
                        default=list(convergence.PHYSICS_DTS), help="comma-separated physics steps [s]")
    parser.add_argument("--regularizations", type=lambda s: [positive_float(v) for v in s.split(",")],
                        default=list(convergence.REGULARIZATIONS), help="comma-separated friction factors")
    parser.add_argument("--workers", type=positive_int, default=2, help="episodes run at once (processes)")
    args = parser.parse_args(argv)
    for flag in ("controllers", "physics_dts", "regularizations"):
        parser.distinct(f"--{flag.replace('_', '-')}", getattr(args, flag))
    from impc_bench.config import PlantConfig

    default_dt, default_factor = PlantConfig.physics_dt, PlantConfig.friction_regularization
    if default_dt not in args.physics_dts or default_factor not in args.regularizations:
        parser.error(f"--physics-dts and --regularizations must include the default setting (physics_dt "
                     f"{PlantConfig.physics_dt}, friction_regularization {PlantConfig.friction_regularization})")
    table = convergence.study(args.controllers, args.physics_dts, args.regularizations, args.duration, args.starts,
                              progress=lambda line: print(line, flush=True), workers=args.workers)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "convergence.csv", table)
    convergence_figure(table, args.results / "fig16_convergence.png")
    verdict = convergence.default_verdict(table)
    print(verdict.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    bad = verdict[~verdict["within"]]
    print(f"default within tolerance of the finest: {len(verdict) - len(bad)} of {len(verdict)} quantities "
          f"({args.results / 'convergence.csv'})")
    return 1 if len(bad) else 0


if __name__ == "__main__":
    sys.exit(main())
