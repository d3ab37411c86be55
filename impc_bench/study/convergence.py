"""Numerical convergence of the plant (issue 27, part 1): every Table II quantity over physics steps and
friction regularisations, against the finest setting.

The closed loop with quantised encoders is sensitive to its initial condition: a difference far below one
encoder count changes when a joint sticks and breaks away, and with it TDC's joint-1 RMS error by several per
cent (measured: 5-6 % standard deviation at every setting). One episode per setting would therefore compare
noise with noise. Each setting runs ``starts`` episodes whose start pose is shifted by a fraction of one
encoder count (``i / starts`` of a count on every joint, i = 0 .. starts-1: the same experiment as far as any
sensor can tell), and a quantity is the mean over them, with its standard deviation beside it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

#: the Table II quantities, per controller: RMS error per joint (deg) and J of eq. (39)
QUANTITIES = ("rms_error_deg_1", "rms_error_deg_2", "rms_error_deg_3", "cost_J")
PHYSICS_DTS = (0.001, 0.0005, 0.00025, 0.000125)  # s
REGULARIZATIONS = (1.0, 0.5, 0.25)
CONTROLLERS = ("impc", "tdc", "tsmc", "ctc")
#: (the finest: 0.125 ms x 0.25, a friction time constant of one physics step, 0.125 ms)
#: the acceptance tolerance: relative to the finest setting, or absolute for RMS errors in degrees
RELATIVE_TOLERANCE = 0.05
ABSOLUTE_TOLERANCE_DEG = 0.002


@dataclass(frozen=True)
class Setting:
    physics_dt: float
    friction_regularization: float

    @property
    def overrides(self) -> list[str]:
        return [f"plant.physics_dt={self.physics_dt!r}",
                f"plant.friction_regularization={self.friction_regularization!r}"]


def encoder_count(cfg: Any) -> np.ndarray:
    """One encoder count per joint [rad, joint side]: 2 pi / (counts per revolution x gear ratio)."""
    from impc_bench.config import per_joint

    n = len(cfg.reference.offset)
    counts = np.array(per_joint("sensor.encoder_counts_per_rev", cfg.sensor.encoder_counts_per_rev, n, integer=True))
    gears = np.array(per_joint("sensor.gear_ratio", cfg.sensor.gear_ratio, n))
    return 2.0 * math.pi / (counts * gears)


def start_offsets(cfg: Any, starts: int) -> list[list[float]]:
    """The start poses of one setting's episodes: reference.offset plus i/starts of one encoder count per joint."""
    count = encoder_count(cfg)
    base = np.asarray(cfg.reference.offset, float)
    return [(base + count * i / starts).tolist() for i in range(starts)]


def run_setting(controller: str, setting: Setting, duration: float, starts: int,
                extra: Sequence[str] = ()) -> tuple[pd.DataFrame, float]:
    """One controller at one setting: a row per start (the quantities), and the wall time per simulated second."""
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    base = make_cfg(f"controller={controller}", f"duration={duration!r}", *setting.overrides, *extra)
    rows, wall = [], 0.0
    for i, offset in enumerate(start_offsets(base, starts)):
        cfg = make_cfg(f"controller={controller}", f"duration={duration!r}", *setting.overrides, *extra,
                       f"reference.offset=[{','.join(repr(v) for v in offset)}]")
        began = time.perf_counter()
        summary = run_or_stop(cfg, resolve_runs(cfg)[0]).summary
        wall += time.perf_counter() - began
        row = {"start": i, "diverged": bool(summary["diverged"]), "cost_J": summary["cost_J"]}
        row.update({f"rms_error_deg_{j}": v for j, v in enumerate(summary["rms_error_deg"], start=1)})
        rows.append(row)
    return pd.DataFrame(rows), wall / (starts * duration)


def _run_all(jobs: list[tuple[str, Setting]], duration: float, starts: int, extra: Sequence[str],
             workers: int) -> dict[tuple[str, Setting], tuple[pd.DataFrame, float]]:
    """Every (controller, setting) of the study, ``workers`` at a time (joblib processes)."""
    if workers <= 1:
        return {job: run_setting(job[0], job[1], duration, starts, extra) for job in jobs}
    from joblib import Parallel, delayed

    results = Parallel(n_jobs=workers)(delayed(run_setting)(c, s, duration, starts, extra) for c, s in jobs)
    return dict(zip(jobs, results))


def study(controllers: Sequence[str] = CONTROLLERS, physics_dts: Sequence[float] = PHYSICS_DTS,
          regularizations: Sequence[float] = REGULARIZATIONS, duration: float = 30.0, starts: int = 5,
          extra: Sequence[str] = (), progress: Callable[[str], None] | None = None,
          workers: int = 1) -> pd.DataFrame:
    """results/convergence.csv: one row per controller x setting x quantity with the mean and standard deviation
    over the starts, the finest setting's mean, the difference to it and whether it is within tolerance."""
    from impc_bench.config import PlantConfig
    from impc_bench.sim.plant import friction_time_constant

    default = Setting(PlantConfig.physics_dt, PlantConfig.friction_regularization)
    settings = [Setting(dt, r) for dt in physics_dts for r in regularizations]
    finest = min(settings, key=lambda s: (friction_time_constant(s.physics_dt, s.friction_regularization),
                                          s.physics_dt))
    rows = []
    jobs = [(controller, setting) for controller in controllers for setting in settings]
    done = _run_all(jobs, duration, starts, extra, workers)
    for controller in controllers:
        means: dict[Setting, pd.Series] = {}
        for setting in settings:
            frame, cost = done[(controller, setting)]
            means[setting] = frame[list(QUANTITIES)].mean()
            for quantity in QUANTITIES:
                rows.append({"controller": controller, "physics_dt_ms": setting.physics_dt * 1e3,
                             "friction_regularization": setting.friction_regularization,
                             "friction_time_constant_ms": 1e3 * friction_time_constant(
                                 setting.physics_dt, setting.friction_regularization),
                             "default": setting == default, "finest": setting == finest,
                             "quantity": quantity, "mean": float(frame[quantity].mean()),
                             "std": float(frame[quantity].std(ddof=1)) if len(frame) > 1 else math.nan,
                             "starts": len(frame), "diverged": int(frame["diverged"].sum()),
                             "wall_s_per_simulated_s": cost})
            if progress is not None:
                factor = setting.friction_regularization
                progress(f"{controller:5s} dt {setting.physics_dt * 1e3:6.3f} ms  x{factor:<5g}"
                         + "  ".join(f"{q} {means[setting][q]:.4g}" for q in QUANTITIES)
                         + f"  ({cost:.3f} s per simulated s)")
    table = pd.DataFrame(rows)
    return with_differences(table)


def with_differences(table: pd.DataFrame) -> pd.DataFrame:
    """Add the finest setting's mean per controller and quantity, the relative and absolute difference to it
    and ``within``: relative <= 5 % or, for an RMS error, absolute <= 0.002 deg."""
    table = table.copy()
    finest = table[table["finest"]].set_index(["controller", "quantity"])["mean"]
    reference = [finest.get((c, q), math.nan) for c, q in zip(table["controller"], table["quantity"])]
    table["finest_mean"] = reference
    table["abs_difference"] = (table["mean"] - table["finest_mean"]).abs()
    table["rel_difference"] = table["abs_difference"] / table["finest_mean"].abs()
    is_rms = table["quantity"].str.startswith("rms_error_deg")
    absolute_ok = is_rms & (table["abs_difference"] <= ABSOLUTE_TOLERANCE_DEG)
    table["within"] = (table["rel_difference"] <= RELATIVE_TOLERANCE) | absolute_ok
    return table


def default_verdict(table: pd.DataFrame) -> pd.DataFrame:
    """The default setting's rows: every quantity of every controller, within tolerance of the finest or not."""
    return table[table["default"]][["controller", "quantity", "mean", "finest_mean", "rel_difference",
                                     "abs_difference", "within"]]
