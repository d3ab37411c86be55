"""Verdicts about any controller (issue 28, part 4): a focus controller against every other one and against
the best built-in per metric, from the benchmark's held-out test episodes (results/benchmark/tests.csv).

Every controller runs the same test references, so the comparison is paired: per reference r the log ratio
d_r = log(m_focus,r / m_other,r) of a positive metric m (J, RMS error, RMS du). Its mean over the references
is the verdict's size (exp(mean) the typical ratio: 0.5 = half the other's), with a bootstrap 95 % interval
(``scipy.stats.bootstrap``, BCa, the references resampled) that, taken back through exp, stays positive. Its
two-sided p-value is the bootstrap's own (twice the smaller share of resampled means on either side of 0),
Holm-corrected across the focus controller's table (every metric x opponent x robot x sensing level): a verdict
is "better" or "worse" only where the corrected p is below ``alpha``. With six references a bootstrap resamples
few distinct sets, so the intervals are wide and the p-values coarse; ``interval_width_by_count`` says how the
width falls with the number of references.

Pure functions of a tests table; nothing here runs an episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

#: the positive metrics a claim compares (column of tests.csv -> name in the table)
METRICS = {"cost_J": "J", "rms_error_mean_deg": "RMS error", "rms_delta_u_mean": "RMS du"}
#: the built-in controllers (the "best built-in" of a metric is the best of these but the focus)
BUILT_INS = ("impc", "tdc", "tsmc", "ctc")
RESAMPLES = 9999


def picks(tests: pd.DataFrame) -> pd.DataFrame:
    """The picked trial's test episodes (one row per robot, controller, sensing level and reference)."""
    chosen = tests[tests["pick"].astype(bool)] if "pick" in tests else tests
    return chosen.drop_duplicates(subset=["robot", "controller", "sensing", "reference"])


def log_ratios(chosen: pd.DataFrame, focus: str, other: str, metric: str) -> pd.Series:
    """d_r = log(focus / other) per test reference both ran with a positive, finite value (by reference)."""
    a = chosen[chosen["controller"] == focus].set_index("reference")[metric].astype(float)
    b = chosen[chosen["controller"] == other].set_index("reference")[metric].astype(float)
    both = pd.concat([a, b], axis=1, keys=["a", "b"], join="inner")
    valid = both[(both["a"] > 0) & (both["b"] > 0) & np.isfinite(both["a"]) & np.isfinite(both["b"])]
    return np.log(valid["a"] / valid["b"])


def bootstrap_mean(d: np.ndarray, seed: int = 0, resamples: int = RESAMPLES) -> tuple[float, float, float]:
    """(95 % interval low, high, two-sided p) of the mean of ``d`` by the bootstrap over its elements."""
    from scipy import stats

    d = np.asarray(d, float)
    if len(d) < 2 or np.ptp(d) == 0.0:  # one value, or all equal: no spread to resample
        value = float(d.mean()) if len(d) else float("nan")
        return value, value, (0.0 if len(d) >= 2 and value != 0.0 else 1.0)
    rng = np.random.default_rng(seed)
    result = stats.bootstrap((d,), np.mean, n_resamples=resamples, method="BCa", rng=rng)
    low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
    if not (np.isfinite(low) and np.isfinite(high)):  # BCa degenerate on a tiny sample: the percentile interval
        result = stats.bootstrap((d,), np.mean, n_resamples=resamples, method="percentile",
                                 rng=np.random.default_rng(seed))
        low, high = float(result.confidence_interval.low), float(result.confidence_interval.high)
    means = result.bootstrap_distribution
    p = 2.0 * min(float(np.mean(means <= 0.0)), float(np.mean(means >= 0.0)))
    return low, high, min(1.0, max(p, 1.0 / (resamples + 1)))


def holm(p: Sequence[float]) -> np.ndarray:
    """Holm's step-down adjusted p-values (family-wise error over all of ``p``)."""
    p = np.asarray(p, float)
    order = np.argsort(p)
    adjusted = np.empty_like(p)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, (len(p) - rank) * p[index])
        adjusted[index] = min(1.0, running)
    return adjusted


#: claims.csv's columns (claims_table's rows; an empty table keeps them, so the file is a valid CSV)
COLUMNS = ("robot", "sensing", "metric", "focus", "against", "opponent", "references", "mean_log_ratio", "ratio",
           "ratio_low", "ratio_high", "p", "p_holm", "verdict")


def claims_table(tests: pd.DataFrame, focus: str, alpha: float = 0.05, seed: int = 0,
                 built_ins: Sequence[str] = BUILT_INS) -> pd.DataFrame:
    """One row per robot, sensing level, metric and opponent (every other controller, and the best built-in of
    that metric by its mean): references, the mean log ratio, its ratio and interval (exp), p, Holm's p and
    the verdict. A focus controller absent from ``tests`` is a ValueError naming the ones present."""
    chosen = picks(tests)
    present = sorted(set(chosen["controller"]))
    if focus not in present:
        raise ValueError(f"--focus {focus} is not allowed: expected one of {', '.join(present)} (the controllers "
                         "of these test episodes)")
    rows = []
    for (robot, sensing), group in chosen.groupby(["robot", "sensing"], sort=False):
        if focus not in set(group["controller"]):
            continue
        others = [c for c in dict.fromkeys(group["controller"]) if c != focus]
        for metric, label in METRICS.items():
            opponents = [(c, c) for c in others]
            rivals = [c for c in others if c in built_ins]
            if rivals:  # the best built-in of this metric (its mean over the references)
                means = group[group["controller"].isin(rivals)].groupby("controller")[metric].mean()
                opponents.append((f"best built-in ({means.idxmin()})", str(means.idxmin())))
            for shown, other in opponents:
                d = log_ratios(group, focus, other, metric).to_numpy()
                low, high, p = bootstrap_mean(d, seed) if len(d) else (float("nan"),) * 2 + (1.0,)
                mean = float(d.mean()) if len(d) else float("nan")
                rows.append({"robot": robot, "sensing": sensing, "metric": label, "focus": focus,
                             "against": shown, "opponent": other, "references": len(d), "mean_log_ratio": mean,
                             "ratio": float(np.exp(mean)), "ratio_low": float(np.exp(low)),
                             "ratio_high": float(np.exp(high)), "p": p})
    table = pd.DataFrame(rows)
    if table.empty:
        return pd.DataFrame(columns=list(COLUMNS))
    # the family: each distinct comparison once (a "best built-in" row restates one of the rows beside it)
    key = ["robot", "sensing", "metric", "opponent"]
    family = table.drop_duplicates(subset=key)
    adjusted = pd.Series(holm(family["p"].to_numpy()), index=pd.MultiIndex.from_frame(family[key]))
    table["p_holm"] = [adjusted[tuple(k)] for k in table[key].itertuples(index=False)]
    table["verdict"] = np.where(table["p_holm"] >= alpha, "no significant difference",
                                np.where(table["mean_log_ratio"] < 0, "better", "worse"))
    return table


def claims_markdown(table: pd.DataFrame) -> list[str]:
    """The claims table of one focus controller as Markdown lines (ratios focus/opponent, lower is better)."""
    if table.empty:
        return []
    focus = table["focus"].iloc[0]
    lines = [f"**{focus}** against each controller and the best built-in per metric: the ratio {focus} / "
             "opponent over the paired test references (below 1: lower, i.e. better, for all three metrics), with "
             "its bootstrap 95 % interval; verdicts Holm-corrected over the "
             f"{len(table.drop_duplicates(subset=['robot', 'sensing', 'metric', 'opponent']))} distinct comparisons.",
             "",
             "| robot | sensing | metric | against | refs | ratio [95 % interval] | Holm p | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for row in table.itertuples():
        lines.append(f"| {row.robot} | {row.sensing} | {row.metric} | {row.against} | {row.references} | "
                     f"{row.ratio:.3g} [{row.ratio_low:.3g}, {row.ratio_high:.3g}] | {row.p_holm:.3g} | "
                     f"{row.verdict} |")
    return lines


def interval_width_by_count(tests: pd.DataFrame, focus: str, other: str, metric: str = "cost_J",
                            counts: Sequence[int] = (3, 4, 5, 6), seed: int = 0) -> pd.DataFrame:
    """How the interval's width (on the log scale) falls with the number of references: the mean width over
    every subset size in ``counts`` (random subsets of the references there are, 20 each), per robot and
    sensing level. The protocol's 6 references bound the sizes measured here; 12 or 24 need a protocol that
    tests on more (conf/protocol/)."""
    rng = np.random.default_rng(seed)
    rows = []
    for (robot, sensing), group in picks(tests).groupby(["robot", "sensing"], sort=False):
        d = log_ratios(group, focus, other, metric).to_numpy()
        for count in counts:
            if count > len(d):
                continue
            widths = []
            for _ in range(20 if count < len(d) else 1):
                sample = rng.choice(d, size=count, replace=False)
                low, high, _ = bootstrap_mean(sample, seed, resamples=1999)
                widths.append(high - low)
            rows.append({"robot": robot, "sensing": sensing, "references": count,
                         "log_width": float(np.mean(widths))})
    return pd.DataFrame(rows)
