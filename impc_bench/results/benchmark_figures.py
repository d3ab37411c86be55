"""The benchmark protocol's figure and verdicts (impc-bench benchmark, results/benchmark/), from its tables only."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.results.plots import save  # noqa: E402
from impc_bench.study import protocol as proto  # noqa: E402

COLORS = {"impc": "tab:blue", "tdc": "tab:red", "tsmc": "tab:green", "ctc": "tab:purple"}
METRIC_LABELS = {"rms_error_mean_deg": "RMS error [deg]", "rms_delta_u_mean": "RMS du [N m]", "cost_J": "J (39)",
                 "max_constraint_excess": "max constraint excess", "step_time_p50_us": "step p50 [us]",
                 "step_time_p99_us": "step p99 [us]", "step_time_max_us": "step max [us]"}


def shown(name: str) -> str:
    """A controller's name as tables and plots print it: the paper's acronyms upper-cased, any other (a plugin)
    exactly as given."""
    return name.upper() if name in ("impc", "tdc", "tsmc", "ctc") else str(name)


def benchmark_figure(tests: pd.DataFrame, trials: pd.DataFrame, robot: str, path: Path) -> None:
    """One panel per sensing level: each controller's test-set front (mean over the test references, with the
    95 % interval of both objectives), its pick as a diamond, its training front faint."""
    rows = tests[tests["robot"] == robot]
    levels = list(dict.fromkeys(rows["sensing"]))
    fig, axes = plt.subplots(1, max(len(levels), 1), figsize=(6.2 * max(len(levels), 1), 4.8), squeeze=False)
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, level in zip(axes[0], levels):
        for i, (controller, group) in enumerate(rows[rows["sensing"] == level].groupby("controller", sort=False)):
            color = COLORS.get(controller, palette[(i + 4) % len(palette)])
            stats = []
            for trial, points in group.groupby("trial"):
                x = proto.interval(points["rms_error_mean_deg"].to_numpy())
                y = proto.interval(points["rms_delta_u_mean"].to_numpy())
                stats.append((trial, *x, *y, bool(points["pick"].any())))
            frame = pd.DataFrame(stats, columns=["trial", "x", "xlo", "xhi", "y", "ylo", "yhi", "pick"])
            frame = frame.sort_values("x")
            xerr = np.vstack([frame["x"] - frame["xlo"], frame["xhi"] - frame["x"]]).clip(min=0)
            yerr = np.vstack([frame["y"] - frame["ylo"], frame["yhi"] - frame["y"]]).clip(min=0)
            ax.errorbar(frame["x"], frame["y"], xerr=np.nan_to_num(xerr), yerr=np.nan_to_num(yerr), fmt="o", ms=3,
                        color=color, alpha=0.55, lw=0.7, label=f"{shown(controller)}: test front ({len(frame)})")
            pick = frame[frame["pick"]]
            ax.scatter(pick["x"], pick["y"], marker="D", s=90, color=color, edgecolor="k", zorder=5,
                       label=f"{shown(controller)} pick")
            train = trials[(trials["robot"] == robot) & (trials["controller"] == controller)
                           & trials["pareto"].astype(bool)].sort_values("rms_error_mean_deg")
            ax.plot(train["rms_error_mean_deg"], train["rms_delta_u_mean"], "--", color=color, lw=0.8, alpha=0.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("test RMS error, mean over joints and test references [deg]")
        ax.set_ylabel("test RMS du [N m]")
        ax.set_title(f"{robot}, {level}", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"Benchmark protocol on {robot}: test-set fronts (bars: 95 % intervals over the test references; "
                 "dashed: training fronts)", fontsize=10)
    fig.tight_layout()
    save(fig, path)


def leaderboard_lines(board: pd.DataFrame) -> list[str]:
    """The leaderboard as a Markdown table: per robot and sensing level, each controller's pick."""
    lines = ["| robot | sensing | controller | RMS error [deg] | RMS du [N m] | J | max excess | steps beyond "
             "limits (pos / vel / input, max) | step p99 [us] | deadline misses | train->test J | feasible trials |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, row in board.iterrows():
        beyond = " / ".join(f"{row.get(f'{kind}_excess_fraction_max', np.nan):.1%}" for kind in proto.LIMIT_KINDS)
        lines.append(f"| {row['robot']} | {row['sensing']} | {shown(row['controller'])} | "
                     f"{_cell(row, 'rms_error_mean_deg')} | {_cell(row, 'rms_delta_u_mean')} | "
                     f"{_cell(row, 'cost_J')} | "
                     f"{row['max_constraint_excess_mean']:.3g} | {beyond} | "
                     f"{row.get('step_time_p99_us_mean', np.nan):.3g} | {int(row.get('deadline_misses', 0) or 0)} | "
                     f"{row['cost_J_ratio']:.3g} | {int(row['feasible_trials'])}/{int(row['trials'])} |")
    return lines


def _cell(row: pd.Series, metric: str) -> str:
    mean, lo, hi = row[f"{metric}_mean"], row[f"{metric}_lo"], row[f"{metric}_hi"]
    rank = row.get(f"{metric}_rank", np.nan)
    text = f"{mean:.4g} [{lo:.3g}, {hi:.3g}]" if np.isfinite(lo) else f"{mean:.4g}"
    return text + (f" (#{int(rank)})" if np.isfinite(rank) else "")


def _verdict(imp: pd.Series, metric: str, against: pd.DataFrame, infeasible: Sequence[str] = ()) -> str:
    """Whether IMPC's pick beats every one of ``against`` on ``metric``; ``infeasible``: the compared controllers
    that are not on the board because the failure rule left them no feasible trial (named, never counted as
    beaten: IMPC then wins by feasibility, not by the metric)."""
    absent = f"{', '.join(name.upper() for name in infeasible)}: no feasible trial"
    if against.empty:
        return f"IMPC alone is feasible ({absent})" if infeasible else "–"
    best = all(imp[f"{metric}_mean"] < o[f"{metric}_mean"] for _, o in against.iterrows())
    separate = all(np.isfinite([imp[f"{metric}_hi"], o[f"{metric}_lo"]]).all()
                   and imp[f"{metric}_hi"] < o[f"{metric}_lo"] for _, o in against.iterrows())
    verdict = ("yes, significantly" if separate else "yes, intervals overlap") if best else "**no**"
    return f"{verdict} ({absent})" if infeasible else verdict


def _untested(robot: str, names: tuple[str, ...], untested: set[tuple[str, str]]) -> list[str]:
    """Those of ``names`` that the failure rule left untested on ``robot``."""
    return [name for name in names if (robot, name) in untested]


def claims(board: pd.DataFrame, infeasible: Iterable[tuple[str, str]] = ()) -> list[str]:
    """Per robot and sensing level: do the paper's claims (IMPC: lowest J, smoothest torques, smaller error
    than TDC) survive on the held-out references? Significant where the 95 % intervals are disjoint.
    ``infeasible``: (robot, controller) pairs with no feasible trial (untested.csv), named in the cells whose
    comparison they would be part of."""
    untested = set(infeasible)
    out = ["| robot | sensing | IMPC has the lowest J (vs TDC, TSMC) | IMPC is the smoothest (RMS du; vs TDC, TSMC) | "
           "IMPC tracks better than TDC | and against CTC (model-based, not the paper's): lower J / smoother |",
           "|---|---|---|---|---|---|"]
    for (robot, sensing), group in board.groupby(["robot", "sensing"], sort=False):
        if "impc" not in set(group["controller"]):
            continue
        imp = group[group["controller"] == "impc"].iloc[0]
        paper = group[group["controller"].isin(["tdc", "tsmc"])]  # the paper's claims are against its baselines
        ctc = group[group["controller"] == "ctc"]
        baselines, no_tdc, no_ctc = (_untested(robot, names, untested) for names in (("tdc", "tsmc"), ("tdc",),
                                                                                       ("ctc",)))
        out.append(f"| {robot} | {sensing} | {_verdict(imp, 'cost_J', paper, baselines)} | "
                   f"{_verdict(imp, 'rms_delta_u_mean', paper, baselines)} | "
                   f"{_verdict(imp, 'rms_error_mean_deg', paper[paper['controller'] == 'tdc'], no_tdc)} | "
                   f"{_verdict(imp, 'cost_J', ctc, no_ctc)} / {_verdict(imp, 'rms_delta_u_mean', ctc, no_ctc)} |")
    if len(out) == 2:  # a header without a row says nothing: say why instead
        return ["IMPC is not on the leaderboard (not among the protocol's controllers, or no feasible trial), so the "
                "paper's claims are not examined here; the claims per controller (SUMMARY.md) compare the others."]
    return out


def summary_text(protocol: Any, board: pd.DataFrame, tests: pd.DataFrame, wall_s: float, quick: bool,
                 demand: list[str] | None = None, untested: pd.DataFrame | None = None) -> str:
    """results/benchmark/SUMMARY.md: the protocol, the leaderboard, the claims, the verdict lines; ``demand``:
    the lines of protocol.demand_notes (what the references need beyond a scenario's input limit); ``untested``:
    untested.csv's rows (robot, controller, line): the controllers with no feasible trial (not in the leaderboard)."""
    untested = untested if untested is not None else pd.DataFrame(columns=["robot", "controller", "line"])
    fronts = tests.groupby(["robot", "controller", "sensing", "trial"], as_index=False).mean(numeric_only=True)
    train = ", ".join(r.label for r in protocol.train)
    test = ", ".join(r.label for r in protocol.test)
    lines = [f"# Benchmark protocol `{protocol.name}`{' (quick)' if quick else ''}", "",
             f"Tuned on {train} ({protocol.train_duration:g} s each, {proto.sensing_label(protocol.train_sensing)}; "
             f"{protocol.trials} trials per robot and controller, objectives the mean over the training references); "
             f"ranked on {test} ({protocol.test_duration:g} s each) under "
             f"{', '.join(proto.sensing_label(s) for s in protocol.test_sensing)}; timing={protocol.timing}, failure "
             f"rule limit_rule={protocol.limit_rule}. Means with 95 % intervals over the {len(protocol.test)} test "
             "references (positive quantities: the bootstrap interval of the mean; the others: t); (#k) the rank; "
             f"train->test J the pick's test J over its training J. Wall time {wall_s:.0f} s.", "",
             *leaderboard_lines(board), "",
             *(["Not ranked (no feasible trial under the failure rule, so not tested):", "",
                *[f"- {line}" for line in untested["line"]], ""] if len(untested) else []),
             "Do the paper's claims survive on held-out trajectories and under noise?", "",
             *claims(board, zip(untested["robot"], untested["controller"])), "",
             *[f"- {line}" for line in proto.verdicts(board, fronts)], ""]
    if demand:
        lines += ["What the references need (`demand.csv`: the share of each reference's time at which it is beyond "
                  "each limit of its scenario, the torque by the nominal arm's inverse dynamics):", "",
                  *[f"- {line}" for line in demand], ""]
    return "\n".join(lines)
