"""Calibrate a labelled arm to the paper: Optuna (TPE, seeded) over the plausible plant space (per-joint Coulomb,
viscous friction, rotor inertia, gear stiffness, current loop, I/O latency, encoder x1/x4, noise; bounds and
reasons in impc_bench/study/plant_space.py), fitted to Table II's TDC and IMPC rows only.

    impc-bench calibrate           # 300 trials -> results/calibration.csv, conf/robot/arm3dof_calibrated.yaml
    impc-bench calibrate --trials 20 --duration 2 --robot-file /tmp/cal.yaml   # a quick look

The default arm is never changed: the fit becomes its own robot (robot=arm3dof_calibrated), judged in
impc-bench reproduce on what it was not fitted to (TSMC, the Ts and N sweeps, Scenarios 2-5, smoothness).
"""

from __future__ import annotations

import sys
from pathlib import Path

from impc_bench.util.arguments import ArgumentParser, describe, nonnegative_int, positive_float, positive_int
from impc_bench.util.paths import CONF_DIR, work_dir


def main(argv: list[str] | None = None) -> int:
    from impc_bench.study import calibration
    from impc_bench.util.files import atomic_write, write_csv

    parser = ArgumentParser(prog="impc-bench calibrate", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results", help="where calibration.csv goes")
    parser.add_argument("--robot-file", type=Path, default=None,
                        help="the robot config to write (default: conf/robot/arm3dof_calibrated.yaml of a checkout, "
                             "else ./arm3dof_calibrated.yaml)")
    parser.add_argument("--trials", type=positive_int, default=300, help="plants tried (the issue asks >= 300)")
    parser.add_argument("--startup", type=positive_int, default=30, help="random trials before TPE")
    parser.add_argument("--duration", type=positive_float, default=5.0,
                        help="episode length [s] per controller and trial (one reference period)")
    parser.add_argument("--workers", type=positive_int, default=2, help="trials evaluated at once (processes)")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="the sampler's seed")
    parser.add_argument("--uncertainty-plants", type=int, default=24,
                        help="of the plants within 2x the best misfit, a uniform sample of this many (seeded by "
                             "--seed) get every claim checked (results/uncertainty.csv; 17 episodes each; 0 = skip)")
    parser.add_argument("--uncertainty-only", action="store_true",
                        help="only the uncertainty step, from an existing results/calibration.csv")
    args = parser.parse_args(argv)
    if args.robot_file is not None:
        parser.writable("--robot-file", args.robot_file)
    parser.writable("--results", args.results, folder=True)
    if args.uncertainty_plants < 0:
        parser.error(f"--uncertainty-plants {args.uncertainty_plants} is not allowed: expected a number >= 0")
    robot_file = args.robot_file
    if robot_file is None:
        checkout = CONF_DIR / "robot"
        robot_file = checkout / "arm3dof_calibrated.yaml" if (Path.cwd() / "conf" / "robot").resolve() == \
            checkout.resolve() else Path.cwd() / "arm3dof_calibrated.yaml"
    if args.uncertainty_only:
        import pandas as pd

        path = args.results / "calibration.csv"
        if not path.is_file():
            parser.error(f"--uncertainty-only needs {path} (impc-bench calibrate writes it)")
        return _uncertainty(pd.read_csv(path), args)
    print(f"calibrating: {args.trials} trials of IMPC, TDC, TSMC x {args.duration:g} s, seed {args.seed}", flush=True)
    table = calibration.calibrate(args.trials, args.duration, args.seed, args.workers, args.startup,
                                  progress=lambda done, best: print(f"  {done}/{args.trials} trials, best misfit "
                                                                    f"{best:.4g}", flush=True)
                                  if done % 10 == 0 or done == args.trials else None)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "calibration.csv", table)
    point = calibration.best_point(table)
    text = calibration.robot_yaml(point, table, args.trials, args.duration, args.seed)
    atomic_write(robot_file, lambda tmp: Path(tmp).write_text(text))
    best = table.loc[table["misfit"].idxmin()]
    print(f"best misfit {best['misfit']:.4g} (trial {int(best['trial'])}); wrote {robot_file} and "
          f"{args.results / 'calibration.csv'}")
    shares = calibration.claim_shares(calibration.near_best(table))
    print(f"{len(calibration.near_best(table))} plants within 2x the best misfit; Scenario-1 claims hold on "
          + ", ".join(f"{k} {100 * v:.0f} %" for k, v in shares.items()))
    return _uncertainty(table, args) if args.uncertainty_plants else 0


def _uncertainty(table, args) -> int:
    from impc_bench.study import calibration
    from impc_bench.util.files import write_csv

    near = calibration.near_best(table)
    count = min(len(near), args.uncertainty_plants)
    print(f"uncertainty: every claim on {count} of the {len(near)} plants within 2x the best misfit (a uniform "
          f"sample, seed {args.seed})", flush=True)
    plants = calibration.uncertainty(table, args.duration, args.uncertainty_plants, args.workers, seed=args.seed,
                                     progress=lambda done, total: print(f"  {done}/{total} plants", flush=True))
    write_csv(args.results / "uncertainty.csv", plants)
    holds = [c for c in plants.columns if c.startswith("holds_")]
    print("claims hold on " + ", ".join(f"{c[len('holds_'):]} {100 * plants[c].astype(float).mean():.0f} %"
                                        for c in holds) + f" ({args.results / 'uncertainty.csv'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
