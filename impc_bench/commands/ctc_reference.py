"""What knowing the model buys: computed torque (controller=ctc) beside TDC and IMPC in Scenario 1.

    impc-bench ctc-reference            # 30 s episodes, paper presets -> results/ctc.csv

Rows: the nominal plant, robot.payload_mass=0.4, robot.friction_scale=2 (CTC with its nominal model, so
only the plant changes), and the oracle (ctc.model=plant, robot.friction_scale=0, a 2e6-count encoder).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pandas as pd

from impc_bench.study.compose import compose_config
from impc_bench.study.episode import run_or_stop
from impc_bench.study.plan import resolve_runs
from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.files import write_csv
from impc_bench.util.paths import work_dir

CASES = {"nominal plant": [], "payload_mass=0.4": ["robot.payload_mass=0.4"],
         "friction_scale=2": ["robot.friction_scale=2"]}
ORACLE = ["ctc.model=plant", "robot.friction_scale=0", "sensor.encoder_counts_per_rev=2000000"]


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench ctc-reference", description=describe(__doc__))
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--tuning", default="paper")
    parser.add_argument("--out", type=Path, default=work_dir() / "results" / "ctc.csv")
    args = parser.parse_args(argv)
    parser.writable("--out", args.out)
    try:  # the output's folder is made (or refused) before any episode runs
        args.out.parent.mkdir(parents=True, exist_ok=True)
        if args.out.is_dir() or not os.access(args.out.parent, os.W_OK):
            raise OSError("not a writable file path")
    except OSError as exc:
        parser.error(f"--out {args.out} is not allowed: expected a CSV file path in a writable folder "
                     f"({getattr(exc, 'strerror', None) or exc})")
    rows = []
    runs = [(case, c, ov) for case, ov in CASES.items() for c in ("ctc", "tdc", "impc")]
    runs.append(("oracle (ctc.model=plant, friction 0, 2e6 counts)", "ctc", ORACLE))
    for case, controller, overrides in runs:
        cfg = compose_config([f"controller={controller}", f"duration={args.duration}", f"tuning={args.tuning}",
                              *overrides])
        s = run_or_stop(cfg, resolve_runs(cfg)[0]).summary
        rms = s["rms_error_deg"]
        rows.append({"case": case, "controller": controller, "overrides": " ".join(overrides),
                     **{f"rms_error_deg_{j + 1}": v for j, v in enumerate(rms)},
                     "rms_delta_u_mean": sum(s["rms_delta_u"]) / len(rms), "cost_J": s["cost_J"],
                     "max_abs_torque": max(s["max_abs_torque"]), "diverged": s["diverged"]})
        print(case, controller, [f"{v:.4f}" for v in rms], f"J={s['cost_J']:.4g}", flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(args.out, pd.DataFrame(rows))
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
