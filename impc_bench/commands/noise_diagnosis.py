"""Why IMPC collapses under encoder noise, and whether a shared estimator fixes it.

    impc-bench noise-diagnosis                 # -> results/noise_diagnosis.csv, results/estimator_noise.csv
    impc-bench noise-diagnosis --only paths    # one experiment: paths, gbar, constraints, jerk, estimator

Scenario 1, 10 s, at the presets where the collapse was measured (``DIAGNOSED``: the earlier tuned presets),
noise in counts (sensor.noise_counts). Experiments:
- paths: the noise injected on one path of the controller only, with noise_counts=0 in the plant and the
  noisy encoder reading formed here from the true joint angle (round(q/delta + noise) delta, as the plant
  does). Writing c = the noise-free quantised state (q, qdot) and m = the noisy one, a step receives
  x(k) and the previous x(k-1) that its time-delay estimate differences:
    both : x(k) = m(k),  x(k-1) = m(k-1)                    (the real noise)
    tde  : x(k) = c(k),  x(k-1) = c(k) - (m(k) - m(k-1))    (only the difference, i.e. the TDE, is noisy)
    state: x(k) = m(k),  x(k-1) = m(k) - (c(k) - c(k-1))    (only the level is noisy, its difference clean)
  (IMPC: x(k-1) is the q_prev, qdot_prev block of its parameter vector; TDC: qdot(k-1) of its TDE.)
  The diagnosis tool draws this noise from its own generator seeded from ``seed`` (not the episode's).
- gbar: IMPC's gbar scaled at fixed Q and R; constraints: impc.state_constraints=false;
- jerk: sensor.kalman_jerk swept with sensor.estimator=kalman;
- estimator: noise 0, 0.5, 1, 2 counts x difference / kalman x every controller, seeds 0-2, mean and 95 %
  t-interval (results/estimator_noise.csv).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

from impc_bench.controllers import build_controller
from impc_bench.controllers.impc import IMPC
from impc_bench.controllers.tdc import TDC
from impc_bench.sim.episode import simulate_episode
from impc_bench.sim.plant import ArmPlant, quantise
from impc_bench.study.compose import compose_config
from impc_bench.study.episode import run_or_stop
from impc_bench.study.plan import resolve_runs
from impc_bench.util.arguments import ArgumentParser, describe, positive_float, positive_int, word_list
from impc_bench.util.files import write_csv
from impc_bench.util.paths import work_dir

MODES = ("none", "both", "tde", "state")


class Injector:
    """Forms the noise-free and noisy readings at each step and says what x(k-1) the controller differences."""

    def __init__(self, plant: ArmPlant, counts: float, mode: str, seed: int) -> None:
        self.plant, self.counts, self.mode = plant, counts, mode
        self.rng = np.random.default_rng(10_000 + seed)
        n = plant.n_joints
        self.clean, self.noisy = np.zeros(2 * n), np.zeros(2 * n)
        self.clean_prev, self.noisy_prev = np.zeros(2 * n), np.zeros(2 * n)
        self.started = False

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """(x(k), x(k-1)) the controller is to use."""
        p, n = self.plant, self.plant.n_joints
        self.clean_prev[:], self.noisy_prev[:] = self.clean, self.noisy
        qn = quantise(p.q_true.copy(), p.resolution, np.zeros(n), self.rng.standard_normal(n) * self.counts)
        qc = p.q_meas.copy()
        if not self.started:  # at rest before t = 0
            self.clean_prev[:n], self.noisy_prev[:n], self.started = qc, qn, True
        self.clean[:n], self.clean[n:] = qc, (qc - self.clean_prev[:n]) / p.ts
        self.noisy[:n], self.noisy[n:] = qn, (qn - self.noisy_prev[:n]) / p.ts
        c, m, cp, mp = self.clean, self.noisy, self.clean_prev, self.noisy_prev
        return {"none": (c, cp), "both": (m, mp), "tde": (c, c - (m - mp)), "state": (m, m - (c - cp))}[self.mode]


class InjectedIMPC(IMPC):
    injector: Injector

    def step(self, k, q, qd, u_prev):
        x, prev = self.injector.read()
        n = self.n_joints
        self._p[:2 * n] = prev  # IMPC shifts it into the x(k-1) block
        return super().step(k, x[:n].copy(), x[n:].copy(), u_prev)


class InjectedTDC(TDC):
    injector: Injector

    def step(self, k, q, qd, u_prev):
        x, prev = self.injector.read()
        n = self.n_joints
        self._qd_prev[:] = prev[n:]  # qdot(k-1) of the TDE
        return super().step(k, x[:n].copy(), x[n:].copy(), u_prev)


#: the parameters the collapse was measured at (the paper arm's tuned presets of the Optuna-2.10 search,
#: conf/tuning/tuned.yaml before issue 20's retuning; IMPC gbar 59-99, Q_q 4769, Q_qd 0.33): pinned, so the
#: diagnosis does not move when the presets are retuned. The retuned presets (tuning=tuned, gbar 150-260)
#: degrade far less: the mechanism needs a small gbar (see the gbar sweep below).
DIAGNOSED = ["impc.gbar=[98.64356426864389,67.99901207000097,58.83886030204961]",
             "impc.q_weights=[4769.410559479238,0.3335099042884386,50.0,1.0]",
             "impc.r_weights=[60.02101912657409,27.45059223132423,171.8187942882803]",
             "tdc.gbar=[276.5428955974595,274.01210619643825,197.96979220357483]",
             "tdc.omega_n=32.884639330852785", "tdc.zeta=0.8104834763227393"]


def summary_row(s: dict, **keys) -> dict:
    rms = s["rms_error_true_deg"]
    return {**keys, **{f"rms_true_deg_{j + 1}": v for j, v in enumerate(rms)}, "rms_true_deg_max": max(rms),
            "rms_delta_u_mean": float(np.mean(s["rms_delta_u"])), "slack_steps": s["slack_steps"],
            "qp_failures": s["qp_failures"], "diverged": s["diverged"], "cost_J": s["cost_J"]}


def run(overrides: list[str]) -> dict:
    cfg = compose_config(overrides)
    return run_or_stop(cfg, resolve_runs(cfg)[0]).summary


def injected_run(controller: str, mode: str, counts: float, overrides: list[str]) -> dict:
    """The summary of one episode (sensor.noise_counts=0 in the plant) with ``counts`` of noise on ``mode``'s path."""
    cls = {"impc": InjectedIMPC, "tdc": InjectedTDC}[controller]
    cfg = compose_config([f"controller={controller}", *overrides])
    (spec,) = resolve_runs(cfg)
    plant = ArmPlant(spec.robot, cfg.robot, cfg.sensor, cfg.plant, spec.ts, np.random.default_rng(int(cfg.seed)))
    ctrl = build_controller(cfg, spec, plant.n_joints)
    ctrl.__class__ = cls
    ctrl.injector = Injector(plant, counts, mode, int(cfg.seed))
    return simulate_episode(cfg, spec, plant, ctrl).summary


def paths(base: list[str], counts: float) -> list[dict]:
    rows = []
    for controller in ("impc", "tdc"):
        for mode in MODES:
            s = injected_run(controller, mode, counts, base)
            rows.append(summary_row(s, experiment="paths", controller=controller, level=f"{mode}, {counts:g} counts"))
            print(rows[-1]["experiment"], controller, rows[-1]["level"], f"{rows[-1]['rms_true_deg_max']:.4f}",
                  rows[-1]["slack_steps"], flush=True)
    return rows


def interval_table(frame: pd.DataFrame) -> pd.DataFrame:
    """Per controller, estimator and noise level: runs, divergences, and for each metric over the runs that did
    not diverge the mean and the half-width of its 95 % t-interval (NaN for one run)."""
    from scipy import stats

    metrics = [c for c in frame.columns if c.startswith("rms_true_deg")] + ["rms_delta_u_mean", "cost_J",
                                                                           "slack_steps"]
    rows = []
    for key, group in frame.groupby(["controller", "estimator", "noise_counts"], sort=True):
        ok = group[~group["diverged"].astype(bool)]
        row = dict(zip(["controller", "estimator", "noise_counts"], key), runs=len(group),
                   diverged=int(group["diverged"].sum()))
        for m in metrics:
            values = ok[m].to_numpy(float)
            row[m] = values.mean() if len(values) else float("nan")
            row[f"{m}_ci95"] = (stats.t.ppf(0.975, len(values) - 1) * values.std(ddof=1) / np.sqrt(len(values))
                                if len(values) > 1 else float("nan"))
        rows.append(row)
    return pd.DataFrame(rows)


EXPERIMENTS = ("paths", "gbar", "constraints", "jerk", "estimator")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench noise-diagnosis", description=describe(__doc__))
    parser.add_argument("--duration", type=positive_float, default=10.0)
    parser.add_argument("--seeds", type=positive_int, default=3)
    parser.add_argument("--only", type=word_list(EXPERIMENTS), default=None,
                        help=f"comma-separated, of {','.join(EXPERIMENTS)}")
    parser.add_argument("--results", type=Path, default=work_dir() / "results")
    args = parser.parse_args(argv)
    base = [f"duration={args.duration}", *DIAGNOSED]
    rows: list[dict] = []
    todo = args.only if args.only else list(EXPERIMENTS)

    def add(experiment, controller, level, overrides):
        given = {word.split("=", 1)[0] for word in overrides}  # (an experiment's own value replaces the base's)
        s = run([f"controller={controller}", *[w for w in base if w.split("=", 1)[0] not in given], *overrides])
        rows.append(summary_row(s, experiment=experiment, controller=controller, level=level))
        print(experiment, controller, level, f"{rows[-1]['rms_true_deg_max']:.4f}", s["slack_steps"], flush=True)

    if "paths" in todo:
        rows += paths(base, 1.0)
    if "gbar" in todo:
        gbar = np.array(compose_config(base).impc.gbar)
        for scale in (0.25, 0.5, 1.0, 2.0, 4.0):
            add("gbar", "impc", f"gbar x{scale:g}, 1 count",
                ["sensor.noise_counts=1", f"impc.gbar=[{','.join(f'{g * scale:.6g}' for g in gbar)}]"])
    if "constraints" in todo:
        for counts in (0, 1, 2):
            for on in ("true", "false"):
                add("constraints", "impc", f"state_constraints={on}, {counts} counts",
                    [f"sensor.noise_counts={counts}", f"impc.state_constraints={on}"])
    if "jerk" in todo:
        for jerk in (10, 30, 100, 300, 1000):
            for controller in ("impc", "tdc"):
                add("jerk", controller, f"kalman_jerk={jerk}, 1 count",
                    ["sensor.noise_counts=1", "sensor.estimator=kalman", f"sensor.kalman_jerk={jerk}"])
    args.results.mkdir(parents=True, exist_ok=True)
    if rows:
        write_csv(args.results / "noise_diagnosis.csv", pd.DataFrame(rows))
    if "estimator" in todo:
        runs = []
        for controller in ("impc", "tdc", "tsmc", "ctc"):
            for estimator in ("difference", "kalman"):
                for counts in (0.0, 0.5, 1.0, 2.0):
                    for seed in range(args.seeds if counts > 0 else 1):
                        s = run([f"controller={controller}", *base, f"sensor.estimator={estimator}",
                                 f"sensor.noise_counts={counts}", f"seed={seed}"])
                        runs.append({"controller": controller, "estimator": estimator, "noise_counts": counts,
                                     "seed": seed, **summary_row(s)})
                    print("estimator", controller, estimator, counts,
                          f"{np.mean([r['rms_true_deg_max'] for r in runs[-(args.seeds if counts else 1):]]):.4f}",
                          flush=True)
        frame = pd.DataFrame(runs)
        write_csv(args.results / "estimator_noise_runs.csv", frame)
        write_csv(args.results / "estimator_noise.csv", interval_table(frame))
    return 0


if __name__ == "__main__":
    sys.exit(main())
