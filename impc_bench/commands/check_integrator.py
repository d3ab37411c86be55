"""Integrator accuracy check: the same torque sequence, open loop, through several MuJoCo
integrators and physics steps, against a 0.01 ms RK4 solution.

    impc-bench check-integrator     # writes results/integrator_check.csv (~1 min)

The torques are those of a closed-loop Scenario 1 IMPC episode (8 s). From the recorded true state
at the start of each 1 s window, every setting integrates the recorded torques open loop; the
table gives the largest position and velocity deviation from the fine solution over the windows,
in radians and in encoder counts (the resolution the controllers see), and the wall time per
simulated second of physics alone. (A closed-loop comparison cannot separate integrators: the
quantised loop amplifies any difference of one count into a different trajectory.)

Accuracy first, then speed: the default, RK4 with a 1 ms step (one step per control period), is
both far more accurate than Euler at 0.2 ms and cheaper.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.paths import work_dir

REFERENCE = ("RK4", 0.00001)
SETTINGS = [("Euler", 0.00002), ("Euler", 0.0001), ("Euler", 0.0002), ("Euler", 0.0005), ("Euler", 0.001),
            ("implicitfast", 0.0002), ("implicitfast", 0.0005), ("RK4", 0.0002), ("RK4", 0.0005), ("RK4", 0.001)]
WINDOW_STEPS = 1000  # 1 s at the 1 ms control period
CONTROL_PERIOD = 0.001


def integrate(model, q0, qd0, torques, integrator: str, step: float) -> tuple[np.ndarray, float]:
    """Open-loop states (K, 2n) after each control period, and the wall time of the physics."""
    import mujoco

    model.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")
    model.opt.timestep = step
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(model, data)
    substeps = int(round(CONTROL_PERIOD / step))
    n = model.nu
    out = np.zeros((len(torques), 2 * n))
    wall = 0.0
    for k, tau in enumerate(torques):
        data.ctrl[:] = tau
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=substeps)
        wall += time.perf_counter() - start
        out[k, :n], out[k, n:] = data.qpos, data.qvel
    return out, wall


def main(argv: list[str] | None = None) -> int:

    import mujoco

    from impc_bench.sim.robot import load_model, model_file
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs
    from impc_bench.util.files import write_csv

    parser = ArgumentParser(prog="impc-bench check-integrator", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results", help="where integrator_check.csv goes")
    args = parser.parse_args(argv)
    cfg = make_cfg("controller=impc", "duration=8")
    recorded = run_or_stop(cfg, resolve_runs(cfg)[0]).signals
    model = load_model(model_file(cfg.robot.model_path))
    mujoco.mj_setConst(model, mujoco.MjData(model))
    count = 2.0 * np.pi / (cfg.sensor.encoder_counts_per_rev * cfg.sensor.gear_ratio)
    starts = range(0, len(recorded["torque"]) - WINDOW_STEPS + 1, WINDOW_STEPS)
    n = model.nu

    def run(integrator: str, step: float) -> tuple[list[np.ndarray], float]:
        states, wall = [], 0.0
        for s in starts:
            out, w = integrate(model, recorded["q_true"][s], recorded["qd_true"][s],
                               recorded["torque"][s:s + WINDOW_STEPS], integrator, step)
            states.append(out)
            wall += w
        return states, wall

    fine, _ = run(*REFERENCE)
    simulated = len(starts) * WINDOW_STEPS * CONTROL_PERIOD
    rows = []
    for integrator, step in SETTINGS:
        states, wall = run(integrator, step)
        dq = max(np.abs(a[:, :n] - b[:, :n]).max() for a, b in zip(states, fine))
        dqd = max(np.abs(a[:, n:] - b[:, n:]).max() for a, b in zip(states, fine))
        rows.append({"integrator": integrator, "physics_timestep_ms": step * 1e3, "windows": len(starts),
                     "max_position_error_rad": dq, "max_position_error_counts": dq / count,
                     "max_velocity_error_rad_s": dqd, "physics_wall_us_per_ms": 1e6 * wall / (simulated * 1e3)})
        print(f"  {integrator:12s} {step * 1e3:5.2f} ms: max |dq| {dq:.2e} rad ({dq / count:6.2f} counts), "
              f"max |dqd| {dqd:.2e} rad/s, physics {rows[-1]['physics_wall_us_per_ms']:.1f} us per ms", flush=True)
    write_csv(args.results / "integrator_check.csv", pd.DataFrame(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
