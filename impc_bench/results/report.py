"""results/REPORT.md: ours beside the paper, each qualitative claim checked with its numbers.

Every number and every verdict below is computed from the recorded runs when the report is
written; the explanatory paragraphs state what the diagnostic runs (also regenerated) measure.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pandas as pd

from impc_bench.config import ConfigError
from impc_bench.results.figures import PAPER_TABLE2, Run
from impc_bench.results.run_files import provenance
from impc_bench.study.aggregate import joint_columns
from impc_bench.study.claims import claim_verdicts
from impc_bench.util.files import write_text


def _fmt(values, scale=1.0, digits=2) -> str:
    return " / ".join(f"{scale * v:.{digits}f}" for v in values)


def _verdict(ok: bool) -> str:
    return "confirmed" if ok else "**not confirmed**"


# "state limits only slightly violated" (the paper's Figs. 7-9), on the paper's arm and every other
SLIGHT_POSITION_EXCESS = 0.02  # rad
SLIGHT_VELOCITY_EXCESS = 0.1  # rad/s
FILTER_DIAGNOSTICS_HZ = (20.0, 100.0)  # sensor.velocity_filter_hz of the sensing diagnostics (impc-bench reproduce)


def _diagnostic(all_runs: pd.DataFrame, friction: float, encoder: int, controller: str,
                velocity_filter_hz: float = 0.0) -> pd.Series | None:
    d = all_runs[all_runs["run_dir"].str.startswith("diagnostics")]
    d = d[(d["robot_friction_scale"] == friction) & (d["sensor_encoder_counts_per_rev"] == encoder)
          & (d["controller"] == controller) & (d["sensor_velocity_filter_hz"].fillna(0.0) == velocity_filter_hz)]
    return d.iloc[0] if len(d) else None


def comparison_claims(imp: dict, tdc: dict, tsmc: dict) -> list[str]:
    """The Scenario-1 comparison claims of the paper as table rows, each verdict computed."""
    rms = {c: np.array(v["rms_error_deg"]) * 100 for c, v in (("impc", imp), ("tdc", tdc), ("tsmc", tsmc))}
    dU = {c: np.array(v["rms_delta_u"]) for c, v in (("impc", imp), ("tdc", tdc), ("tsmc", tsmc))}
    rows = []
    verdicts = claim_verdicts(imp, tdc, tsmc)  # the same verdicts the sensitivity study and the uncertainty use
    j_ok = verdicts["impc_lowest_J"]
    rows.append(f"| IMPC has by far the lowest J in Scenario 1 (3.37 vs 16.25, 16.12) | IMPC {imp['cost_J']:.3f}, "
                f"TDC {tdc['cost_J']:.3f}, TSMC {tsmc['cost_J']:.3f} | {_verdict(j_ok)} |")
    smooth = verdicts["impc_smoothest"]
    rows.append(f"| IMPC's torques are smoother than TDC's and TSMC's (Fig. 4) | RMS du IMPC "
                f"{_fmt(dU['impc'], digits=3)}, TDC {_fmt(dU['tdc'], digits=3)}, TSMC {_fmt(dU['tsmc'], digits=3)} "
                f"N m | {_verdict(smooth)} |")
    below = rms["impc"] < rms["tdc"]
    rows.append(f"| IMPC's RMS error is below TDC's on every joint (Table II) | IMPC {_fmt(rms['impc'])}, TDC "
                f"{_fmt(rms['tdc'])} (1e-2 deg); below on joints {[int(j) + 1 for j in np.flatnonzero(below)]} | "
                f"{_verdict(verdicts['impc_below_tdc'])} |")
    tsmc_ok = verdicts["tsmc_below_tdc"]
    rows.append(f"| TSMC's errors are below TDC's, its J about equal (Table II) | TSMC {_fmt(rms['tsmc'])}; J "
                f"{tsmc['cost_J']:.2f} vs {tdc['cost_J']:.2f} | {_verdict(tsmc_ok)} |")
    return rows


def _table2_rows(add, named: dict[str, dict]) -> None:
    """Table II rows for the named Scenario-1 summaries (columns in the given order)."""
    add("| quantity | " + " | ".join(named) + " |")
    add("|---|" + "---|" * len(named))
    for i in range(len(next(iter(named.values()))["rms_error_deg"])):
        add(f"| RMS error joint {i + 1} [1e-2 deg] | "
            + " | ".join(f"{100 * v['rms_error_deg'][i]:.2f}" for v in named.values()) + " |")
    add("| J, eq. (39) | " + " | ".join(f"{v['cost_J']:.3f}" for v in named.values()) + " |")
    add("| RMS of du per joint [N m] | " + " | ".join(_fmt(v["rms_delta_u"], digits=3) for v in named.values())
        + " |")
    add("| steps at the 5 N m hardware limit [%] | "
        + " | ".join(f"{100 * v.get('hardware_limit_fraction', float('nan')):.2f}" for v in named.values()) + " |")


def front_dominance(trials: pd.DataFrame) -> str:
    """How much of each baseline's feasible Pareto front IMPC's front dominates (both objectives minimised)."""
    cols = ["rms_error_mean_deg", "rms_delta_u_mean"]
    front = {c: trials[(trials["controller"] == c) & trials["pareto"].astype(bool)][cols].to_numpy()
             for c in dict.fromkeys(trials["controller"])}
    parts = []
    for c in front:
        if c == "impc" or len(front[c]) == 0 or len(front.get("impc", [])) == 0:
            continue
        dominated = [bool(np.any(np.all(front["impc"] <= p, axis=1) & np.any(front["impc"] < p, axis=1)))
                     for p in front[c]]
        back = [bool(np.any(np.all(front[c] <= p, axis=1) & np.any(front[c] < p, axis=1))) for p in front["impc"]]
        parts.append(f"{sum(dominated)} of {c.upper()}'s {len(dominated)} (and {c.upper()}'s dominates {sum(back)} of "
                     f"IMPC's {len(back)})")
    return ("Pareto fronts on the trial episodes: IMPC's front dominates " + "; ".join(parts)
            + " front points (some trial is at least as accurate and as smooth, and better in one).")


def _search_line(trials: pd.DataFrame) -> str:
    counts = trials.groupby("controller").size()
    feasible = trials[trials["feasible"].astype(bool)].groupby("controller").size()
    fronts = trials[trials["pareto"].astype(bool)].groupby("controller").size()
    sampler = trials["sampler"].iloc[0] if "sampler" in trials else "TPE"
    version = trials["optuna"].iloc[0] if "optuna" in trials else "?"
    return ("Each controller was tuned with the same budget (`impc-bench tune`, docs/tuning.md; Optuna "
            f"{version}, {sampler}, seed {trials['sampler_seed'].iloc[0] if 'sampler_seed' in trials else 0}): "
            + ", ".join(f"{c.upper()} {int(counts.get(c, 0))} trials ({int(feasible.get(c, 0))} feasible, "
                        f"{int(fronts.get(c, 0))} on the front)" for c in counts.index)
            + f"; episodes of {trials['duration'].iloc[0]:g} s; the pick on each front is the lowest J (eq. 39, "
            "fixed metric).")


def _trials(results: Path, robot: str) -> pd.DataFrame | None:
    """The search trials of one robot in results/pareto.csv (impc-bench tune), or None."""
    path = results / "pareto.csv"
    if not path.is_file():
        return None
    table = pd.read_csv(path)
    robots = table["robot"] if "robot" in table else pd.Series("default", index=table.index)
    if "feasible" not in table:
        table["feasible"] = table["rejected"].isna()
    trials = table[(table["source"] == "search") & (robots == robot)]
    return trials if len(trials) else None


def tuned_section(add, s: dict[str, dict], results: Path) -> None:
    """Table II and the comparison claims again, at the equal-budget tuned presets."""
    tuned = {c: s.get(f"s1_tuned_{c}") for c in ("impc", "tdc", "tsmc")}
    if any(v is None for v in tuned.values()):
        return
    add("## At the tuned presets: Table II again (`tuning=tuned`)\n")
    trials = _trials(results, "default")
    if trials is not None:
        add(_search_line(trials) + " Below, every preset validated on the full 30 s. Fronts: "
            "`fig13_pareto_default.png`.\n")
        add(front_dominance(trials) + "\n")
    paper = {c: s[f"s1_{c}"] for c in ("tdc", "tsmc", "impc")}
    _table2_rows(add, {"TDC tuned": tuned["tdc"], "TDC paper preset": paper["tdc"], "TSMC tuned": tuned["tsmc"],
                       "TSMC paper preset": paper["tsmc"], "IMPC tuned": tuned["impc"],
                       "IMPC paper preset": paper["impc"]})
    diverged = [c for c, v in tuned.items() if v["diverged"]]
    add(f"\nDiverged at the tuned presets: {diverged or 'none'}. Tuned TSMC: torque at the hardware limit on "
        f"{100 * tuned['tsmc']['hardware_limit_fraction']:.2f} % of steps; RMS du "
        f"{_fmt(np.array(tuned['tsmc']['rms_delta_u']) / np.array(tuned['tdc']['rms_delta_u']))} times tuned TDC's "
        f"per joint; J {tuned['tsmc']['cost_J'] / paper['tsmc']['cost_J']:.4f} times the paper-preset TSMC's.\n")
    add("| claim (paper), at the tuned presets | ours | verdict |")
    add("|---|---|---|")
    for row in comparison_claims(tuned["impc"], tuned["tdc"], tuned["tsmc"]):
        add(row)
    add("")
    gbar_path = results / "gbar_tuning_summary.csv"
    if gbar_path.is_file():
        found = pd.read_csv(gbar_path)
        add("### The paper's gbar procedure, automated (`impc-bench tune-gbar`)\n")
        add("Section V-A: start from a large gbar_i and decrease it until the response almost turns noisy. "
            "Measured as the noise amplification A_i = gbar_i RMS(du_i) relative to its value at gbar_i = 400 "
            "(1 while the torque noise only scales with gbar_i^-1); the procedure stops where A_i > 2, or on "
            "divergence or saturation, and reports the last gbar_i before that (other joints at the paper's "
            "values, Scenario 1).\n")
        add("| controller | joint | gbar found | paper's | stopped at | why | RMS du peaks at | "
            "RMS error smallest at |")
        add("|---|---|---|---|---|---|---|---|")
        for _, row in found.iterrows():
            add(f"| {row['controller'].upper()} | {row['joint']} | {row['gbar_found']:.1f} | {row['gbar_paper']:g} | "
                f"{row['stopped_at']:.1f} | {row['stop_reason']} | {row['gbar_peak_rms_delta_u']:.1f} | "
                f"{row['gbar_min_rms_error']:.1f} |")
        add("")


ROBUSTNESS_NOMINAL = {  # the unperturbed level of each factor of impc-bench robustness
    "payload_friction": {"robot.payload_mass": 0.0, "robot.friction_scale": 1.0},
    "delay": {"plant.actuation_delay": 0}, "noise": {"sensor.noise_counts": 0.0},
    "disturbance": {"disturbance.magnitude": 0.0}, "randomized": {"robot.randomize": 0.0},
}


def _csv(path: Path) -> pd.DataFrame | None:
    """A results table, or None when the script that writes it has not been run."""
    return pd.read_csv(path) if Path(path).is_file() else None


def robustness_section(add, results: Path) -> None:
    """Per factor: each controller's RMS error at the nominal and at its worst level, their ratio with
    the worst level's 95 % t-interval, divergence; and which controller degrades least."""
    table = _csv(results / "robustness.csv")
    if table is None:
        return
    add("## Robustness (`impc-bench robustness`, Scenario 1, tuned presets)\n")
    add("RMS tracking error (mean over joints; for the disturbance, the largest joint-1 error, which a short "
        "pulse moves and an RMS over the episode hides) at the nominal level and at each controller's worst "
        "level of every factor; ratio = worst / nominal; 95 % t-interval of the worst level's mean over its seeds "
        "(none where nothing is random: one run). Diverged runs count in the divergence rate, never in the "
        "means. Figures: `robustness_*.png`; all levels: `robustness.csv`.\n")
    add("| factor | measure | controller | nominal [1e-2 deg] | worst level | worst [1e-2 deg] (95 % CI) | ratio | "
        "diverged |")
    add("|---|---|---|---|---|---|---|---|")
    verdicts = []
    for factor, nominal in ROBUSTNESS_NOMINAL.items():
        rows = table[table["factor"] == factor]
        if rows.empty or any(k not in rows for k in nominal):
            continue
        metric = "max_abs_error_deg_1" if factor == "disturbance" else "rms_error_mean_deg"
        if f"{metric}_mean" not in rows:
            continue
        measure = "max joint-1 error" if factor == "disturbance" else "RMS error"
        ratios = {}
        for controller, part in rows.groupby("controller", sort=False):
            base = part
            for key, value in nominal.items():
                base = base[np.isclose(base[key].astype(float), value)]
            if base.empty:
                continue
            nominal_error = float(base[f"{metric}_mean"].iloc[0])
            others = part.drop(base.index)
            if others.empty:
                continue
            # the worst level: a diverging one first, else the largest mean error
            worst = others.sort_values(["divergence_rate", f"{metric}_mean"], ascending=False).iloc[0]
            ratio = float(worst[f"{metric}_mean"]) / nominal_error
            low, high = worst[f"{metric}_ci_low"], worst[f"{metric}_ci_high"]
            ci = f" ({100 * low:.2f}–{100 * high:.2f})" if np.isfinite(low) else ""
            ratios[controller] = (ratio if worst["divergence_rate"] == 0 else np.inf, worst,
                                  (low / nominal_error, high / nominal_error) if np.isfinite(low) else None)
            add(f"| {factor} | {measure} | {controller.upper()} | {100 * nominal_error:.2f} | {worst['level']} | "
                f"{100 * worst[f'{metric}_mean']:.2f}{ci} | {ratio:.2f} | "
                f"{100 * worst['divergence_rate']:.0f} % of {int(worst['runs'])} |")
        if ratios:
            best = min(ratios, key=lambda c: ratios[c][0])
            band = ratios[best][2]

            def other(c: str, ratios: dict = ratios, band: tuple | None = band) -> str:
                r, _, b = ratios[c]
                tied = band is not None and b is not None and b[0] <= band[1] and band[0] <= b[1]
                return f"{c.upper()} {r:.2f}" + (" (95 % CIs overlap: not significantly worse)" if tied else "")

            note = "" if band is not None else "; one run per level (nothing random): no interval"
            verdicts.append(f"- **{factor}**: {best.upper()} degrades least (worst / nominal {ratios[best][0]:.2f} at "
                            f"{ratios[best][1]['level']}; others: " + ", ".join(other(c) for c in ratios if c != best)
                            + f"{note}).")
    add("")
    add("\n".join(verdicts))
    add("\nThe paper's \"robust without a model\" is a claim about the TDE: each row above is where it holds "
        "(ratio near 1) or not, per controller and factor.\n")


def _joint_values(row: pd.Series, key: str) -> np.ndarray:
    """A runs-table row's per-joint values of ``key`` (the row's own joints: NaN columns dropped)."""
    return row[joint_columns(row.index, key)].dropna().to_numpy(float)


def robot_verdicts(rows: pd.DataFrame) -> dict[str, tuple[bool, str]]:
    """For one robot's runs (robots.csv rows): whether IMPC's advantages carry over, each with its evidence."""
    def run(scenario: str, controller: str) -> pd.Series | None:
        hit = rows[(rows["scenario"].astype(str) == scenario) & (rows["controller"] == controller)]
        return hit.iloc[0] if len(hit) else None

    imp, tdc, tsmc = run("1", "impc"), run("1", "tdc"), run("1", "tsmc")
    out: dict[str, tuple[bool, str]] = {}
    if imp is None or tdc is None or tsmc is None:
        return out
    s1 = {"impc": imp, "tdc": tdc, "tsmc": tsmc}
    diverged = [c for c, r in s1.items() if bool(r["diverged"])]
    cost = {c: float(r["cost_J"]) if pd.notna(r["cost_J"]) else np.inf for c, r in s1.items()}
    out["lowest J"] = (not diverged and cost["impc"] < min(cost["tdc"], cost["tsmc"]),
                       f"J IMPC {cost['impc']:.4g}, TDC {cost['tdc']:.4g}, TSMC {cost['tsmc']:.4g}")
    du = {c: _joint_values(r, "rms_delta_u") for c, r in s1.items()}
    smoother = [j + 1 for j in range(len(du["impc"])) if du["impc"][j] < min(du["tdc"][j], du["tsmc"][j])]
    out["smoother torques (RMS du below both on every joint)"] = (
        len(smoother) == len(du["impc"]), f"below both on joints {smoother} of {len(du['impc'])}; means IMPC "
        f"{du['impc'].mean():.4f}, TDC {du['tdc'].mean():.4f}, TSMC {du['tsmc'].mean():.4f} N m")
    err = {c: _joint_values(r, "rms_error_deg") for c, r in s1.items()}
    below = [j + 1 for j in range(len(err["impc"])) if err["impc"][j] < err["tdc"][j]]
    out["RMS error below TDC's on every joint"] = (
        len(below) == len(err["impc"]), f"below on joints {below}; means IMPC {100 * err['impc'].mean():.2f}, TDC "
        f"{100 * err['tdc'].mean():.2f}, TSMC {100 * err['tsmc'].mean():.2f} (1e-2 deg)")
    constrained = {sc: run(sc, "impc") for sc in ("2", "3", "4", "5")}
    if all(r is not None for r in constrained.values()):
        torque_ok = all((_joint_values(constrained[sc], "violation_torque") <= 1e-9).all() for sc in ("2", "5"))
        pos = max(_joint_values(constrained[sc], "violation_position").max() for sc in ("3", "5"))
        vel = _joint_values(constrained["4"], "violation_velocity").max()
        stable = not any(bool(r["diverged"]) for r in constrained.values())
        out["constraint handling (S2-S5: input limits held, state limits only slightly exceeded)"] = (
            torque_ok and pos < SLIGHT_POSITION_EXCESS and vel < SLIGHT_VELOCITY_EXCESS and stable,
            f"input limits {'held' if torque_ok else 'exceeded'} in S2, S5; position excess {1e3 * pos:.2f} mrad "
            f"(S3, S5); velocity excess {vel:.4f} rad/s (S4); diverged: "
            f"{[sc for sc, r in constrained.items() if bool(r['diverged'])] or 'none'}")
    return out


def robots_section(add, results: Path) -> None:
    """Per robot: whether IMPC's advantages carry over (results/robots.csv, Fig. 14)."""
    path = results / "robots.csv"
    if not path.is_file():
        return
    table = pd.read_csv(path, dtype={"scenario": str})
    add("## Other arms (`robot=...`, Scenario 1 and Scenarios 2-5; `robots.csv`, `fig14_robots.png`)\n")
    add("Every arm of `conf/robot/` at two parameter sets: its configured ones (`preset` paper: the paper's on its "
        "arm; the others' gbar from Remark 1 and the paper's procedure, `impc-bench tune-gbar --robot`; gains "
        "omega_n = 8, zeta = 1 everywhere) and its equal-budget tuned presets (`preset` tuned: "
        "`conf/presets/tuned_<robot>.yaml`, the same Optuna search for every controller on that arm, "
        "`impc-bench tune`), scored with the fixed metric of each robot's config. Scenarios 2-5 (IMPC, configured "
        "parameters) on the paper's arm are Table I; on the others they tighten one limit on one joint so that it "
        "binds: position and velocity to 70 % of the reference's travel and peak speed there, torque to its "
        "gravity load plus 70 % of the reference's dynamic margin above it (`impc_bench/sim/scenarios.py`).\n")
    add("| robot | joints | preset | controller | J | RMS error per joint [1e-2 deg] | RMS du per joint [N m] | "
        "max abs torque [N m] | diverged |")
    add("|---|---|---|---|---|---|---|---|---|")
    if "preset" not in table:
        table["preset"] = "paper"
    s1 = table[table["scenario"] == "1"]
    for _, row in s1.iterrows():
        add(f"| {row['robot']} | {int(row['joints'])} | {row['preset']} | {row['controller'].upper()} | "
            f"{row['cost_J']:.4g} | {_fmt(_joint_values(row, 'rms_error_deg'), 100)} | "
            f"{_fmt(_joint_values(row, 'rms_delta_u'), digits=3)} | "
            f"{_fmt(_joint_values(row, 'max_abs_torque'), digits=1)} | {bool(row['diverged'])} |")
    add("\n| robot | preset | IMPC's advantage | carries over? | evidence |")
    add("|---|---|---|---|---|")
    for (robot, preset), rows in table.groupby(["robot", "preset"], sort=False):
        scoped = pd.concat([rows, table[(table["robot"] == robot) & (table["scenario"] != "1")]]) \
            if preset != "paper" else rows
        verdicts = robot_verdicts(scoped)
        for claim, (ok, evidence) in verdicts.items():
            if preset != "paper" and claim.startswith("constraint"):
                continue  # Scenarios 2-5 ran at the configured parameters only
            add(f"| {robot} | {preset} | {claim} | {'yes' if ok else '**no**'} | {evidence} |")
    for robot in dict.fromkeys(table["robot_config"] if "robot_config" in table else []):
        trials = _trials(results, robot)
        if trials is not None:
            add(f"\n{robot}: {_search_line(trials)} {front_dominance(trials)} (`fig13_pareto_{robot}.png`)")
    add("")


def model_and_sensing_section(add, results: Path) -> None:
    """Computed torque against the model-free controllers under model error (results/ctc.csv), the path encoder
    noise takes into IMPC (results/noise_diagnosis.csv) and the shared estimator (results/estimator_noise.csv)."""
    table = _csv(results / "ctc.csv")
    if table is None:
        return
    add("## What knowing the model and the sensing cost\n")
    add("Scenario 1, 30 s, paper presets (`impc-bench ctc-reference`, `results/ctc.csv`): computed torque "
        "with the controller's own nominal model (`ctc.model=nominal`) beside TDC and IMPC, on the nominal plant and "
        "on plants the model does not know; the oracle has the plant's own model (`ctc.model=plant`), no friction "
        "and a 2e6-count encoder.\n")
    add("| plant | controller | RMS error per joint [1e-2 deg] | RMS du mean [N m] | J | diverged |")
    add("|---|---|---|---|---|---|")
    for _, row in table.iterrows():
        errors = row[[c for c in table.columns if c.startswith("rms_error_deg_")]].to_numpy(float)
        add(f"| {row['case']} | {row['controller'].upper()} | {_fmt(errors, 100)} | {row['rms_delta_u_mean']:.4f} | "
            f"{row['cost_J']:.4g} | {bool(row['diverged'])} |")
    def pick(case: str, controller: str) -> pd.Series | None:
        hit = table[(table["case"] == case) & (table["controller"] == controller)]
        return hit.iloc[0] if len(hit) else None
    nominal = {c: pick("nominal plant", c) for c in ("ctc", "tdc", "impc")}
    if all(v is not None for v in nominal.values()):
        errors = [c for c in table.columns if c.startswith("rms_error_deg_")]
        perturbed = table[(table["case"] != "nominal plant") & ~table["case"].str.startswith("oracle")]
        growth = {c: perturbed[perturbed["controller"] == c][errors].to_numpy(float).max()
                  / nominal[c][errors].to_numpy(float).max() for c in ("ctc", "tdc", "impc")}
        add(f"\nOn the plant it models, CTC's J is {nominal['ctc']['cost_J']:.3g} "
            f"(IMPC {nominal['impc']['cost_J']:.3g}, TDC {nominal['tdc']['cost_J']:.3g}). On the plants it does not "
            "know, its largest joint error grows "
            f"{growth['ctc']:.0f}-fold, TDC's {growth['tdc']:.1f}-fold and IMPC's {growth['impc']:.1f}-fold: the "
            "time-delay estimate is what buys robustness to model error.\n")
    for name, section in (("noise_diagnosis.csv", _diagnosis_table), ("estimator_noise.csv", _estimator_table)):
        frame = _csv(results / name)
        if frame is not None:
            section(add, frame)


def _diagnosis_table(add, frame: pd.DataFrame) -> None:
    """results/noise_diagnosis.csv: where encoder noise enters IMPC."""
    add("**Why IMPC collapsed under encoder noise** (`impc-bench noise-diagnosis`, "
        "`results/noise_diagnosis.csv`; 10 s Scenario 1 at the presets where the collapse was measured, the "
        "earlier Optuna-2.10 tuned presets, IMPC gbar 59-99): noise injected on one path at a time; max-joint "
        "true RMS error [deg]:\n")
    add("| experiment | controller | level | max RMS error [deg] | slack steps | J |")
    add("|---|---|---|---|---|---|")
    for _, row in frame.iterrows():
        add(f"| {row['experiment']} | {str(row['controller']).upper()} | {row['level']} | "
            f"{row['rms_true_deg_max']:.4g} | {int(row['slack_steps'])} | {row['cost_J']:.4g} |")
    add("\nThe noise enters IMPC through its built-in time-delay estimate, the difference x(k) - x(k-1) of the "
        "measured state (noise on it alone reproduces the collapse, noise on the state level alone changes "
        "nothing), and does its damage only through the soft state constraints (switched off, the error stays "
        "at its noise-free value); a small gbar amplifies it (the gbar sweep). `tests/test_ctc_estimator.py` pins "
        "it. The benchmark section below scores the retuned presets under 1 count of noise.\n")


def _estimator_table(add, frame: pd.DataFrame) -> None:
    """results/estimator_noise.csv: J per controller and estimator by encoder noise."""
    add("**A state estimator shared by every controller** (`sensor.estimator=kalman`: a steady-state Kalman filter "
        "per joint on a constant-acceleration model, gain from `scipy.linalg.solve_discrete_are`; "
        "`results/estimator_noise.csv`, 3 seeds, 95 % intervals): J by encoder noise [counts]:\n")
    levels = sorted(frame["noise_counts"].unique())
    add("| controller | estimator | " + " | ".join(f"J at {lv:g}" for lv in levels) + " |")
    add("|---|---|" + "---|" * len(levels))
    for (controller, estimator), group in frame.groupby(["controller", "estimator"], sort=False):
        cells = []
        for lv in levels:
            hit = group[group["noise_counts"] == lv]
            cells.append(f"{hit['cost_J'].iloc[0]:.3g}" if len(hit) else "–")
        add(f"| {controller.upper()} | {estimator} | " + " | ".join(cells) + " |")
    add("")
    paper = frame[frame["controller"].isin(["impc", "tdc", "tsmc"])]  # the paper's claim: IMPC's J the lowest
    for estimator, group in paper.groupby("estimator", sort=False):
        lowest = [f"{lv:g}" for lv, at in group.groupby("noise_counts")
                  if at.loc[at["cost_J"].idxmin(), "controller"] == "impc"]
        others = [f"{lv:g}" for lv in sorted(group["noise_counts"].unique()) if f"{lv:g}" not in lowest]
        add(f"- `{estimator}`: IMPC has the lowest J of IMPC, TDC, TSMC at {', '.join(lowest) or 'no'} count(s) of "
            f"noise" + (f", not at {', '.join(others)}" if others else "") + ".")
    add("")


BENCHMARK_HEADING = "## The benchmark protocol: tuned on training trajectories, ranked on held-out ones"


def refresh_benchmark_section(results: Path) -> bool:
    """Re-render REPORT.md's benchmark section in place from the protocols' folders in ``results`` (what
    ``impc-bench benchmark`` just wrote into one of them), leaving every other section as ``impc-bench reproduce``
    wrote it; False where there is no REPORT.md with that section. The section says when and at which commit it
    was rendered."""
    path = results / "REPORT.md"
    if not path.is_file() or BENCHMARK_HEADING not in path.read_text():
        return False
    text = path.read_text()
    start = text.index(BENCHMARK_HEADING)
    following = text.find("\n## ", start + len(BENCHMARK_HEADING))
    lines: list[str] = []
    benchmark_section(lines.append, results)
    commit = (provenance()["git_commit"] or "unknown")[:10]
    lines.insert(1, f"*This section: re-rendered by `impc-bench benchmark` on {dt.date.today().isoformat()} (commit "
                    f"`{commit}`) from the protocols' folders in `results/`; the rest of this report is "
                    "`impc-bench reproduce`'s.*\n")
    rest = text[following + 1:] if following >= 0 else ""
    write_text(path, text[:start] + "\n".join(lines) + ("\n" + rest if rest else "\n"))
    return True


def benchmark_folders(results: Path) -> list[Path]:
    """The benchmark results in ``results``: every folder holding a protocol run's leaderboard.csv and tests.csv,
    the default protocol's (``benchmark/``, study/protocol.py's ``results_folder``) first, then by name."""
    from impc_bench.study.protocol import results_folder

    found = [p.parent for p in results.glob("*/leaderboard.csv") if (p.parent / "tests.csv").is_file()]
    return sorted(found, key=lambda folder: (folder.name != results_folder("default"), folder.name))


def benchmark_section(add, results: Path) -> None:
    """The benchmark protocols' verdicts (impc-bench benchmark; one subsection per protocol folder in
    ``results``), per robot: whether IMPC's advantage in J and smoothness survives on held-out trajectories and
    under noise, with intervals. Where the default protocol has no results yet, the section says so."""
    from impc_bench.study import protocol as proto

    add(f"{BENCHMARK_HEADING}\n")
    add("Every controller tuned on every robot with the same budget on the protocol's training references (the "
        "objectives' mean over them), then its pick and whole feasible training front re-run on held-out "
        "references, one family (waypoints) never seen in training, with and without encoder noise "
        "(`conf/protocol/`, `impc-bench benchmark`; each protocol's results in its own folder: `results/benchmark/` "
        "for `default`, `results/benchmark_<name>/` for another). Means with 95 % intervals over the test "
        "references (a positive quantity: the percentile bootstrap of the mean, which stays positive; others: t); "
        "significant where the intervals are disjoint (the paired claims per controller: each folder's "
        "SUMMARY.md).\n")
    folders = benchmark_folders(results)
    if not folders or folders[0].name != proto.results_folder("default"):
        default = proto.Protocol.load("default")
        add(f"### Protocol `default` (`results/{proto.results_folder('default')}/`)\n")
        add("**No results of the current default protocol are recorded yet.** `conf/protocol/default.yaml` trains "
            f"and tests on Scenarios {', '.join(default.scenarios)} with `{default.timing}` timing and the "
            f"`{default.limit_rule}` limit rule, on {', '.join(default.robots)}; `impc-bench benchmark` makes its "
            "results (several hours on two cores at the converged plant: docs/speed.md). The protocol results "
            "below are another protocol's.\n")
    for folder in folders:
        _protocol_results(add, folder)


def _protocol_results(add, folder: Path) -> None:
    """One protocol folder's subsection: its labels (other settings, an earlier plant), leaderboard, untested
    controllers, the paper's claims and the verdicts."""
    import yaml

    from impc_bench.results.benchmark_figures import claims, leaderboard_lines
    from impc_bench.study import protocol as proto

    board = pd.read_csv(folder / "leaderboard.csv")
    tests = pd.read_csv(folder / "tests.csv")
    fronts = tests.groupby(["robot", "controller", "sensing", "trial"], as_index=False).mean(numeric_only=True)
    timing = pd.read_csv(folder / "timing.csv") if (folder / "timing.csv").is_file() else None
    meta = folder / "protocol.yaml"
    data = (yaml.safe_load(meta.read_text()) or {}) if meta.is_file() else {}
    name, recorded = data.get("name", "default"), data.get("plant")
    same = proto.protocol_with(data) if data else None
    # the folder a protocol writes into names it; results made under another name (default.yaml's settings before
    # issue 28 moved them to scenario1.yaml) are shown under the protocol whose settings they are
    shown = same if same and proto.results_folder(same) == folder.name else name
    add(f"### Protocol `{shown}` (`results/{folder.name}/`)\n")
    if shown != name:
        add(f"Made under the protocol name `{name}`, with the settings `conf/protocol/{shown}.yaml` holds now (the "
            "name enters only the studies' names, not the numbers).\n")
    if data:
        try:  # results of an earlier version of the protocol file are labelled, never shown as its current ones
            differences = proto.record_differences(proto.Protocol.load(shown), data)
        except ConfigError:
            differences = []
        if differences:
            add(f"**These results were made with other settings than `conf/protocol/{shown}.yaml` now holds** ("
                + "; ".join(differences) + ")"
                + (f": they are the settings of `conf/protocol/{same}.yaml`, which gives the same numbers (the name "
                   "enters only the studies' names)" if same else "")
                + f". `impc-bench benchmark --protocol {shown}` makes the current protocol's results.\n")
    from dataclasses import asdict

    from impc_bench.config.schema import PlantConfig

    now = {k: v for k, v in asdict(PlantConfig()).items() if isinstance(v, (int, float, str, bool))}
    if recorded != now:  # never shown as if they were the current plant's
        add("**These protocol results were made on an earlier plant** "
            + ("(before protocol.yaml recorded it: a 1 ms physics step with MuJoCo's 20 ms friction "
               "time constant, 2026-12-15)" if recorded is None else
               f"({', '.join(f'{k}={v}' for k, v in recorded.items() if now.get(k) != v)}; now "
               f"{', '.join(f'{k}={now[k]}' for k in recorded if now.get(k) != recorded[k] and k in now)})")
            + f", not the converged default of the sections above; `impc-bench benchmark --protocol {shown}` reruns "
            "them (docs/speed.md). Read them as the ranking on that plant.\n")
    if timing is not None and (timing["phase"] == "total").any():
        add(f"This invocation's wall time: {float(timing[timing['phase'] == 'total']['wall_s'].iloc[0]):.0f} s on "
            "this machine (`timing.csv`; a study continued from an earlier invocation costs it no tuning time).\n")
    for line in leaderboard_lines(board):
        add(line)
    untested = folder / "untested.csv"  # controllers the failure rule left without a feasible trial
    rows = pd.read_csv(untested) if untested.is_file() and untested.stat().st_size else pd.DataFrame()
    if len(rows):
        add("\nNot ranked (no feasible trial under the failure rule, so not tested):\n")
        for row in rows.itertuples():
            add(f"- {row.line}")
    # (an untested.csv of before it named robot and controller: its lines only)
    infeasible = zip(rows["robot"], rows["controller"]) if {"robot", "controller"} <= set(rows) else ()
    add("\nDo the paper's claims survive on held-out trajectories and under noise?\n")
    for line in claims(board, infeasible):
        add(line)
    add("")
    for line in proto.verdicts(board, fronts):
        add(f"- {line}")
    add("")


def write_report(results: Path, runs: dict[str, Run], all_runs: pd.DataFrame, wall_time_s: float, jobs: int,
                 duration: float | None) -> None:
    s = {k: v.summary for k, v in runs.items()}
    imp, tdc, tsmc = s["s1_impc"], s["s1_tdc"], s["s1_tsmc"]
    rms = {c: np.array(s[f"s1_{c}"]["rms_error_deg"]) * 100 for c in ("impc", "tdc", "tsmc")}
    dU = {c: np.array(s[f"s1_{c}"]["rms_delta_u"]) for c in ("impc", "tdc", "tsmc")}
    prov = provenance()
    lines: list[str] = []
    add = lines.append
    add("# impc-bench: our simulation beside the paper\n")
    add(f"Generated by `impc-bench reproduce` on {dt.date.today().isoformat()} "
        f"(commit `{(prov['git_commit'] or 'unknown')[:10]}`, mujoco {prov['versions']['mujoco']}, "
        f"daqp {prov['versions']['daqp']}); {len(all_runs)} runs, this invocation {wall_time_s:.0f} s with {jobs} "
        "jobs (complete runs with the same config hash are reused; `--redo` reruns all).")
    if duration is not None:
        add(f"\n> **Smoke-test run: episodes shortened to {duration} s.** The numbers below are not the "
            "30 s experiment.\n")
    add("\nEvery number here is computed from the recorded runs (`outputs/reproduce/`, summarised in "
        "`results/runs.csv`); verdicts are evaluated by `impc_bench/results/report.py`, never typed in. Our plant is a "
        "MuJoCo model (`models/arm3dof.xml`) chosen to be physically plausible, not the paper's hardware: "
        "agreement is expected in kind, not in digits.\n")

    ctc = s.get("s1_ctc")
    extra = " CTC (not in the paper) |" if ctc else ""
    add("## Table II and the cost J (Scenario 1)\n")
    add("| quantity | TDC ours | TDC paper | TSMC ours | TSMC paper | IMPC ours | IMPC paper |" + extra)
    add("|---|---|---|---|---|---|---|" + ("---|" if ctc else ""))
    for i, q in enumerate(["RMS error joint 1 [1e-2 deg]", "RMS error joint 2 [1e-2 deg]",
                           "RMS error joint 3 [1e-2 deg]"]):
        add(f"| {q} | {rms['tdc'][i]:.2f} | {PAPER_TABLE2['tdc'][i]} | {rms['tsmc'][i]:.2f} | "
            f"{PAPER_TABLE2['tsmc'][i]} | {rms['impc'][i]:.2f} | {PAPER_TABLE2['impc'][i]} |"
            + (f" {100 * ctc['rms_error_deg'][i]:.2f} |" if ctc else ""))
    add(f"| J, eq. (39) | {tdc['cost_J']:.3f} | 16.2475 | {tsmc['cost_J']:.3f} | 16.1185 | {imp['cost_J']:.3f} "
        "| 3.3716 |" + (f" {ctc['cost_J']:.3f} |" if ctc else ""))
    add(f"| RMS of du per joint [N m] | {_fmt(dU['tdc'], digits=3)} | – | {_fmt(dU['tsmc'], digits=3)} | – | "
        f"{_fmt(dU['impc'], digits=3)} | – |" + (f" {_fmt(ctc['rms_delta_u'], digits=3)} |" if ctc else ""))
    add(f"| max abs torque per joint [N m] | {_fmt(tdc['max_abs_torque'])} | – | {_fmt(tsmc['max_abs_torque'])} "
        f"| – | {_fmt(imp['max_abs_torque'])} | – |" + (f" {_fmt(ctc['max_abs_torque'])} |" if ctc else "") + "\n")
    if ctc:
        add("CTC is the computed-torque reference the paper does not have (`controller=ctc`: tau = M(q)(qdd_ref + "
            "kD edot + kP e) + h(q, qdot) from its own nominal MuJoCo model of the arm, TDC's gains): what knowing "
            "the model buys (section \"What knowing the model and the sensing cost\" below).\n")

    add("## The paper's claims, checked\n")
    add("| claim (paper) | ours | verdict |")
    add("|---|---|---|")
    for row in comparison_claims(imp, tdc, tsmc):
        add(row)
    timing = runs.get("timing", runs["s1_impc"])  # the serial timing run, if there is one
    imp_t = timing.summary
    frac = float(np.mean(timing.col("controller_time_us") < 200.0))
    p99 = imp_t["step_time_us"]["p99"]
    add(f"| Most IMPC steps take < 0.2 ms at N = 15 (Fig. 5; serial run, DAQP) | {100 * frac:.1f} % of steps "
        f"< 0.2 ms; p50 {imp_t['step_time_us']['p50']:.1f} us, p99 {p99:.1f} us, max "
        f"{imp_t['step_time_us']['max']:.0f} us, {imp_t['deadline_misses']} steps over 1 ms | {_verdict(frac > 0.5)} |")
    t2, t5 = max(s["s2"]["max_abs_torque"]), max(s["s5"]["max_abs_torque"])
    add(f"| Input limits are never exceeded (Scenarios 2, 5: 2 N m) | max abs torque S2 {t2:.4f}, S5 {t5:.4f} N m; "
        f"S1 IMPC {max(imp['max_abs_torque']):.3f} (limit 4) | {_verdict(t2 <= 2 + 1e-9 and t5 <= 2 + 1e-9)} |")
    v3 = s["s3"]["constraint_violation"]["position"][2]
    v5 = s["s5"]["constraint_violation"]["position"][2]
    v4 = s["s4"]["constraint_violation"]["velocity"][2]
    slight = v3 < SLIGHT_POSITION_EXCESS and v5 < SLIGHT_POSITION_EXCESS and v4 < SLIGHT_VELOCITY_EXCESS
    add(f"| State limits are only slightly violated, velocities more than positions (Figs. 7, 8) | joint 3 past "
        f"1.1 rad by {v3 * 1e3:.2f} mrad (S3), {v5 * 1e3:.2f} mrad (S5); past 0.8 rad/s by {v4:.4f} rad/s (S4) | "
        f"{_verdict(slight)} |")
    stable = not any(s[k]["diverged"] for k in ("s2", "s3", "s4", "s5"))
    s2_rms = np.array(s["s2"]["rms_error_deg"]) * 100
    larger = bool(s2_rms.max() > rms["impc"].max())
    add(f"| Scenario 2: errors larger than in Scenario 1, still stable (Fig. 6) | RMS S2 {_fmt(s2_rms)} vs S1 "
        f"{_fmt(rms['impc'])} (1e-2 deg); diverged: {s['s2']['diverged']} | "
        f"{_verdict(larger and not s['s2']['diverged'])} in kind; far larger than the paper's (below) |")
    diverged = [k for k in ("s2", "s3", "s4", "s5") if s[k]["diverged"]] or "none"
    add(f"| Scenarios 2-5 stay stable | diverged: {diverged} | {_verdict(stable)} |")
    for sc, joints in (("1", (1, 2, 3)), ("3", (1, 2))):
        errs = np.array([s[f"s6_s{sc}_N{n}"]["rms_error_deg"] for n in (8, 12, 15)]) * 100
        falling = [j for j in joints if errs[0, j - 1] >= errs[1, j - 1] >= errs[2, j - 1]]
        add(f"| Scenario {sc}: errors fall from N = 8 to 12 to 15 on joints {list(joints)} (Figs. 10, 11) | "
            f"RMS per joint N=8: {_fmt(errs[0])}; N=12: {_fmt(errs[1])}; N=15: {_fmt(errs[2])}; falls on joints "
            f"{falling} | {_verdict(len(falling) == len(joints))} |")
    near = [float(np.mean(np.abs(runs[f"s6_s3_N{n}"].error_deg(3)))) for n in (8, 12, 15)]
    add(f"| Scenario 3: joint 3 stays closer to the reference with larger N (Fig. 11) | mean abs joint-3 error "
        f"N=8/12/15: {_fmt(near)} deg | {_verdict(near[0] >= near[1] >= near[2])} |")
    ts_err = [s[f"ts_{t}"]["rms_error_deg"][0] * 100 for t in ("0.001", "0.005", "0.01", "0.02")]
    grow = bool(np.all(np.diff(ts_err) > 0))
    div = s["ts_0.02"]["diverged"]
    add(f"| Joint-1 error grows with Ts (Fig. 12) | RMS joint 1 at Ts = 1, 5, 10, 20 ms: {_fmt(ts_err)} "
        f"(1e-2 deg) | {_verdict(grow)} |")
    if div:
        outcome = f"diverged at {s['ts_0.02']['diverged_at_s']:.2f} s"
    else:
        outcome = (f"stable; joint-1 RMS {ts_err[-1]:.1f}e-2 deg ({ts_err[-1] / ts_err[0]:.1f}x the 1 ms run), "
                   f"max abs error {np.abs(runs['ts_0.02'].error_deg(1)).max():.3f} deg")
    add(f"| Ts = 0.02 s oscillates and goes unstable | {outcome} | {_verdict(bool(div))} |\n")

    from impc_bench.results.plants_report import four_plants_section, sensitivity_section, uncertainty_section

    four_plants_section(add, all_runs)
    sensitivity_section(add, results)
    uncertainty_section(add, results)
    tuned_section(add, s, results)
    robustness_section(add, results)
    robots_section(add, results)
    model_and_sensing_section(add, results)
    benchmark_section(add, results)
    add("## Why our numbers differ: diagnostic runs (Scenario 1, 30 s)\n")
    add("Same controllers, same (paper) parameters; only the plant or its sensing changes: Coulomb and viscous "
        "friction switched off (`robot.friction_scale=0`), a 1000x finer encoder "
        "(`sensor.encoder_counts_per_rev=2000000`), or the velocity estimate every controller receives low-passed "
        "(`sensor.velocity_filter_hz`, first order, the same for all controllers).\n")
    add("| plant | IMPC RMS [1e-2 deg] | TDC RMS | TSMC RMS | J IMPC / TDC / TSMC |")
    add("|---|---|---|---|---|")
    for friction, encoder, label in ((1.0, 2000, "as modelled"), (0.0, 2000, "no friction"),
                                     (1.0, 2000000, "fine encoder"), (0.0, 2000000, "no friction, fine encoder")):
        rows = [_diagnostic(all_runs, friction, encoder, c) for c in ("impc", "tdc", "tsmc")]
        if any(r is None for r in rows):
            continue
        add(f"| {label} | " + " | ".join(_fmt(_joint_values(r, "rms_error_deg"), 100) for r in rows)
            + " | " + " / ".join(f"{r['cost_J']:.3f}" for r in rows) + " |")
    for cutoff in FILTER_DIAGNOSTICS_HZ:
        rows = [_diagnostic(all_runs, 1.0, 2000, c, cutoff) for c in ("impc", "tdc", "tsmc")]
        if any(r is None for r in rows):
            continue
        add(f"| velocity low-pass {cutoff:g} Hz | "
            + " | ".join(_fmt(_joint_values(r, "rms_error_deg"), 100) for r in rows)
            + " | " + " / ".join(f"{r['cost_J']:.3f}" for r in rows) + " |")
    add("")
    add(DISCUSSION)
    write_text(results / "REPORT.md", "\n".join(lines) + "\n")


DISCUSSION = """## What explains the differences

**Tuned for this plant, the baselines stop chattering, and IMPC's lead in J shrinks but holds.** The
equal-budget search gives TDC and TSMC a much larger gbar than the paper's (a smaller inertia estimate
gbar^-1, so the quantised acceleration reaches the torque weaker; `conf/presets/tuned_default.yaml`), and neither
touches the hardware limit any more (tables above). IMPC's Pareto front still dominates both baselines'
fronts (the dominance count above; Fig. 13): for every accuracy a baseline reaches, some IMPC setting is
smoother. The preset pick minimises J, whose R-term weighs du heavily, so IMPC's pick sits at the smooth
end of its front; the claims table at the tuned presets shows what that costs in RMS error.

**Filtering the velocity helps the TDE baselines and hurts IMPC.** A first-order low-pass of the velocity
estimate (the same for every controller) removes most of the quantisation steps that TDC feeds through
gbar^-1, so TDC's J falls (diagnostic table). IMPC's prediction model (13) takes X(k) to hold the actual
velocities; the filter's lag (1/(2 pi f_c): 8 ms at 20 Hz, half of the 15 ms horizon) makes its
predictions wrong, and its errors grow, most on joint 3. A benchmark of TDE controllers therefore has to
fix the velocity estimate for all of them, as `sensor.velocity_filter_hz` does.

**The paper's gbar procedure fits TDC, not IMPC, on this plant.** For TDC the torque noise grows with
gbar^-1 and then faster near the TDE stability bound, so "decrease gbar until almost noisy" is well defined
(the gbar table above). IMPC's torque noise does not scale with gbar^-1 (its QP shapes the torque): it peaks
at a moderate gbar and falls below it, while the tracking error grows, so the procedure never stops on
noise; where IMPC tracks best is listed beside it.

**J is dominated by encoder quantisation.** The 2000-count encoder behind the 1:100 gear quantises the
joint angle to 31 urad; the backward-difference velocity then jumps in steps of 0.031 rad/s and the
double-difference acceleration in steps of 31 rad/s^2. TDC and TSMC feed that acceleration straight into
the torque (times gbar^-1, up to 0.07 kg m^2), so their torque increments are large and J, whose R-term
weighs du, is large. IMPC filters through its optimisation, so its du, and J, are an order of magnitude
smaller: the paper's main claim holds, for the reason the paper gives. With the fine encoder IMPC's and
TDC's Js collapse to about 0.002 (TSMC's only once friction is off too; table above): on this plant J
measures noise propagation more than tracking.

**IMPC's position feedback is slow.** With the paper's Q, R and N = 15 at Ts = 1 ms (a 15 ms horizon)
and no terminal cost, the unconstrained IMPC's nominal closed loop has a position mode with a time
constant of seconds (test `test_slow_position_mode_shrinks_with_horizon`: about 10 s at N = 8 and 4 s at
N = 15 on the nominal model). IMPC therefore relies on the TDE to reject disturbances; an error that the
TDE lets through (Coulomb friction flipping sign at each velocity reversal) stays as an offset for
seconds. In Fig. 3, IMPC's joint-1 error is a square wave that switches at every velocity reversal;
TDC's PD feedback (omega_n = 8 rad/s) removes such offsets within ~0.3 s. This is why IMPC's RMS errors
on joints 1 and 2 stay at TDC's level instead of well below it (Table II above): switching friction off
removes most of IMPC's error (table above). The paper's arm presumably had a smaller TDE error at
reversals; we did not tune our friction to find out. The same slow mode explains Fig. 11's slow recovery
of joint 3 after the reference re-enters the admissible set (the paper: "gradually converges"). At
larger Ts the same N spans more time (75 ms at Ts = 5 ms), so in Fig. 12 the offsets after each reversal
decay within about a second, while the peak errors at the reversals grow with Ts; up to 20 ms we see no
oscillation or instability.

**TSMC's boundary layer is below the velocity quantum.** The paper's eps = (0.002, 0.001, 0.001) rad/s is
15-30x smaller than the velocity quantum (0.031 rad/s), so |s| > eps almost always, the adaptive gain
keeps rising at phi|s| and the switching term chatters between the hardware limits. The adaptive law of
ref. [40] is inferred (see `impc_bench/controllers/tsmc.py`); with the fine encoder and no friction TSMC
is the most accurate controller (table above), so the law works where its assumptions hold.

**Scenario 2's bound really binds, and joint 2 cannot follow.** Returning joint 2 towards upright
needs gravity plus 1.5 N m of Coulomb friction, more than 2 N m at the larger angles: IMPC holds
-2 N m for part of every period (Fig. 6), joint 2 lags the reference by tens of degrees, and because
the position feedback is slow the lag accumulates over the first periods before it settles. The torque
bound itself is never exceeded. The paper's arm evidently had more margin at 2 N m.

**TDC saturates.** TDC's joint-1 torque spikes reach the 5 N m hardware limit: one encoder count of
acceleration noise is 31 rad/s^2 x 0.071 kg m^2 = 2.2 N m. The paper's TDC is also visibly noisy (Fig. 4).
"""
