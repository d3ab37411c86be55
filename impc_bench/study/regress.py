"""Check runs against the stored regression thresholds (upper bounds on J and RMS errors, and the
relations between runs that the paper claims and our measurements show).

    python -m impc_bench.regress results/                  # results/runs.csv, or any folder of runs
    python -m impc_bench.regress outputs/reproduce --thresholds conf/regression.yaml
    python -m impc_bench.regress results/ --write-thresholds  # refresh bounds: measured * (1 + margin)

Exit code 0 when every bound and relation holds, 1 with a readable table of what broke.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from impc_bench.study.aggregate import INVALID_SUMMARY
from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.paths import CONF_DIR

DEFAULT_THRESHOLDS = CONF_DIR / "regression.yaml"


def load_runs(path: Path) -> pd.DataFrame:
    """A table of runs from a runs.csv, or from the summary.json files below a folder."""
    from impc_bench.study.aggregate import collect

    path = Path(path)
    if path.is_file() and path.suffix.lower() != ".csv":  # a summary.json, a log: no table of runs
        raise OSError(f"expected a folder of runs or a runs.csv, not the file {path.name}")
    if path.is_file():
        frame = _cells(pd.read_csv(path, dtype={"scenario": str}))
    elif (path / "runs.csv").is_file():
        frame = _cells(pd.read_csv(path / "runs.csv", dtype={"scenario": str}))
    else:
        frame = collect(path)
    if "scenario" in frame:
        frame["scenario"] = frame["scenario"].astype(str)
    return frame


def _cells(frame: pd.DataFrame) -> pd.DataFrame:
    """A runs.csv read cell by cell where a column is text: one bad cell ("yes" among booleans, "abc" among
    numbers) makes pandas read its whole column as strings, and the check would blame every row; here "True" and
    "False" are booleans, a number literal a number, anything else stays text and is refused in its own row."""
    def cell(value: Any) -> Any:
        if not isinstance(value, str):
            return value
        if value in ("True", "False"):
            return value == "True"
        try:
            return float(value)
        except ValueError:
            return value

    for column in frame.columns:
        text = frame[column].dtype == object or pd.api.types.is_string_dtype(frame[column])
        if column not in _TEXT_COLUMNS and text:
            frame[column] = frame[column].map(cell).astype(object)
    return frame


#: columns that are text in a runs.csv (never read as numbers or booleans)
_TEXT_COLUMNS = ("scenario", "variant", "controller", "robot", "run_dir", "config_hash", "error", "preset",
                 "controller_params", "setup_params", "divergence_reason", "controller_class", "git_commit")


PAPER_ROBOT = "arm3dof"  # robot=default; an entry without `robot` is about it


def _select(runs: pd.DataFrame, scenario: str, variant: str, controller: str,
            robot: str = PAPER_ROBOT) -> pd.DataFrame:
    # diagnostic runs (another plant) never stand in for the paper's runs
    folders = runs.get("run_dir", pd.Series("", index=runs.index)).astype(str)
    plain = runs[~(folders.eq("diagnostics") | folders.str.startswith("diagnostics/"))]  # reproduce's own folder
    # the thresholds hold for the configured parameters (tuning=paper); tuned runs are not that
    plain = plain[plain.get("preset", pd.Series("paper", index=plain.index)).astype(object).fillna("paper") == "paper"]
    # runs recorded before summaries named their robot are the paper arm's
    robots = plain.get("robot", pd.Series(PAPER_ROBOT, index=plain.index)).astype(object).fillna(PAPER_ROBOT)
    chosen = plain[(plain["scenario"] == str(scenario)) & (plain["variant"] == variant)
                   & (plain["controller"] == controller) & (robots == robot)]
    # one run is one piece of evidence: a copy of its folder (or its row twice) has its configuration hash, seed
    # and numbers. The hash does not cover the code, so a rerun after a code change shares hash and seed with the
    # old run: with other numbers it is another run, and both are checked (never the first one found only)
    if not {"config_hash", "seed"} <= set(chosen):
        return chosen
    # a copy agrees in every recorded field but where it lies and what the clock measured (a rerun's wall and step
    # times differ, its numbers do not): a copy with another error, completion, divergence or metric is checked
    numbers = [c for c in chosen.columns if c not in ("config_hash", "seed") and not _clock_field(c)]
    key = chosen[numbers].astype(str)
    frame = pd.concat([chosen[["config_hash", "seed"]].astype(str), key], axis=1)
    known = chosen["config_hash"].notna() & chosen["seed"].notna()  # (a run without them is its own)
    copies = known & frame.duplicated()
    return chosen[~copies]


def _clock_field(column: str) -> bool:
    """A runs-table column that differs between identical reruns: the folder, wall and CPU clocks, provenance."""
    return column in ("run_dir", "wall_time_s", "real_time_factor", "deadline_misses", "late_commands") or \
        column.startswith(("step_time_us", "step_time_clock", "provenance"))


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
    margin = data.get("margin", 0.2)
    if not (isinstance(margin, (int, float)) and not isinstance(margin, bool) and 0 <= margin < 100):
        raise ThresholdsError(f"--thresholds {path}: margin={margin!r} is not allowed: expected a number in [0, 100) "
                              "(the bounds are the measured values x (1 + margin))")
    unknown = sorted(set(data) - {"margin", "runs", "relations"})
    if unknown:
        raise ThresholdsError(f"--thresholds {path}: unknown key(s) {unknown}, expected margin, runs, relations")
    seen: dict[tuple, int] = {}
    for i, entry in enumerate(data.get("runs") or []):
        _check_entry(path, f"runs[{i}]", entry, ENTRY_KEYS, ("scenario", "controller"))
        key = (entry.get("robot", PAPER_ROBOT), str(entry["scenario"]), entry.get("variant", "main"),
               entry["controller"])
        if key in seen:  # its runs would be checked and counted twice
            raise ThresholdsError(f"--thresholds {path}: runs[{i}] is not allowed: it repeats runs[{seen[key]}] (the "
                                  "same robot, scenario, variant and controller); expected each once")
        seen[key] = i
        if not any(key in entry for key in BOUND_KEYS):  # it would "hold" on any run: counted as a bound, checking none
            raise ThresholdsError(f"--thresholds {path}: runs[{i}] has no bound: expected at least one of "
                                  f"{', '.join(BOUND_KEYS)}")
    for i, relation in enumerate(data.get("relations") or []):
        kind = relation.get("type") if isinstance(relation, dict) else None
        if kind not in RELATION_KEYS:
            raise ThresholdsError(f"--thresholds {path}: relations[{i}].type={kind!r} is not allowed: expected one "
                                  f"of {sorted(RELATION_KEYS)}")
        _check_entry(path, f"relations[{i}]", relation, RELATION_KEYS[kind], tuple(RELATION_KEYS[kind]))
    return data


#: what a thresholds entry may hold: where it applies, its pinned settings, its bounds
ENTRY_KEYS = ("scenario", "variant", "controller", "robot", "duration", "ts", "horizon", "cost_J", "rms_error_deg")
#: the bounds an entry holds (at least one)
BOUND_KEYS = ("cost_J", "rms_error_deg")
RELATION_KEYS = {"cost_ratio": ("type", "scenario", "better", "worse", "factor"),
                 "max_torque": ("type", "scenarios", "controller", "limit"),
                 "increasing": ("type", "scenario", "controller", "metric", "order")}
_NUMBER_KEYS = ("duration", "ts", "horizon", "cost_J", "factor", "limit")


def _check_entry(path: Path, where: str, entry: Any, allowed: tuple[str, ...], required: tuple[str, ...]) -> None:
    """One thresholds entry: a mapping of known keys, the required ones present, numbers finite numbers, bounds
    lists of finite numbers: a misspelt key or a word for a number is refused, never skipped."""
    import math

    if not isinstance(entry, dict):
        raise ThresholdsError(f"--thresholds {path}: {where}={entry!r} is not allowed: expected a mapping")
    unknown = sorted(set(entry) - set(allowed))
    if unknown:
        raise ThresholdsError(f"--thresholds {path}: {where} has unknown key(s) {unknown}: expected only "
                              f"{', '.join(allowed)}")
    missing = [k for k in required if k not in entry]
    if missing:
        raise ThresholdsError(f"--thresholds {path}: {where} lacks {missing}")

    def finite(value: Any) -> bool:
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

    for key in _NUMBER_KEYS:
        if key in entry and not (finite(entry[key]) and entry[key] > 0):  # a bound or a setting: positive
            raise ThresholdsError(f"--thresholds {path}: {where}.{key}={entry[key]!r} is not allowed: expected a "
                                  "finite number > 0")
    if "rms_error_deg" in entry and not (isinstance(entry["rms_error_deg"], list) and entry["rms_error_deg"]
                                         and all(finite(v) and v > 0 for v in entry["rms_error_deg"])):
        raise ThresholdsError(f"--thresholds {path}: {where}.rms_error_deg={entry['rms_error_deg']!r} is not "
                              "allowed: expected a list of finite numbers > 0, one per joint")
    # names that no run can have: an entry that could only ever be "missing" (or skipped by --present-only)
    names = _known_names()
    for key, kind in (("scenario", "scenarios"), ("controller", "controllers"), ("better", "controllers"),
                      ("robot", "robots")):
        if key in entry and str(entry[key]) not in names[kind]:
            raise ThresholdsError(f"--thresholds {path}: {where}.{key}={entry[key]!r} is not allowed: expected one "
                                  f"of {sorted(names[kind])}")
    for key, kind in (("worse", "controllers"), ("scenarios", "scenarios")):
        for value in entry.get(key, []) if isinstance(entry.get(key), list) else []:
            if str(value) not in names[kind]:
                raise ThresholdsError(f"--thresholds {path}: {where}.{key} holds {value!r}, not allowed: expected "
                                      f"names of {sorted(names[kind])}")


def _known_names() -> dict[str, set[str]]:
    """The scenarios (conf/scenario), controllers (built-in and installed) and robot labels (conf/robot: the
    model file's stem, "_elastic" for an elastic one, or robot.name) a run can record."""
    from impc_bench.controllers.registry import available
    from impc_bench.study.compose import group_choices
    from impc_bench.util.paths import CONF_DIR

    robots = {PAPER_ROBOT}
    for file in (CONF_DIR / "robot").glob("*.yaml"):
        data = yaml.safe_load(file.read_text()) or {}
        section = data.get("robot", {}) if isinstance(data, dict) else {}
        stem = Path(str(section.get("model_path", "arm3dof.xml"))).stem
        robots |= {stem, f"{stem}_elastic"}
        if section.get("name"):
            robots.add(str(section["name"]))
    return {"scenarios": set(group_choices("scenario")), "controllers": set(available()), "robots": robots}


def _name(robot: str, scenario: Any, variant: str, controller: str) -> str:
    """A checked run's label: robot, scenario/variant/controller, and the preset the bounds are for."""
    return f"{robot}:{scenario}/{variant}/{controller} (paper preset)"


#: what an entry of the thresholds file may pin; a run that differs in one of them is refused
SETTINGS = ("duration", "ts", "horizon")
#: a summary's fields as the check reads them: booleans, numbers (or None where a run gave none)
_NUMERIC_PREFIXES = ("cost_J", "rms_error_deg_", "max_abs_torque_")
#: a summary's settings and counts, numbers
_NUMERIC_FIELDS = ("seed", "duration", "ts", "horizon", "simulated_s", "steps")


class SettingsMismatch(ThresholdsError):
    """Runs that match an entry but were made with other settings (a 3 s run against 30 s bounds)."""


def summary_problem(row: pd.Series) -> str | None:
    """Why a run's summary cannot be read as one (the schema: ``diverged`` a boolean, J and the per-joint
    numbers numbers or missing, no run error), or None."""
    error = row.get("error")
    if isinstance(error, str) and error:
        return f"the run failed ({error[:80]})"
    diverged = row.get("diverged")
    if not isinstance(diverged, (bool, np.bool_)):
        return f"diverged={diverged!r} is not a boolean"
    for column in _NUMERIC_FIELDS:  # a number stored as a string is refused, never read
        value = row.get(column)
        if isinstance(value, (str, bool, np.bool_)):
            return f"{column}={value!r} is not a number"
    completed = row.get("completed")
    if completed is not True and completed is not np.True_:  # an interrupted run is no evidence that a bound holds
        return f"the run did not complete (completed={completed!r})"
    for column, value in row.items():
        if str(column).startswith(_NUMERIC_PREFIXES) and not (
                value is None or (isinstance(value, (int, float, np.integer, np.floating))
                                  and not isinstance(value, (bool, np.bool_)))):
            return f"{column}={value!r} is not a number"
        if str(column).startswith(_NUMERIC_PREFIXES) and value is not None and pd.notna(value) and value < 0:
            return f"{column}={value!r} is negative"
    return None


def check(runs: pd.DataFrame, thresholds: dict[str, Any], present_only: bool = False,
          counts: dict[str, int] | None = None) -> list[tuple[str, str, str]]:
    """(what, limit, measured) for every broken bound or relation; empty when all hold. Every run that
    matches an entry is checked (all seeds; ``counts``: how many per entry). A summary that breaks the
    schema is a broken entry (never read as a pass); runs whose duration, ts or horizon differ from what
    the entry pins raise ``SettingsMismatch``. ``present_only``: a bound or relation without any run is
    skipped (and not counted in ``counts``) instead of reported missing."""
    broken: list[tuple[str, str, str]] = []
    mismatched: list[str] = []
    counts = {} if counts is None else counts

    def matching(scenario, variant, controller, robot=PAPER_ROBOT, pinned: dict | None = None,
                 entry: bool = True) -> pd.DataFrame:
        """The valid runs of one entry (``entry``: a bound, counted and its bad summaries reported; a
        relation reuses them, neither counted nor reported twice)."""
        name = _name(robot, scenario, variant, controller)
        rows = _select(runs, scenario, variant, controller, robot)
        if "error" in rows:  # a failed run breaks its entry, whatever it recorded before failing (never a pass)
            errors = rows["error"].astype(object)
            bogus = errors.astype(str).str.startswith(INVALID_SUMMARY) | errors.eq("unreadable summary.json")
            failed = rows[errors.notna() & ~bogus]  # (a summary that is no record: reported as such below)
            if entry and not failed.empty:
                for _, row in failed.iterrows():
                    broken.append((f"{name} {row.get('run_dir', '')}".rstrip(), "a run that did not fail",
                                   f"the run failed: {row['error']}"))
                counts[name] = counts.get(name, 0) + len(failed)
            rows = rows.drop(failed.index)
            if rows.empty and not failed.empty:
                return rows
        for key, wanted in (pinned or {}).items():
            if key not in rows and not rows.empty:  # a runs.csv without the column: unknown, never assumed
                mismatched.append(f"{name}: the runs record no {key} (thresholds: {wanted})")
                return rows.iloc[0:0]
            if key not in rows:
                continue
            values = pd.to_numeric(rows[key], errors="coerce")
            off = rows[~np.isclose(values, float(wanted), rtol=1e-9, atol=0.0)]
            for _, row in off.iterrows():
                mismatched.append(f"{name} {row.get('run_dir', '?')} has {key}={row[key]} (thresholds: {wanted})")
            rows = rows.drop(off.index)
        if entry and "controller_params" in rows and not rows.empty:  # the paper preset's parameters, not others
            wanted_params = preset_params(robot, scenario, controller)
            for index, row in rows.iterrows():
                given = row.get("controller_params")
                if isinstance(given, str) and wanted_params is not None and json.loads(given) != wanted_params:
                    differ = _differences(json.loads(given), wanted_params)
                    mismatched.append(f"{name} {row.get('run_dir', '?')} has other {controller} parameters than "
                                      f"the paper preset ({differ})")
                    rows = rows.drop(index)
        if entry and "setup_params" in rows and not rows.empty:  # the paper's plant, sensing and task, not others
            wanted_setup = preset_setup(robot, scenario)
            for index, row in rows.iterrows():
                flat = _flat_mismatch(row, wanted_setup)
                if flat:  # a table's own columns that contradict its setup (an edited runs.csv)
                    mismatched.append(f"{name} {row.get('run_dir', '?')} has {flat}")
                    rows = rows.drop(index)
                    continue
                given = row.get("setup_params")
                if isinstance(given, str) and wanted_setup is not None and json.loads(given) != wanted_setup:
                    differ = _nested_differences(json.loads(given), wanted_setup)
                    mismatched.append(f"{name} {row.get('run_dir', '?')} was made on another plant, sensing or task "
                                      f"than the thresholds' ({differ})")
                    rows = rows.drop(index)
        if rows.empty:
            if not present_only:
                broken.append((name, "a run", "missing"))
            return rows
        good = []
        for index, row in rows.iterrows():
            problem = summary_problem(row)
            if problem and entry:
                broken.append((f"{name} {row.get('run_dir', '')}".rstrip(), "a valid summary", problem))
            elif not problem:
                good.append(index)
        if entry:
            counts[name] = counts.get(name, 0) + len(rows)
        return rows.loc[good]

    for entry in thresholds.get("runs", []):
        robot = entry.get("robot", PAPER_ROBOT)
        pinned = {key: entry[key] for key in SETTINGS if key in entry}
        rows = matching(entry["scenario"], entry.get("variant", "main"), entry["controller"], robot, pinned)
        name = _name(robot, entry["scenario"], entry.get("variant", "main"), entry["controller"])
        for _, row in rows.iterrows():
            where = f" [{row['run_dir']}]" if len(rows) > 1 and "run_dir" in row else ""
            if bool(row["diverged"]):
                broken.append((f"{name}{where} diverged", "False", "True"))
            if "cost_J" in entry and not (pd.notna(row["cost_J"]) and row["cost_J"] <= entry["cost_J"]):
                broken.append((f"{name}{where} cost_J", f"<= {entry['cost_J']:.4g}", _shown(row["cost_J"])))
            measured = [c for c in row.index if str(c).startswith("rms_error_deg_") and pd.notna(row[c])]
            if "rms_error_deg" in entry and len(entry["rms_error_deg"]) != len(measured):
                broken.append((f"{name}{where} rms_error_deg", f"{len(entry['rms_error_deg'])} bounds",
                               f"{len(measured)} joints"))
            for j, bound in enumerate(entry.get("rms_error_deg", []), start=1):
                value = row.get(f"rms_error_deg_{j}")
                if not (pd.notna(value) and value <= bound):
                    broken.append((f"{name}{where} rms_error_deg joint {j}", f"<= {bound:.4g}", _shown(value)))
    for rel in thresholds.get("relations", []):
        kind = rel["type"]
        if kind == "cost_ratio":  # better's J below factor x each worse's J, on every pair of their runs
            best = matching(rel["scenario"], "main", rel["better"], entry=False)
            for worse in rel["worse"]:
                other = matching(rel["scenario"], "main", worse, entry=False)
                if best.empty or other.empty:
                    continue
                highest, lowest = best["cost_J"].astype(float).max(), other["cost_J"].astype(float).min()
                if not highest < rel["factor"] * lowest:
                    broken.append((f"scenario {rel['scenario']}: J {rel['better']} < {rel['factor']} x J {worse}",
                                   f"< {rel['factor'] * lowest:.4g}", f"{highest:.4g}"))
        elif kind == "max_torque":
            for scenario in rel["scenarios"]:
                rows = matching(scenario, "main", rel["controller"], entry=False)
                if rows.empty:
                    continue
                columns = [c for c in rows.columns if str(c).startswith("max_abs_torque_")]
                peak = float(np.nanmax(rows[columns].astype(float).to_numpy()))
                if not peak <= rel["limit"] + 1e-9:
                    broken.append((f"scenario {scenario}: max abs torque", f"<= {rel['limit']}", f"{peak:.6g}"))
        elif kind == "increasing":  # every run of a variant below every run of the next
            spans = []
            for variant in rel["order"]:
                rows = matching(rel["scenario"], variant, rel["controller"], entry=False)
                spans.append(None if rows.empty else (float(rows[rel["metric"]].min()),
                                                      float(rows[rel["metric"]].max())))
            if None not in spans and not all(a[1] < b[0] for a, b in zip(spans, spans[1:])):
                broken.append((f"{rel['scenario']}: {rel['metric']} increasing over {rel['order']}", "increasing",
                               ", ".join(f"{lo:.4g}" if lo == hi else f"{lo:.4g}..{hi:.4g}" for lo, hi in spans)))
        else:
            raise ThresholdsError(f"unknown relation type {kind!r}: expected cost_ratio, max_torque or increasing")
    if mismatched:
        more = f" (and {len(mismatched) - 1} more)" if len(mismatched) > 1 else ""
        raise SettingsMismatch(f"runs made with other settings than the thresholds': {mismatched[0]}{more}; "
                               "rerun them at the thresholds' settings, or pass other --thresholds")
    return broken


def _shown(value: Any) -> str:
    """A measured number as the table shows it; 'missing' where the summary has none (null, a short list)."""
    try:
        return "missing" if value is None or pd.isna(value) else f"{float(value):.4g}"
    except (TypeError, ValueError):
        return repr(value)


_PRESETS: dict[tuple[str, str, str], Any] = {}


def preset_params(robot: str, scenario: str, controller: str) -> Any:
    """The controller's section as ``tuning=paper`` composes it for this robot and scenario (what the
    thresholds are about), as plain data; None where it cannot be composed (a plugin, another robot)."""
    key = (robot, str(scenario), controller)
    if key not in _PRESETS:
        from omegaconf import OmegaConf

        from impc_bench.config import ConfigError
        from impc_bench.study.compose import compose_overrides

        group = "default" if robot == PAPER_ROBOT else robot
        try:
            cfg = compose_overrides([f"robot={group}", f"scenario='{scenario}'", f"controller={controller}",
                                     "tuning=paper"])
            _PRESETS[key] = OmegaConf.to_container(cfg[controller], resolve=True)
        except (ConfigError, KeyError, AttributeError):
            _PRESETS[key] = None
    return _PRESETS[key]


_SETUPS: dict[tuple[str, str], Any] = {}


def preset_setup(robot: str, scenario: str) -> Any:
    """The robot, sensor, plant, disturbance, reference and metric sections as the paper configuration
    composes them for this robot and scenario (aggregate's ``setup_params``); None where it cannot be composed."""
    key = (robot, str(scenario))
    if key not in _SETUPS:
        from omegaconf import OmegaConf

        from impc_bench.config import ConfigError
        from impc_bench.study.aggregate import SETUP_SECTIONS
        from impc_bench.study.compose import compose_overrides

        group = "default" if robot == PAPER_ROBOT else robot
        try:
            cfg = compose_overrides([f"robot={group}", f"scenario='{scenario}'", "tuning=paper"])
            _SETUPS[key] = {k: OmegaConf.to_container(cfg[k], resolve=True) for k in SETUP_SECTIONS if k in cfg}
        except (ConfigError, KeyError, AttributeError):
            _SETUPS[key] = None
    return _SETUPS[key]


#: runs-table columns that repeat a setup value (aggregate's flat columns): (column, section, key)
_FLAT_SETUP = (("robot_payload_mass", "robot", "payload_mass"), ("robot_mass_scale", "robot", "mass_scale"),
               ("robot_friction_scale", "robot", "friction_scale"),
               ("sensor_encoder_counts_per_rev", "sensor", "encoder_counts_per_rev"),
               ("sensor_velocity_filter_hz", "sensor", "velocity_filter_hz"))


def _flat_mismatch(row: pd.Series, wanted: Any) -> str | None:
    """The first flat setup column of a runs-table row that differs from the thresholds' setup, or None."""
    if not isinstance(wanted, dict):
        return None
    for column, section, key in _FLAT_SETUP:
        if column not in row or pd.isna(row[column]):
            continue
        expected = (wanted.get(section) or {}).get(key)
        if isinstance(expected, (int, float)) and not np.isclose(float(row[column]), float(expected)):
            return f"{column}={row[column]} (thresholds' setup: {expected})"
    return None


def _nested_differences(given: Any, wanted: Any, prefix: str = "") -> str:
    """The dotted keys where two nested mappings differ, with both values (the first three)."""
    diff: list[str] = []

    def walk(a: Any, b: Any, path: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{path}.{k}" if path else str(k))
        elif a != b:
            diff.append(f"{path}={a!r} vs {b!r}")

    walk(given, wanted, prefix)
    return "; ".join(diff[:3]) + ("; ..." if len(diff) > 3 else "") if diff else "differ"


def _differences(given: Any, wanted: Any) -> str:
    keys = sorted(set(given) | set(wanted)) if isinstance(given, dict) and isinstance(wanted, dict) else []
    diff = [f"{k}: {given.get(k)!r} vs {wanted.get(k)!r}" for k in keys if given.get(k) != wanted.get(k)]
    return "; ".join(diff[:3]) + ("; ..." if len(diff) > 3 else "") if diff else "differ"


def measured_thresholds(runs: pd.DataFrame, template: dict[str, Any]) -> dict[str, Any]:
    """``template`` with every run's bounds replaced by the worst measured value over its runs (all seeds)
    times (1 + margin), and the settings the runs were made with (``SETTINGS``) pinned."""
    from impc_bench.study.aggregate import joint_columns

    margin = float(template.get("margin", 0.2))
    out = dict(template)
    entries, missing = [], []
    for entry in template.get("runs", []):
        robot = entry.get("robot", PAPER_ROBOT)
        rows = _select(runs, entry["scenario"], entry.get("variant", "main"), entry["controller"], robot)
        if rows.empty:
            missing.append(_name(robot, entry["scenario"], entry.get("variant", "main"), entry["controller"]))
            continue
        bad = [summary_problem(row) for _, row in rows.iterrows()]
        if any(bad):
            raise ThresholdsError(f"--write-thresholds: a summary cannot be read: {next(b for b in bad if b)}")
        new = dict(entry)
        for key in SETTINGS:
            values = rows[key].dropna().unique() if key in rows else []
            if len(values) == 1:
                new[key] = values[0].item() if hasattr(values[0], "item") else values[0]
            elif len(values) > 1:
                label = _name(robot, entry["scenario"], entry.get("variant", "main"), entry["controller"])
                raise ThresholdsError(f"--write-thresholds: the runs of {label} differ in {key} ({sorted(values)})")
        new["cost_J"] = float(f"{rows['cost_J'].astype(float).max() * (1 + margin):.4g}")
        new["rms_error_deg"] = [float(f"{rows[c].astype(float).max() * (1 + margin):.4g}")
                                for c in joint_columns(rows.columns, "rms_error_deg") if rows[c].notna().any()]
        entries.append(new)
    if missing:
        raise ThresholdsError(f"--write-thresholds: no runs for {len(missing)} entries ({missing[0]}"
                              f"{', ...' if len(missing) > 1 else ''}); nothing written")
    out["runs"] = entries
    return out


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench regress", description=describe(__doc__))
    parser.add_argument("runs", type=Path, help="runs.csv, a folder holding runs.csv, or a folder of run folders")
    parser.add_argument("--thresholds", type=Path, default=DEFAULT_THRESHOLDS)
    parser.add_argument("--write-thresholds", action="store_true",
                        help="rewrite the thresholds file's bounds from these runs (measured x (1 + margin))")
    parser.add_argument("--present-only", action="store_true",
                        help="check only the bounds and relations whose runs are present (e.g. one scenario)")
    args = parser.parse_args(argv)
    if not args.runs.exists():
        print(f"impc-bench regress: error: {args.runs} does not exist", file=sys.stderr)
        return 2
    try:
        thresholds = read_thresholds(args.thresholds)
        runs = load_runs(args.runs)
        errors = runs.get("error", pd.Series(index=runs.index, dtype=object)).astype(str)
        invalid = runs[errors.str.startswith(INVALID_SUMMARY) | errors.eq("unreadable summary.json")]
        if len(invalid) == len(runs) and len(runs):  # nothing to check: one line (a bogus one matching an entry
            first = invalid.iloc[0]                   # beside good ones breaks that entry: check())
            print(f"impc-bench regress: error: no valid run summary in {args.runs} ({first['run_dir']}/summary.json: "
                  f"{first['error']}; {len(invalid)} of {len(runs)} refused)", file=sys.stderr)
            return 2
        for _, row in invalid.iterrows():
            print(f"  refused {row['run_dir']}/summary.json: {row['error']}")
        if runs.empty or not {"scenario", "variant", "controller"} <= set(runs.columns):
            print(f"impc-bench regress: error: no runs with summaries in {args.runs}", file=sys.stderr)
            return 2
        lacking = [c for c in ("controller_params", "setup_params") if c not in runs]
        if lacking:  # an older runs.csv: the parameters and the plant it was made with are unknown, never assumed
            print(f"impc-bench regress: error: {args.runs} records no {' and no '.join(lacking)} (the parameters "
                  "and the plant the runs were made with); regenerate it with impc-bench aggregate or reproduce",
                  file=sys.stderr)
            return 2
        if args.write_thresholds:
            args.thresholds.write_text(yaml.safe_dump(measured_thresholds(runs, thresholds), sort_keys=False))
            print(f"thresholds written to {args.thresholds}")
            return 0
        counts: dict[str, int] = {}
        broken = check(runs, thresholds, present_only=args.present_only, counts=counts)
        # a row that names no controller or scenario (an edited table) is never skipped silently
        keys = [k for k in ("controller", "scenario", "variant") if k in runs]
        nameless = runs[runs[keys].isna().any(axis=1) & ~runs.index.isin(invalid.index)] if keys else runs.iloc[:0]
        broken += [(str(row.get("run_dir", f"row {i}")), "a controller, scenario and variant",
                    "missing") for i, row in nameless.iterrows()]
        # a summary that cannot be read is never a pass, whichever entry it would have matched
        broken += [(f"{row['run_dir']}/summary.json", "a valid summary", str(row["error"])[:90])
                   for _, row in invalid.iterrows()
                   if not any(str(row["run_dir"]) in what for what, _, _ in broken)]
    except (ThresholdsError, KeyError, TypeError) as exc:
        reason = str(exc) if isinstance(exc, ThresholdsError) else f"a malformed entry ({type(exc).__name__}: {exc})"
        print(f"impc-bench regress: error: {reason}", file=sys.stderr)
        return 2
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        print(f"impc-bench regress: error: {args.runs}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    total = len(thresholds.get("runs", [])) + len(thresholds.get("relations", []))
    entries = [e for e in thresholds.get("runs", [])]
    held = sum(_name(e.get("robot", PAPER_ROBOT), e["scenario"], e.get("variant", "main"), e["controller"]) in counts
               for e in entries)
    for name, n in counts.items():
        print(f"  {name}: {n} run{'s' * (n != 1)} checked")
    if not broken and not counts:
        print(f"regression check FAILED: no run matches any of the {total} bounds and relations ({args.thresholds})")
        return 1
    if not broken:
        skipped = len(entries) - held
        scope = f"; {skipped} bounds skipped: no run (--present-only)" if skipped else ""
        print(f"regression check passed: {held} bounds on {sum(counts.values())} runs and the relations whose runs "
              f"are present hold{scope} ({args.thresholds})")
        return 0
    width = max(len(b[0]) for b in broken)
    print(f"regression check FAILED: {len(broken)} broken ({args.thresholds})")
    print(f"{'what':<{width}}  {'allowed':<14}  measured")
    for what, limit, value in broken:
        print(f"{what:<{width}}  {limit:<14}  {value}")
    return 1


if __name__ == "__main__":
    sys.exit(main())
