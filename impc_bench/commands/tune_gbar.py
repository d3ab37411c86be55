"""The paper's gbar procedure (Section V-A, after its ref. [55]), automated, per joint.

    impc-bench tune-gbar                  # TDC and IMPC, joints 1-3 (~1-2 min)
    impc-bench tune-gbar --robot panda7   # any conf/robot/ arm, every joint (Panda: ~10 min)
    impc-bench tune-gbar --quick          # short episodes, coarse grid (tests)

Section V-A: "1) start with a sufficiently large positive value for gbar_i to guarantee stability
and 2) decrease gbar_i until the closed-loop system almost shows a noisy response." Step 1 starts
at GBAR_START on the paper's arm and at the robot's configured (Remark 1) value elsewhere. We make
"noisy" measurable. The torque noise of joint i is the RMS of its per-step increment du_i (the
part of the torque that changes from one 1 ms period to the next). With a well-behaved TDE loop
it is encoder-quantisation noise passed through gbar_i^-1, so it grows like 1/gbar_i; when gbar_i^-1
approaches the joint's inertia bound the TDE loop starts to amplify it. So the measure is the
noise amplification

    A_i(gbar_i) = gbar_i RMS(du_i)(gbar_i) / (gbar_start RMS(du_i)(gbar_start)),

1 while the noise only scales with gbar_i^-1, and the procedure stops at the first gbar_i (going
down a geometric grid from gbar_start) where A_i exceeds NOISY_AMPLIFICATION = 2 (the noise is
twice what the 1/gbar scaling explains), or the episode diverges or joint i saturates (its torque
at the hardware limit on more than 1 % of steps; on other arms, scanned sequentially, any joint:
lowering gbar_i can destabilise a coupled joint first); the value reported is the last one before that,
the smallest gbar_i that is not yet noisy. A controller whose torque noise does not scale with
gbar_i^-1 (IMPC: its QP, not gbar^-1, shapes the torque) may never turn noisy on the grid: then the
procedure ends at the grid's end, and the summary also gives where joint i's RMS du peaks and where
its tracking error is smallest. On the paper's arm the other joints keep the paper's values. On
another arm (--robot) the joints are scanned in order from the Remark-1 start (impc_bench/
remark1.py), each with the values found for the joints before it (coordinate-wise: on the
strongly coupled Panda, per-joint minima found independently destabilise TDC together). Scenario 1,
the robot's parameters otherwise. Writes results/gbar_tuning.csv (every grid point) and
results/gbar_tuning_summary.csv (found gbar per controller and joint beside the configured one);
for another robot, results/gbar_tuning_<robot>.csv and results/gbar_tuning_<robot>_summary.csv.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from impc_bench.sim.reference import CosineReference
from impc_bench.sim.remark1 import mass_matrices, remark1_gbar
from impc_bench.sim.robot import model_file
from impc_bench.study.compose import register_configs
from impc_bench.study.episode import run_or_stop
from impc_bench.study.objectives import MAX_SATURATED_FRACTION
from impc_bench.study.plan import resolve_runs
from impc_bench.util.arguments import ArgumentParser, describe, distinct_names, positive_float
from impc_bench.util.files import write_csv
from impc_bench.util.paths import work_dir

PAPER_GBAR = (14.0, 32.0, 80.0)  # the paper arm's configured values (conf/base_config: tdc/impc.gbar)
NOISY_AMPLIFICATION = 2.0
GBAR_START = 400.0
GRID_FACTOR = 0.85  # each step down multiplies gbar_i by this
GBAR_MIN = 1.0


def compose_robot(robot: str, overrides: list[str]):
    from impc_bench.study.compose import compose_overrides

    return compose_overrides([f"robot={robot}", *overrides])  # a bad robot: one-line ConfigError


def episode(robot: str, controller: str, joint: int, gbar: float, duration: float, base: list[float]) -> dict:
    gbars = list(base)
    gbars[joint] = gbar
    cfg = compose_robot(robot, [f"controller={controller}", f"duration={duration}",
                                f"{controller}.gbar=[{','.join(map(str, gbars))}]"])
    (spec,) = resolve_runs(cfg)
    s = run_or_stop(cfg, spec).summary
    return {"robot": robot, "controller": controller, "joint": joint + 1, "gbar": gbar,
            "rms_delta_u": s["rms_delta_u"][joint], "rms_error_deg": s["rms_error_deg"][joint],
            "hardware_limit_fraction": s["hardware_limit_fraction_per_joint"][joint],
            "hardware_limit_fraction_any": s["hardware_limit_fraction"], "diverged": s["diverged"]}


def scan(robot: str, controller: str, joint: int, duration: float, factor: float,
         base: list[float]) -> tuple[list[dict], float | None]:
    """Walk gbar_i down the grid; (every point, the smallest gbar_i before the response turns noisy)."""
    rows, found, reference = [], None, None
    # sequential (other arms): the joints found before were accepted unsaturated, so any joint
    # saturating is this change's doing; independent (the paper's arm): the others sit at the paper's
    # values, whose own saturation (TDC's joint 1 does) must not end joint i's scan
    saturation = "hardware_limit_fraction" if robot == "default" else "hardware_limit_fraction_any"
    # step 1, "a sufficiently large value to guarantee stability": GBAR_START on the paper's arm;
    # on other arms the Remark-1 start (impc_bench/sim/remark1.py; a fixed 400 is no such value on the
    # Panda: with a TDE inertia estimate of 1/400 of joint 2's, the joint cannot follow its gravity
    # load and diverges)
    gbar = GBAR_START if robot == "default" else base[joint]
    while gbar >= GBAR_MIN:
        row = episode(robot, controller, joint, gbar, duration, base)
        if reference is None:
            reference = gbar * row["rms_delta_u"]
        row["amplification"] = gbar * row["rms_delta_u"] / reference
        row["saturated"] = bool(row[saturation] > MAX_SATURATED_FRACTION)
        noisy = row["diverged"] or row["amplification"] > NOISY_AMPLIFICATION or row["saturated"]
        row["noisy"] = bool(noisy)
        rows.append(row)
        if noisy:
            break
        found = gbar
        gbar *= factor
    return rows, found


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench tune-gbar", description=describe(__doc__))
    parser.add_argument("--quick", action="store_true", help="2 s episodes, a coarse grid")
    parser.add_argument("--duration", type=positive_float, default=None,
                        help="episode length [s] (default 10 s; --quick: 2 s unless given)")
    parser.add_argument("--results", type=Path, default=work_dir() / "results")
    parser.add_argument("--controllers", type=distinct_names, default="tdc,impc")
    parser.add_argument("--robot", default="default", help="a conf/robot/ name")
    args = parser.parse_args(argv)
    register_configs()
    duration, factor = (2.0, 0.5) if args.quick else (10.0, GRID_FACTOR)
    duration = args.duration if args.duration is not None else duration  # an explicit --duration wins
    t0 = time.time()
    rows, found = [], []
    first = compose_robot(args.robot, [])
    for controller in args.controllers.split(","):
        if "gbar" not in (first.get(controller) or {}):
            print(f"impc-bench tune-gbar: error: --controllers {controller} is not allowed: expected controllers "
                  "with a gbar (tdc, impc, tsmc)", file=sys.stderr)
            return 2
    for controller in args.controllers.split(","):
        cfg = compose_robot(args.robot, [])
        configured = [float(g) for g in getattr(cfg, controller).gbar]
        if args.robot == "default":  # the paper's values; each joint scanned with the others at them
            base = list(configured)
        else:  # the Remark-1 start; joints scanned in order, each keeping the ones found before it
            masses = mass_matrices(model_file(cfg.robot.model_path), CosineReference.from_config(cfg.reference))
            start, beta, radius = remark1_gbar(masses)
            base = start.tolist()
            print(f"{args.robot} {controller}: Remark-1 start gbar = 1 / ({beta:.4f} M_ii(q0)) = "
                  f"{[round(g, 2) for g in base]} (spectral radius {radius:.3f})", flush=True)
        for joint in range(len(base)):
            points, value = scan(args.robot, controller, joint, duration, factor, list(base))
            rows += points
            frame = pd.DataFrame(points)
            found.append({"robot": args.robot, "controller": controller, "joint": joint + 1, "gbar_found": value,
                          "gbar_configured": configured[joint], "gbar_start": base[joint],
                          "gbar_paper": PAPER_GBAR[joint] if args.robot == "default" else None,
                          "stopped_at": points[-1]["gbar"],
                          "gbar_peak_rms_delta_u": frame.loc[frame["rms_delta_u"].idxmax(), "gbar"],
                          "gbar_min_rms_error": frame.loc[frame["rms_error_deg"].idxmin(), "gbar"],
                          "stop_reason": ("diverged" if points[-1]["diverged"] else "saturated"
                                          if points[-1]["saturated"] else "noisy" if points[-1]["noisy"]
                                          else "never noisy (grid end)"),
                          "grid_points": len(points)})
            print(f"{args.robot} {controller} joint {joint + 1}: gbar {value if value is None else round(value, 2)} "
                  f"(configured {configured[joint]:g}; stopped at {points[-1]['gbar']:.2f}: "
                  f"{found[-1]['stop_reason']}, {time.time() - t0:.0f} s)", flush=True)
            if args.robot != "default" and value is not None:
                base[joint] = value  # sequential: the next joint is scanned with this one found
        if args.robot != "default":
            print(f"{args.robot} {controller}: gbar found = {[round(g, 2) for g in base]}", flush=True)
    stem = "gbar_tuning" if args.robot == "default" else f"gbar_tuning_{args.robot}"
    write_csv(args.results / f"{stem}.csv", pd.DataFrame(rows))
    write_csv(args.results / f"{stem}_summary.csv", pd.DataFrame(found))
    print(f"done in {time.time() - t0:.0f} s -> {args.results / f'{stem}_summary.csv'}")
    return 0 if all(np.isfinite(f["gbar_found"] or np.nan) for f in found) else 1


if __name__ == "__main__":
    sys.exit(main())
