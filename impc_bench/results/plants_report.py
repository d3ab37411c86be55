"""REPORT sections of issue 27: Table II and the claims on four plants of the paper's arm (paper / default /
elastic / calibrated), what decides the numbers (results/sensitivity.csv), and the claims under plant
uncertainty (results/calibration.csv). Everything from the recorded runs' table (results/runs.csv) and the
studies' CSVs; nothing typed in."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from impc_bench.study.claims import CLAIM_TEXT, CLAIMS, plant_claims

#: (column, run_dir prefix of its runs); the default arm's are the reproduce main sweep's
PLANTS = (("default", ""), ("elastic", "robots/arm3dof_elastic/"), ("calibrated", "robots/arm3dof_calibrated/"))
PAPER_TABLE2 = {"tdc": (2.38, 1.50, 8.56, 16.2475), "tsmc": (1.36, 1.16, 3.05, 16.1185),
                "impc": (1.17, 0.68, 3.93, 3.3716)}


def _folders(prefix: str) -> dict[str, str]:
    main = prefix == ""
    keys = {f"s1_{c}": (f"scenario_1/{c}" if main else f"{prefix}s1/{c}") for c in ("impc", "tdc", "tsmc")}
    keys.update({f"s{k}": (f"scenario_{k}" if main else f"{prefix}s{k}/impc") for k in (2, 3, 4, 5)})
    keys.update({f"s6_s{s}_N{n}": f"{prefix}scenario_6/s{s}_N{n}/impc" for s in (1, 3) for n in (8, 12, 15)})
    keys.update({f"ts_{t}": f"{prefix}scenario_ts_sweep/ts{t}/impc" for t in ("0.001", "0.005", "0.01", "0.02")})
    return keys


def _summary(row: pd.Series) -> dict[str, Any]:
    def joints(key: str) -> list[float]:
        cols = sorted((c for c in row.index if str(c).startswith(f"{key}_") and str(c)[len(key) + 1:].isdigit()),
                      key=lambda c: int(str(c)[len(key) + 1:]))
        return [float(row[c]) for c in cols if pd.notna(row[c])]

    return {"cost_J": row.get("cost_J"), "rms_error_deg": joints("rms_error_deg"),
            "rms_delta_u": joints("rms_delta_u"), "max_abs_torque": joints("max_abs_torque"),
            "violation_position": joints("violation_position"), "violation_velocity": joints("violation_velocity"),
            "diverged": bool(row.get("diverged")) if pd.notna(row.get("diverged")) else True}


def plant_runs(all_runs: pd.DataFrame, prefix: str) -> dict[str, dict[str, Any]]:
    """One plant's summaries by key (s1_impc, s2, s6_s1_N8, ts_0.02, ...), those present."""
    if all_runs.empty or "run_dir" not in all_runs:
        return {}
    by_dir = {str(r["run_dir"]): r for _, r in all_runs.iterrows()}
    return {key: _summary(by_dir[folder]) for key, folder in _folders(prefix).items() if folder in by_dir}


#: what the calibration was fitted to (everything else on the calibrated arm is held out)
FITTED = "TDC's and IMPC's Table II rows and J"


def four_plants_section(add: Callable[[str], None], all_runs: pd.DataFrame) -> None:
    plants = {name: plant_runs(all_runs, prefix) for name, prefix in PLANTS}
    plants = {k: v for k, v in plants.items() if v}
    if len(plants) < 2:
        return
    add("## Table II and the claims on four plants of the paper's arm\n")
    add("The paper's numbers beside three simulated plants of its arm, every one at the paper presets: `default` "
        "(`robot=default`, rigid gears, physically sourced), `elastic` (`robot=arm3dof_elastic`: the same arm with "
        "harmonic-drive gear compliance and the encoders on the motors, cited stiffness) and `calibrated` "
        "(`robot=arm3dof_calibrated`: the elastic family fitted by `impc-bench calibrate` to " + FITTED + " only; "
        "**its TSMC row and every claim below are held out**). Scenario 1, 30 s.\n")
    names = list(plants)
    add("| controller | quantity | paper | " + " | ".join(names) + " |")
    add("|---|---|---|" + "---|" * len(names))
    for controller in ("tdc", "tsmc", "impc"):
        for i, label in enumerate(("RMS joint 1 [1e-2 deg]", "RMS joint 2", "RMS joint 3", "J, eq. (39)")):
            cells = []
            for name in names:
                run = plants[name].get(f"s1_{controller}")
                if run is None:
                    cells.append("-")
                    continue
                value = run["cost_J"] if i == 3 else (100 * run["rms_error_deg"][i] if run["rms_error_deg"] else None)
                cells.append("-" if value is None or pd.isna(value) else f"{value:.3g}")
            fitted = " (fitted on calibrated)" if controller in ("tdc", "impc") else " (held out)"
            add(f"| {controller.upper()}{fitted if i == 0 else ''} | {label} | {PAPER_TABLE2[controller][i]:g} | "
                + " | ".join(cells) + " |")
    line = rotor_tde_line("arm3dof_elastic")
    if line:
        add("\n" + line)
    add("\n| claim | paper | " + " | ".join(names) + " |")
    add("|---|---|" + "---|" * len(names))
    verdicts = {name: plant_claims(runs) for name, runs in plants.items()}
    for claim, text in CLAIM_TEXT.items():
        cells = ["-" if verdicts[n][claim] is None else ("yes" if verdicts[n][claim] else "**no**") for n in names]
        add(f"| {text} | yes (its claim) | " + " | ".join(cells) + " |")
    add("")


def rotor_tde_line(robot: str) -> str | None:
    """Remark 1's TDE condition for the rotor alone, |1 - gbar_i^-1 / J_rotor,i| < 1: what a TDE loop closed on a
    motor-side encoder sees above the gear's resonance, where the link no longer moves with the rotor."""
    from impc_bench.sim.plant import ArmPlant
    from impc_bench.study.compose import make_cfg

    try:
        cfg = make_cfg(f"robot={robot}")
    except Exception:  # noqa: BLE001 - a robot that does not compose has no line
        return None
    plant = ArmPlant.from_config(cfg, float(cfg.ts))
    if not len(plant.rotor_dofs):
        return None
    rotor = plant.model.dof_armature[plant.rotor_dofs]
    parts = []
    for j, (g, inertia) in enumerate(zip(cfg.tdc.gbar, rotor), start=1):
        value = abs(1.0 - 1.0 / (float(g) * float(inertia)))
        parts.append(f"joint {j}: |1 - 1/(gbar J_rotor)| = {value:.2f}{' **> 1**' if value >= 1 else ''}")
    return (f"Why TDC suffers on the elastic arm: above a gear's resonance the encoder on the motor sees the rotor "
            f"alone, and Remark 1's TDE condition must then hold for the rotor's inertia (`{robot}`, the paper's "
            f"gbar): " + "; ".join(parts) + ". Where it exceeds 1 the time-delay estimate feeds back more than "
            "the rotor's own inertia and a limit cycle at the gear resonance follows.")


def sensitivity_section(add: Callable[[str], None], results: Path) -> None:
    path = results / "sensitivity.csv"
    if not path.is_file():
        return
    table = pd.read_csv(path)
    runs = pd.read_csv(results / "sensitivity_runs.csv") if (results / "sensitivity_runs.csv").is_file() else None
    add("## What decides the numbers (global sensitivity, `impc-bench sensitivity`)\n")
    plants = "" if runs is None else f" ({len(runs)} plants x IMPC, TDC, TSMC, CTC, Scenario 1 at the paper presets)"
    add("Morris screening (SALib) over the plausible plant space of the paper's arm (`impc_bench/study/"
        f"plant_space.py`: its factors, bounds and their sources){plants}. mu* is the mean absolute elementary "
        "effect of a factor moved over its whole range, on the log of a Table II quantity (so 0.69 = a factor 2) or "
        "on a claim's margin (`impc_bench/study/claims.py`); `results/sensitivity.csv`, "
        "`results/fig17_sensitivity.png`.\n")
    add("| quantity | top factors (mu*) |")
    add("|---|---|")
    for quantity, group in table.groupby("quantity", sort=False):
        best = group.sort_values("mu_star", ascending=False).head(3)
        add(f"| {quantity} | " + ", ".join(f"{r.factor} ({r.mu_star:.2g})" for r in best.itertuples()) + " |")
    ranks = table.groupby("factor")["mu_star"].median().sort_values(ascending=False)
    add(f"\nOver all quantities the median mu* ranks the factors {', '.join(ranks.index[:4])} first and "
        f"{', '.join(ranks.index[-3:])} last.")
    if runs is not None:
        claims = [c for c in runs.columns if str(c).startswith("claim_")]
        add(" Share of the screened plants on which each claim holds: "
            + ", ".join(f"{c[len('claim_'):]} {100 * float((runs[c] > 0).mean()):.0f} %" for c in claims) + ".")
    add("")


def uncertainty_section(add: Callable[[str], None], results: Path) -> None:
    path = results / "calibration.csv"
    if not path.is_file():
        return
    table = pd.read_csv(path)
    best = table["misfit"].min()
    near = table[table["misfit"] <= 2 * best]
    add("## The claims under plant uncertainty (`impc-bench calibrate`)\n")
    add(f"The calibration tried {len(table)} plants (`results/calibration.csv`); best misfit {best:.3g} (sum of "
        "squared log ratios over TDC's and IMPC's three RMS errors and J; the goal was <= 1.0). Per fitted "
        "quantity at the best plant (ours vs the paper):")
    row = table.loc[table["misfit"].idxmin()]
    parts = []
    for controller in ("tdc", "impc"):
        for key, paper in zip(("rms_1", "rms_2", "rms_3", "J"), PAPER_TABLE2[controller]):
            parts.append(f"{controller.upper()} {key} {row[f'{controller}_{key}']:.3g} vs {paper:g}")
    add("; ".join(parts) + ".\n")
    plants = pd.read_csv(results / "uncertainty.csv") if (results / "uncertainty.csv").is_file() else None
    if plants is None:
        add(f"On the {len(near)} plants within 2x the best misfit, the share on which each Scenario-1 claim holds:\n")
        add("| claim | share of plants within 2x the best misfit |")
        add("|---|---|")
        for claim, text in CLAIMS.items():
            column = f"claim_{claim}"
            if column in near:
                add(f"| {text} | {100 * float((near[column] > 0).mean()):.0f} % |")
        add("")
        return
    from impc_bench.study.calibration import wilson_interval

    add(f"{len(near)} plants lie within 2x the best misfit. The Scenario-1 claims are decided on every one of them "
        "from the calibration's own episodes (`results/calibration.csv`, its `claim_*` margins). "
        + ("Every claim was run on every one of them" if len(plants) >= len(near) else
           f"Every claim was run on a uniform random sample of {len(plants)} of them")
        + " (`impc-bench calibrate --uncertainty-only`; `results/uncertainty.csv`: Scenario 1 with IMPC, TDC, TSMC, "
        "Scenarios 2-6 and the Ts sweep with IMPC, the calibration's episode length; 17 episodes per plant)"
        + (", in brackets the 95 % Wilson interval of the share" if len(plants) >= len(near) else
           ", whose share estimates the share of all of them (in brackets its 95 % Wilson interval)")
        + ". The share of the plants on which each claim holds:\n")
    every_claim = f"all {len(plants)}" if len(plants) >= len(near) else f"a sample of {len(plants)}"
    add(f"| claim | all {len(near)} plants (Scenario 1) | {every_claim} (every claim) |")
    add("|---|---|---|")
    for claim, text in CLAIM_TEXT.items():
        column = f"holds_{claim}"
        if column not in plants:
            continue
        values = plants[column].dropna().astype(bool)
        margins = near[f"claim_{claim}"].dropna() if f"claim_{claim}" in near else None
        every = "-" if margins is None or not len(margins) else (
            f"{100 * float((margins > 0).mean()):.0f} % ({int((margins > 0).sum())} of {len(margins)})")
        low, high = wilson_interval(int(values.sum()), len(values))
        add(f"| {text} | {every} | {100 * float(values.mean()):.0f} % ({int(values.sum())} of {len(values)}; "
            f"{100 * low:.0f}-{100 * high:.0f} %) |")
    add("")
