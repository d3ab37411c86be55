#!/usr/bin/env python
"""Integrator accuracy check: closed-loop Scenario 1 IMPC runs (10 s) with several MuJoCo
integrators and physics steps, against a 0.02 ms Euler run as the reference solution.

    python scripts/check_integrator.py     # writes results/integrator_check.csv

Accuracy first, then speed: the default (Euler, 0.2 ms) was chosen from this table: the cheapest
setting that deviates from the reference no more than the converged settings (RK4 0.01 ms, Euler 0.1 ms) do.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

SETTINGS = [("Euler", 0.00002), ("RK4", 0.00001), ("Euler", 0.0001), ("Euler", 0.0002), ("Euler", 0.0005),
            ("implicitfast", 0.0001), ("RK4", 0.0002), ("RK4", 0.0005), ("RK4", 0.001)]


def main() -> int:
    from conftest import make_cfg

    from impc_bench.config import resolve_runs
    from impc_bench.outputs import write_csv
    from impc_bench.runner import run_episode

    rows, reference = [], None
    for integrator, step in SETTINGS:
        cfg = make_cfg("controller=impc", "duration=10", f"plant.physics_timestep={step}",
                       f"plant.integrator={integrator}")
        start = time.perf_counter()
        result = run_episode(cfg, resolve_runs(cfg)[0])
        wall = time.perf_counter() - start
        q = result.signals["q_true"]
        reference = q if reference is None else reference
        deviation = np.degrees(np.abs(q - reference).max(axis=0))
        rms = 100 * np.array(result.summary["rms_error_deg"])
        rows.append({"integrator": integrator, "physics_timestep_ms": step * 1e3, "wall_s_per_10s": round(wall, 3),
                     **{f"rms_error_1e-2deg_{j + 1}": round(v, 3) for j, v in enumerate(rms)},
                     **{f"max_dev_from_reference_deg_{j + 1}": round(v, 4) for j, v in enumerate(deviation)}})
        print(rows[-1], flush=True)
    write_csv(ROOT / "results" / "integrator_check.csv", pd.DataFrame(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
