#!/usr/bin/env python
"""Tune every controller on this plant with the same budget, and pick one preset from each front.

    python scripts/tune.py                        # the full search (conf/search/: 250 trials each, ~9 min)
    python scripts/tune.py --trials 6 --duration 0.5 --results /tmp/r --preset /tmp/tuned.yaml   # tiny

For each controller, one Hydra multirun with the Optuna sweeper (``search=<controller>``, the same
trials, episodes, seed and two objectives for all: RMS tracking error and RMS torque increment),
trials in parallel through the joblib launcher. The paper's preset is run on the same episode for
reference. Writes ``pareto.csv`` (every trial: controller, trial number, both objectives, J,
parameters, whether it failed and whether it is on its controller's Pareto front),
``fig13_pareto.png`` and the tuned preset ``conf/tuning/tuned.yaml`` (per controller: on the front,
the lowest J of eq. (39) with the fixed metric). The same searches run on a cluster with
``python -m impc_bench search=<controller> hydra/launcher=submitit_slurm ...``; then
``--collect-only`` builds the same files from their sweep folders.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from impc_bench.results.run_files import provenance, read_summary  # noqa: E402
from impc_bench.study import tuning  # noqa: E402
from impc_bench.study.multirun import run_multirun  # noqa: E402
from impc_bench.study.objectives import objective_values, rejection  # noqa: E402
from impc_bench.util.files import write_csv  # noqa: E402


def run_paper_presets(runs_dir: Path, duration: float | None, jobs: int) -> None:
    """The paper's preset of each controller on the trials' episode (for the figure and the note)."""
    overrides = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={jobs}", "hydra.sweep.subdir=${controllers.0}",
                 "controller=" + ",".join(tuning.CONTROLLERS), "output.plots=false",
                 f"duration={duration if duration is not None else search_setting('duration')}"]
    run_multirun(overrides, runs_dir / "paper", runs_dir / "paper_sweep.log", len(tuning.CONTROLLERS))


def paper_rows(runs_dir: Path) -> pd.DataFrame:
    rows = []
    for controller in tuning.CONTROLLERS:
        summary = read_summary(runs_dir / "paper" / controller) or {"error": "missing"}
        values = objective_values(summary, list(tuning.OBJECTIVE_COLUMNS)) if "error" not in summary else (None,) * 2
        rows.append({"controller": controller, "source": "paper", "trial": None,
                     tuning.OBJECTIVE_COLUMNS[0]: values[0], tuning.OBJECTIVE_COLUMNS[1]: values[1],
                     "cost_J": summary.get("cost_J"), "hardware_limit_fraction": summary.get("hardware_limit_fraction"),
                     "rejected": rejection(summary), "duration": summary.get("duration"), "pareto": False})
    return pd.DataFrame(rows)


def search_setting(name: str) -> float:
    """``duration`` or the sweeper's ``n_trials`` from conf/search/common.yaml (the shared budget)."""
    import yaml

    common = yaml.safe_load((ROOT / "conf" / "search" / "common.yaml").read_text())
    return common[name] if name in common else common["hydra"]["sweeper"][name]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    parser.add_argument("--trials", type=int, default=None, help="trials per controller (default: conf/search)")
    parser.add_argument("--duration", type=float, default=None, help="trial episode length (default: conf/search)")
    parser.add_argument("--jobs", type=int, default=2, help="parallel trials")
    parser.add_argument("--runs-dir", type=Path, default=ROOT / "outputs" / "tuning")
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument("--preset", type=Path, default=ROOT / "conf" / "tuning" / "tuned.yaml")
    parser.add_argument("--collect-only", action="store_true", help="only read existing sweep folders")
    args = parser.parse_args()
    t0 = time.time()
    prov = provenance()  # before this script writes anything: the commit the trials ran on
    extra = []
    if args.trials is not None:
        extra.append(f"hydra.sweeper.n_trials={args.trials}")
    if args.duration is not None:
        extra.append(f"duration={args.duration}")
    frames = []
    for i, controller in enumerate(tuning.CONTROLLERS, start=1):
        sweep_dir = args.runs_dir / controller
        if not args.collect_only:
            import shutil

            shutil.rmtree(sweep_dir, ignore_errors=True)  # a study starts from its seed, never from old trials
            print(f"{i}/{len(tuning.CONTROLLERS) + 1} search {controller}", flush=True)
            run_multirun([f"search={controller}", f"hydra.launcher.n_jobs={args.jobs}",
                          f"hydra.sweeper.n_jobs={args.jobs}", *extra], sweep_dir,
                         args.runs_dir / f"{controller}_search.log", args.trials or search_setting("n_trials"),
                         quiet_every=10)
        trials = tuning.read_trials(sweep_dir, controller)
        if trials.empty:
            print(f"tune: error: no trials in {sweep_dir}", file=sys.stderr)
            return 1
        frames.append(trials)
    if not args.collect_only:
        print(f"{len(tuning.CONTROLLERS) + 1}/{len(tuning.CONTROLLERS) + 1} paper presets on the trial episode")
        run_paper_presets(args.runs_dir, args.duration, args.jobs)
    frames.append(paper_rows(args.runs_dir))
    table = pd.concat(frames, ignore_index=True)
    write_csv(args.results / "pareto.csv", table)
    picks, missing = {}, []
    for controller in tuning.CONTROLLERS:
        trials = table[table["controller"] == controller]
        try:
            picks[controller] = tuning.pick(trials)
        except ValueError as exc:  # every trial failed: the preset keeps the paper's parameters for it
            print(f"tune: warning: {exc}; tuning=tuned keeps the paper's parameters for {controller}", file=sys.stderr)
            missing.append(controller)
    counts = table[table["source"] == "search"].groupby("controller").size().to_dict()
    header = "\n".join([
        "Tuned presets: one per controller, found by scripts/tune.py (README, 'Tuning'); select with tuning=tuned.",
        f"Found on {time.strftime('%Y-%m-%d')} at commit {(prov['git_commit'] or 'unknown')[:10]}"
        f"{' (dirty tree)' if prov['git_dirty'] else ''}; "
        f"Optuna {prov_version('optuna')} multi-objective TPE (conf/search/common.yaml), seed 0.",
        f"Trials per controller: {counts}; episode: Scenario 1, {table['duration'].dropna().iloc[0]:g} s.",
        "Objectives (both minimised): mean RMS tracking error [deg], mean RMS torque increment [N m]; a trial",
        "failed on divergence or with the torque at the hardware limit on more than 1 % of steps.",
        "Pick: on each controller's Pareto front, the trial with the lowest J of eq. (39) (metric.*, fixed).",
        *[f"{c}: trial {int(r['trial'])}, RMS error {r['rms_error_mean_deg']:.4g} deg, "
          f"RMS du {r['rms_delta_u_mean']:.4g} N m, J {r['cost_J']:.4g}" for c, r in picks.items()],
        *[f"{c}: no valid trial; the paper's parameters are kept" for c in missing],
    ])
    tuning.write_preset(args.preset, picks, header)
    from impc_bench.results.figures import pareto_figure

    pareto_figure(table, args.results / "fig13_pareto.png")
    failed = table[(table["source"] == "search") & table["rejected"].notna()].groupby("controller").size().to_dict()
    print(f"done in {time.time() - t0:.0f} s: trials {counts}, failed {failed}; preset {args.preset}, "
          f"{args.results / 'pareto.csv'}")
    return 0


def prov_version(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "?"


if __name__ == "__main__":
    sys.exit(main())
