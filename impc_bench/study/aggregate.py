"""Gather many runs' summary.json into one table, whatever launcher produced them, and (``--by``)
statistics per group: mean, standard deviation and a 95 % t-interval of the mean.

    python -m impc_bench.aggregate multirun/2026-12-12/10-00-00 -o sweep.csv
    python -m impc_bench.aggregate multirun/... --by controller,robot.payload_mass   # -> <dir>/stats.csv
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.files import read_json, write_csv

#: the configuration sections that make the experiment besides the controller: the arm, its sensing, the
#: numerics, the disturbance, the trajectory and the score (``setup_params``)
SETUP_SECTIONS = ("robot", "sensor", "plant", "disturbance", "reference", "metric")
JOINT_KEYS = ("rms_error_deg", "max_abs_error_deg", "max_abs_position", "max_abs_velocity", "max_abs_torque",
              "rms_delta_u")


def flatten(summary: dict) -> dict:
    row = {k: summary.get(k) for k in ("controller", "robot", "joints", "scenario", "variant", "preset", "horizon",
                                       "ts", "duration",
                                       "cost_J", "diverged", "diverged_at_s", "completed", "qp_failures", "slack_steps",
                                       "deadline_misses", "wall_time_s", "real_time_factor", "config_hash",
                                       "error", "divergence_reason")}
    if summary.get("name"):  # an ad hoc plugin's own name (its controller is "plugin", its config section)
        row["name"] = summary["name"]
    for key in JOINT_KEYS:
        for j, value in enumerate(summary.get(key) or [], start=1):
            row[f"{key}_{j}"] = value
    for kind, values in (summary.get("limits") or {}).items():  # per joint (a number in older summaries)
        for j, value in enumerate(values if isinstance(values, list) else [], start=1):
            row[f"limit_{kind}_{j}"] = value
    for kind, values in (summary.get("constraint_violation") or {}).items():
        for j, value in enumerate(values, start=1):
            row[f"violation_{kind}_{j}"] = value
    for stat, value in (summary.get("step_time_us") or {}).items():
        row[f"step_time_us_{stat}"] = value
    config = summary.get("config") or {}
    section = (config.get("plugin") or {}).get("params") if summary.get("controller") == "plugin" else config.get(
        str(summary.get("controller")))
    # the controller's parameters as run, one comparable text (regress pins them to the preset)
    row["controller_params"] = json.dumps(section, sort_keys=True) if isinstance(section, dict) else None
    # the plant, sensing, task and score as run (regress pins them to the paper configuration's)
    setup = {key: config.get(key) for key in SETUP_SECTIONS if isinstance(config.get(key), dict)}
    row["setup_params"] = json.dumps(setup, sort_keys=True) if setup else None
    for key in ("payload_mass", "mass_scale", "friction_scale"):
        row[f"robot_{key}"] = config.get("robot", {}).get(key)
    row["sensor_encoder_counts_per_rev"] = config.get("sensor", {}).get("encoder_counts_per_rev")
    row["sensor_velocity_filter_hz"] = config.get("sensor", {}).get("velocity_filter_hz")
    row["hardware_limit_fraction"] = summary.get("hardware_limit_fraction")
    row["seed"] = summary.get("seed")
    trial = summary.get("trial") or {}
    if trial:
        row["trial_number"] = trial.get("number")
        row["trial_rejected"] = trial.get("rejected")
        for name, value in zip(trial.get("objectives") or [], trial.get("values") or []):
            row[f"objective_{name}"] = value
    return row


def config_value(summary: dict, key: str):
    """A dotted config key's value in a summary (``robot.payload_mass``), or a top-level summary key."""
    if key in summary and not isinstance(summary[key], dict):
        return summary[key]
    node = summary.get("config") or {}
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return json.dumps(node) if isinstance(node, (list, dict)) else node


def joint_columns(columns, key: str) -> list[str]:
    """The per-joint columns ``<key>_1`` ... ``<key>_n`` among ``columns``, in joint order."""
    found = [c for c in columns if c.startswith(f"{key}_") and c[len(key) + 1:].isdigit()]
    return sorted(found, key=lambda c: int(c.rsplit("_", 1)[1]))


# the statistics' metrics; every joint's rms_error_deg_j and max_abs_error_deg_j are added to them
STAT_METRICS = ("cost_J", "rms_error_mean_deg", "rms_delta_u_mean", "max_abs_torque_max")


def group_stats(runs: pd.DataFrame, by: list[str], metrics: tuple[str, ...] | None = None,
                confidence: float = 0.95) -> pd.DataFrame:
    """Per group of ``by``: number of runs, divergence rate, and for each metric over the runs that
    completed without diverging its mean, standard deviation (ddof 1) and the t-interval of the mean
    at ``confidence`` (mean +- t_{(1+c)/2, n-1} s / sqrt(n); NaN for a single run). A failed or diverged
    run counts in ``runs`` and the rates, never in the means. Default metrics: STAT_METRICS and
    each joint's RMS and max error."""
    from scipy import stats

    runs = runs.copy()
    if metrics is None:
        metrics = (*STAT_METRICS, *joint_columns(runs.columns, "rms_error_deg"),
                   *joint_columns(runs.columns, "max_abs_error_deg"))
    rms_cols = joint_columns(runs.columns, "rms_error_deg")
    du_cols = joint_columns(runs.columns, "rms_delta_u")
    tau_cols = joint_columns(runs.columns, "max_abs_torque")
    runs["rms_error_mean_deg"] = runs[rms_cols].mean(axis=1) if rms_cols else float("nan")
    runs["rms_delta_u_mean"] = runs[du_cols].mean(axis=1) if du_cols else float("nan")
    runs["max_abs_torque_max"] = runs[tau_cols].max(axis=1) if tau_cols else float("nan")
    failed = runs["error"].notna() if "error" in runs else pd.Series(False, index=runs.index)
    # a run stopped before its first step (a signal at start-up) records neither flag: not a divergence, and like
    # any run that did not complete it is no sample of the metric (counted as failed)
    if "completed" in runs:
        failed = failed | runs["completed"].map(lambda v: v is False or v is np.False_)
    flags = runs["diverged"] if "diverged" in runs else pd.Series(False, index=runs.index)
    diverged = flags.fillna(False).astype(bool) & ~failed
    runs["_ok"] = ~failed & ~diverged
    rows = []
    for key, group in runs.groupby(by, dropna=False, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        row = dict(zip(by, key))
        ok = group[group["_ok"]]
        bad = diverged[group.index]
        row.update({"runs": len(group), "failed": int(failed[group.index].sum()), "diverged": int(bad.sum()),
                    "divergence_rate": float(bad.mean())})
        for metric in metrics:
            if metric not in ok:
                continue
            values = ok[metric].dropna().to_numpy(float)
            n = len(values)
            mean = float(values.mean()) if n else float("nan")
            std = float(values.std(ddof=1)) if n > 1 else float("nan")
            half = float(stats.t.ppf((1 + confidence) / 2, n - 1) * std / n ** 0.5) if n > 1 else float("nan")
            row.update({f"{metric}_mean": mean, f"{metric}_std": std, f"{metric}_ci_low": mean - half,
                        f"{metric}_ci_high": mean + half, f"{metric}_n": n})
        rows.append(row)
    return pd.DataFrame(rows)


#: a run folder's own files, never an output of aggregate
RUN_FILES = ("summary.json", "timeseries.csv")
#: the error text of a summary.json that breaks the schema (``summary_problem``)
INVALID_SUMMARY = "not a run summary"

#: a run summary's typed fields (the record app.py and api.py write; docs/outputs.md)
_SUMMARY_TEXT = ("controller", "scenario", "variant", "robot", "config_hash", "timing")
_SUMMARY_FLAGS = ("completed", "diverged")
_SUMMARY_NUMBERS = ("cost_J", "simulated_s", "duration", "ts", "hardware_limit_fraction", "wall_time_s",
                    "real_time_factor", "diverged_at_s", "qp_failures", "deadline_misses", "slack_steps",
                    "late_commands")
_SUMMARY_LISTS = ("rms_error_deg", "rms_error_true_deg", "max_abs_error_deg", "max_abs_torque", "rms_delta_u",
                  "max_abs_position", "max_abs_velocity", "hardware_limit_fraction_per_joint")


def _is_number(value: Any) -> bool:
    """A finite number: summary.json writes a non-finite value as null (and names it under ``non_finite``), so a
    NaN or Infinity token is a hand-edited record, never a run's number."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


#: what a run's ``preset`` records (tuning=paper or tuning=tuned)
PRESETS = ("paper", "tuned")

#: the configuration's numbers a summary is checked against (a number stored as a string there is refused too)
_CONFIG_NUMBERS = ("duration", "ts", "seed", "horizon")


def _inconsistency(summary: dict) -> str | None:
    """Where a summary contradicts itself (its numbers and the configuration it says it was made with), or None:
    a record edited by hand, or two runs' files mixed, is never read as a run."""
    config = summary["config"]
    for key in ("duration", "seed"):
        given, recorded = summary.get(key), config.get(key)
        if given is not None and recorded is not None and _is_number(given) and _is_number(recorded) \
                and abs(float(given) - float(recorded)) > 1e-9 * max(1.0, abs(float(recorded))):
            return f"{key}={given!r} contradicts its config.{key}={recorded!r}"
    if summary.get("variant", "main") == "main":  # a variant sets its own ts and horizon; the main run is the config's
        for key in ("ts", "horizon"):
            given, recorded = summary.get(key), config.get(key)
            if _is_number(given) and _is_number(recorded) and abs(float(given) - float(recorded)) > 1e-12:
                return f"{key}={given!r} contradicts its config.{key}={recorded!r}"
    for key in ("controller", "preset"):  # (config.controller: a record naming one; config.preset: the label's)
        if key in config and config[key] is not None and summary.get(key) is not None \
                and config[key] != summary[key]:
            return f"{key}={summary[key]!r} contradicts its config.{key}={config[key]!r}"
    if summary.get("preset") is not None and summary["preset"] not in PRESETS:
        return f"preset={summary['preset']!r} is not allowed: expected one of {', '.join(PRESETS)}"
    controllers = config.get("controllers")  # the run's controller is one its config ran
    if isinstance(controllers, list) and controllers and isinstance(summary.get("controller"), str) \
            and summary["controller"] not in controllers:
        return f"controller={summary['controller']!r} contradicts its config.controllers={controllers!r}"
    robot_cfg = config.get("robot") if isinstance(config.get("robot"), dict) else {}
    name = robot_cfg.get("name") or (Path(str(robot_cfg.get("model_path", ""))).stem or None)
    if isinstance(summary.get("robot"), str) and name and not str(summary["robot"]).startswith(str(name)):
        return f"robot={summary['robot']!r} contradicts its config's robot ({name})"
    joints = summary.get("joints")
    if _is_number(joints):
        for key in _SUMMARY_LISTS:
            value = summary.get(key)
            if isinstance(value, list) and len(value) != int(joints):
                return f"{key} has {len(value)} values for joints={joints}"
    simulated, duration, ts = summary.get("simulated_s"), summary.get("duration"), summary.get("ts")
    if all(_is_number(v) for v in (simulated, duration, ts)):
        if simulated > duration + 1e-9:
            return f"simulated_s={simulated!r} is longer than duration={duration!r}"
        whole = summary.get("completed") is True and summary.get("diverged") is False
        if whole and abs(simulated - duration) > ts / 2 + 1e-9:  # a complete run that did not diverge ran it all
            return (f"simulated_s={simulated!r} is not duration={duration!r} although the run completed without "
                    "diverging")
    return None


def summary_problem(summary: Any) -> str | None:
    """Why ``summary`` (a parsed summary.json) is not a run's record, or None: an object with a
    ``controller`` and a boolean ``completed`` (or a failed job's ``error`` text), text fields text,
    flags booleans, numbers numbers (or null), per-joint fields lists of numbers (or nulls). A number
    stored as a string is refused, never read."""
    if not isinstance(summary, dict):
        return f"a JSON {type(summary).__name__}, expected an object"
    if "error" in summary:  # a failed run's record: what went wrong, in words
        if not isinstance(summary["error"], str):
            return f"error={summary['error']!r} is not text"
        return None if summary["error"].strip() else "error='' is empty: a failed run's record names what went wrong"
    for key in ("controller", "completed"):
        if key not in summary:
            return f"no {key!r} field"
    if not isinstance(summary.get("config"), dict) or not summary["config"]:  # what the run was made with
        return "no 'config' recorded (the configuration the run was made with)"
    for key in _SUMMARY_TEXT:
        if (summary.get(key) is not None or key == "controller") and not isinstance(summary[key], str):
            return f"{key}={summary[key]!r} is not text"
    for key in _SUMMARY_FLAGS:
        if key in summary and not isinstance(summary[key], bool):
            return f"{key}={summary[key]!r} is not a boolean"
    for key in _SUMMARY_NUMBERS:
        if summary.get(key) is not None and not _is_number(summary[key]):
            return f"{key}={summary[key]!r} is not a number"
        if _is_number(summary.get(key)) and summary[key] < 0:  # every one of them is a size, a count or a time
            return f"{key}={summary[key]!r} is negative"
    for key in _SUMMARY_LISTS:
        value = summary.get(key)
        if isinstance(value, list) and any(_is_number(v) and v < 0 for v in value):
            return f"{key}={value!r} has a negative value"
    for key in _CONFIG_NUMBERS:
        value = summary["config"].get(key)
        if value is not None and not _is_number(value):
            return f"config.{key}={value!r} is not a number"
    problem = _inconsistency(summary)
    if problem:
        return problem
    for key in _SUMMARY_LISTS:
        value = summary.get(key)
        if value is not None and not (isinstance(value, list) and all(v is None or _is_number(v) for v in value)):
            return f"{key}={value!r} is not a list of numbers"
    return None


def _key_twice(path: Path) -> str | None:
    """A key an object of the JSON file holds twice (``"cost_J": 999, ..., "cost_J": 0.5``), or None."""
    found: list[str] = []

    def pairs(items: list) -> dict:
        keys = [k for k, _ in items]
        found.extend(sorted({k for k in keys if keys.count(k) > 1}))
        return dict(items)

    try:
        json.loads(path.read_text(), object_pairs_hook=pairs)
    except (OSError, ValueError):
        return None
    return f"{found[0]!r} is given twice (JSON would keep the last)" if found else None


def collect(root: Path, config_keys: list[str] | tuple[str, ...] = ()) -> pd.DataFrame:
    """One row per summary.json below ``root`` (the path of its folder in column ``run_dir``), plus a
    column per dotted config key asked for."""
    rows = []
    for path in sorted(Path(root).rglob("summary.json")):
        summary = read_json(path) if path.is_file() else None
        twice = _key_twice(path) if isinstance(summary, dict) else None
        if twice is not None:  # JSON keeps the last of a key given twice: an edited record, never read
            rows.append({"run_dir": str(path.parent.relative_to(root)), "error": f"{INVALID_SUMMARY}: {twice}",
                         "completed": False})
            continue
        if not isinstance(summary, dict):  # not JSON, not an object ([1, 2], null, "hello"), a folder
            rows.append({"run_dir": str(path.parent.relative_to(root)), "error": "unreadable summary.json",
                         "completed": False})
            continue
        problem = summary_problem(summary)
        if problem is not None:  # valid JSON of another schema, numbers as strings: marked, never read as a run
            rows.append({"run_dir": str(path.parent.relative_to(root)), **flatten(summary),
                         "error": f"{INVALID_SUMMARY}: {problem}", "completed": False})
            continue
        row = {"run_dir": str(path.parent.relative_to(root)), **flatten(summary)}
        row.update({key: config_value(summary, key) for key in config_keys})
        rows.append(row)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench aggregate", description=describe(__doc__))
    parser.add_argument("root", type=Path, help="folder holding run folders (a Hydra sweep dir, results, ...)")
    parser.add_argument("-o", "--output", type=Path, default=None, help="CSV to write (default: <root>/runs.csv)")
    parser.add_argument("--by", default=None, help="comma-separated keys (e.g. controller,robot.payload_mass): "
                        "also write per-group mean, std and 95 %% t-interval to <root>/stats.csv (or --stats)")
    parser.add_argument("--stats", type=Path, default=None, help="where --by writes its table")
    args = parser.parse_args(argv)
    if args.stats is not None and not args.by:  # (the table --by writes: without it nothing would go there)
        print("impc_bench.aggregate: error: --stats is not allowed without --by (it is where the --by table goes)",
              file=sys.stderr)
        return 2
    if not args.root.is_dir():
        print(f"impc_bench.aggregate: error: {args.root} is not a folder", file=sys.stderr)
        return 2
    for flag, path in (("--output", args.output), ("--stats", args.stats)):  # never over a run's own files
        if path is not None and (path.name in RUN_FILES or path.suffix.lower() != ".csv" or path.is_dir()):
            print(f"impc_bench.aggregate: error: {flag} {path} is not allowed: expected a .csv file path (not a "
                  f"folder, not a run's {' or '.join(RUN_FILES)})", file=sys.stderr)
            return 2
    output = args.output if args.output is not None else args.root / "runs.csv"
    stats = args.stats if args.stats is not None else args.root / "stats.csv"
    if args.by and output.resolve() == stats.resolve():  # the stats table would replace the runs table
        print(f"impc_bench.aggregate: error: --stats {stats} is not allowed: it is the runs table's file too "
              "(--output); expected two files", file=sys.stderr)
        return 2
    by = [key.strip() for key in args.by.split(",")] if args.by is not None else []
    if args.by is not None and (not by or not all(by)):
        print(f"impc_bench.aggregate: error: --by {args.by!r} is not allowed: expected comma-separated keys (e.g. "
              "controller,robot.payload_mass)", file=sys.stderr)
        return 2
    frame = collect(args.root, config_keys=[k for k in by if k not in ("controller", "scenario", "variant")])
    if frame.empty:
        print(f"impc_bench.aggregate: error: no summary.json below {args.root}", file=sys.stderr)
        return 2
    errors = frame.get("error", pd.Series(index=frame.index, dtype=object)).astype(str)
    unreadable = frame[errors.eq("unreadable summary.json") | errors.str.startswith(INVALID_SUMMARY)]
    if len(unreadable) == len(frame):
        first = unreadable.iloc[0]
        print(f"impc_bench.aggregate: error: no valid run summary below {args.root} ({len(frame)} summary.json; "
              f"{first['run_dir']}: {first['error']})", file=sys.stderr)
        return 2
    for run_dir, why in zip(unreadable["run_dir"], unreadable["error"]):
        print(f"impc_bench.aggregate: skipped {run_dir}: {why}", file=sys.stderr)
    frame = frame.drop(unreadable.index)
    unknown = [key for key in by if key not in frame.columns or frame[key].isna().all()]
    if unknown:
        known = sorted(c for c in frame.columns if not c.startswith(("config.", "provenance.")))
        print(f"impc_bench.aggregate: error: --by {','.join(unknown)} is not allowed: expected summary keys "
              f"(e.g. {', '.join(known[:12])}, ...) or config keys present in the runs (e.g. robot.payload_mass)",
              file=sys.stderr)
        return 2
    out = args.output or args.root / "runs.csv"
    target = out
    try:
        write_csv(out, frame)
        print(f"{len(frame)} runs -> {out}")
        if by:
            table = group_stats(frame, by)
            target = args.stats or args.root / "stats.csv"
            write_csv(target, table)
            print(f"{len(table)} groups by {','.join(by)} -> {target}")
    except OSError as exc:
        print(f"impc_bench.aggregate: error: cannot write {target}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
