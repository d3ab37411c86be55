"""The controller contract in executable form (in the spirit of gymnasium's ``check_env``).

    from impc_bench.testing import check_controller
    problems = check_controller(MyController, params={"kp": 100})   # [] when every rule holds
    check_controller(MyController, raise_on_problem=True)            # AssertionError listing them

It runs short closed-loop episodes of Scenario 1 on the simulated arm and reports, one line each,
every broken rule of docs/controllers.md: wrong output shape or dtype, a non-finite torque, inputs
changed in place, missing per-step attributes, state kept across ``reset``, different output for
identical input, memory growing per step, a step slower than the control period.
"""

from __future__ import annotations

import tracemalloc
from collections.abc import Mapping
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from impc_bench.controllers.base import Controller
from impc_bench.sim.episode import ControllerContractError

#: more than this many bytes retained per step over a replay counts as memory growth
MAX_GROWTH_PER_STEP = 64


class _Recorder(Controller):
    """Wraps a controller: records every input and output, and checks each call's rules."""

    name = "recorder"

    def __init__(self, inner: Controller) -> None:
        self.inner = inner
        self.calls: list[tuple[int, np.ndarray, np.ndarray, np.ndarray]] = []
        self.outputs: list[np.ndarray] = []
        self.problems: dict[str, str] = {}
        self.lookahead = inner.lookahead
        self.n_joints = inner.n_joints

    def reset(self, reference, q0) -> None:
        try:
            self.inner.reset(reference, q0)
        except (KeyboardInterrupt, SystemExit) as exc:  # the checker reports it (a real Ctrl-C here too)
            reason = f"reset raised {type(exc).__name__}({exc}): a controller must not end the run"
            self.problems.setdefault("raised", reason)
            raise ControllerContractError(reason) from None

    def step(self, k, q, qd, u_prev):
        inputs = (q.copy(), qd.copy(), u_prev.copy())
        try:
            out = self.inner.step(k, q, qd, u_prev)
        except (KeyboardInterrupt, SystemExit) as exc:  # a controller must not stop the process
            reason = f"step raised {type(exc).__name__}({exc}) at step {k}: a controller must not end the run"
            self.problems.setdefault("raised", reason)
            raise ControllerContractError(reason) from None
        n = self.n_joints
        if not isinstance(out, np.ndarray):
            self.problems.setdefault("type", f"step returned {type(out).__name__}, expected a numpy array")
            out = np.asarray(out, dtype=float)
        if out.shape != (n,):
            self.problems.setdefault("shape", f"step returned shape {out.shape}, expected ({n},)")
        if out.dtype != np.float64:
            self.problems.setdefault("dtype", f"step returned dtype {out.dtype}, expected float64")
        if not np.all(np.isfinite(out)):
            self.problems.setdefault("finite", f"step returned a non-finite torque at step {k}: {out.tolist()}")
        if any(not np.array_equal(a, b) for a, b in zip(inputs, (q, qd, u_prev))):
            self.problems.setdefault("inputs", f"step changed its inputs (q, qdot or u_prev) in place at step {k}")
        for attr, kind in (("status", int), ("iterations", int), ("slack_used", bool)):
            if not isinstance(getattr(self.inner, attr, None), (kind, np.integer, np.bool_)):
                self.problems.setdefault(attr, f"after step, controller.{attr} is {getattr(self.inner, attr, None)!r}, "
                                         f"expected {kind.__name__}")
        safe = np.array(out, dtype=float).reshape(-1)[:n] if out.size >= n else np.zeros(n)
        self.calls.append((k, *inputs))
        self.outputs.append(safe.copy())
        self.status = getattr(self.inner, "status", 0)
        self.iterations = getattr(self.inner, "iterations", 0)
        self.slack_used = getattr(self.inner, "slack_used", False)
        return safe  # the runner goes on with a well-formed torque, so every other rule is checked too


def _params(cls: type[Controller], params: Mapping[str, Any] | Any | None, cfg: Any) -> Any:
    from impc_bench.controllers import CONTROLLERS

    if params is None and cls.__dict__.get("name") in CONTROLLERS and CONTROLLERS[cls.name] is cls:
        return cfg[cls.name]  # a built-in: its default section
    if params is None or isinstance(params, Mapping):
        from impc_bench.controllers.registry import with_defaults

        given = with_defaults(cls, dict(params or {}), cfg, key="params")  # its Params' defaults, as on every path
        return OmegaConf.create(given) if isinstance(given, dict) else given
    return params


def check_controller(controller: type[Controller] | Controller, params: Mapping[str, Any] | None = None,
                     duration: float = 1.0, scenario: str = "1", raise_on_problem: bool = False,
                     robot: str | None = None, overrides: Mapping[str, Any] | list[str] | None = None) -> list[str]:
    """Check the controller contract (docs/controllers.md); returns one line per broken rule. ``robot``: a
    conf/robot choice (default: the paper's arm); ``overrides``: any other setting, as for ``simulate``."""
    from impc_bench.config import ConfigError
    from impc_bench.sim.reference import ReferenceTable, make_reference
    from impc_bench.study.compose import compose_config
    from impc_bench.study.episode import run_episode
    from impc_bench.study.plan import resolve_runs

    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration > 0:
        raise ConfigError(f"duration={duration!r} is not allowed: expected seconds > 0 (a number)")
    if params is not None and not isinstance(params, Mapping):
        raise ConfigError(f"params={params!r} is not allowed: expected a mapping of parameter names to values")
    bad_keys = [k for k in (params or {}) if not isinstance(k, str)]
    if bad_keys:  # (as simulate(): a configuration's keys are names)
        raise ConfigError(f"params key {bad_keys[0]!r} is not allowed: expected parameter names (strings)")
    if params is not None:  # values of the types a configuration holds (as simulate(): one line, not the controller's
        from impc_bench.api import _literal  # fault)

        _literal(dict(params))
    checked = getattr(controller, "__name__", type(controller).__name__)
    try:  # the episode is composed as a TDC run (the checker swaps the controller in): its errors name the class
        from impc_bench.api import _override_list

        extra = _override_list(overrides)
        for word in extra:  # the checker's own settings are its keyword arguments
            key = word.split("=", 1)[0].lstrip("+~")
            if key in ("controller", "scenario", "duration", "robot") or key.startswith("plugin"):
                raise ConfigError(f"overrides[{key!r}] is not allowed: check_controller sets it itself (its keyword "
                                  "arguments scenario=, duration=, robot=; the class is the controller)")
        cfg = compose_config([f"scenario={scenario}", "controller=tdc", f"duration={duration}",
                              *([f"robot={robot}"] if robot is not None else []), *extra])
        (spec,) = resolve_runs(cfg)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("tdc is estimated", f"a check of {checked} is estimated")) from None
    problems: list[str] = []
    if isinstance(controller, Controller):
        cls, first = type(controller), controller
    elif isinstance(controller, type) and issubclass(controller, Controller):
        cls, first = controller, None
    else:
        return _finish(type(controller), [f"{controller!r} is neither a Controller subclass nor an instance of one"],
                       raise_on_problem)

    def build() -> Controller:
        from impc_bench.controllers.base import PlantVariations
        from impc_bench.controllers.registry import construct
        from impc_bench.sim.robot import Robot

        robot = spec.robot if spec.robot is not None else Robot.from_config(cfg.robot)
        return construct(cls, _params(cls, params, cfg), spec, robot.n_joints, robot, PlantVariations(cfg.robot))

    try:
        instance = first if first is not None else build()
    except (Exception, KeyboardInterrupt, SystemExit) as exc:  # the checker reports what construction raised
        return _finish(cls, [f"construction {cls.__name__}(params, ts, horizon, limits, n_joints) raised "
                f"{type(exc).__name__}: {exc}"], raise_on_problem)
    # 1) a closed-loop episode on the plant, every call recorded and checked
    recorder = _Recorder(instance)
    try:
        result = run_episode(cfg, spec, controller=recorder)
    except Exception as exc:
        return _finish(cls, list(recorder.problems.values())
                       or [f"a {duration:g} s episode raised {type(exc).__name__}: {exc}"], raise_on_problem)
    problems += list(recorder.problems.values())
    malformed = bool({"type", "shape", "dtype"} & set(recorder.problems))
    if result.summary["diverged"]:
        problems.append(f"the {duration:g} s Scenario-{scenario} episode diverged at "
                        f"{result.summary['diverged_at_s']:.3f} s: {result.summary['divergence_reason']} "
                        "(the remaining checks replay its recorded steps)")
    calls, outputs = recorder.calls, np.array(recorder.outputs)
    if not calls:
        problems.append("the episode made no controller call")
    elif len(outputs) > 1 and outputs.ndim == 2 and np.isfinite(outputs).all() and np.ptp(outputs, axis=0).max() == 0:
        value = ", ".join(f"{v:g}" for v in outputs[0])
        problems.append(f"the torque never changes: ({value}) N m at every one of the {len(outputs)} steps "
                        "(a controller that ignores its inputs; zero: no output at all)")
    if not calls or malformed:  # the replays would compare torques the controller never returned
        return _finish(cls, problems, raise_on_problem)
    reference = make_reference(cfg.reference)
    table = ReferenceTable.build(reference, spec.ts, int(round(duration / spec.ts)), instance.lookahead + 1)
    q0 = calls[0][1]

    def replay(target: Controller, count: int | None = None, keep: bool = True) -> np.ndarray | None:
        target.reset(table, q0.copy())
        out = np.zeros((len(calls[:count]), instance.n_joints)) if keep else None
        for i, (k, q, qd, u_prev) in enumerate(calls[:count]):
            torque = target.step(k, q, qd, u_prev)  # the recorded arrays: the rules forbid changing them
            if keep:
                out[i] = np.asarray(torque, dtype=float).reshape(-1)[:instance.n_joints]
        return out

    def differs(a: np.ndarray, b: np.ndarray) -> bool:  # a NaN where the other run has the same NaN is equal
        return a.shape == b.shape and not np.allclose(a, b, rtol=0, atol=1e-9, equal_nan=True)

    def gap(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.nanmax(np.abs(a - b))) if np.isfinite(a - b).any() else float("nan")

    try:
        # 2) determinism first: a fresh instance gives the same torques as the first one. A controller that
        # is not (random, timing-dependent) cannot be judged on reset: its replay differs whatever it keeps
        fresh = replay(build())
        if differs(fresh, outputs):
            problems.append(f"different output for identical input: a fresh instance differs by up to "
                            f"{gap(fresh, outputs):.3g} N m (randomness, timing, or state kept outside the "
                            "instance, at class or module level; the state-across-reset check is skipped)")
        else:
            # 3) state across reset: the same instance, reset, given the same inputs, gives the same torques
            again = replay(instance)
            if differs(again, outputs):
                step = int(np.argmax(~np.isclose(again, outputs, rtol=0, atol=1e-9, equal_nan=True).all(axis=1)))
                problems.append(f"state kept across reset: after reset, the same inputs give another torque from "
                                f"step {step} on (max difference {gap(again, outputs):.3g} N m)")
        # 4) memory per step: after reset and a warm-up, what the remaining steps retain
        instance.reset(table, q0.copy())
        warm = min(200, len(calls) // 2)
        for k, q, qd, u_prev in calls[:warm]:
            instance.step(k, q, qd, u_prev)
        tracemalloc.start()
        base, _ = tracemalloc.get_traced_memory()
        for k, q, qd, u_prev in calls[warm:]:
            instance.step(k, q, qd, u_prev)
        current, _ = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        growth = (current - base) / max(len(calls) - warm, 1)
        if growth > MAX_GROWTH_PER_STEP:
            problems.append(f"memory grows by {growth:.0f} bytes per step (more than {MAX_GROWTH_PER_STEP}): "
                            "preallocate in __init__/reset")
    except Exception as exc:
        problems.append(f"replaying the recorded steps raised {type(exc).__name__}: {exc}")
    # 5) timing: the median step must fit the control period
    p50_us = result.summary["step_time_us"]["p50"]
    if p50_us * 1e-6 > spec.ts:
        problems.append(f"step takes {p50_us:.0f} us (median), more than the control period "
                        f"ts = {spec.ts * 1e6:.0f} us")
    return _finish(cls, problems, raise_on_problem)


def _finish(cls: type, problems: list[str], raise_on_problem: bool) -> list[str]:
    if raise_on_problem and problems:
        lines = "\n".join(f"- {p}" for p in problems)
        raise AssertionError(f"{cls.__name__} breaks the controller contract:\n{lines}")
    return problems
