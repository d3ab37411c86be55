"""The CLI: ``python -m impc_bench [overrides]`` (Hydra). Thin: validate, run, write, report."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from impc_bench.config import ConfigError, RunSpec
from impc_bench.sim.episode import failure_reason
from impc_bench.study.compose import INFO_CHOICES, apply_preset_folder, register_configs
from impc_bench.study.plan import resolve_runs
from impc_bench.util import interrupts
from impc_bench.util.paths import CONF_DIR

log = logging.getLogger("impc_bench")
register_configs()


def format_table(summaries: list[dict[str, Any]]) -> str:
    header = (f"{'run':<18} {'RMS err [1e-2 deg] j1/j2/j3':<29} {'J (39)':>9} {'max|tau| j1/j2/j3':<19} "
              f"{'p99 [us]':>8} {'status':<10}")
    lines = [header, "-" * len(header)]
    for s in summaries:
        s = {**s, "label": shown_label(s)}
        if "error" in s:
            lines.append(f"{s['label']:<18} FAILED: {s['error']}")
            continue
        if "rms_error_deg" not in s:  # interrupted before its metrics were written
            lines.append(f"{s['label']:<18} interrupted")
            continue
        rms = "/".join("nan" if v is None else f"{100 * v:.2f}" for v in s["rms_error_deg"])
        tau = "/".join("nan" if v is None else f"{v:.2f}" for v in s["max_abs_torque"])
        cost = "nan" if s["cost_J"] is None else f"{s['cost_J']:.3f}"
        state = "diverged" if s["diverged"] else ("ok" if s["completed"] else "incomplete")
        if s["qp_failures"]:
            state += f" ({s['qp_failures']} QP fallbacks)"
        if s.get("warnings"):
            state += " (warning: constant torque)"
        lines.append(f"{s['label']:<18} {rms:<29} {cost:>9} {tau:<19} {s['step_time_us']['p99']:>8.1f} "
                     f"{state:<10}")
    return "\n".join(lines)


def shown_label(summary: dict[str, Any]) -> str:
    """A run's label as tables print it: an ad hoc plugin by its own name (summary ``name``), not "plugin"."""
    label = str(summary.get("label", summary.get("controller", "?")))
    name = summary.get("name")
    if name and label.rsplit("/", 1)[-1] == "plugin":
        return f"{label.rsplit('/', 1)[0]}/{name}" if "/" in label else str(name)
    return label


def log_to_file(message: str) -> None:
    """Write ``message`` (a traceback) to the job's log file only, never to the terminal."""
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, message, None, None)
    for handler in logging.getLogger().handlers + log.handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


def run_all(cfg: Any, runs: list[RunSpec], out_dir: Path, progress: bool) -> list[dict[str, Any]]:
    from impc_bench.results import run_files

    with run_files.claimed(out_dir):  # (exclusive: two runs started together into one folder)
        return _run_all(cfg, runs, out_dir, progress)


def _run_all(cfg: Any, runs: list[RunSpec], out_dir: Path, progress: bool) -> list[dict[str, Any]]:
    import pandas as pd

    from impc_bench.api import run_spec
    from impc_bench.results import plots
    from impc_bench.results import run_files as outputs

    single = len(runs) == 1
    summaries, frames = [], {}
    bar = None
    if progress:
        from tqdm import tqdm

        total = sum(int(round(cfg.duration / r.ts)) for r in runs)
        bar = tqdm(total=total, unit="step", unit_scale=True, desc="episodes", leave=False)
    for spec in runs:  # before anything runs: no run writes over another run's record
        outputs.refuse_foreign_record(out_dir if single else out_dir / spec.label, spec, single=single,
                                      seed=int(cfg.seed), cfg=cfg)
    if not single:  # a multi-controller run never beside a single run's record at the top
        outputs.refuse_foreign_record(out_dir, None, single=False)
    for spec in runs:
        run_dir = out_dir if single else out_dir / spec.label
        if bar is not None:
            bar.set_description(spec.label)
        previous = outputs.read_summary(run_dir) if cfg.output.skip_existing else None
        if (previous and previous.get("completed") and "error" not in previous
                and previous.get("config_hash") == outputs.config_hash(cfg, spec.label)
                and (run_dir / "timeseries.csv").is_file()):
            log.info("skipping %s: complete outputs for the same config in %s", spec.label, run_dir)
            previous["label"] = spec.label
            summaries.append(previous)
            frames[spec.label] = pd.read_csv(run_dir / "timeseries.csv")
            if bar is not None:
                bar.update(int(round(cfg.duration / spec.ts)))
            continue
        # an ad hoc plugin's label is its configuration section, "plugin": the log names its class too
        who = f"{spec.label} {cfg.plugin.cls}" if spec.controller == "plugin" and cfg.get("plugin") else spec.label
        log.info("running %s (scenario %s, ts=%g s, N=%d)", who, spec.scenario, spec.ts, spec.horizon)
        try:
            summary, frames[spec.label] = run_spec(cfg, spec, run_dir, progress=bar.update if bar is not None else None,
                                                   plots=cfg.output.plots)
        except ConfigError:
            raise
        except BaseException as caught:
            if not isinstance(caught, Exception | KeyboardInterrupt):
                raise  # (SystemExit, GeneratorExit)
            exc: BaseException = caught
            if not isinstance(caught, KeyboardInterrupt) and interrupts.received() is not None:
                # a library turned the signal into its own error (a lazy import's ImportError): the interrupt
                exc = interrupts.Interrupted(interrupts.received())
            if isinstance(exc, KeyboardInterrupt):
                summary = _interrupted_record(cfg, spec, run_dir, exc)
            else:  # a broken run (a plugin's exception too) is recorded, never lost
                reason = failure_reason(exc)
                log.error("run %s failed: %s (traceback in the log file)", spec.label, reason)
                log_to_file(f"run {spec.label} failed:\n{traceback.format_exc()}")
                summary = getattr(exc, "record", None)  # run_spec wrote it: the steps recorded, config, hash
                if not isinstance(summary, dict):
                    summary = outputs.failure_record(cfg, spec, reason)
                    outputs.write_json(run_dir / "summary.json", summary)
        summary["label"] = spec.label
        summaries.append(summary)
        if not summary.get("completed", True) and "error" not in summary:
            if "simulated_s" in summary:
                log.warning("run %s interrupted at %.3f s; partial outputs written", spec.label,
                            summary["simulated_s"])
            break
        if "error" not in summary and summary["diverged"]:
            log.warning("run %s diverged at %.3f s: %s", spec.label, summary["diverged_at_s"],
                        summary["divergence_reason"])
    if bar is not None:
        bar.close()
    if len(frames) > 1 and cfg.output.plots:
        limit = list(runs[0].limits.torque) if len({r.limits.torque for r in runs}) == 1 else None
        plots.save_comparison(frames, "", "error [deg]", out_dir / "compare_tracking_error.png",
                              f"scenario {runs[0].scenario}: tracking errors", transform=plots.tracking_error_deg)
        plots.save_comparison(frames, "torque", "torque [N m]", out_dir / "compare_torque.png",
                              f"scenario {runs[0].scenario}: torques", limit=limit)
    return summaries


def _interrupted_record(cfg: Any, spec: RunSpec, run_dir: Path, exc: KeyboardInterrupt) -> dict[str, Any]:
    """Ctrl-C or SIGTERM outside the loop: a valid record, never a lost one."""
    from impc_bench.results import run_files as outputs

    with interrupts.deferred():
        written = outputs.read_summary(run_dir)
        if written is not None and written.get("config_hash") == outputs.config_hash(cfg, spec.label) \
                and "rms_error_deg" in written:
            summary = written  # the run's whole record was written before the signal was let through
            summary["interrupted_after"] = str(exc) or "SIGINT"
        else:  # before any step was recorded: the configuration, hash and provenance, no metrics
            summary = {"controller": spec.controller, "scenario": spec.scenario, "variant": spec.variant,
                       "completed": False, "interrupted": str(exc) or "SIGINT", "simulated_s": 0.0,
                       "config_hash": outputs.config_hash(cfg, spec.label),
                       "provenance": outputs.provenance(),
                       "config": OmegaConf.to_container(cfg, resolve=True)}
            outputs.write_json(run_dir / "summary.json", summary)
    return summary


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    # a sweep's job in a pool worker (joblib's loky, submitit): the CLI's signal handling is this job's for
    # its duration, so that a signal the sweep's parent passes on (callbacks.py) ends it with its record
    interrupts.started()  # a run begins: from now on a signal is raised and every started run keeps its record
    in_worker = not interrupts.installed_here()
    if not in_worker:
        during_setup = interrupts.release_job_setup()  # a signal while Hydra made this job's folder
        with record_if_stopped_early(cfg):
            if during_setup is not None:
                raise interrupts.Interrupted(during_setup)
            run_job(cfg)
        interrupts.hold_between_jobs()  # (an in-process sweep: until the next job's task begins)
        return
    previous = interrupts.install()
    hydra_cfg = HydraConfig.get()
    pool = "joblib" in str(hydra_cfg.launcher.get("_target_", ""))
    marker = Path(hydra_cfg.runtime.output_dir) / interrupts.RUNNING_MARKER
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(str(os.getpid()))  # the parent signals this pid and waits while the file exists
        # then (the order closes the race with the parent's marker scan): dispatched after the sweep stopped?
        stopping = Path(hydra_cfg.sweep.dir) / interrupts.STOPPING_MARKER
        with record_if_stopped_early(cfg):
            if stopping.exists():
                raise interrupts.Interrupted(signal.SIGTERM)
            try:
                run_job(cfg)  # an interrupt ends the job with its record written and goes back to the pool as its error
            except KeyboardInterrupt:
                if stopping.exists() or interrupts.received() == signal.SIGINT:
                    raise  # the sweep stops (its parent wrote the marker before passing the signal on; Ctrl-C)
                # a SIGTERM to this job alone (kill <pid>): its record is written; raised into the pool it would
                # make joblib stop the other running jobs before they write theirs, so the sweep goes on past it
                print(f"impc_bench: job {hydra_cfg.job.num} stopped by SIGTERM; its record is kept (completed: "
                      "false), the sweep goes on", file=sys.stderr)
    finally:
        # between jobs a pool worker ignores signals: the parent stops the pool once the records are written
        interrupts.uninstall((signal.SIG_IGN, signal.SIG_IGN) if pool else previous)
        marker.unlink(missing_ok=True)


@contextlib.contextmanager
def record_if_stopped_early(cfg: DictConfig) -> Iterator[None]:
    """A signal before the first run of the job began (while its configuration is resolved, or a sweep's
    job dispatched after the sweep stopped): the job's folder still gets a valid record, its configuration,
    hash and provenance with ``completed: false`` and no metrics, so that every started job has one."""
    try:
        yield
    except KeyboardInterrupt as exc:
        _try_early_record(cfg, exc)
        raise
    except Exception as exc:
        if interrupts.received() is None:
            raise
        # a library turned the signal into its own error (a lazy import's ImportError "initialization failed",
        # OmegaConf's wrapping): it is the interrupt, and Hydra would print it as a traceback and exit 1
        stop = interrupts.Interrupted(interrupts.received())
        _try_early_record(cfg, stop)
        raise stop from exc


def _try_early_record(cfg: DictConfig, exc: KeyboardInterrupt) -> None:
    try:
        _write_early_record(cfg, exc)
    except Exception:  # the signal cut a library's import (pandas half-initialised): no record, still 130/143
        pass


def _write_early_record(cfg: DictConfig, exc: KeyboardInterrupt) -> None:
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    if (out_dir / "summary.json").exists() or any(out_dir.glob("*/summary.json")):
        return
    from impc_bench.results import run_files as outputs

    with interrupts.held():
        label = str((cfg.get("controllers") or [cfg.get("controller", "?")])[0])
        try:
            config, digest = OmegaConf.to_container(cfg, resolve=True), outputs.config_hash(cfg, label)
        except Exception:  # a configuration that does not resolve is recorded as given
            config, digest = OmegaConf.to_container(cfg, resolve=False), None
        record = {"controller": label, "scenario": str(OmegaConf.select(cfg, "scenario.name", default="?")),
                  "completed": False, "interrupted": str(exc) or "SIGINT", "simulated_s": 0.0,
                  "config_hash": digest, "provenance": outputs.provenance(), "config": config}
        outputs.write_json(out_dir / "summary.json", record)


def run_job(cfg: DictConfig) -> None:
    hydra_cfg = HydraConfig.get()
    out_dir = Path(hydra_cfg.runtime.output_dir)
    multirun = hydra_cfg.mode == RunMode.MULTIRUN
    try:
        apply_preset_folder(cfg, str(hydra_cfg.runtime.choices.get("robot") or "default"),  # tuning.dir
                            list(hydra_cfg.overrides.task))
        runs = resolve_runs(cfg)
    except ConfigError as exc:
        print(f"impc_bench: error: {exc}", file=sys.stderr)
        if multirun:  # one bad job must not stop the sweep: record it, the sweep report lists it
            from impc_bench.util.files import write_json

            write_json(out_dir / "summary.json", {"error": f"ConfigError: {exc}", "completed": False,
                                                  "overrides": list(hydra_cfg.overrides.task)})
            return
        sys.exit(2)
    progress = bool(cfg.output.progress) and sys.stderr.isatty() and not multirun
    try:
        summaries = run_all(cfg, runs, out_dir, progress)
    except ConfigError as exc:
        print(f"impc_bench: error: {exc}", file=sys.stderr)
        sys.exit(2)
    table = format_table(summaries)
    interrupted = any(not s.get("completed", True) and "error" not in s for s in summaries)
    failed = [s for s in summaries if "error" in s]
    if multirun:
        log.info("results in %s\n%s", out_dir, table)
    else:
        print(f"\n{table}\n\noutputs: {out_dir}")
    if interrupted:
        raise interrupts.Interrupted(interrupts.received() or signal.SIGINT)
    if failed and not multirun:  # a sweep's callback reports failed jobs and exits 1 at its end
        for s in failed:
            print(f"impc_bench: run {s['label']} failed: {s['error']}", file=sys.stderr)
        sys.exit(1)
    return None


def cli() -> None:
    """``python -m impc_bench``: check every override before Hydra starts (one line, exit 2), run, and
    turn Ctrl-C / SIGTERM anywhere into one line and exit 130 / 143 (every started run keeps a valid
    summary.json)."""
    from impc_bench.study.compose import flags_first, open_free_mappings, preset_folder_words, quote_numeric_groups
    from impc_bench.study.plan import preflight

    interrupts.install()
    interrupts.starting(release_claims)  # (again: install reset the state) a signal before the first run: one line
    try:
        sys.argv[1:] = flags_first(preset_folder_words(open_free_mappings(quote_numeric_groups(sys.argv[1:]))))
        argv = sys.argv[1:]
        check_flags(argv)
        if not any(flag in argv for flag in _INFO_FLAGS):
            multirun = any(flag in argv for flag in ("-m", "--multirun"))
            folder = preflight(argv, multirun=multirun)
            if folder is not None:
                claim_before_hydra(folder, argv, multirun)
        else:
            check_info_overrides(argv)
        try:
            main()
        finally:
            release_claims()
            interrupts.finished()  # a signal from here on: exit 130 / 143 at once, nothing is left to write
        if interrupts.received() is not None:  # held while a record or plot was written, after the loop ended
            code = interrupts.exit_code()
            print(f"impc_bench: interrupted ({'SIGTERM' if code == 143 else 'SIGINT'}) after the runs ended; "
                  "every record is written", file=sys.stderr)
            sys.exit(code)
    except ConfigError as exc:
        print(f"impc_bench: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except Exception:
        if interrupts.received() is None:
            raise
        code = interrupts.exit_code()  # a library failed while the signal unwound it: still an interrupt
        record_unstarted_jobs(code)
        print(f"impc_bench: interrupted ({'SIGTERM' if code == 143 else 'SIGINT'})", file=sys.stderr)
        sys.exit(code)
    except KeyboardInterrupt as exc:
        code = interrupts.exit_code(getattr(exc, "signum", None))
        record_unstarted_jobs(code)
        print(f"impc_bench: interrupted ({'SIGTERM' if code == 143 else 'SIGINT'}); every started run has a "
              "summary.json (completed: false where it stopped)", file=sys.stderr)
        sys.exit(code)


def record_unstarted_jobs(code: int) -> None:
    """A pool sweep stopped while a worker was still making a job's folder (Hydra's .hydra/ and log, before the
    job's own handler took over) leaves that folder without a record: it gets one here, its configuration, hash
    and provenance with ``completed: false`` and no metrics, as every started job has; a dead job's running
    marker is removed."""
    import yaml

    from impc_bench.results import run_files

    sweep = interrupts.sweep_folder()
    if sweep is None or not sweep.is_dir():
        return
    for folder in sorted(p for p in sweep.iterdir() if (p / ".hydra" / "config.yaml").is_file()):
        marker = folder / interrupts.RUNNING_MARKER
        if marker.is_file() and not interrupts.process_alive(interrupts.marker_pid(marker)):
            marker.unlink(missing_ok=True)
        if (folder / "summary.json").exists() or any(folder.glob("*/summary.json")) or marker.is_file():
            continue
        with contextlib.suppress(Exception):  # (a record of a job nothing was run of: best effort, never a crash)
            cfg = OmegaConf.load(folder / ".hydra" / "config.yaml")
            names = list(cfg.get("controllers") or cfg.scenario.get("controllers") or ["?"])
            try:
                config, digest = OmegaConf.to_container(cfg, resolve=True), run_files.config_hash(cfg, str(names[0]))
            except Exception:  # noqa: BLE001 (a configuration that does not resolve is recorded as given)
                config, digest = OmegaConf.to_container(cfg, resolve=False), None
            overrides = folder / ".hydra" / "overrides.yaml"
            run_files.write_json(folder / "summary.json", {
                "controller": str(names[0]), "scenario": str(OmegaConf.select(cfg, "scenario.name", default="?")),
                "variant": "main", "completed": False, "simulated_s": 0.0,
                "interrupted": f"{'SIGTERM' if code == 143 else 'SIGINT'} before the job's run began",
                "overrides": yaml.safe_load(overrides.read_text()) if overrides.is_file() else [],
                "config_hash": digest, "provenance": run_files.provenance(), "config": config})


#: the folder this process claimed before Hydra started; removed when the CLI ends
CLAIMED: list[Path] = []


def claim_before_hydra(folder: Path, argv: list[str], multirun: bool) -> None:
    """Claim a given run or sweep folder before Hydra writes into it (its .hydra/ and log would otherwise land in
    another run's folder before that run is refused), and for a single run refuse another run's record there."""
    from impc_bench.results import run_files
    from impc_bench.study.compose import compose_overrides, override_words

    if not multirun:
        cfg = compose_overrides(override_words(argv))
        runs = resolve_runs(cfg)
        single = len(runs) == 1
        for spec in runs:
            run_files.refuse_foreign_record(folder if single else folder / spec.label, spec, single=single,
                                            seed=int(cfg.seed), cfg=cfg)
        if not single:
            run_files.refuse_foreign_record(folder, None, single=False)
    else:
        refuse_other_sweep(folder, argv)
    CLAIMED.append(run_files.claim_folder(folder, "hydra.sweep.dir" if multirun else "hydra.run.dir"))


def refuse_other_sweep(folder: Path, argv: list[str]) -> None:
    """A sweep folder whose earlier sweep laid its jobs out otherwise (another hydra.sweep.subdir) is refused: the
    two layouts' job folders would mix in one folder and its report. (Other overrides: ``run_files`` refuses them.)"""
    import yaml

    from impc_bench.study.compose import override_words

    record = folder / "multirun.yaml"
    if not record.is_file():
        return
    try:
        earlier = (yaml.safe_load(record.read_text()) or {}).get("hydra", {}).get("overrides", {})
    except (OSError, yaml.YAMLError, AttributeError):
        return

    def subdir(words: list) -> list[str]:
        return sorted(str(w) for w in words if str(w).split("=", 1)[0] == "hydra.sweep.subdir")

    if subdir(override_words(argv)) != subdir(earlier.get("hydra") or []):
        shown = " ".join(subdir(earlier.get("hydra") or [])) or "the default hydra.sweep.subdir"
        raise ConfigError(f"hydra.sweep.dir={folder} is not allowed: its earlier sweep laid out its job folders with "
                          f"{shown}; expected a new folder, or the same sweep again to complete it")


def release_claims() -> None:
    """Remove the claims ``claim_before_hydra`` made (every record is written)."""
    while CLAIMED:
        claim = CLAIMED.pop()
        with contextlib.suppress(OSError):
            if claim.read_text().split()[:1] == [str(os.getpid())]:  # ("pid start")
                claim.unlink()


def check_flags(argv: list[str]) -> None:
    """Hydra's own flags, refused in one line where Hydra would print a traceback: more than one mode,
    a rerun file or a config name that does not exist."""
    unknown = [a for a in argv if a.startswith("-") and a.split("=", 1)[0] not in HYDRA_FLAGS
               and not a.lstrip("-").replace(".", "").isdigit()]
    if unknown:
        raise ConfigError(f"{unknown[0]} is not allowed: expected overrides key=value and Hydra's flags "
                          f"({', '.join(f for f in HYDRA_FLAGS if f.startswith('--'))})")
    modes = {flag for flag in argv if flag in ("-m", "--multirun", "-c", "--cfg", "-i", "--info", "-sc",
                                                "--shell-completion")}
    kinds = {{"-m": "--multirun", "-c": "--cfg", "-i": "--info", "-sc": "--shell-completion"}.get(f, f) for f in modes}
    if len(kinds) > 1:
        raise ConfigError(f"{' and '.join(sorted(kinds))} together are not allowed: expected one of --multirun, "
                          "--cfg, --info, --shell-completion (--cfg job shows one job's config, without -m)")
    for i, flag in enumerate(argv):
        value = argv[i + 1] if i + 1 < len(argv) else None
        if flag == "--experimental-rerun" and (value is None or not Path(value).is_file()):
            raise ConfigError(f"--experimental-rerun {value} is not allowed: expected a run's "
                              ".hydra/config.pickle file (written with hydra.job.flags.save_config_pickle)")
        if flag in ("--config-path", "-cp", "--config-dir", "-cd") and (value is None or not Path(value).is_dir()):
            raise ConfigError(f"{flag} {value} is not allowed: expected an existing folder of config files")
        if flag in ("--config-path", "-cp") and not (Path(value) / "config.yaml").is_file():
            raise ConfigError(f"{flag} {value} is not allowed: expected a folder holding config.yaml (the primary "
                              "config: impc-bench's conf/ or a copy of it)")
        if flag in ("--cfg", "-c") and value not in CFG_CHOICES:
            raise ConfigError(f"{flag} {value} is not allowed: expected {flag} followed by one of "
                              f"{', '.join(CFG_CHOICES)}")
        if flag in ("--info", "-i") and value is not None and not value.startswith("-") and value not in INFO_CHOICES:
            raise ConfigError(f"{flag} {value} is not allowed: expected {flag} alone or one of "
                              f"{', '.join(INFO_CHOICES)} after it (put overrides before {flag})")
        if flag in ("--resolve", "-r") and not any(a in argv for a in ("--cfg", "-c")):
            raise ConfigError(f"{flag} is not allowed without --cfg: it resolves the interpolations of the "
                              "configuration --cfg job prints")
        if flag in ("--package", "-p"):
            if not any(a in argv for a in ("--cfg", "-c")) or value is None or value.startswith("-"):
                raise ConfigError(f"{flag} is not allowed here: expected --cfg job {flag} <key>, e.g. --package tdc")
            from omegaconf import OmegaConf

            from impc_bench.study.compose import compose_overrides

            composed = compose_overrides(override_words_of(argv))
            if value != "_global_" and OmegaConf.select(composed, value) is None:
                raise ConfigError(f"{flag} {value} is not allowed: expected a key of the configuration, e.g. one of "
                                  f"{', '.join(sorted(str(k) for k in composed))}")
        if flag in ("--shell-completion", "-sc") and (value is None or value.split("=", 1)[0] not in
                                                       ("install", "uninstall", "query")):
            raise ConfigError(f"{flag} {value} is not allowed: expected {flag} install=bash (or uninstall=bash, "
                              "install=zsh, install=fish)")
        if flag == "--hydra-help" and override_words_of(argv):
            raise ConfigError("--hydra-help with overrides is not allowed: it prints Hydra's own flags; give it "
                              "alone (--cfg job shows the configuration your overrides compose)")
        if flag in ("--config-name", "-cn"):
            names = sorted(p.stem for p in CONF_DIR.glob("*.yaml") if p.stem != "regression")  # that one: bounds
            if value not in names and not any(a in argv for a in ("--config-path", "-cp", "--config-dir", "-cd")):
                raise ConfigError(f"--config-name {value} is not allowed: expected one of {', '.join(names)}")


#: Hydra's command-line flags (hydra/_internal/utils.py get_args_parser)
HYDRA_FLAGS = ("-h", "--help", "--hydra-help", "--version", "-c", "--cfg", "-p", "--package", "-r", "--resolve",
               "-m", "--multirun", "-sc", "--shell-completion", "-cp", "--config-path", "-cn", "--config-name",
               "-cd", "--config-dir", "--experimental-rerun", "-i", "--info")

#: the value of Hydra's --cfg
CFG_CHOICES = ("job", "hydra", "all")
#: the optional value of Hydra's --info


def override_words_of(argv: list[str]) -> list[str]:
    """The overrides of ``argv``: without Hydra's flags, their values, and --info's optional choice."""
    from impc_bench.study.compose import override_words

    kept = [a for i, a in enumerate(argv) if not (a in INFO_CHOICES and i > 0 and argv[i - 1] in ("--info", "-i"))]
    return override_words(kept)


def check_info_overrides(argv: list[str]) -> None:
    """With a flag that only prints (--cfg job, --info, --help), the overrides still get their one-line check:
    Hydra would otherwise compose them and fail in many lines."""
    from impc_bench.study.compose import check_override_values, refuse_null_group

    words = override_words_of(argv)
    for word in words:
        refuse_null_group(word)
    problem = check_override_values(words) if words else None
    if problem:
        raise ConfigError(problem)


#: flags that only print (help, the config, info): no override check, nothing runs
_INFO_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version", "--shell-completion", "-sc")
