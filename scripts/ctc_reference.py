#!/usr/bin/env python
"""What knowing the model buys: computed torque (controller=ctc) beside TDC and IMPC in Scenario 1.

    python scripts/ctc_reference.py            # 30 s episodes, paper presets -> results/ctc.csv

Rows: the nominal plant, robot.payload_mass=0.4, robot.friction_scale=2 (CTC with its nominal model, so
only the plant changes), and the oracle (ctc.model=plant, robot.friction_scale=0, a 2e6-count encoder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from impc_bench.study.compose import compose_config  # noqa: E402
from impc_bench.study.episode import run_episode  # noqa: E402
from impc_bench.study.plan import resolve_runs  # noqa: E402
from impc_bench.util.files import write_csv  # noqa: E402

CASES = {"nominal plant": [], "payload_mass=0.4": ["robot.payload_mass=0.4"],
         "friction_scale=2": ["robot.friction_scale=2"]}
ORACLE = ["ctc.model=plant", "robot.friction_scale=0", "sensor.encoder_counts_per_rev=2000000"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--tuning", default="paper")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "ctc.csv")
    args = parser.parse_args()
    rows = []
    runs = [(case, c, ov) for case, ov in CASES.items() for c in ("ctc", "tdc", "impc")]
    runs.append(("oracle (ctc.model=plant, friction 0, 2e6 counts)", "ctc", ORACLE))
    for case, controller, overrides in runs:
        cfg = compose_config([f"controller={controller}", f"duration={args.duration}", f"tuning={args.tuning}",
                              *overrides])
        s = run_episode(cfg, resolve_runs(cfg)[0]).summary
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
