"""Check runs against the stored regression thresholds (upper bounds on J and RMS errors, and the
relations between runs that the paper claims and our measurements show).

    python -m impc_bench.regress results/                  # results/runs.csv, or any folder of runs
    python -m impc_bench.regress outputs/reproduce --thresholds conf/regression.yaml
    python -m impc_bench.regress results/ --write-thresholds  # refresh bounds: measured * (1 + margin)

Exit code 0 when every bound and relation holds, 1 with a readable table of what broke.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from impc_bench.util.paths import CONF_DIR

DEFAULT_THRESHOLDS = CONF_DIR / "regression.yaml"


def load_runs(path: Path) -> pd.DataFrame:
    """A table of runs from a runs.csv, or from the summary.json files below a folder."""
    from impc_bench.study.aggregate import collect

    path = Path(path)
    if path.is_file():
        frame = pd.read_csv(path, dtype={"scenario": str})
    elif (path / "runs.csv").is_file():
        frame = pd.read_csv(path / "runs.csv", dtype={"scenario": str})
    else:
        frame = collect(path)
    if "scenario" in frame:
        frame["scenario"] = frame["scenario"].astype(str)
    return frame


PAPER_ROBOT = "arm3dof"  # robot=default; an entry without `robot` is about it


def _select(runs: pd.DataFrame, scenario: str, variant: str, controller: str,
            robot: str = PAPER_ROBOT) -> pd.DataFrame:
    # diagnostic runs (another plant) never stand in for the paper's runs
    plain = runs[~runs.get("run_dir", pd.Series("", index=runs.index)).astype(str).str.startswith("diagnostics")]
    # the thresholds hold for the configured parameters (tuning=paper); tuned runs are not that
    plain = plain[plain.get("preset", pd.Series("paper", index=plain.index)).fillna("paper") == "paper"]
    # runs recorded before summaries named their robot are the paper arm's
    robots = plain.get("robot", pd.Series(PAPER_ROBOT, index=plain.index)).fillna(PAPER_ROBOT)
    return plain[(plain["scenario"] == str(scenario)) & (plain["variant"] == variant)
                 & (plain["controller"] == controller) & (robots == robot)]


class ThresholdsError(ValueError):
    """A thresholds file that cannot be used (missing, not YAML, a wrong entry)."""


def read_thresholds(path: Path) -> dict[str, Any]:
    """The thresholds file as a mapping; ``ThresholdsError`` (one line) when it is missing or malformed."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ThresholdsError(f"--thresholds {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise ThresholdsError(f"--thresholds {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    if not isinstance(data, dict) or not isinstance(data.get("runs", []), list) \
            or not isinstance(data.get("relations", []), list) or not (data.get("runs") or data.get("relations")):
        raise ThresholdsError(f"--thresholds {path} is not allowed: expected a mapping with lists 'runs' and "
                              "'relations', not both empty")
    return data


def _name(robot: str, scenario: Any, variant: str, controller: str) -> str:
    """A checked run's label: robot, scenario/variant/controller, and the preset the bounds are for."""
    return f"{robot}:{scenario}/{variant}/{controller} (paper preset)"


def check(runs: pd.DataFrame, thresholds: dict[str, Any], present_only: bool = False) -> list[tuple[str, str, str]]:
    """(what, limit, measured) for every broken bound or relation; empty when all hold. ``present_only``:
    a bound or relation whose run is not among ``runs`` is skipped instead of reported missing."""
    broken: list[tuple[str, str, str]] = []

    def one(scenario, variant, controller, robot=PAPER_ROBOT) -> pd.Series | None:
        rows = _select(runs, scenario, variant, controller, robot)
        if rows.empty:
            if not present_only:
                broken.append((_name(robot, scenario, variant, controller), "a run", "missing"))
            return None
        return rows.iloc[0]

    for entry in thresholds.get("runs", []):
        robot = entry.get("robot", PAPER_ROBOT)
        row = one(entry["scenario"], entry.get("variant", "main"), entry["controller"], robot)
        if row is None:
            continue
        name = _name(robot, entry["scenario"], entry.get("variant", "main"), entry["controller"])
        if bool(row.get("diverged")):
            broken.append((f"{name} diverged", "False", "True"))
        if "cost_J" in entry and not row["cost_J"] <= entry["cost_J"]:
            broken.append((f"{name} cost_J", f"<= {entry['cost_J']:.4g}", f"{row['cost_J']:.4g}"))
        for j, bound in enumerate(entry.get("rms_error_deg", []), start=1):
            value = row[f"rms_error_deg_{j}"]
            if not value <= bound:
                broken.append((f"{name} rms_error_deg joint {j}", f"<= {bound:.4g}", f"{value:.4g}"))
    for rel in thresholds.get("relations", []):
        kind = rel["type"]
        if kind == "cost_ratio":  # better's J below factor x each worse's J
            best = one(rel["scenario"], "main", rel["better"])
            for worse in rel["worse"]:
                other = one(rel["scenario"], "main", worse)
                if best is not None and other is not None and not best["cost_J"] < rel["factor"] * other["cost_J"]:
                    broken.append((f"scenario {rel['scenario']}: J {rel['better']} < {rel['factor']} x J {worse}",
                                   f"< {rel['factor'] * other['cost_J']:.4g}", f"{best['cost_J']:.4g}"))
        elif kind == "max_torque":
            for scenario in rel["scenarios"]:
                row = one(scenario, "main", rel["controller"])
                if row is None:
                    continue
                peak = max(row[c] for c in row.index if c.startswith("max_abs_torque_") and pd.notna(row[c]))
                if not peak <= rel["limit"] + 1e-9:
                    broken.append((f"scenario {scenario}: max abs torque", f"<= {rel['limit']}", f"{peak:.6g}"))
        elif kind == "increasing":
            values = []
            for variant in rel["order"]:
                row = one(rel["scenario"], variant, rel["controller"])
                values.append(None if row is None else float(row[rel["metric"]]))
            if None not in values and not all(a < b for a, b in zip(values, values[1:])):
                broken.append((f"{rel['scenario']}: {rel['metric']} increasing over {rel['order']}", "increasing",
                               ", ".join(f"{v:.4g}" for v in values)))
        else:
            raise ThresholdsError(f"unknown relation type {kind!r}: expected cost_ratio, max_torque or increasing")
    return broken


def measured_thresholds(runs: pd.DataFrame, template: dict[str, Any]) -> dict[str, Any]:
    """``template`` with every run's bounds replaced by the measured value times (1 + margin)."""
    from impc_bench.study.aggregate import joint_columns

    margin = float(template.get("margin", 0.2))
    out = dict(template)
    entries = []
    for entry in template.get("runs", []):
        row = _select(runs, entry["scenario"], entry.get("variant", "main"), entry["controller"],
                      entry.get("robot", PAPER_ROBOT)).iloc[0]
        new = dict(entry)
        new["cost_J"] = float(f"{row['cost_J'] * (1 + margin):.4g}")
        new["rms_error_deg"] = [float(f"{row[c] * (1 + margin):.4g}") for c in joint_columns(row.index, "rms_error_deg")
                                if pd.notna(row[c])]
        entries.append(new)
    out["runs"] = entries
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m impc_bench.regress", description=__doc__.split("\n")[0])
    parser.add_argument("runs", type=Path, help="runs.csv, a folder holding runs.csv, or a folder of run folders")
    parser.add_argument("--thresholds", type=Path, default=DEFAULT_THRESHOLDS)
    parser.add_argument("--write-thresholds", action="store_true",
                        help="rewrite the thresholds file's bounds from these runs (measured x (1 + margin))")
    parser.add_argument("--present-only", action="store_true",
                        help="check only the bounds and relations whose runs are present (e.g. one scenario)")
    args = parser.parse_args(argv)
    if not args.runs.exists():
        print(f"impc_bench.regress: error: {args.runs} does not exist", file=sys.stderr)
        return 2
    try:
        thresholds = read_thresholds(args.thresholds)
        runs = load_runs(args.runs)
        if runs.empty or not {"scenario", "variant", "controller"} <= set(runs.columns):
            print(f"impc_bench.regress: error: no runs with summaries in {args.runs}", file=sys.stderr)
            return 2
        if args.write_thresholds:
            args.thresholds.write_text(yaml.safe_dump(measured_thresholds(runs, thresholds), sort_keys=False))
            print(f"thresholds written to {args.thresholds}")
            return 0
        broken = check(runs, thresholds, present_only=args.present_only)
    except (ThresholdsError, KeyError, TypeError) as exc:
        reason = str(exc) if isinstance(exc, ThresholdsError) else f"a malformed entry ({type(exc).__name__}: {exc})"
        print(f"impc_bench.regress: error: {reason}", file=sys.stderr)
        return 2
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        print(f"impc_bench.regress: error: {args.runs}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if not broken:
        n = len(thresholds.get("runs", [])) + len(thresholds.get("relations", []))
        scope = " (those whose runs are present)" if args.present_only else ""
        print(f"regression check passed: {n} bounds and relations{scope} hold ({args.thresholds})")
        return 0
    width = max(len(b[0]) for b in broken)
    print(f"regression check FAILED: {len(broken)} broken ({args.thresholds})")
    print(f"{'what':<{width}}  {'allowed':<14}  measured")
    for what, limit, value in broken:
        print(f"{what:<{width}}  {limit:<14}  {value}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
