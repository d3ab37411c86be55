"""Calibration of a labelled arm to the paper (issue 27, part 4): Optuna (TPE, seeded) over the plant space of
study/plant_space.py, within its bounds, minimising the misfit to the TDC and IMPC rows of Table II (three RMS
errors and J each: the sum of squared log ratios). TSMC is run on every plant but never fitted (its adaptive law
is inferred, docs/model.md): its row is held out, and so is everything else the calibrated arm is judged on.

The result is its own robot, ``robot=arm3dof_calibrated`` (conf/robot/arm3dof_calibrated.yaml, written by
``impc-bench calibrate`` with a provenance header); the default arm stays the physically sourced one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from impc_bench.study import plant_space

FITTED = ("tdc", "impc")
CONTROLLERS = ("impc", "tdc", "tsmc")  # TSMC run for the held-out row and the claims, not fitted


def suggest(trial: Any) -> dict[str, float]:
    """A point of the plant space from an Optuna trial, in each factor's natural units and scale."""
    point = {}
    for factor in plant_space.FACTORS:
        if factor.scale == "log":
            point[factor.name] = trial.suggest_float(factor.name, factor.low, factor.high, log=True)
        elif factor.scale == "int":
            point[factor.name] = float(trial.suggest_int(factor.name, int(factor.low), int(factor.high)))
        elif factor.scale == "choice":
            point[factor.name] = float(trial.suggest_categorical(factor.name, [int(factor.low), int(factor.high)]))
        else:
            point[factor.name] = trial.suggest_float(factor.name, factor.low, factor.high)
    return point


def evaluate(point: Mapping[str, float], duration: float) -> dict[str, Any]:
    """The plant's Table II rows (IMPC, TDC, TSMC), claim margins and misfit parts (plant_space.misfit)."""
    quantities = plant_space.evaluate(point, CONTROLLERS, duration)
    return {**quantities, **{f"misfit_{k}" if k != "misfit" else k: v
                             for k, v in plant_space.misfit(quantities, FITTED).items()}}


def calibrate(trials: int, duration: float, seed: int = 0, workers: int = 1, startup: int = 30,
              progress: Callable[[int, float], None] | None = None) -> pd.DataFrame:
    """Run the search: ``trials`` plants, ``workers`` evaluated at once (asked in batches from one seeded TPE
    sampler, so a rerun with the same seed and workers gives the same trials). One row per trial."""
    import optuna
    from joblib import Parallel, delayed

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup, multivariate=True)
    study = optuna.create_study(direction="minimize", sampler=sampler)
    rows: list[dict[str, Any]] = []
    best = math.inf
    while len(rows) < trials:
        batch = [study.ask() for _ in range(min(max(1, workers), trials - len(rows)))]
        points = [suggest(t) for t in batch]
        results = Parallel(n_jobs=len(points))(delayed(evaluate)(p, duration) for p in points) if len(points) > 1 \
            else [evaluate(points[0], duration)]
        for trial, point, result in zip(batch, points, results):
            value = float(result["misfit"])
            study.tell(trial, value)
            best = min(best, value)
            rows.append({"trial": trial.number, **point, **result})
        if progress is not None:
            progress(len(rows), best)
    return pd.DataFrame(rows)


def best_point(table: pd.DataFrame) -> dict[str, float]:
    row = table.loc[table["misfit"].idxmin()]
    return {name: float(row[name]) for name in plant_space.FACTOR_NAMES}


def near_best(table: pd.DataFrame, factor: float = 2.0) -> pd.DataFrame:
    """The calibration's plants within ``factor`` x the best misfit (part 6: verdicts under plant uncertainty)."""
    return table[table["misfit"] <= factor * table["misfit"].min()]


def claim_shares(plants: pd.DataFrame) -> dict[str, float]:
    """For each claim, the share of ``plants`` on which it holds (margin > 0)."""
    return {c[len("claim_"):]: float((plants[c] > 0).mean()) for c in plants.columns if str(c).startswith("claim_")}


def held_out_claims(point: Mapping[str, float], duration: float) -> dict[str, Any]:
    """Every claim of REPORT's four-column table on the plant of ``point`` (study/claims.py: plant_claims):
    Scenario 1 with IMPC, TDC, TSMC, Scenarios 2-5, Scenario 6 and the Ts sweep with IMPC, ``duration`` each."""
    from impc_bench.study.claims import plant_claims, plant_summary
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    extra = [*plant_space.overrides(point), f"duration={duration!r}"]
    runs: dict[str, Any] = {}
    for controller in CONTROLLERS:
        cfg = make_cfg(f"controller={controller}", "scenario='1'", *extra)
        runs[f"s1_{controller}"] = plant_summary(run_or_stop(cfg, resolve_runs(cfg)[0]).summary)
    for scenario in ("2", "3", "4", "5", "6", "ts_sweep"):
        cfg = make_cfg("controller=impc", f"scenario='{scenario}'", *extra)
        for spec in resolve_runs(cfg):
            key = {"6": f"s6_{spec.variant}", "ts_sweep": f"ts_{spec.variant[2:]}"}.get(scenario, f"s{scenario}")
            runs[key] = plant_summary(run_or_stop(cfg, spec).summary)
    return {f"holds_{k}": v for k, v in plant_claims(runs).items()}


def uncertainty_sample(table: pd.DataFrame, most: int, seed: int = 0) -> pd.DataFrame:
    """The plants within 2x the best misfit that part 6 runs every claim on: all of them when there are at most
    ``most``, else a uniform random sample of ``most`` (seeded; each plant costs 17 episodes), so that the share of
    the sample on which a claim holds estimates its share of all of them (the best ``most`` would not: they are the
    plants closest to the paper's numbers). Sorted by trial."""
    near = near_best(table)
    if len(near) > most:
        rng = np.random.default_rng(seed)
        near = near.iloc[np.sort(rng.choice(len(near), size=most, replace=False))]
    return near.sort_values("trial")


def wilson_interval(holds: int, count: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The 95 % Wilson score interval of a share ``holds`` / ``count`` (binomial sampling; sound at 0 and 1)."""
    if count == 0:
        return (float("nan"), float("nan"))
    share = holds / count
    centre = (share + z * z / (2 * count)) / (1 + z * z / count)
    half = z * np.sqrt(share * (1 - share) / count + z * z / (4 * count * count)) / (1 + z * z / count)
    return (float(max(0.0, centre - half)), float(min(1.0, centre + half)))


def uncertainty(table: pd.DataFrame, duration: float, most: int = 24, workers: int = 1,
                progress: Callable[[int, int], None] | None = None, seed: int = 0) -> pd.DataFrame:
    """Part 6: every claim of the four-column table on the plants of ``uncertainty_sample``; one row per plant
    (its trial, misfit and verdicts)."""
    from joblib import Parallel, delayed

    near = uncertainty_sample(table, most, seed)
    points = [{name: float(row[name]) for name in plant_space.FACTOR_NAMES} for _, row in near.iterrows()]
    rows: list[dict[str, Any]] = []
    for start in range(0, len(points), max(1, workers)):
        chunk = points[start:start + max(1, workers)]
        verdicts = Parallel(n_jobs=len(chunk))(delayed(held_out_claims)(p, duration) for p in chunk) \
            if len(chunk) > 1 else [held_out_claims(chunk[0], duration)]
        for (_, row), result in zip(near.iloc[start:start + len(chunk)].iterrows(), verdicts):
            rows.append({"trial": int(row["trial"]), "misfit": float(row["misfit"]), **result})
        if progress is not None:
            progress(len(rows), len(points))
    return pd.DataFrame(rows)


def robot_yaml(point: Mapping[str, float], table: pd.DataFrame, trials: int, duration: float, seed: int) -> str:
    """conf/robot/arm3dof_calibrated.yaml: the overrides of ``point`` as a robot config, with its provenance."""
    best = table.loc[table["misfit"].idxmin()]
    stiffness = [round(k * point["gear_stiffness"], 3) for k in plant_space.BASE_STIFFNESS]
    lines = ["# @package _global_",
             "# robot=arm3dof_calibrated: a CALIBRATED arm, not a physically sourced one. Written by",
             "# `impc-bench calibrate`",
             f"# (impc_bench/study/calibration.py): Optuna {_optuna_version()} TPE, seed {seed}, {trials} trials, "
             f"{duration:g} s Scenario-1 episodes at",
             "# the paper presets, minimising the sum of squared log ratios to Table II's TDC and IMPC rows (3 RMS + J",
             "# each; TSMC and everything else held out). Bounds (the plant space, impc_bench/study/plant_space.py):"]
    for f in plant_space.FACTORS:
        lines.append(f"#   {f.name}: [{f.low:g}, {f.high:g}] ({f.scale}): {f.why}")
    lines.append("# Fitted values:")
    for f in plant_space.FACTORS:
        lines.append(f"#   {f.name} = {point[f.name]:.6g}")
    lines.append(f"# Misfit {best['misfit']:.4g} (goal <= 1.0); per quantity (squared log ratio, ours vs paper):")
    for controller in FITTED:
        for key, paper in zip(("rms_1", "rms_2", "rms_3", "J"), plant_space.PAPER[controller]):
            ours = best.get(f"{controller}_{key}")
            lines.append(f"#   {controller} {key}: {ours:.4g} vs {paper:g} -> {best[f'misfit_{controller}_{key}']:.3g}")
    lines += ["defaults:", "  - arm3dof_elastic", "robot:", "  name: arm3dof_calibrated",
              f"  coulomb_scale: [{point['coulomb_1']:.6g}, {point['coulomb_2']:.6g}, {point['coulomb_3']:.6g}]",
              f"  viscous_scale: {point['viscous']:.6g}", f"  rotor_inertia_scale: {point['rotor_inertia']:.6g}",
              "  transmission:", f"    stiffness: [{', '.join(f'{k:g}' for k in stiffness)}]",
              "sensor:", f"  encoder_counts_per_rev: {int(point['encoder_counts'])}",
              f"  noise_counts: {point['noise_counts']:.6g}",
              "plant:", f"  current_loop_hz: {point['current_loop_hz']:.6g}",
              f"  io_latency_steps: {int(point['io_latency_steps'])}", ""]
    return "\n".join(lines)


def _optuna_version() -> str:
    import optuna

    return optuna.__version__
