"""Issue 27's check of the elastic transmission: with the gear stiffness x1000 the elastic arm's Table II is the
rigid arm's within 5 % (relative, for every quantity: no absolute floor).

Both arms run the same sub-count starts (the convergence study's design, study/convergence.py). One start says
little about TDC's joint 1: its RMS error scatters from start to start by about 10 % at 10 s (5-7 % at 30 s:
4.9 % rigid, 6.6 % elastic over 16 starts, results/elastic_stiff_episodes.csv), because a shift far below one
encoder count changes when the joint sticks and breaks away, and that scatter is chaotic: the rigid and the stiff
arm's values at the same start are uncorrelated (measured: r = -0.03 over 16 starts at 10 s, -0.24 at 30 s), so
pairing does not help. A Table II quantity is therefore the mean over starts, and starts are added in blocks
until the standard error of every quantity's mean, on both arms, is at most a third of the tolerance
(``SE_FRACTION`` x 5 % of the rigid mean), or ``max_starts`` is reached; then a 5 % difference is three standard
errors of each mean, and the verdict is not a coin toss.

The friction must be converged for both arms, and it converges later on the elastic one: MuJoCo's friction loss
lets a joint under a load F below its Coulomb friction creep at a velocity proportional to the time constant and
to F over the inertia its constraint sees (docs/model.md), and on the elastic arm that is the rotor's alone. For
joint 2 the rigid link's inertia is 4.7x its reflected rotor inertia, so at one time constant the elastic arm's
joint-2 friction is about 4.7x softer: at 125 us CTC's joint-2 error differed by 15 % between the arms (0.0036
against 0.0041 deg, 28 standard errors), at 31 us by 2.4 %. The check runs at 31 us (two physics steps).

The starts are placed by the van der Corput sequence (fractions 0, 1/2, 1/4, 3/4, ... of one count on every
joint), so that every prefix of them spreads evenly over the count whatever block the study stops at.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from impc_bench.study.convergence import QUANTITIES, RELATIVE_TOLERANCE, encoder_count

CONTROLLERS = ("impc", "tdc", "tsmc", "ctc")
#: a physics step the x1000 gears' 70 krad/s link resonance allows (RK4: 1.1 rad per step) and near-hard Coulomb
#: friction on both arms (friction_regularization 0.5 at this step: a 31 us time constant, two physics steps)
FINE = ("plant.physics_dt=0.000015625", "plant.friction_regularization=0.5")
#: x1000 the cited gear stiffness of conf/robot/arm3dof_elastic.yaml (Harmonic Drive RSF-14B/11B/8B)
STIFF = ("robot=arm3dof_elastic", "robot.transmission.stiffness=[4.7e6,3.4e6,1e6]")
ARMS = {"rigid": (), "stiff_elastic": STIFF}
#: the standard error each mean is driven below, as a fraction of the tolerance
SE_FRACTION = 1.0 / 3.0


def start_fraction(i: int) -> float:
    """The i-th van der Corput fraction in base 2: 0, 1/2, 1/4, 3/4, 1/8, 5/8, ..."""
    fraction, scale = 0.0, 0.5
    while i:
        if i & 1:
            fraction += scale
        i >>= 1
        scale /= 2.0
    return fraction


def start_offset(cfg: Any, i: int) -> list[float]:
    """The i-th start pose: reference.offset plus ``start_fraction(i)`` of one encoder count on every joint."""
    return (np.asarray(cfg.reference.offset, float) + encoder_count(cfg) * start_fraction(i)).tolist()


def run_start(controller: str, arm: str, i: int, duration: float) -> dict[str, Any]:
    """One episode: the controller at the paper preset on ``arm`` from start i; its Table II quantities."""
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    overrides = [f"controller={controller}", f"duration={duration!r}", *ARMS[arm], *FINE]
    offset = start_offset(make_cfg(*overrides), i)
    cfg = make_cfg(*overrides, f"reference.offset=[{','.join(repr(v) for v in offset)}]")
    summary = run_or_stop(cfg, resolve_runs(cfg)[0]).summary
    row = {"controller": controller, "arm": arm, "start": i, "diverged": bool(summary["diverged"]),
           "cost_J": summary["cost_J"]}
    row.update({f"rms_error_deg_{j}": v for j, v in enumerate(summary["rms_error_deg"], start=1)})
    return row


def resolved(frame: pd.DataFrame) -> bool:
    """Whether one controller's episodes (both arms) pin every quantity's mean to a third of the tolerance."""
    rigid = frame[frame["arm"] == "rigid"]
    for quantity in QUANTITIES:
        target = RELATIVE_TOLERANCE * abs(float(rigid[quantity].mean()))
        for _, group in frame.groupby("arm"):
            if len(group) < 2 or group[quantity].std(ddof=1) / math.sqrt(len(group)) > SE_FRACTION * target:
                return False
    return True


def verdict(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per controller and quantity: both arms' means and standard errors, the relative and absolute
    difference, ``within`` (5 % of the rigid mean, and no episode of either arm diverged: a diverged episode's
    errors are not a Table II number), ``diverged`` (those episodes) and ``resolved`` (the stopping rule met)."""
    rows = []
    for controller, frame in episodes.groupby("controller", sort=False):
        done = resolved(frame)
        diverged = int(frame["diverged"].sum())
        for quantity in QUANTITIES:
            stats = {arm: (float(g[quantity].mean()), float(g[quantity].std(ddof=1) / math.sqrt(len(g))), len(g))
                     for arm, g in frame.groupby("arm")}
            (rigid, se_rigid, starts), (stiff, se_stiff, _) = stats["rigid"], stats["stiff_elastic"]
            difference = abs(stiff - rigid)
            within = difference <= RELATIVE_TOLERANCE * abs(rigid) and not diverged
            rows.append({"controller": controller, "quantity": quantity, "rigid": rigid, "stiff_elastic": stiff,
                         "rigid_se": se_rigid, "stiff_elastic_se": se_stiff, "abs_difference": difference,
                         "relative_difference": difference / abs(rigid), "within": bool(within),
                         "starts": starts, "diverged": diverged, "resolved": done})
    return pd.DataFrame(rows)


def study(controllers: Sequence[str] = CONTROLLERS, duration: float = 30.0, block: int = 4, max_starts: int = 32,
          workers: int = 2, progress: Callable[[str], None] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run both arms block by block (``block`` starts each) until ``resolved`` for each controller or
    ``max_starts``; returns (every episode's row, ``verdict``)."""
    from joblib import Parallel, delayed

    rows: list[dict[str, Any]] = []
    pending = {c: 0 for c in controllers}  # starts run so far, per controller still being refined
    while pending:
        jobs = [(c, arm, i) for c, done in pending.items() for i in range(done, min(done + block, max_starts))
                for arm in ARMS]
        results = Parallel(n_jobs=workers)(delayed(run_start)(c, arm, i, duration) for c, arm, i in jobs) \
            if workers > 1 else [run_start(c, arm, i, duration) for c, arm, i in jobs]
        rows.extend(results)
        frame = pd.DataFrame(rows)
        for controller in list(pending):
            pending[controller] = min(pending[controller] + block, max_starts)
            mine = frame[frame["controller"] == controller]
            if progress is not None:
                means = mine.groupby("arm")["rms_error_deg_1"].mean()
                progress(f"{controller:5s} {pending[controller]:3d} starts: joint-1 RMS rigid {means['rigid']:.4g}, "
                         f"stiff {means['stiff_elastic']:.4g} deg")
            if resolved(mine) or pending[controller] >= max_starts:
                del pending[controller]
    episodes = pd.DataFrame(rows)
    return episodes, verdict(episodes)
