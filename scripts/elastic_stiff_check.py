#!/usr/bin/env python
"""Issue 27's acceptance line "with the gear stiffness x1000 the elastic arm's Table II is within 5 % of the
rigid arm's", at full length: tests/test_elastic.py checks it on 0.6 s episodes (where a difference below three
standard errors of the start-to-start spread counts as equal); this runs longer episodes and prints the plain
relative differences, at the physics step the 70 krad/s link resonance of the x1000 gears allows and hard friction.

    python scripts/elastic_stiff_check.py --duration 10 --starts 3     # ~10 min on 2 cores -> stdout and a CSV
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from impc_bench.study.compose import compose_config
from impc_bench.study.convergence import start_offsets
from impc_bench.study.episode import run_episode
from impc_bench.study.plan import resolve_runs

FINE = ["plant.physics_dt=0.000015625", "plant.friction_regularization=2"]  # as the test: 125 us friction
STIFF = ["robot=arm3dof_elastic", "robot.transmission.stiffness=[4.7e6,3.4e6,1e6]"]  # x1000 the cited stiffness


def quantities(controller: str, arm: list[str], offset: list[float], duration: float) -> list[float]:
    cfg = compose_config([f"controller={controller}", f"duration={duration}", *arm, *FINE, "output.plots=false",
                          f"reference.offset=[{','.join(repr(v) for v in offset)}]"])
    summary = run_episode(cfg, resolve_runs(cfg)[0]).summary
    return [*summary["rms_error_deg"], summary["cost_J"]]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--starts", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("elastic_stiff_check.csv"))
    args = parser.parse_args()
    if not args.duration > 0 or args.starts < 1 or args.workers < 1:
        print("elastic_stiff_check: error: --duration > 0, --starts >= 1 and --workers >= 1 expected", file=sys.stderr)
        return 2
    offsets = start_offsets(compose_config(["controller=tdc", f"duration={args.duration}"]), args.starts)
    jobs = [(c, name, arm, list(o)) for c in ("impc", "tdc", "tsmc", "ctc")
            for name, arm in (("rigid", []), ("stiff_elastic", STIFF)) for o in offsets]
    values = Parallel(n_jobs=args.workers)(delayed(quantities)(c, arm, o, args.duration) for c, _, arm, o in jobs)
    rows = []
    names = ("rms_1_deg", "rms_2_deg", "rms_3_deg", "J")
    for controller in ("impc", "tdc", "tsmc", "ctc"):
        mean = {arm: np.mean([v for (c, a, _, _), v in zip(jobs, values) if c == controller and a == arm], axis=0)
                for arm in ("rigid", "stiff_elastic")}
        for i, name in enumerate(names):
            rigid, stiff = float(mean["rigid"][i]), float(mean["stiff_elastic"][i])
            diff = abs(stiff - rigid)
            rows.append({"controller": controller, "quantity": name, "rigid": rigid, "stiff_elastic": stiff,
                         "relative_difference": diff / abs(rigid), "within": diff <= 0.05 * abs(rigid)
                         or (i < 3 and diff <= 0.002), "duration": args.duration, "starts": args.starts})
    table = pd.DataFrame(rows)
    table.to_csv(args.out, index=False)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"within 5 % (or 0.002 deg): {int(table['within'].sum())} of {len(table)} -> {args.out}")
    return 0 if table["within"].all() else 1


if __name__ == "__main__":
    sys.exit(main())
