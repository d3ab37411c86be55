"""Regenerate everything in results/: Table II, Figs. 3-12, the robots comparison (robots.csv, Fig. 14),
the run table and REPORT.md.

    impc-bench reproduce            # reuse complete runs with the same config, run the rest
    impc-bench reproduce --redo     # run everything again

Runs go through the CLI as Hydra multiruns on the joblib launcher (one job per core, BLAS
single-threaded); raw run folders land in outputs/reproduce/ (not committed), the downsampled
figure data, PNGs and the report in results/ (committed).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from impc_bench.config import ConfigError
from impc_bench.results.report import FILTER_DIAGNOSTICS_HZ
from impc_bench.study import launch, tuning
from impc_bench.study.multirun import SINGLE_THREADED, run_multirun
from impc_bench.util.arguments import ArgumentParser, describe, word_list
from impc_bench.util.paths import CONF_DIR, work_dir

QUICK_DURATION = 0.4  # [s] --quick: every episode this long
LONGEST_TS = 0.02  # [s] the Ts sweep's longest control period: --duration is a whole number of them
SCENARIOS = ["6", "ts_sweep", "1", "3", "5", "2", "4"]  # longest first, for the two workers
EPISODES = {"1": 3, "2": 1, "3": 1, "4": 1, "5": 1, "6": 6, "ts_sweep": 4}
# Diagnostics for the report: Scenario 1 without friction and/or with an almost ideal encoder
DIAGNOSTICS = ["robot.friction_scale=0,1", "sensor.encoder_counts_per_rev=2000,2000000"]
FILTER_HZ = FILTER_DIAGNOSTICS_HZ  # sensing diagnostics: the velocity estimate low-passed (same for all)
# every arm of conf/robot/ (of the plant variants, the paper arm's: elastic, calibrated): Scenario 1 with all
# three controllers, Scenarios 2-5 with IMPC
_ALL_ROBOTS = sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))
# the paper arm's other plants (issue 27): also Scenario 6 and the Ts sweep, for REPORT's four-column claims table
# (the calibrated arm is judged there on everything it was not fitted to)
HELD_OUT_ROBOTS = [r for r in ("arm3dof_elastic", "arm3dof_calibrated") if r in _ALL_ROBOTS]
ROBOTS = sorted({*tuning.base_robots(), *HELD_OUT_ROBOTS})
TUNED_ROBOTS = [r for r in ROBOTS if (CONF_DIR / "presets" / f"tuned_{r}.yaml").is_file()]


def robot_episodes(robots: list[str] | None = None) -> int:
    """The robots step's episodes: per arm Scenario 1 x 4 controllers and Scenarios 2-5 with IMPC, Scenario 1 x 4
    at the tuned presets where an arm has them, Scenario 6 and the Ts sweep on the held-out plants."""
    robots = ROBOTS if robots is None else robots
    return (8 * len(robots) + 4 * len([r for r in robots if r in TUNED_ROBOTS])
            + (EPISODES["6"] + EPISODES["ts_sweep"]) * len([r for r in robots if r in HELD_OUT_ROBOTS]))


def sweep(runs_dir: Path, subdir: str, overrides: list[str], launcher: launch.Launcher, redo: bool,
          duration: float | None, expected: int, log_name: str | None = None) -> tuple[int, int]:
    """Run one multirun on the launcher (joblib, or submitit on Slurm); (exit code, number of runs it wrote,
    i.e. not reused)."""
    extra = [f"duration={duration}"] if duration is not None else []
    log_name = log_name or subdir.split("_")[0]
    return run_multirun([*launcher.hydra_overrides(), f"hydra.sweep.subdir={subdir}",
                         "output.plots=false", f"output.skip_existing={'false' if redo else 'true'}", *overrides,
                         *extra], runs_dir, runs_dir / f"{log_name}_sweep.log", expected)


def tuning_table(runs: dict, duration: float | None) -> pd.DataFrame:
    """results/tuning.csv: per controller and preset (paper, tuned) the parameters and Scenario-1 scores."""
    rows = []
    for preset, prefix in (("paper", "s1_"), ("tuned", "s1_tuned_")):
        for controller in ("tdc", "tsmc", "impc", "ctc"):
            run = runs.get(prefix + controller)
            if run is None:
                continue
            s = run.summary
            row = {"controller": controller, "preset": preset, "duration": s["duration"],
                   "parameters": json.dumps(s["config"][controller], sort_keys=True), "cost_J": s["cost_J"],
                   "hardware_limit_fraction": s["hardware_limit_fraction"], "diverged": s["diverged"]}
            for j, value in enumerate(s["rms_error_deg"], start=1):
                row[f"rms_error_deg_{j}"] = value
            for j, value in enumerate(s["rms_delta_u"], start=1):
                row[f"rms_delta_u_{j}"] = value
            for j, value in enumerate(s["hardware_limit_fraction_per_joint"], start=1):
                row[f"hardware_limit_fraction_{j}"] = value
            rows.append(row)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench reproduce", description=describe(__doc__))
    parser.add_argument("--redo", action="store_true", help="rerun runs whose outputs are already complete")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="parallel jobs")
    parser.add_argument("--runs-dir", type=Path, default=work_dir() / "outputs" / "reproduce")
    parser.add_argument("--results", type=Path, default=work_dir() / "results")
    parser.add_argument("--retune", action="store_true",
                        help="rerun the equal-budget tuning (impc-bench tune) and the gbar procedure "
                             "(impc-bench tune-gbar) instead of reusing results/pareto.csv, conf/presets/")
    parser.add_argument("--quick", action="store_true",
                        help=f"every episode {QUICK_DURATION:g} s: the whole pipeline in a few minutes (a smoke test; "
                             "the numbers then differ from the report's)")
    parser.add_argument("--duration", type=float, default=None,
                        help="episode length override (a quick smoke test; numbers then differ from the report)")
    parser.add_argument("--robots", type=word_list(tuple(ROBOTS)), default=list(ROBOTS),
                        help=f"the arms of the robots step, comma-separated (default: {','.join(ROBOTS)})")
    launch.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.quick:
        args.duration = QUICK_DURATION if args.duration is None else args.duration
    try:
        if args.duration is not None and not (args.duration > 0 and abs(args.duration / LONGEST_TS
                                                                       - round(args.duration / LONGEST_TS)) < 1e-6):
            raise ConfigError(f"--duration {args.duration} is not allowed: expected seconds > 0, a whole multiple of "
                              f"{LONGEST_TS} s (the Ts sweep's longest period: every episode is whole periods)")
        launcher = launch.from_arguments(args, args.jobs, args.runs_dir / "slurm", "--jobs")
    except ConfigError as exc:
        print(f"impc-bench reproduce: error: {exc}", file=sys.stderr)
        return 2
    if args.redo and args.runs_dir.is_dir() and any(args.runs_dir.iterdir()):
        # its runs of an earlier plant or setup are other runs' records to every job (refused there, one by one):
        # --redo moves them aside whole (nothing is deleted) and runs into the emptied folder
        aside = args.runs_dir.with_name(f"{args.runs_dir.name}.before-{time.strftime('%Y%m%d-%H%M%S')}")
        args.runs_dir.rename(aside)
        print(f"reproduce --redo: the earlier runs moved to {aside}", flush=True)
    if launcher.kind == "slurm":
        print(f"slurm: every sweep's runs are jobs of hydra-submitit-launcher (partition "
              f"{launcher.partition or 'default'}, {launcher.workers} at once; the Fig. 5 timing run stays local); "
              f"submitit logs in {launcher.folder}", flush=True)
    t0 = time.time()
    rc = 0
    n_main = sum(EPISODES.values())
    n_diag = 12 + 3 * len(FILTER_HZ)
    print(f"reproduce: {n_main} paper episodes + 4 at the tuned presets + 1 CTC + {n_diag} diagnostic episodes + "
          f"{robot_episodes(args.robots)} robot episodes, {args.jobs} jobs, runs in {args.runs_dir}")
    if args.retune:
        print("0/5 retuning: impc-bench tune (every robot, every built-in, fresh studies) and impc-bench tune-gbar")
        for cmd in ([sys.executable, "-m", "impc_bench.cli", "tune", "--fresh", "--results", str(args.results)],
                    [sys.executable, "-m", "impc_bench.cli", "tune-gbar", "--results", str(args.results)]):
            rc |= subprocess.run(cmd, env=dict(os.environ, **SINGLE_THREADED)).returncode
    print("1/5 scenarios 1-6 and the Ts sweep")
    rc_main, executed = sweep(args.runs_dir, "scenario_${scenario.name}",
                              ["scenario=" + ",".join(f"'{s}'" for s in SCENARIOS)], launcher, args.redo,
                              args.duration, n_main)
    rc |= rc_main
    print("2/5 Scenario 1 at the tuned presets (tuning=tuned, conf/presets/tuned_default.yaml)")
    rc_tuned, executed_tuned = sweep(args.runs_dir / "tuned", "${controllers.0}",
                                     ["scenario='1'", "tuning=tuned", "controller=impc,tdc,tsmc,ctc"], launcher,
                                     args.redo, args.duration, 4, log_name="tuned")
    rc |= rc_tuned
    executed += executed_tuned
    print("   Scenario 1, computed torque with the nominal model (controller=ctc; not the paper's)")
    rc_ctc, executed_ctc = sweep(args.runs_dir, "ctc", ["scenario='1'", "controller=ctc"], launcher, args.redo,
                                 args.duration, 1, log_name="ctc")
    rc |= rc_ctc
    executed += executed_ctc
    print("3/5 diagnostics (Scenario 1: friction off, fine encoder, velocity low-pass)")
    rc_diagnostics, executed_diagnostics = sweep(
        args.runs_dir / "diagnostics", "fs${robot.friction_scale}_enc${sensor.encoder_counts_per_rev}",
        ["scenario='1'", *DIAGNOSTICS], launcher, args.redo, args.duration, 12)
    rc |= rc_diagnostics
    executed += executed_diagnostics
    rc_filter, executed_filter = sweep(
        args.runs_dir / "diagnostics", "filter${sensor.velocity_filter_hz}/${controllers.0}",
        ["scenario='1'", "controller=impc,tdc,tsmc", "sensor.velocity_filter_hz=" + ",".join(map(str, FILTER_HZ))],
        launcher, args.redo, args.duration, 3 * len(FILTER_HZ), log_name="filter")
    rc |= rc_filter
    executed += executed_filter
    robots = args.robots
    tuned_robots = [r for r in robots if r in TUNED_ROBOTS]
    held_out = [r for r in robots if r in HELD_OUT_ROBOTS]
    print(f"robots: {', '.join(robots)} (Scenario 1 x 3 controllers, Scenarios 2-5 IMPC)")
    robots_dir = args.runs_dir / "robots"
    robot_subdir = "${hydra:runtime.choices.robot}/s${scenario.name}/${controllers.0}"
    for overrides, count, name, subdir in (
            (["scenario='1'", "controller=impc,tdc,tsmc,ctc"], 4, "robots_s1", robot_subdir),
            (["scenario='1'", "controller=impc,tdc,tsmc,ctc", "tuning=tuned"], 4, "robots_s1_tuned",
             "${hydra:runtime.choices.robot}/s1_tuned/${controllers.0}"),  # (robots with tuned presets only)
            (["scenario='2','3','4','5'", "controller=impc"], 4, "robots_s2-5", robot_subdir)):
        arms = tuned_robots if "tuning=tuned" in overrides else robots
        if not arms:
            continue
        rc_robots, executed_robots = sweep(robots_dir, subdir, ["robot=" + ",".join(arms), *overrides],
                                           launcher, args.redo, args.duration, count * len(arms), log_name=name)
        rc |= rc_robots
        executed += executed_robots
    if held_out:
        print(f"   {', '.join(held_out)}: Scenario 6 and the Ts sweep (IMPC), the held-out claims")
        rc_held, executed_held = sweep(robots_dir, "${hydra:runtime.choices.robot}/scenario_${scenario.name}",
                                       ["robot=" + ",".join(held_out), "scenario='6','ts_sweep'"], launcher,
                                       args.redo, args.duration,
                                       (EPISODES["6"] + EPISODES["ts_sweep"]) * len(held_out),
                                       log_name="held_out")
        rc |= rc_held
        executed += executed_held
    print("4/5 Fig. 5 timing: Scenario 1 IMPC alone, serially (parallel jobs distort latency)")
    timing_cmd = [sys.executable, "-m", "impc_bench", "scenario='1'", "controller=impc", "output.plots=false",
                  f"hydra.run.dir={args.runs_dir / 'timing'}",
                  f"output.skip_existing={'false' if args.redo else 'true'}"]
    if args.duration is not None:
        timing_cmd.append(f"duration={args.duration}")
    rc |= subprocess.run(timing_cmd, capture_output=True, text=True).returncode
    timing_summary = args.runs_dir / "timing" / "summary.json"
    executed += int(timing_summary.exists() and timing_summary.stat().st_mtime >= t0)
    print("5/5 figures, Table II, tuning tables, report")
    from impc_bench.results import report
    from impc_bench.results.figures import build_figures, pareto_figure, table2
    from impc_bench.results.run_files import provenance
    from impc_bench.study.aggregate import collect
    from impc_bench.util.files import write_csv

    runs = build_figures(args.runs_dir, args.results)
    write_csv(args.results / "table2.csv", table2(runs))
    write_csv(args.results / "tuning.csv", tuning_table(runs, args.duration))
    pareto_path = args.results / "pareto.csv"
    if pareto_path.is_file():  # the committed trials (impc-bench tune; --retune reruns them): one figure per robot
        pareto = pd.read_csv(pareto_path)
        for robot, trials in pareto.groupby("robot", sort=False):
            pareto_figure(trials, args.results / f"fig13_pareto_{robot}.png", str(robot))
    from impc_bench.results.reference_figures import families_figure

    families_figure(robots, args.results / "fig15_reference_families.png")
    all_runs = collect(args.runs_dir)
    write_csv(args.results / "runs.csv", all_runs)
    from impc_bench.results.robots_figures import robots_figure, robots_table

    robots = robots_table(all_runs)
    if not robots.empty:
        write_csv(args.results / "robots.csv", robots)
        robots_figure(robots, args.results / "fig14_robots.png")
    wall = time.time() - t0
    report.write_report(args.results, runs, all_runs, wall_time_s=wall, jobs=args.jobs, duration=args.duration)
    # this invocation's wall time beside the benchmark's throughput table (meaningful end to end
    # only when every run was executed, i.e. with --redo)
    write_csv(args.results / "reproduce_timing.csv", pd.DataFrame([{
        "date": time.strftime("%Y-%m-%d %H:%M"), "git_commit": provenance()["git_commit"],
        "wall_time_s": round(wall, 1), "jobs": args.jobs, "runs": len(all_runs), "runs_executed": executed,
        "runs_reused": len(all_runs) - executed, "redo": args.redo, "duration_override": args.duration}]))
    failed = all_runs[all_runs["error"].notna()] if "error" in all_runs else all_runs.iloc[:0]
    print(f"done in {wall:.0f} s: {len(all_runs)} runs, {len(failed)} failed; results in {args.results}")
    return 1 if (rc or len(failed)) else 0


if __name__ == "__main__":
    sys.exit(main())
