"""The Python API: run an episode from a notebook or a script and get its data back.

    from impc_bench import simulate
    run = simulate("impc", scenario="3", horizon=12, duration=5)
    run.summary["cost_J"], run.timeseries.head(), run.plot()
    run = simulate(MyController, duration=2, params={"kp": 100}, overrides={"robot.payload_mass": 0.3})

The CLI runs every episode through ``run_spec`` too, so both give the same numbers and files.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from impc_bench.config import ConfigError, RunSpec
from impc_bench.study.plan import resolve_runs


@dataclass
class SimulationResult:
    """One episode: ``summary`` (summary.json's dict), ``timeseries`` (timeseries.csv's columns, one row
    per step), ``config`` (the resolved configuration) and ``plot()`` (the run's tracking figure)."""

    summary: dict[str, Any]
    timeseries: pd.DataFrame
    #: the composed configuration the run used; ``config`` resolves a copy of it when first read (resolving a
    #: whole configuration takes ~50 ms: a notebook's loop of short runs should not pay it unasked)
    composed: DictConfig | None = None
    output_dir: Path | None = None

    @property
    def config(self) -> DictConfig:
        """The resolved configuration (interpolations replaced by their values)."""
        if "_resolved" not in self.__dict__:
            self.__dict__["_resolved"] = OmegaConf.create(OmegaConf.to_container(self.composed, resolve=True))
        return self.__dict__["_resolved"]

    def plot(self):
        """The run's figure: tracking error and torque per joint (a matplotlib Figure)."""
        from impc_bench.results.plots import run_figure

        return run_figure(self.timeseries, self.summary)


def run_spec(cfg: Any, spec: RunSpec, run_dir: Path | None = None, progress: Callable[[int], None] | None = None,
             plots: bool = True) -> tuple[dict[str, Any], pd.DataFrame]:
    """One episode of ``spec``: simulated, and (with ``run_dir``) written as timeseries.csv, PNG and
    summary.json, streamed chunk by chunk. Returns the summary (as written) and the timeseries frame
    (for a long episode written to disk, its evenly strided preview)."""
    from impc_bench.results import run_files as outputs
    from impc_bench.sim.episode import failure_reason
    from impc_bench.study.episode import run_episode

    if run_dir is None:
        result = run_episode(cfg, spec, progress=progress)
        return outputs.finished_summary(result, cfg), outputs.timeseries_frame(result)
    from impc_bench.util import interrupts

    writer = outputs.TimeseriesWriter(Path(run_dir) / "timeseries.csv", cfg.output.record_every)
    try:
        result = run_episode(cfg, spec, progress=progress, sink=writer)
    except Exception as exc:  # a failed run is recorded: its steps up to the failure, or (before the loop) its setup
        partial = getattr(exc, "episode_result", None)
        with interrupts.held():
            if partial is not None:
                writer.close()
                exc.record = outputs.write_run(partial, run_dir, cfg, plots=plots, csv_written=True)[0]
            else:
                writer.discard()
                exc.record = outputs.failure_record(cfg, spec, failure_reason(exc))
                outputs.write_json(Path(run_dir) / "summary.json", exc.record)
        raise
    except BaseException:
        writer.discard()
        raise
    # the record is written whole, plots included; a signal meanwhile is held, then ends the caller's loop
    with interrupts.held() as caught:
        writer.close()
        written = outputs.write_run(result, run_dir, cfg, plots=plots, csv_written=True)
    if caught.signum is not None:
        raise interrupts.Interrupted(caught.signum)
    return written


PARAM_TYPES = "None, a bool, an int, a float, a str, or a list or mapping of them"


def _run_with_signals(call: Callable[[], Any]) -> Any:
    """``call()`` with Ctrl-C and SIGTERM turned into a clean stop of the episode (in the main thread, unless the
    caller already installed impc-bench's handlers): the steps recorded so far are kept and, with an output
    folder, written whole (summary.json with ``completed: false``); then the signal is delivered again to the
    handler the caller had (Python's default: KeyboardInterrupt for Ctrl-C, the end of the process for SIGTERM),
    so that a script is never left running as if nothing happened."""
    import signal
    import threading

    from impc_bench.util import interrupts

    own = threading.current_thread() is threading.main_thread() and not interrupts.installed_here()
    if not own:
        return call()
    previous = interrupts.install()
    signum = None
    try:
        result = call()
    except interrupts.Interrupted as exc:  # during the record's writing: it is whole (held), then raised
        result, signum = None, exc.signum
    finally:
        interrupts.uninstall(previous)
    signum = signum if signum is not None else interrupts.received()
    if signum is not None:
        interrupts.forget()
        signal.raise_signal(signum)  # the caller's own handler decides (it may return: then so do we)
        if result is None:
            raise interrupts.Interrupted(signum)
    return result


def _literal(value: Any, key: str = "params") -> Any:
    """A parameter value as OmegaConf stores it verbatim: ``${...}`` in strings escaped (no interpolation); a
    value it cannot store as given (another type, the string '???', its missing-value marker) is a ConfigError."""
    if hasattr(value, "tolist"):  # numpy arrays and scalars: their Python values
        value = value.tolist()
    if isinstance(value, str):
        if value == "???":
            raise ConfigError(f"{key}='???' is not allowed: OmegaConf reads '???' as a missing value; expected "
                              "another string")
        return value.replace("${", "\\${")
    if isinstance(value, Mapping):
        return {str(k): _literal(v, f"{key}[{k!r}]") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_literal(v, f"{key}[{i}]") for i, v in enumerate(value)]
    if value is None or isinstance(value, (bool, int, float)):
        return value
    raise ConfigError(f"{key}={type(value).__name__} object is not allowed: expected {PARAM_TYPES}")


def _override_list(overrides: Mapping[str, Any] | list[str] | None) -> list[str]:
    if overrides is None:
        return []
    if not isinstance(overrides, (Mapping, list, tuple)) or (
            not isinstance(overrides, Mapping) and not all(isinstance(w, str) for w in overrides)):
        raise ConfigError(f"overrides={overrides!r} is not allowed: expected a mapping {{key: value}} or a list of "
                          "'key=value' strings")
    keys = list(overrides) if isinstance(overrides, Mapping) else [w.split("=", 1)[0] for w in overrides]
    for key in keys:
        if str(key).lstrip("+~").startswith("hydra"):
            raise ConfigError(f"overrides[{key!r}] is not allowed: Hydra's settings belong to the CLI; simulate() "
                              "writes its files to output_dir")
    if isinstance(overrides, Mapping):
        return [f"{k}={_override_value(v, str(k), top=True)}" for k, v in overrides.items()]
    return list(overrides)


def _override_value(value: Any, key: str, top: bool = False) -> str:
    """A Python value as the override grammar writes it: numpy arrays and scalars as their Python values,
    lists ``[a,b]``, mappings ``{name:value}``, None ``null``, booleans ``true``/``false``; a string at the top as
    given (a group choice, ``scenario: "3"``), inside a list or mapping quoted."""
    import json

    if hasattr(value, "tolist"):
        value = value.tolist()
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value if top else json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_override_value(v, f"{key}[{i}]") for i, v in enumerate(value)) + "]"
    if isinstance(value, Mapping):
        bad = [k for k in value if not isinstance(k, str) or not k.isidentifier()]
        if bad:
            raise ConfigError(f"overrides[{key!r}] key {bad[0]!r} is not allowed: expected names (identifiers)")
        return "{" + ",".join(f"{k}:{_override_value(v, f'{key}.{k}')}" for k, v in value.items()) + "}"
    raise ConfigError(f"overrides[{key!r}]={type(value).__name__} object is not allowed: expected numbers, strings, "
                      "booleans, None, lists or mappings of them")


#: simulate()'s keyword arguments (named in the error for any other)
SIMULATE_ARGS = ("controller", "scenario", "horizon", "duration", "ts", "params", "overrides", "output_dir", "tuning")


def simulate(controller: str | type, scenario: str | int | None = None, horizon: int | None = None,
             duration: float | None = None, ts: float | None = None, params: Mapping[str, Any] | None = None,
             overrides: Mapping[str, Any] | list[str] | None = None, output_dir: str | Path | None = None,
             tuning: str | None = None, **unknown: Any) -> SimulationResult:
    """Run one episode and return its data.

    ``controller``: a registered name (``"impc"``, ``"tdc"``, ``"tsmc"``, an installed plugin's name) or
    a ``Controller`` subclass (any class, also one defined in a notebook; run as ``controller=plugin``
    with ``params`` as its parameter mapping, values passed as given: None, booleans, strings, no
    interpolation). ``scenario``: default "1". ``overrides``: any other CLI key, as a mapping
    (``{"robot.payload_mass": 0.3}``) or as ``["key=value", ...]``; a key that is also a keyword argument
    here is a ``ConfigError`` (say it once). ``output_dir``: also write the run's files there, as the CLI
    does. Bad settings raise ``ConfigError`` with the CLI's message.
    """
    from impc_bench.controllers import Controller, register_class

    if unknown:  # (Python's TypeError names the word but not what is allowed, nor where a setting goes)
        name = sorted(unknown)[0]
        raise ConfigError(f"{name}= is not allowed: expected a keyword argument of simulate() "
                          f"({', '.join(SIMULATE_ARGS)}); any other setting goes in overrides={{{name!r}: value}}")
    if isinstance(controller, Controller):  # (an instance would be stringified into an override)
        raise ConfigError(f"controller={type(controller).__name__}(...) instance is not allowed: expected a "
                          f"registered name or the class itself, simulate(controller={type(controller).__name__}) "
                          "(it builds one instance per episode; its parameters go in params=)")
    if output_dir is not None and not isinstance(output_dir, (str, os.PathLike)):
        raise ConfigError(f"output_dir={output_dir!r} is not allowed: expected a folder (a str or a Path; None: no "
                          "files written)")
    if output_dir is not None and not str(output_dir).strip():
        raise ConfigError("output_dir='' is not allowed: expected a folder (None: no files written)")
    if isinstance(controller, str):  # (a numpy or other str subclass: its plain text)
        controller = str(controller)
    for name, value in (("ts", ts), ("duration", duration)):  # float32 0.001 is 0.0010000000475: never a grid
        if getattr(value, "dtype", None) is not None and str(value.dtype) != "float64" and "float" in str(value.dtype):
            raise ConfigError(f"{name}={value!r} ({value.dtype}) is not allowed: expected a Python float or float64 "
                              f"({value.dtype} holds {float(value)!r})")
    extra = _override_list(overrides)
    if params is not None and not isinstance(params, Mapping):
        raise ConfigError(f"params={params!r} is not allowed: expected a mapping of parameter names to values")
    bad_keys = [k for k in (params or {}) if not isinstance(k, str)]
    if bad_keys:  # (a configuration's keys are strings: 1 would arrive as '1')
        raise ConfigError(f"params key {bad_keys[0]!r} is not allowed: expected parameter names (strings)")
    literal = {k: _literal(v, f"params[{k!r}]") for k, v in params.items()} if params else {}
    given = {"controller": controller, "scenario": scenario, "horizon": horizon, "duration": duration, "ts": ts,
             "tuning": tuning}
    if isinstance(controller, type):
        given.update({"plugin.cls": controller, "plugin.params": params})
    from impc_bench.study.compose import refuse_null_group

    for word in extra:
        key = word.split("=", 1)[0].lstrip("+~")
        refuse_null_group(word)
        if key in ("controllers", "scenario.controllers") or (key.startswith("scenario.variants")
                                                              and key.endswith(".controllers")):
            raise ConfigError(f"overrides[{key!r}] is not allowed: the keyword argument controller= chooses the "
                              "run's controller (simulate runs one episode of one controller)")
        # the same key twice; plugin.params.x beside params= too (scenario.limits.torque beside scenario= is a
        # change of the chosen scenario, as on the CLI)
        root = ".".join(key.split(".")[:2]) if key.startswith("plugin.") else key
        for name in {key, root}:
            if given.get(name) is not None:
                raise ConfigError(f"overrides[{key!r}] is not allowed beside the keyword argument {name}=: give "
                                  "each setting once")
    # scenario= in overrides stands for the keyword (the default "1" only when neither gives one)
    in_overrides = any(w.split("=", 1)[0].lstrip("+~") == "scenario" for w in extra)
    args = [] if scenario is None and in_overrides else [f"scenario={'1' if scenario is None else scenario}"]
    if isinstance(controller, str) and controller != controller.strip():
        raise ConfigError(f"controller={controller!r} is not allowed: expected a name without surrounding spaces, "
                          f"e.g. {controller.strip()!r}")
    if isinstance(controller, type):
        if not issubclass(controller, Controller):
            raise ConfigError(f"controller={controller!r} is not allowed: expected a subclass of "
                              "impc_bench.Controller or a registered name")
        args += ["controller=plugin", f"plugin.cls={register_class(controller)}"]
    else:
        if params:
            raise ConfigError("params is only for a controller class; for a registered controller use "
                              f"overrides={{'{controller}.<key>': value}}")
        args.append(f"controller={controller}")
    for key, value in (("horizon", horizon), ("duration", duration), ("ts", ts), ("tuning", tuning)):
        if value is not None:
            args.append(f"{key}={value}")
    from impc_bench.study.compose import compose_config

    cfg = compose_config(args + extra)
    if isinstance(controller, type) and params:  # as given: no string conversion, no interpolation
        OmegaConf.update(cfg, "plugin.params", literal, merge=True, force_add=True)
    runs = resolve_runs(cfg)
    from impc_bench.controllers.registry import reads_horizon
    from impc_bench.study.plan import Reads, check_unread, check_unread_gains

    reads = Reads()
    reads.add(cfg, runs)
    check_unread(extra, reads)
    check_unread_gains(extra, cfg)
    if horizon is not None and not any(reads_horizon(r.controller, cfg) for r in runs):
        raise ConfigError(f"horizon={horizon!r} is not allowed with controller={runs[0].controller!r}: only a "
                          "controller with a prediction horizon reads it (impc, or a controller class)")
    if len(runs) != 1:
        raise ConfigError(f"scenario={scenario!r} is not allowed here: it has {len(runs)} runs (variants); "
                          "simulate runs one episode")
    run_dir = Path(output_dir) if output_dir is not None else None
    if run_dir is not None:
        from impc_bench.util.files import path_problem

        too_long = path_problem(run_dir)
        if too_long:
            raise ConfigError(f"output_dir={str(run_dir)[:60]!r}... is not allowed: {too_long}")
    if run_dir is not None:  # a file, or a folder that cannot be made (a name over 255 bytes): refused before
        try:                 # simulating
            if run_dir.exists() and not run_dir.is_dir():
                raise ConfigError(f"output_dir={str(run_dir)!r} is not allowed: it is a file, expected a folder")
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"output_dir={str(run_dir)!r} is not allowed: it cannot be created "
                              f"({exc.strerror or exc}); expected a folder you can write to") from None
    with contextlib.ExitStack() as stack:
        if run_dir is not None:  # claimed (two calls at once), and never into a folder holding another run's record
            from impc_bench.results.run_files import claimed, refuse_foreign_record

            stack.enter_context(claimed(run_dir, key="output_dir"))
            refuse_foreign_record(run_dir, runs[0], single=True, key="output_dir", seed=int(cfg.seed), cfg=cfg)
        summary, frame = _run_with_signals(lambda: run_spec(cfg, runs[0], run_dir=run_dir,
                                                            plots=bool(cfg.output.plots)))
    return SimulationResult(summary=summary, timeseries=frame, composed=cfg, output_dir=run_dir)
