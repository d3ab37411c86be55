"""The paper's Figs. 3-12 and Table II from recorded runs (timeseries.csv and summary.json only).

Each figure is a PNG plus a CSV holding exactly the plotted points: column ``t`` and one column
per plotted line named ``<panel> | <series>`` (empty where a series has no point at that time),
downsampled to at most ~2000 points per series to keep results/ small.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.results.plots import save, tracking_error_deg  # noqa: E402
from impc_bench.util.files import write_csv  # noqa: E402

MAX_POINTS = 2000
PAPER_TABLE2 = {  # Table II (1e-2 deg) and the costs J of eq. (39), Section V-B
    "tdc": [2.38, 1.50, 8.56, 16.2475],
    "tsmc": [1.36, 1.16, 3.05, 16.1185],
    "impc": [1.17, 0.68, 3.93, 3.3716],
}
STYLE = {"IMPC": "tab:blue", "TDC": "tab:red", "TSMC": "tab:green"}


@dataclass
class Run:
    frame: pd.DataFrame
    summary: dict

    @property
    def t(self) -> np.ndarray:
        return self.frame["t"].to_numpy()

    def error_deg(self, joint: int) -> np.ndarray:
        return tracking_error_deg(self.frame, joint)

    def col(self, name: str) -> np.ndarray:
        return self.frame[name].to_numpy()

    @property
    def joints(self) -> range:
        """1..n, the recorded joints (from the CSV's torque columns)."""
        return range(1, sum(1 for c in self.frame.columns if c.startswith("torque_")) + 1)


def load_run(folder: Path) -> Run:
    return Run(pd.read_csv(folder / "timeseries.csv"), json.loads((folder / "summary.json").read_text()))


@dataclass
class Panel:
    ylabel: str
    lines: list[tuple[str, np.ndarray, np.ndarray]] = field(default_factory=list)
    hlines: list[float] = field(default_factory=list)
    reduce: str = "stride"  # or "max": the maximum over each window (timing plots keep their spikes)
    #: limit lines of one series (its run's own limits, from its summary.json), drawn where it is drawn
    limits: dict[str, list[float]] = field(default_factory=dict)

    @property
    def column(self) -> str:
        """The label on one line, as the figure's CSV names the panel's columns."""
        return self.ylabel.replace("\n", ", ")


def _downsample(t: np.ndarray, y: np.ndarray, reduce: str) -> tuple[np.ndarray, np.ndarray]:
    stride = max(1, int(np.ceil(len(t) / MAX_POINTS)))
    if stride == 1:
        return t, y
    if reduce == "max":
        n = len(t) // stride * stride
        return t[:n:stride], y[:n].reshape(-1, stride).max(axis=1)
    return t[::stride], y[::stride]


def _finish(fig: plt.Figure, title: str, path_png: Path, rows: list[pd.Series]) -> None:
    """Title, layout, the PNG, and beside it the CSV of exactly the plotted (downsampled) points."""
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    save(fig, path_png)
    table = pd.concat(rows, axis=1).sort_index()
    table.index.name = "t"
    write_csv(path_png.with_suffix(".csv"), table.reset_index(), float_format="%.6g")


def save_figure(path_png: Path, title: str, panels: list[Panel], ncols: int = 1) -> None:
    nrows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.5 * ncols, 2.1 * nrows + 0.8), sharex=True, squeeze=False)
    rows = []
    # one colour per series label across all panels; the reference is drawn thin and black
    labels = list(dict.fromkeys(label for panel in panels for label, _, _ in panel.lines if label != "reference"))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {label: STYLE.get(label, palette[i % len(palette)]) for i, label in enumerate(labels)}
    flat = list(axes.T.ravel() if ncols > 1 else axes.ravel())
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    for ax, panel in zip(flat, panels):
        for label, t, y in panel.lines:
            td, yd = _downsample(t, y, panel.reduce)
            if label == "reference":
                ax.plot(td, yd, lw=0.7, ls="-.", color="k", label=label)
            else:
                ax.plot(td, yd, lw=0.8, label=label, color=colors[label])
            rows.append(pd.Series(yd, index=np.round(td, 9), name=f"{panel.column} | {label}"))
        for h in panel.hlines:
            ax.axhline(h, color="k", ls="--", lw=0.8)
        for label, values in panel.limits.items():
            for h in values:
                ax.axhline(h, color=colors.get(label, "k"), ls="--", lw=0.8)
        ax.set_ylabel(panel.ylabel, fontsize=9)
        ax.grid(alpha=0.3)
        if len(panel.lines) > 1:
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    if len(panels) < len(flat):  # the last visible panel of a short column carries the x label too
        flat[len(panels) - 1].set_xlabel("time [s]")
        flat[len(panels) - 1].tick_params(labelbottom=True)
    _finish(fig, title, path_png, rows)


def save_split_figure(path_png: Path, title: str, panels: list[Panel]) -> None:
    """Like ``save_figure``, but each series of a panel gets its own column (y shared along the row),
    so that no trace (a chattering one, say) can cover another. Same CSV as ``save_figure``."""
    series = list(dict.fromkeys(label for panel in panels for label, _, _ in panel.lines if label != "reference"))
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {label: STYLE.get(label, palette[i % len(palette)]) for i, label in enumerate(series)}
    fig, axes = plt.subplots(len(panels), len(series), figsize=(3.6 * len(series) + 1.0, 2.0 * len(panels) + 0.9),
                             sharex=True, sharey="row", squeeze=False)
    rows = []
    for r, panel in enumerate(panels):
        for label, t, y in panel.lines:
            td, yd = _downsample(t, y, panel.reduce)
            rows.append(pd.Series(yd, index=np.round(td, 9), name=f"{panel.column} | {label}"))
            targets = range(len(series)) if label == "reference" else [series.index(label)]
            for c in targets:
                ax = axes[r, c]
                if label == "reference":
                    ax.plot(td, yd, lw=0.7, ls="-.", color="k")
                else:
                    ax.plot(td, yd, lw=0.7, color=colors[label])
        for c in range(len(series)):
            ax = axes[r, c]
            for h in panel.hlines + panel.limits.get(series[c], []):
                ax.axhline(h, color="k", ls="--", lw=0.8)
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(series[c], fontsize=10, color=colors[series[c]])
        axes[r, 0].set_ylabel(panel.ylabel, fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    _finish(fig, title, path_png, rows)


def _errors(runs: dict[str, Run], joints=None) -> list[Panel]:
    joints = next(iter(runs.values())).joints if joints is None else joints
    return [Panel(f"joint {j} error [deg]", [(k, r.t, r.error_deg(j)) for k, r in runs.items()]) for j in joints]


def _limit_lines(runs: dict[str, Run], kind: str, joint: int, scale: float = 1.0) -> dict[str, list[float]]:
    """Each run's own limit of ``kind`` on ``joint`` (1-based) as +-lines, from its summary.json."""
    lines = {}
    for name, run in runs.items():
        limits = run.summary.get("limits", {}).get(kind)
        if limits:
            value = scale * float(limits[joint - 1])
            lines[name] = [value, -value]
    return lines


def _torques(runs: dict[str, Run]) -> list[Panel]:
    return [Panel(f"joint {j} torque [N m]", [(k, r.t, r.col(f"torque_{j}")) for k, r in runs.items()],
                  limits=_limit_lines(runs, "torque", j)) for j in next(iter(runs.values())).joints]


def build_figures(root: Path, out: Path) -> dict[str, Run]:
    """Read the reproduce runs below ``root`` and write Figs. 3-12 into ``out``. Returns the runs."""
    r: dict[str, Run] = {}
    for key, folder in {
        "s1_impc": "scenario_1/impc", "s1_tdc": "scenario_1/tdc", "s1_tsmc": "scenario_1/tsmc",
        "s2": "scenario_2", "s3": "scenario_3", "s4": "scenario_4", "s5": "scenario_5",
        **{f"s6_s{s}_N{n}": f"scenario_6/s{s}_N{n}/impc" for s in (1, 3) for n in (8, 12, 15)},
        **{f"ts_{t}": f"scenario_ts_sweep/ts{t}/impc" for t in ("0.001", "0.005", "0.01", "0.02")},
    }.items():
        r[key] = load_run(root / folder)
    if (root / "ctc" / "summary.json").is_file():  # the computed-torque reference (not the paper's)
        r["s1_ctc"] = load_run(root / "ctc")
    for controller in ("impc", "tdc", "tsmc", "ctc"):  # Scenario 1 at the tuned presets (tuning=tuned)
        if (root / "tuned" / controller / "summary.json").is_file():
            r[f"s1_tuned_{controller}"] = load_run(root / "tuned" / controller)
    if (root / "timing" / "summary.json").is_file():
        r["timing"] = load_run(root / "timing")  # Scenario 1 IMPC alone, run serially for clean timings
    out.mkdir(parents=True, exist_ok=True)
    s1 = {"IMPC": r["s1_impc"], "TDC": r["s1_tdc"], "TSMC": r["s1_tsmc"]}
    save_split_figure(out / "fig03_s1_tracking_errors.png", "Fig. 3 — Scenario 1: tracking errors (paper presets)",
                      _errors(s1))
    save_split_figure(out / "fig04_s1_torques.png", "Fig. 4 — Scenario 1: torques (paper presets; dashed: 4 N m, "
                      "IMPC's input limit; the hardware limit is 5 N m)", _torques(s1))
    if all(f"s1_tuned_{c}" in r for c in ("impc", "tdc", "tsmc")):
        tuned = {"IMPC": r["s1_tuned_impc"], "TDC": r["s1_tuned_tdc"], "TSMC": r["s1_tuned_tsmc"]}
        save_split_figure(out / "fig03t_s1_tuned_tracking_errors.png",
                          "Fig. 3 at the tuned presets — Scenario 1: tracking errors", _errors(tuned))
        save_split_figure(out / "fig04t_s1_tuned_torques.png", "Fig. 4 at the tuned presets — Scenario 1: torques",
                          _torques(tuned))
    clock = r.get("timing", r["s1_impc"])
    # (two-line labels: one line of each is as tall as its panel and ran into the other's)
    timing = [Panel("step time [us]\nmax of each window",
                    [("IMPC", clock.t, clock.col("controller_time_us"))], [1000.0, 200.0], "max"),
              Panel("step time [us]\nevenly sampled steps",
                    [("IMPC", clock.t, clock.col("controller_time_us"))], [200.0])]
    save_figure(out / "fig05_s1_computing_time.png", "Fig. 5 — Scenario 1: IMPC computing time per step "
                "(lines: 1 ms period, 0.2 ms)", timing)

    def limited(key: str, name: str, signal: str | None, scale: float, unit: str, fig: str, title: str) -> None:
        """Scenario ``name`` beside Scenario 1; every limit line is the run's own (its summary.json)."""
        pair = {"S1": r["s1_impc"], name: r[key]}
        panels = _errors(pair)
        if signal:
            ref = [("reference", pair["S1"].t, np.degrees(pair["S1"].col(f"{signal.replace('meas', 'ref')}_3")))]
            lines = [(k, v.t, scale * v.col(f"{signal}_3")) for k, v in pair.items()]
            kind = "position" if signal == "q_meas" else "velocity"
            panels.append(Panel(f"joint 3 {unit}", ref + lines, limits=_limit_lines(pair, kind, 3, scale)))
        panels += _torques(pair)
        save_split_figure(out / fig, title, panels)

    deg = float(np.degrees(1.0))
    limited("s2", "S2", None, 1, "", "fig06_s2_input_limit.png",
            "Fig. 6 — Scenario 2 (2 N m) vs Scenario 1: tracking errors and torques")
    limited("s3", "S3", "q_meas", deg, "position [deg]", "fig07_s3_position_limit.png",
            "Fig. 7 — Scenario 3 (1.1 rad) vs Scenario 1: errors, joint-3 position, torques")
    limited("s4", "S4", "qd_meas", deg, "velocity [deg/s]", "fig08_s4_velocity_limit.png",
            "Fig. 8 — Scenario 4 (0.8 rad/s) vs Scenario 1: errors, joint-3 velocity, torques")
    limited("s5", "S5", "q_meas", deg, "position [deg]", "fig09_s5_position_input_limit.png",
            "Fig. 9 — Scenario 5 (1.1 rad, 2 N m) vs Scenario 1: errors, joint-3 position, torques")

    s6_1 = {f"N={n}": r[f"s6_s1_N{n}"] for n in (8, 12, 15)}
    save_split_figure(out / "fig10_s6_s1_horizons.png", "Fig. 10 — Scenario 6: Scenario 1 with N = 8, 12, 15",
                      _errors(s6_1))
    s6_3 = {f"N={n}": r[f"s6_s3_N{n}"] for n in (8, 12, 15)}
    ref3 = r["s6_s3_N15"]
    position = Panel("joint 3 position [deg]", [("reference", ref3.t, np.degrees(ref3.col("q_ref_3")))]
                     + [(k, v.t, np.degrees(v.col("q_meas_3"))) for k, v in s6_3.items()],
                     limits=_limit_lines(s6_3, "position", 3, deg))
    save_split_figure(out / "fig11_s6_s3_horizons.png", "Fig. 11 — Scenario 6: Scenario 3 with N = 8, 12, 15",
                      _errors(s6_3) + [position])
    sweep = {f"Ts={t} s": r[f"ts_{t}"] for t in ("0.001", "0.005", "0.01", "0.02")}
    save_figure(out / "fig12_ts_sweep_joint1.png", "Fig. 12 — Scenario 1, IMPC: joint-1 tracking error vs Ts",
                [Panel(f"joint 1 error [deg], {k}", [(k, v.t, v.error_deg(1))]) for k, v in sweep.items()])
    return r


def table2(runs: dict[str, Run]) -> pd.DataFrame:
    """Table II and J of eq. (39): ours beside the paper's."""
    rows = []
    for i, quantity in enumerate(["rms_error_joint1_1e-2deg", "rms_error_joint2_1e-2deg",
                                  "rms_error_joint3_1e-2deg", "cost_J"]):
        row = {"quantity": quantity}
        for name in ("tdc", "tsmc", "impc"):
            s = runs[f"s1_{name}"].summary
            ours = s["cost_J"] if i == 3 else 100.0 * s["rms_error_deg"][i]
            row[name.upper()] = round(ours, 4)
            row[f"{name.upper()}_paper"] = PAPER_TABLE2[name][i]
        if "s1_ctc" in runs:  # computed torque with the nominal model: not in the paper (no paper column)
            s = runs["s1_ctc"].summary
            row["CTC_not_in_paper"] = round(s["cost_J"] if i == 3 else 100.0 * s["rms_error_deg"][i], 4)
        rows.append(row)
    return pd.DataFrame(rows)


def pareto_figure(table: pd.DataFrame, path_png: Path, robot: str | None = None) -> None:
    """Fig. 13 (one per robot): every tuning trial, RMS error against RMS du, one colour per controller:
    infeasible trials as crosses, feasible ones as dots, the feasible Pareto front as a line, the
    configured (paper) preset on the trials' episode as a star and the tuned pick (lowest J on the front)
    as a diamond."""
    from impc_bench.study.tuning import pick

    fig, ax = plt.subplots(figsize=(8.0, 5.6))
    x_col, y_col = "rms_error_mean_deg", "rms_delta_u_mean"
    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # (rows merged from an older pareto.csv may lack a flag: NaN counts as false, not as bool(nan) = True)
    feasible_col = table["feasible"].eq(True) if "feasible" in table else table["rejected"].isna()
    for i, controller in enumerate(dict.fromkeys(table["controller"])):
        rows = table[table["controller"] == controller]
        color = STYLE.get(str(controller).upper(), palette[(i + 3) % len(palette)])
        name = str(controller).upper() if controller in ("tdc", "tsmc", "impc", "ctc") else str(controller)
        trials = rows[rows["source"] == "search"]
        good = trials[feasible_col.loc[trials.index]]
        bad = trials.drop(good.index)
        ax.scatter(bad[x_col], bad[y_col], marker="x", s=12, color=color, alpha=0.25, lw=0.8)
        ax.scatter(good[x_col], good[y_col], s=12, color=color, alpha=0.5,
                   label=f"{name}: {len(good)} feasible / {len(trials)} trials")
        front = good[good["pareto"].eq(True)].sort_values(x_col)
        ax.plot(front[x_col], front[y_col], "-o", ms=3.5, color=color, lw=1.3)
        paper = rows[rows["source"] == "paper"]
        ax.scatter(paper[x_col], paper[y_col], marker="*", s=220, color=color, edgecolor="k", zorder=5,
                   label=f"{name} configured preset" + (" (infeasible)" if paper["rejected"].notna().any() else ""))
        if len(front):
            chosen = pick(trials)
            ax.scatter([chosen[x_col]], [chosen[y_col]], marker="D", s=90, color=color, edgecolor="k", zorder=6,
                       label=f"{name} tuned pick (J {chosen['cost_J']:.3g})")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("RMS tracking error, mean over joints [deg]")
    ax.set_ylabel("RMS torque increment du, mean over joints [N m]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="best")
    duration = table["duration"].dropna()
    episode = f"{duration.iloc[0]:g} s" if len(duration) else "?"
    where = f" on {robot}" if robot else ""
    ax.set_title(f"Fig. 13 — equal-budget tuning{where}, Scenario 1 ({episode} episodes): Pareto fronts\n"
                 "x: infeasible trial (diverged, failed, or > 1 % of steps at the torque limit)", fontsize=10)
    fig.tight_layout()
    save(fig, path_png)
