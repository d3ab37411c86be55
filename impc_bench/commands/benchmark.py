"""The benchmark protocol: tune on training trajectories, rank on held-out ones, with intervals.

    impc-bench benchmark                              # conf/protocol/default.yaml: 3 robots x 3 built-ins
    impc-bench benchmark --protocol paper_arm         # the paper's arm only (< 10 min on 2 cores)
    impc-bench benchmark --quick                      # the same protocol, small (CI)
    impc-bench benchmark --controllers impc,tdc,tsmc,plugin:examples.pid_gravity.pid_gravity:PIDGravity

For every robot and controller of the protocol (impc_bench/study/protocol.py): an Optuna study of the
protocol's budget whose objectives are the means over the training references (the tuning engine,
study/tuning.py; --workers processes share it; an existing study is continued, --fresh starts anew); the
pick (lowest J on the feasible front) and every point of the feasible training front re-run on every test
reference at every sensing level; each finished group of test episodes is recorded in --runs-dir's
``tests.jsonl`` (study/test_records.py), so a stopped run resumes its test phase as it resumes its studies.
Writes into --results (results/benchmark/ for the default protocol, results/benchmark_<name>/ for another):
``leaderboard.csv``,
``fronts.csv`` (every trial: training objectives; test means of the evaluated points), ``tests.csv``
(every test episode), ``fig_benchmark_<robot>.png``, ``timing.csv`` and ``SUMMARY.md`` (the verdicts).
"""

from __future__ import annotations

import contextlib
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd

from impc_bench.config import ConfigError
from impc_bench.results.run_files import provenance
from impc_bench.study import launch, test_records, tuning
from impc_bench.study import protocol as proto
from impc_bench.study.storage import check_url
from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.files import write_csv, write_text
from impc_bench.util.paths import portable_path, work_dir


def _evaluate(task: tuple) -> list[dict]:
    """A group of test episodes (one target, reference and sensing level; front points differing in their
    parameters): run together in the batch engine when the protocol's batch > 1."""
    target, settings, trials, points, reference, sensing, duration = task
    problem = tuning.Problem(target, settings, [], [])
    results = proto.evaluate_points(problem, points, reference, sensing, duration)
    return [{"robot": target.robot, "controller": target.label, "trial": trial, "reference": reference.label,
             "family": reference.family, "sensing": proto.sensing_label(sensing), **metrics}
            for trial, metrics in zip(trials, results)]


CLAIMS_MARK = "## Claims per controller"


def write_claims(results: Path, focus: str | None) -> int:
    """results/claims.csv and SUMMARY.md's claims section (replaced, the rest of SUMMARY.md kept): for each focus
    controller its paired, Holm-corrected claims against every other one and the best built-in
    (results/claims.py)."""
    from impc_bench.results import claims

    tests_path = results / "tests.csv"
    if not tests_path.is_file():
        print(f"impc-bench benchmark: error: --results {results} holds no tests.csv (run the protocol first)",
              file=sys.stderr)
        return 2
    tests = pd.read_csv(tests_path)
    names = list(dict.fromkeys(tests["controller"])) if focus is None else focus.split(",")
    # a focus controller the failure rule left untested (untested.csv) gets a sentence, not an error
    untested_path = results / "untested.csv"
    untested = pd.read_csv(untested_path) if untested_path.is_file() else pd.DataFrame()
    listed = set(untested["controller"].dropna().astype(str)) if "controller" in untested else set()
    not_tested = listed - set(tests["controller"])  # (an untested.csv of before names no controller)
    try:
        tables = [claims.claims_table(tests, name) if name not in not_tested else
                  pd.DataFrame(columns=list(claims.COLUMNS)) for name in names]
    except ValueError as exc:
        print(f"impc-bench benchmark: error: {exc}", file=sys.stderr)
        return 2
    write_csv(results / "claims.csv", pd.concat(tables, ignore_index=True))
    summary = results / "SUMMARY.md"
    kept = summary.read_text().split(CLAIMS_MARK)[0].rstrip() + "\n\n" if summary.is_file() else ""
    section = [CLAIMS_MARK, "", "Paired over the test references (every controller ran the same ones): the mean log "
               "ratio with a bootstrap 95 % interval, Holm-corrected per focus controller (results/claims.py, "
               "docs/benchmark.md).", ""]
    for name, table in zip(names, tables):
        if name in not_tested:
            section += [f"**{name}**: not tested (no feasible trial under the failure rule; untested.csv), so it has "
                        "no claims.", ""]
            continue
        section += [*claims.claims_markdown(table), ""] if not table.empty else [
            f"**{name}**: no other controller was tested beside it (the others had no feasible trial, or there are "
            "none), so there is nothing to compare it with.", ""]
    # how the interval narrows with the number of test references: subsets of the references there are (the
    # first focus controller's J against the second controller's; 12 or 24 need a protocol testing on more)
    protocol_references = int(tests["reference"].nunique())
    more = results / "tests_widths.csv"  # the picks on further references (benchmark --widths N)
    if more.is_file():
        tests = pd.concat([claims.picks(tests), pd.read_csv(more)], ignore_index=True)
    references = int(tests["reference"].nunique())
    # --widths N counts trajectories: each is tracked in every scenario of the protocol (labels s3/..., s4/...)
    trajectories = int(tests["reference"].astype(str).str.replace(r"^s\d+/", "", regex=True).nunique())
    if len(names) and len(dict.fromkeys(tests["controller"])) > 1 and references >= 3:
        other = next(c for c in dict.fromkeys(tests["controller"]) if c != names[0])
        counts = sorted({c for c in (3, 6, 12, 24, references) if c <= references})
        widths = claims.interval_width_by_count(tests, names[0], other, counts=counts)
        write_csv(results / "claims_width.csv", widths)
        if not widths.empty:
            mean = widths.groupby("references")["log_width"].mean()
            section += [f"Interval width against the number of test references ({names[0]} / {other}, J, the mean "
                        "width of the log-ratio interval over random subsets; claims_width.csv): "
                        + ", ".join(f"{int(k)}: {v:.3g}" for k, v in mean.items())
                        + f" (the protocol tests on {protocol_references} references"
                        + (f"; its picks ran on {references} with benchmark --widths {trajectories}"
                           + (f", {trajectories} trajectories in each of {references // trajectories} scenarios"
                              if trajectories != references else "") + ")"
                           if references > protocol_references else ")") + ".", ""]
    write_text(summary, kept + "\n".join(section))
    print(f"claims of {', '.join(names)}: {results / 'claims.csv'}, {summary}")
    from impc_bench.results.report import refresh_benchmark_section

    if refresh_benchmark_section(results.parent):  # results/REPORT.md beside the protocol's folder
        print(f"REPORT.md's benchmark section re-rendered: {results.parent / 'REPORT.md'}")
    return 0


def plant_record() -> dict:
    """The plant these results were made on (the defaults of plant.*, the numerics every episode used): REPORT
    says so beside them, and results of an earlier plant are labelled as such."""
    from dataclasses import asdict

    from impc_bench.config.schema import PlantConfig

    return {k: v for k, v in asdict(PlantConfig()).items() if isinstance(v, (int, float, str, bool))}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench benchmark", description=describe(__doc__))
    parser.add_argument("--protocol", default="default", help="a conf/protocol/ name or a protocol file")
    parser.add_argument("--quick", action="store_true", help="the protocol made small: 8 trials, 1 s episodes")
    parser.add_argument("--robots", default=None, help="only these of the protocol's robots (comma-separated)")
    parser.add_argument("--controllers", default=None, help="instead of the protocol's (built-ins, plugin:mod:Class)")
    parser.add_argument("--workers", type=int, default=2, help="processes per study and for the test episodes")
    parser.add_argument("--batch", type=int, default=None,
                        help="trials and test episodes run together in the batch engine (default: the protocol's "
                             "budget.batch, 1)")
    parser.add_argument("--storage", default=None, help="Optuna RDB URL (default: journal files under --runs-dir)")
    parser.add_argument("--fresh", action="store_true", help="start the protocol's studies and test records anew")
    parser.add_argument("--runs-dir", type=Path, default=None, help="journals (default outputs/benchmark/<name>)")
    parser.add_argument("--results", type=Path, default=None,
                        help="the results folder (default: results/benchmark/ for the default protocol, "
                             "results/benchmark_<name>/ for another, so that one protocol's never overwrite another's)")
    parser.add_argument("--focus", default=None,
                        help="the controller(s) whose claims table SUMMARY.md and claims.csv get, comma-separated "
                             "(default: every controller in turn)")
    parser.add_argument("--claims-only", action="store_true",
                        help="only (re)write claims.csv and SUMMARY.md's claims from --results' tests.csv")
    parser.add_argument("--widths", type=int, default=None, metavar="N",
                        help="only the interval-width study: the picks of the protocol's complete studies on N test "
                             "trajectories, each in every scenario of the protocol (the protocol's and further seeds "
                             "of its families; tests_widths.csv), then "
                             "claims_width.csv and SUMMARY.md's width line at 3/6/12/24/N references")
    launch.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.widths is not None and (args.claims_only or args.fresh):
        print("impc-bench benchmark: error: --widths is not allowed with --claims-only or --fresh: it reads the "
              "protocol's complete studies", file=sys.stderr)
        return 2
    try:
        protocol = proto.Protocol.load(args.protocol)
    except ConfigError as exc:
        print(f"impc-bench benchmark: error: {exc}", file=sys.stderr)
        return 2
    args.results = args.results or work_dir() / "results" / proto.results_folder(protocol.name)
    if args.claims_only:
        return write_claims(args.results, args.focus)
    try:
        if args.quick:
            protocol = protocol.quick()
        if args.batch is not None:
            if args.batch < 1:
                raise ConfigError(f"--batch {args.batch} is not allowed: expected an integer >= 1")
            from dataclasses import replace

            protocol = replace(protocol, batch=args.batch)
        robots = args.robots.split(",") if args.robots else list(protocol.robots)
        controllers = args.controllers.split(",") if args.controllers else list(protocol.controllers)
        outside = [r for r in robots if r not in protocol.robots]
        if outside:  # --robots picks among the protocol's robots (its help); another arm is another protocol
            raise ConfigError(f"--robots {','.join(robots)} is not allowed: expected names from the protocol's "
                              f"robots {list(protocol.robots)} (another arm: a protocol file that lists it)")
        for flag, names in (("--robots", robots), ("--controllers", controllers)):
            if len(set(names)) < len(names):
                raise ConfigError(f"{flag} {','.join(names)} is not allowed: a name is given twice (each once)")
        prefix = f"{protocol.name}{'-quick' if args.quick else ''}-"
        targets = tuning.parse_targets(robots, controllers, prefix)
        names = list(dict.fromkeys(t.label for t in targets))  # what the tables call them (a plugin's own name)
        unknown = [f for f in (args.focus.split(",") if args.focus else []) if f not in names]
        if unknown:  # before the protocol runs, not after it
            raise ConfigError(f"--focus {unknown[0]} is not allowed: expected one of {', '.join(names)} (the "
                              "controllers this benchmark runs, as its tables name them)")
        # the flags' own checks first: composing every target's episodes below takes tens of seconds
        runs_dir = args.runs_dir or work_dir() / "outputs" / "benchmark" / (protocol.name + ("-quick" * args.quick))
        launcher = launch.from_arguments(args, args.workers, runs_dir / "slurm")
        if args.storage:
            args.storage = check_url(args.storage)
        settings = protocol.settings()
        widths = proto.more_references(protocol, args.widths) if args.widths is not None else ()
        problems = {t: tuning.Problem.build(t, settings) for t in targets}  # every target refused up front
        for problem in {t.robot: p for t, p in problems.items()}.values():  # every test episode kind, per robot
            for reference in dict.fromkeys((*protocol.test, *widths)):
                for sensing in protocol.test_sensing:
                    proto.test_config(problem, reference, sensing, protocol.test_duration)
    except ConfigError as exc:
        print(f"impc-bench benchmark: error: {exc}", file=sys.stderr)
        return 2
    demand = proto.reference_demand(protocol, robots)
    notes = proto.demand_notes(demand, protocol.max_saturated_fraction) if protocol.limit_rule == "scenario" else []
    for line in notes:  # before hours of tuning: what the failure rule will make of a controller without limits
        print(f"note: {line}", flush=True)
    t0 = time.time()
    timing, tables = [], []
    for i, (target, problem) in enumerate(problems.items(), start=1):
        start = time.time()
        journal = runs_dir / "journal" / f"{target.study_name}.log"
        existing = 0
        if not args.fresh and (journal.is_file() or args.storage):
            with contextlib.suppress(ConfigError):
                existing = len(tuning.read_study(target, settings, tuning.storage_for(args.storage, journal))
                               .get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))
        if args.widths is not None and existing < settings.trials:
            print(f"impc-bench benchmark: error: --widths {args.widths} is not allowed yet: the study "
                  f"{target.study_name} holds {existing} of its {settings.trials} trials in {runs_dir} (run "
                  "impc-bench benchmark with this protocol first)", file=sys.stderr)
            return 2
        print(f"{i}/{len(problems)} tune {target.robot}/{target.label}: {settings.trials} trials on "
              f"{len(protocol.train)} training references", flush=True)
        try:
            # (a line a minute: a study of the default protocol takes 10-45 min)
            study = tuning.run_study(problem, journal, args.workers, args.storage, args.fresh, progress=60.0)
        except tuning.WorkerFailed as exc:
            print(f"impc-bench benchmark: error: {exc}", file=sys.stderr)
            return 1
        table = tuning.trials_table(study, target, settings)
        table["pick"] = False
        if table["pareto"].any():
            table.loc[tuning.pick(table).name, "pick"] = True
        for metric, column in (("rms_error_mean_deg", "rms_error_mean_deg"), ("rms_delta_u_mean", "rms_delta_u_mean"),
                               ("cost_J", "cost_J")):
            table[f"train_{metric}"] = table[column]
        tables.append(table)
        timing.append({"phase": "tune", "robot": target.robot, "controller": target.label, "trials": len(table),
                       "batch": protocol.batch,
                       "trials_run_now": len(table) - min(existing, len(table)),  # the rest: an earlier run's
                       "wall_s": round(time.time() - start, 1)})
    trials = pd.concat(tables, ignore_index=True)
    if args.widths is not None:
        return _width_study(args, protocol, problems, trials, widths, launcher)
    tasks = []
    for target in problems:
        points = _points(trials, target)
        size = max(1, protocol.batch)
        for reference in protocol.test:  # ordered so that a worker's consecutive tasks share one composition
            for sensing in protocol.test_sensing:
                for first in range(0, len(points), size):  # up to `batch` front points per task, in lockstep
                    group = points[first:first + size]
                    tasks.append((target, settings, [t for t, _ in group], [p for _, p in group], reference, sensing,
                                  protocol.test_duration))
    untested = []
    for target in problems:  # a result, not a crash: the controller is reported and left out of the test
        mine = trials[(trials["robot"] == target.robot) & (trials["controller"] == target.label)]
        if not mine["pareto"].astype(bool).any():
            line = _untested_line(target, mine)  # (its reason: the hardware limit or the scenario's input limit)
            print(f"impc-bench benchmark: {line} (limit_rule={protocol.limit_rule}, max_saturated_fraction="
                  f"{settings.max_saturated_fraction}); not tested", file=sys.stderr)
            untested.append({"robot": target.robot, "controller": target.label, "line": line})
    if not tasks:
        print(f"impc-bench benchmark: error: protocol {protocol.name}: no controller has a feasible trial, so nothing "
              "can be tested; expected a larger budget or max_saturated_fraction (the studies are kept)",
              file=sys.stderr)
        return 2
    episodes = sum(len(task[2]) for task in tasks)
    records = test_records.TestRecords(runs_dir / test_records.FILE_NAME, fresh=args.fresh)
    context = {"settings": settings.recorded(), "test_duration": protocol.test_duration, "plant": plant_record()}
    keys = [_task_key(context, task) for task in tasks]
    todo = [i for i, key in enumerate(keys) if records.get(key) is None]
    done = len(tasks) - len(todo)
    print(f"test: {episodes} episodes (front points x {len(protocol.test)} references x "
          f"{len(protocol.test_sensing)} sensing levels; batch {protocol.batch})"
          + (f"; {done} of {len(tasks)} groups recorded by an earlier run ({records.path})" if done else ""),
          flush=True)
    start = time.time()
    commit = provenance().get("git_commit")
    # one group per task (local): each is recorded as it ends, so a stopped run loses at most the groups running
    launcher.map(_evaluate, [tasks[i] for i in todo], progress=_progress("test groups", start), local_chunksize=1,
                 on_result=lambda j, rows: records.add(keys[todo[j]], rows, commit))
    results = [row for key in keys for row in records.get(key)]
    timing.append({"phase": "test", "robot": "all", "controller": "all", "trials": episodes, "batch": protocol.batch,
                   "wall_s": round(time.time() - start, 1)})
    tests = pd.DataFrame(results)
    picks = trials.loc[trials["pick"], ["robot", "controller", "trial"]]
    tests["pick"] = tests.merge(picks.assign(pick=True), on=["robot", "controller", "trial"], how="left")[
        "pick"].fillna(False).astype(bool).to_numpy()
    board = proto.leaderboard(tests, trials)
    fronts = _fronts(trials, tests)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "leaderboard.csv", board)
    write_csv(args.results / "fronts.csv", fronts)
    write_csv(args.results / "tests.csv", tests)
    write_csv(args.results / "demand.csv", demand)
    untested_table = pd.DataFrame(untested, columns=["robot", "controller", "line"])
    write_csv(args.results / "untested.csv", untested_table)
    wall = time.time() - t0
    timing.append({"phase": "total", "robot": "all", "controller": "all", "trials": len(trials),
                   "wall_s": round(wall, 1)})
    write_csv(args.results / "timing.csv", pd.DataFrame(timing))
    import yaml

    write_text(args.results / "protocol.yaml", yaml.safe_dump({  # what these results were made with
        "name": protocol.name, "quick": args.quick, "file": portable_path(protocol.path),
        "robots": robots, "controllers": controllers, **proto.recorded_settings(protocol),
        "plant": plant_record()}, sort_keys=False))
    from impc_bench.results.benchmark_figures import benchmark_figure, summary_text

    for robot in robots:
        benchmark_figure(tests, trials, robot, args.results / f"fig_benchmark_{robot}.png")
    write_text(args.results / "SUMMARY.md", summary_text(protocol, board, tests, wall, args.quick, notes,
                                                                untested_table))
    if write_claims(args.results, args.focus) != 0:  # (and REPORT.md's benchmark section, where there is one)
        return 2
    print(f"done in {wall:.0f} s: {args.results / 'leaderboard.csv'}")
    print("\n".join(proto.verdicts(board, tests.groupby(["robot", "controller", "sensing", "trial"], as_index=False)
                                   .mean(numeric_only=True))))
    return 0


def _untested_line(target: Any, mine: pd.DataFrame) -> str:
    """SUMMARY.md's line for a controller with no feasible trial: how many, and the reason of the trial closest to
    the failure rule (the smallest share of steps at the hardware limit or beyond the scenario's input limit)."""
    if mine.empty:
        return f"{target.robot}/{target.label}: no trial"
    shares = mine[["hardware_limit_fraction", "input_excess_fraction"]].astype(float).fillna(1.0).max(axis=1)
    closest = mine.loc[shares.idxmin()]
    return (f"{target.robot}/{target.label}: none of its {len(mine)} trials is feasible; the closest (trial "
            f"{int(closest['trial'])}): {closest['rejected'] or 'rejected'}")


def _task_key(context: dict, task: tuple) -> str:
    """A test group's key in the records (study/test_records.py): what decides its numbers."""
    target, _settings, trials, points, reference, sensing, duration = task
    return test_records.group_key(context, target.robot, target.label, target.section, trials, points,
                                  reference.label, sensing, duration)


def _progress(what: str, start: float) -> Any:
    """A launcher's progress callback: a line every tenth of the tasks, with the time since ``start`` and, before
    the end, the time left at the rate so far."""
    def report(n: int, total: int) -> None:
        if n % max(1, total // 10) == 0 or n == total:
            spent = time.time() - start
            left = f"; about {spent / n * (total - n) / 60:.0f} min left" if n < total else ""
            print(f"  {n}/{total} {what} ({spent:.0f} s{left})", flush=True)

    return report


def _points(trials: pd.DataFrame, target: tuning.Target, only_pick: bool = False) -> list[tuple[int, dict]]:
    """(trial, parameters) of a target's feasible front (or its pick alone), from the trials table."""
    rows = trials[(trials["robot"] == target.robot) & (trials["controller"] == target.label)
                  & trials["pick" if only_pick else "pareto"].astype(bool)]
    prefix_cols = f"{tuning.PARAM_PREFIX}{target.section}."
    return [(int(row["trial"]), {c[len(prefix_cols):]: (v.item() if hasattr(v, "item") else v)
                                 for c, v in row.items()
                                 if c.startswith(prefix_cols) and not (isinstance(v, float) and np.isnan(v))})
            for _, row in rows.iterrows()]


def _width_study(args: Any, protocol: proto.Protocol, problems: dict, trials: pd.DataFrame,
                 references: tuple, launcher: Any) -> int:
    """``--widths N``: each target's pick on the references beyond the protocol's (tests_widths.csv); the claims'
    width line then reads the protocol's test episodes and these together (``write_claims``)."""
    extra = [r for r in references if r not in protocol.test]
    tasks = [(target, problem.settings, [trial], [params], reference, sensing, protocol.test_duration)
             for target, problem in problems.items() for trial, params in _points(trials, target, only_pick=True)
             for reference in extra for sensing in protocol.test_sensing]
    print(f"widths: {len(tasks)} episodes (the picks on {len(extra)} more references x "
          f"{len(protocol.test_sensing)} sensing levels; {len(references)} references in all)", flush=True)
    start = time.time()
    rows = [row for group in launcher.map(_evaluate, tasks, progress=_progress("episodes", start)) for row in group]
    frame = pd.DataFrame(rows).assign(pick=True)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "tests_widths.csv", frame)
    print(f"widths: {len(frame)} episodes in {time.time() - start:.0f} s -> {args.results / 'tests_widths.csv'}")
    return write_claims(args.results, args.focus)


def _fronts(trials: pd.DataFrame, tests: pd.DataFrame) -> pd.DataFrame:
    """Every trial with its training objectives; the evaluated ones with their test means per sensing level."""
    means = tests.groupby(["robot", "controller", "trial", "sensing"])[list(proto.TEST_METRICS)].mean()
    wide = means.unstack("sensing")
    wide.columns = [f"test_{metric}[{sensing}]" for metric, sensing in wide.columns]
    return trials.merge(wide.reset_index(), on=["robot", "controller", "trial"], how="left")


if __name__ == "__main__":
    sys.exit(main())
