"""Robustness study: every controller in Scenario 1 under plant variations, delay, noise, disturbance
and randomised plants, with 95 % confidence intervals over seeds.

    impc-bench robustness                 # full study (~5 min on 2 cores)
    impc-bench robustness --quick         # few levels and seeds, 2 s episodes (< 2 min)
    impc-bench robustness --controllers impc,tdc,tsmc,mypd --tuning paper
    impc-bench robustness --launcher slurm --slurm-partition cpu   # every episode a Slurm array task

Each factor is one Hydra multirun (``--launcher slurm``, or ``hydra/launcher=submitit_slurm`` after ``--``,
takes it to a cluster unchanged), resumable: complete runs with the same config are reused (``--redo`` reruns).
Writes results/robustness.csv (factor, level, controller, runs, mean / std / 95 % t-interval of J and
of the RMS error per joint, divergence rate, max torque) and results/robustness_*.png; REPORT.md's
robustness section is written from that CSV by impc-bench reproduce.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from impc_bench.config import ConfigError
from impc_bench.study import launch
from impc_bench.study.aggregate import collect, group_stats
from impc_bench.study.multirun import run_multirun
from impc_bench.study.plan import preflight
from impc_bench.util.arguments import ArgumentParser, describe, distinct_names, positive_float
from impc_bench.util.files import write_csv
from impc_bench.util.paths import work_dir


@dataclass
class Factor:
    name: str
    sweeps: dict[str, list]  # config key -> levels
    seeds: int  # seeds per level (1 where nothing is random)
    fixed: tuple[str, ...] = ()  # beside every level but an off one (0): the config refuses keys it would ignore

    def overrides(self) -> list[str]:
        return [f"{key}={','.join(map(str, values))}" for key, values in self.sweeps.items()] + list(self.fixed)

    def parts(self) -> list[tuple[list[str], int]]:
        """The sweeps that run the factor's levels (overrides, runs per controller and seed): one; with ``fixed``
        keys of a one-key factor, its off level (0) apart, without them (e.g. no pulse start without a pulse)."""
        levels = 1
        for values in self.sweeps.values():
            levels *= len(values)
        if not self.fixed or len(self.sweeps) != 1:
            return [(self.overrides(), levels)]
        ((key, values),) = self.sweeps.items()
        off, on = [v for v in values if v == 0], [v for v in values if v != 0]
        out = [([f"{key}={','.join(map(str, off))}"], len(off))] if off else []
        return out + ([([f"{key}={','.join(map(str, on))}", *self.fixed], len(on))] if on else [])


def factors(quick: bool, duration: float) -> list[Factor]:
    pulse_at = round(duration / 2, 3)
    seeds = 3 if quick else 10
    return [
        Factor("payload_friction", {"robot.payload_mass": [0.0, 0.5] if quick else [0.0, 0.25, 0.5],
                                    "robot.friction_scale": [1.0, 1.5] if quick else [0.5, 1.0, 1.5]}, 1),
        Factor("delay", {"plant.actuation_delay": [0, 2] if quick else [0, 1, 2, 3]}, 1),
        Factor("noise", {"sensor.noise_counts": [0.0, 1.0] if quick else [0.0, 0.5, 1.0, 2.0]}, seeds),
        Factor("disturbance", {"disturbance.magnitude": [0.0, 2.0]}, 1,
               (f"disturbance.start={pulse_at}", "disturbance.duration=0.1", "disturbance.joint=1")),
        Factor("randomized", {"robot.randomize": [0.0, 0.2]}, seeds),
    ]


def level_label(row: pd.Series, keys: list[str]) -> str:
    return ", ".join(f"{key.split('.')[-1]}={row[key]:g}" for key in keys)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench robustness", description=describe(__doc__))
    parser.add_argument("--quick", action="store_true", help="few levels and seeds, 2 s episodes")
    parser.add_argument("--controllers", type=distinct_names, default="impc,tdc,tsmc,ctc",
                        help="comma-separated controller names")
    parser.add_argument("--tuning", default="tuned", help="parameter preset (conf/tuning): tuned or paper")
    parser.add_argument("--duration", type=positive_float, default=None,
                        help="episode length (default 10 s, quick 2 s)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--redo", action="store_true")
    parser.add_argument("--runs-dir", type=Path, default=None)
    parser.add_argument("--results", type=Path, default=work_dir() / "results")
    launch.add_arguments(parser)
    parser.add_argument("extra", nargs="*", help="after --: more overrides for every run (a launcher, plugin.cls=...)")
    args = parser.parse_args(argv)
    duration = args.duration if args.duration is not None else (2.0 if args.quick else 10.0)
    runs_dir = args.runs_dir or work_dir() / "outputs" / ("robustness_quick" if args.quick else "robustness")
    try:
        chosen = launch.from_arguments(args, args.jobs, runs_dir / "slurm", "--jobs")
    except ConfigError as exc:
        print(f"impc-bench robustness: error: {exc}", file=sys.stderr)
        return 2
    launcher = [] if any(e.startswith("hydra/launcher=") for e in args.extra) else chosen.hydra_overrides()
    if chosen.kind == "slurm":
        print(f"slurm: every run a job of hydra-submitit-launcher (partition {chosen.partition or 'default'}, "
              f"{chosen.workers} at once); submitit logs in {chosen.folder}", flush=True)
    t0 = time.time()
    tables, failed = [], 0
    study = factors(args.quick, duration)
    own = {"seed": "the seeds of each level", "duration": "--duration", "tuning": "--tuning",
           "controller": "--controllers"}
    own.update({key: f"the {factor.name} factor's levels" for factor in study for key in factor.sweeps})
    for extra in args.extra:
        key = extra.split("=", 1)[0].lstrip("+~")
        if key in own:  # the study's own sweep would silently override it, and the record would say otherwise
            print(f"impc-bench robustness: error: -- {extra} is not allowed: the study sets {key} itself "
                  f"({own[key]})", file=sys.stderr)
            return 2
    try:  # every controller, preset and extra override checked before the first sweep starts
        for factor in study:
            for words, _ in factor.parts():
                preflight([f"controller={args.controllers}", f"tuning={args.tuning}", f"duration={duration}",
                           *words, *args.extra], multirun=True)
    except ConfigError as exc:
        print(f"impc-bench robustness: error: {exc}", file=sys.stderr)
        return 2
    for i, factor in enumerate(study, start=1):
        controllers = args.controllers.split(",")
        count = len(controllers) * factor.seeds
        for values in factor.sweeps.values():
            count *= len(values)
        print(f"{i}/{len(study)} {factor.name}: {count} runs", flush=True)
        seeds = ",".join(str(s) for s in range(factor.seeds))
        parts = factor.parts()
        for number, (words, levels) in enumerate(parts, start=1):
            log = runs_dir / (f"{factor.name}.log" if len(parts) == 1 else f"{factor.name}-{number}.log")
            overrides = [*launcher, "hydra.sweep.subdir=${hydra.job.override_dirname}",
                         "hydra.job.config.override_dirname.exclude_keys=[output.skip_existing,output.plots]",
                         f"controller={args.controllers}",
                         f"seed={seeds}", f"duration={duration}", f"tuning={args.tuning}", "output.plots=false",
                         f"output.skip_existing={'false' if args.redo else 'true'}", *words, *args.extra]
            part = len(controllers) * factor.seeds * levels
            rc, _ = run_multirun(overrides, runs_dir / factor.name, log, part,
                                 quiet_every=max(1, part // 5))
            failed += rc != 0
        keys = list(factor.sweeps)
        runs = collect(runs_dir / factor.name, config_keys=keys)
        if runs.empty or "controller" not in runs or runs["controller"].isna().all():
            # (every job failed before its run: a launcher that could not start them, say)
            print(f"impc-bench robustness: error: the {factor.name} factor's sweep recorded no run; see "
                  f"{runs_dir / (factor.name + '*.log')}", file=sys.stderr)
            return 1
        stats = group_stats(runs, ["controller", *keys])
        stats.insert(0, "factor", factor.name)
        stats.insert(1, "level", stats.apply(lambda row, keys=keys: level_label(row, keys), axis=1))
        stats.insert(3, "seeds", factor.seeds)
        tables.append(stats)
    table = pd.concat(tables, ignore_index=True)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "robustness.csv", table)
    from impc_bench.results.robustness_figures import draw_all

    draw_all(table, {f.name: runs_dir / f.name for f in study}, args.results, duration)
    print(f"done in {time.time() - t0:.0f} s: {len(table)} rows -> {args.results / 'robustness.csv'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
