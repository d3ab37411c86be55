"""Tune every controller on every robot with the same budget (Optuna), and pick one preset from each front.

    impc-bench tune                                   # 3 robots x 3 built-ins, 250 trials each, 2 workers
    impc-bench tune --robots default \
        --controllers impc,tdc,tsmc,plugin:examples.pid_gravity.pid_gravity:PIDGravity
    impc-bench tune --trials 6 --duration 0.5 --results /tmp/r --preset-dir /tmp/p    # tiny
    impc-bench tune --worker --robots panda7 --controllers impc --index 3 \
        --storage postgresql://...                             # one worker (a Slurm array task)

One Optuna study per (robot, controller) in a shared storage (a journal file under --runs-dir, or
--storage URL), run by --workers processes that share it (impc_bench/study/tuning.py: in-process trials,
the failure rule as a constraint, the budget exact). A study that exists is continued to its budget
(--fresh starts it anew). Writes ``pareto.csv`` (every trial of every study: robot, controller,
objectives, feasibility, J, parameters, Pareto flag; and each controller's configured preset on the same
episode), ``fig13_pareto_<robot>.png``, ``tuning_cost.csv`` (trials per second, the share of wall time
outside episodes) and the presets ``conf/presets/tuned_<robot>.yaml`` (``tuning=tuned``; per controller,
the lowest J of eq. (39) on its feasible front).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from importlib import metadata
from pathlib import Path

import optuna
import pandas as pd

from impc_bench.config import ConfigError
from impc_bench.results.run_files import provenance
from impc_bench.study import storage, tuning
from impc_bench.study.storage import check_url
from impc_bench.util.arguments import ArgumentParser, describe, nonnegative_int
from impc_bench.util.files import write_csv
from impc_bench.util.paths import CHECKOUT_ROOT, work_dir


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    parser = ArgumentParser(prog="impc-bench tune", description=describe(__doc__))
    parser.add_argument("--robots", default=",".join(tuning.base_robots()),
                        help="conf/robot/ names, comma-separated (default: every arm but the plant variants)")
    parser.add_argument("--controllers", default=",".join(tuning.BUILT_INS),
                        help="built-ins, entry points, plugin:module:Class; comma-separated")
    parser.add_argument("--trials", type=int, default=None, help="budget per study (default conf/search/common.yaml)")
    parser.add_argument("--duration", type=float, default=None, help="trial episode [s] (default conf/search)")
    parser.add_argument("--seed", type=nonnegative_int, default=None,
                        help="sampler seed (default conf/search; worker i: + i)")
    parser.add_argument("--workers", type=int, default=2, help="processes sharing each study")
    parser.add_argument("--batch", type=int, default=None,
                        help="trials a worker evaluates together in the batch engine (default conf/search: 1)")
    parser.add_argument("--storage", default=None, help="Optuna RDB URL (default: a journal file per study)")
    parser.add_argument("--fresh", action="store_true", help="delete existing studies first (else: continue them)")
    parser.add_argument("--runs-dir", type=Path, default=work_dir() / "outputs" / "tuning",
                        help="the journals, one per study (default ./outputs/tuning)")
    parser.add_argument("--results", type=Path, default=work_dir() / "results",
                        help="where pareto.csv (merged: only the rows of the studies run now are replaced), "
                             "tuning_cost.csv and fig13_pareto_<robot>.png go (default: ./results)")
    parser.add_argument("--preset-dir", type=Path, default=default_preset_dir(),
                        help="where tuned_<robot>.yaml go (default: conf/presets, which tuning=tuned reads, when run "
                             "from the checkout's root; else ./presets, never into the installed package)")
    parser.add_argument("--collect-only", action="store_true", help="only read the studies and write the results")
    parser.add_argument("--worker", action="store_true", help="run as one worker of one study (Slurm array task)")
    parser.add_argument("--index", type=int, default=None,
                        help="with --worker: this worker's index, its sampler seed offset (default: "
                             "$SLURM_ARRAY_TASK_ID or 0)")
    parser.add_argument("--stale-after", type=float, default=storage.STALE_AFTER_S,
                        help="a running trial whose heartbeat is older than this [s] is a killed worker's: "
                             "failed, not counted, and run again by another worker")
    args = parser.parse_args(argv)
    if args.index is not None and not args.worker:  # (it would be ignored: only a worker has an index)
        parser.error(f"--index {args.index} is not allowed without --worker (the index of one worker of one study)")
    if args.index is None:
        args.index = int(os.environ.get("SLURM_ARRAY_TASK_ID", 0))
    if args.collect_only and args.fresh:  # (collecting deletes nothing: --fresh would be ignored)
        parser.error("--fresh is not allowed with --collect-only: collecting reads the studies, --fresh deletes them")
    if not args.worker:  # every output place refused before the first trial, not after the tuning
        parser.writable("--results", args.results, folder=True)
        parser.writable("--preset-dir", args.preset_dir, folder=True)
        if not args.storage:
            parser.writable("--runs-dir", args.runs_dir, folder=True)
    return args


def default_preset_dir() -> Path:
    """The checkout's conf/presets when run from its root (the committed presets); ./presets otherwise."""
    if CHECKOUT_ROOT is not None and work_dir().resolve() == CHECKOUT_ROOT.resolve():
        return tuning.PRESET_DIR
    return work_dir() / "presets"


def settings_of(args: argparse.Namespace) -> tuning.Settings:
    settings = tuning.Settings.from_file(trials=args.trials, duration=args.duration, seed=args.seed, batch=args.batch)
    settings.check()
    return settings


def journal(args: argparse.Namespace, target: tuning.Target) -> Path:
    return args.runs_dir / "journal" / f"{target.study_name}.log"


def tune_one(args: argparse.Namespace, problem: tuning.Problem) -> dict:
    """Run (or continue) one study with --workers processes (study/tuning.run_study); returns its cost line."""
    path = journal(args, problem.target)
    complete = (optuna.trial.TrialState.COMPLETE,)
    if args.collect_only:
        study = tuning.read_study(problem.target, problem.settings, tuning.storage_for(args.storage, path))
        before, wall = {t.number for t in study.get_trials(deepcopy=False, states=complete)}, 0.0
    else:
        before = set()  # what existed before this run is not this run's cost
        if not args.fresh and (path.is_file() or args.storage):
            with contextlib.suppress(ConfigError):
                old = tuning.read_study(problem.target, problem.settings, tuning.storage_for(args.storage, path))
                before = {t.number for t in old.get_trials(deepcopy=False, states=complete)}
        t0 = time.perf_counter()
        study = tuning.run_study(problem, path, args.workers, args.storage, args.fresh, progress=True)
        wall = time.perf_counter() - t0
    ran = [t for t in study.get_trials(deepcopy=False, states=complete) if t.number not in before]
    episodes = sum(t.user_attrs.get("episode_wall_s", 0.0) for t in ran)
    target = problem.target
    return {"robot": target.robot, "controller": target.label, "trials": len(ran), "workers": args.workers,
            "wall_s": round(wall, 2), "trials_per_s": round(len(ran) / wall, 3) if wall > 0 and ran else None,
            "episode_s": round(episodes, 2),
            "outside_episodes_share": round(1 - episodes / (wall * max(args.workers, 1)), 3) if ran else None}


def main(argv: list[str] | None = None) -> int:
    args = arguments(argv)
    try:
        settings = settings_of(args)
        for flag, names in (("--robots", args.robots.split(",")), ("--controllers", args.controllers.split(","))):
            if len(set(names)) < len(names):  # (the same study twice, and every row of it twice in pareto.csv)
                raise ConfigError(f"{flag} {','.join(names)} is not allowed: a name is given twice (each once)")
        targets = tuning.parse_targets(args.robots.split(","), args.controllers.split(","))
        unknown = [r for r in args.robots.split(",") if r not in tuning.robots()]
        if unknown:
            raise ConfigError(f"--robots {','.join(unknown)} is not allowed: expected names from {tuning.robots()}")
        if args.workers < 1:
            raise ConfigError(f"--workers {args.workers} is not allowed: expected an integer >= 1")
        if args.index < 0:
            raise ConfigError(f"--index {args.index} is not allowed: expected an integer >= 0")
        if not args.stale_after > 0:
            raise ConfigError(f"--stale-after {args.stale_after} is not allowed: expected seconds > 0")
        if args.storage:
            # one line, exit 2: a missing driver, a bad URL, no answer
            args.storage = check_url(args.storage, must_exist=args.collect_only)
        if args.worker:
            if len(targets) != 1:
                raise ConfigError(f"--worker runs one study: expected one robot and one controller, got "
                                  f"{len(targets)} ({', '.join(t.study_name for t in targets)})")
            (target,) = targets
            problem = tuning.Problem.build(target, settings)
            path = journal(args, target)
            study = tuning.open_study(target, settings, tuning.storage_for(args.storage, path), worker=args.index,
                                      local=False)
            done = tuning.run_worker(problem, study, stale_after_s=args.stale_after)
            print(f"worker {args.index} of {target.study_name}: {done} trials; the study holds "
                  f"{len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))} complete "
                  f"of its budget {storage.budget_of(study)}", flush=True)
            return 0
        problems = {t: tuning.Problem.build(t, settings) for t in targets}  # all refused before the first trial
        if args.collect_only:  # nothing is written unless every study is there
            for target in targets:
                if not args.storage and not journal(args, target).is_file():
                    raise ConfigError(f"--collect-only: no journal {journal(args, target)} (check --runs-dir or "
                                      "--storage): nothing to collect")
                tuning.read_study(target, settings, tuning.storage_for(args.storage, journal(args, target)))
    except ConfigError as exc:
        print(f"impc-bench tune: error: {exc}", file=sys.stderr)
        return 2
    claim = None
    if not args.worker and not args.storage:  # two local runs would each fail the other's running trials
        from impc_bench.results.run_files import claim_folder

        try:
            claim = claim_folder(args.runs_dir / "journal", key="--runs-dir",
                                 hint="wait for it, or use another --runs-dir (workers that share one study on "
                                      "purpose: --storage, docs/tuning.md)")
        except ConfigError as exc:
            print(f"impc-bench tune: error: {exc}", file=sys.stderr)
            return 2
    try:
        return _run(args, settings, targets, problems)
    finally:
        if claim is not None:
            claim.unlink(missing_ok=True)


def _run(args: argparse.Namespace, settings: tuning.Settings, targets: list, problems: dict) -> int:
    """Every study of ``targets`` to its budget, then pareto.csv, tuning_cost.csv, the presets and fig13."""
    prov = provenance()  # before this script writes anything: the commit the trials ran on
    t0 = time.time()
    tables, costs, picks = [], [], {}
    failed: dict[str, str] = {}  # studies every trial of which failed: their commonest reason
    for i, target in enumerate(targets, start=1):
        print(f"{i}/{len(targets)} {target.study_name}: " + ("collecting" if args.collect_only else
              f"{settings.trials} trials, {args.workers} workers"), flush=True)
        problem = problems[target]
        try:
            costs.append(tune_one(args, problem))
            study = tuning.read_study(target, settings, tuning.storage_for(args.storage, journal(args, target)))
        except ConfigError as exc:
            print(f"impc-bench tune: error: {exc}", file=sys.stderr)
            return 2
        except tuning.WorkerFailed as exc:
            print(f"impc-bench tune: error: {exc}", file=sys.stderr)
            return 1
        table = tuning.trials_table(study, target, settings)
        reason = tuning.all_failed(table)
        if reason:
            failed[target.study_name] = reason
        paper = pd.DataFrame([tuning.paper_row(problem)])
        tables.append(pd.concat([table, paper], ignore_index=True))
        try:
            picks[target] = (problem, tuning.pick(table))
        except (ValueError, KeyError) as exc:
            print(f"impc-bench tune: warning: {exc}; tuning=tuned keeps its configured parameters", file=sys.stderr)
        feasible = int(table["feasible"].sum()) if not table.empty else 0
        print(f"  {target.study_name}: {len(table)} trials, {feasible} feasible ({costs[-1]['wall_s']} s)", flush=True)
    all_trials = pd.concat(tables, ignore_index=True)
    all_trials["sampler"] = f"TPE multivariate, constraints, {settings.startup_trials} startup"
    all_trials["sampler_seed"] = settings.seed
    all_trials["optuna"] = metadata.version("optuna")
    merged = merged_trials(args.results / "pareto.csv", all_trials)
    write_csv(args.results / "pareto.csv", merged)
    if not args.collect_only:  # what this run cost, beside the rows of studies run before (kept)
        cost_path = args.results / "tuning_cost.csv"
        old = pd.read_csv(cost_path) if cost_path.is_file() else pd.DataFrame(columns=["robot", "controller"])
        new = pd.DataFrame(costs)
        keep = old[~old.set_index(["robot", "controller"]).index.isin(new.set_index(["robot", "controller"]).index)]
        write_csv(cost_path, pd.concat([keep, new], ignore_index=True))
    write_presets(args, settings, picks, all_trials, prov)
    from impc_bench.results.figures import pareto_figure

    for robot in dict.fromkeys(t.robot for t in targets):  # every study of the robot in pareto.csv, not only this run's
        pareto_figure(merged[merged["robot"] == robot], args.results / f"fig13_pareto_{robot}.png", robot)
    for name, reason in failed.items():  # a broken controller: exit 1 however many other studies were fine
        print(f"impc-bench tune: error: every trial of {name} failed; the commonest reason: {reason}",
              file=sys.stderr)
    if failed:
        return 1
    if not picks:  # every study without a feasible trial: say so, never "presets in ..." with none written
        print(f"impc-bench tune: error: no feasible trial in any study ({', '.join(t.study_name for t in targets)}): "
              f"no preset written; trials in {args.results / 'pareto.csv'}", file=sys.stderr)
        return 1
    written = ", ".join(f"{t.study_name}" for t in picks)
    print(f"done in {time.time() - t0:.0f} s: {args.results / 'pareto.csv'}, presets in {args.preset_dir} ({written})")
    return 0


def write_presets(args: argparse.Namespace, settings: tuning.Settings, picks: dict, table: pd.DataFrame,
                  prov: dict) -> None:
    """conf/presets/tuned_<robot>.yaml, each with its provenance header."""
    for robot in dict.fromkeys(t.robot for t in picks):
        chosen = {t: v for t, v in picks.items() if t.robot == robot}
        counts = table[(table["robot"] == robot) & (table["source"] == "search")].groupby("controller").size()
        feasible = table[(table["robot"] == robot) & (table["source"] == "search")].groupby("controller")[
            "feasible"].sum()
        # fewer trials than the start-up count: every one of them is a random draw (docs/tuning.md)
        startup = (f"{settings.startup_trials} startup trials" if settings.trials > settings.startup_trials else
                   f"{settings.startup_trials} startup trials, so all {settings.trials} are random search")
        found = (f"found on {time.strftime('%Y-%m-%d')} at commit {(prov['git_commit'] or 'unknown')[:10]}"
                 f"{' (dirty tree)' if prov['git_dirty'] else ''}; Optuna {metadata.version('optuna')} TPE "
                 f"(multi-objective, multivariate, constraints; {startup}), seed "
                 f"{settings.seed} (worker i: seed + i); budget {settings.trials} trials, episode Scenario "
                 f"{settings.scenario}, {settings.duration:g} s; objectives {', '.join(settings.objectives)}; "
                 f"feasible: no divergence or run error, torque at the hardware limit on at most "
                 f"{settings.max_saturated_fraction:.0%} of steps; pick: the feasible front's lowest J (eq. 39)")
        # one provenance line per section: a later run for other controllers keeps these lines as they are
        path = tuning.preset_path(robot, args.preset_dir)

        def label(t: tuning.Target) -> str:  # an ad hoc class's section: plugin.presets.<module:Class>
            return f"plugin.presets.{t.name.split(':', 1)[1]}" if t.name.startswith("plugin:") else t.section

        own = {label(t): f"[{label(t)}] {t.label}: {found}; {int(counts.get(t.label, 0))} trials, "
                         f"{int(feasible.get(t.label, 0))} feasible; trial {int(r['trial'])}, RMS error "
                         f"{r['rms_error_mean_deg']:.4g} deg, RMS du {r['rms_delta_u_mean']:.4g} N m, J "
                         f"{r['cost_J']:.4g}" for t, (_, r) in chosen.items()}
        header = [f"Tuned presets of robot={robot}: found by impc-bench tune (docs/tuning.md); selected by "
                  "tuning=tuned. Each section's provenance is its own line [section]."]
        sections = {t.section: tuning.preset_section(p, r) for t, (p, r) in chosen.items()
                    if not t.name.startswith("plugin:")}
        # ad hoc plugins: every class tuned on this robot keeps its parameters, by its module:Class path
        # (plugin.presets; controller=plugin plugin.cls=<path> tuning=tuned reads its entry); plugin.cls names
        # the last one tuned, what controller=plugin tuning=tuned runs without a plugin.cls
        plugins = {t: v for t, v in chosen.items() if t.name.startswith("plugin:")}
        if plugins:
            presets = tuning.load_preset(path, "plugin.presets") if path.is_file() else {}
            for t, (p, r) in plugins.items():
                presets[t.name.split(":", 1)[1]] = tuning.preset_section(p, r)
            sections["plugin.presets"] = presets
            sections["plugin.cls"] = list(plugins)[-1].name.split(":", 1)[1]
        sections["preset"] = "tuned"
        tuning.write_preset(path, sections, header, own)


def merged_trials(path: Path, new: pd.DataFrame) -> pd.DataFrame:
    """pareto.csv: this run's trials beside the rows of the studies it did not run (other robots or
    controllers, kept as they are), never in place of them."""
    if not path.is_file():
        return new
    old = pd.read_csv(path)
    if not {"robot", "controller"} <= set(old.columns):
        return new
    ran = set(zip(new["robot"], new["controller"]))
    keep = old[[(r, c) not in ran for r, c in zip(old["robot"], old["controller"])]]
    return pd.concat([keep, new], ignore_index=True) if len(keep) else new


if __name__ == "__main__":
    sys.exit(main())
