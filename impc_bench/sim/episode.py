"""The episode loop: runs a plant, a reference and a controller together, and records everything.

The plant never sees the controller and vice versa; this module owns the time loop, times each
controller call with ``perf_counter_ns`` (Fig. 5's computing time), stops on divergence and
returns the recorded arrays plus the summary metrics.

Recording is chunked (``output.chunk_seconds``, 60 s): the loop fills preallocated arrays for one
chunk exactly as it always did; when a chunk is full it is handed to ``sink`` (timeseries.csv) and
folded into ``metrics.EpisodeMetrics`` (sums, running maxima, counts), so memory does not grow with
the episode. An episode of one chunk gives the same arrays and summary as an unchunked loop.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from impc_bench.config import RunSpec
from impc_bench.sim import metrics
from impc_bench.sim.plant import ArmPlant
from impc_bench.sim.reference import ReferenceTable, make_reference
from impc_bench.sim.robot import robot_name
from impc_bench.sim.status import STATUS_FALLBACK, STATUS_OK
from impc_bench.sim.timing import CommandSchedule, lateness_steps
from impc_bench.util import interrupts

VECTOR_SIGNALS = ("q_ref", "qd_ref", "q_true", "qd_true", "q_meas", "qd_meas", "torque")
#: a long episode recorded to a sink keeps at most about this many evenly spaced rows in memory (plots)
PREVIEW_ROWS = 60_000
#: a controller may read at most this many reference rows past the episode's steps (its ``lookahead``)
MAX_EXTRA_LOOKAHEAD = 100_000


class ControllerContractError(RuntimeError):
    """A controller broke the contract of docs/controllers.md (its output, its lookahead, or it raised
    SystemExit / KeyboardInterrupt): the run fails with this one-line reason, the sweep goes on."""


def _bad_step_attribute(controller: Any) -> str | None:
    """What is wrong with the per-step information a controller sets (docs/controllers.md), or None: ``status``
    one of STATUS_OK (0) and STATUS_FALLBACK (1), ``iterations`` an integer >= 0, ``slack_used`` a bool (numpy's
    too). Never cast: "yes" is no bool, 0.9 no status."""
    status, iterations, slack = (getattr(controller, name, None) for name in ("status", "iterations", "slack_used"))
    if isinstance(status, bool) or not isinstance(status, (int, np.integer)) or status not in (STATUS_OK,
                                                                                                STATUS_FALLBACK):
        return (f"the controller's status={status!r} is not allowed: expected STATUS_OK ({STATUS_OK}) or "
                f"STATUS_FALLBACK ({STATUS_FALLBACK})")
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 0:
        return f"the controller's iterations={iterations!r} is not allowed: expected an integer >= 0"
    if not isinstance(slack, (bool, np.bool_)):
        return f"the controller's slack_used={slack!r} is not allowed: expected True or False"
    return None


def failure_reason(exc: BaseException) -> str:
    """A failed run's one-line reason, as summary.json's ``error`` records it: ``TypeName: message``."""
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"


def guarded(call: Callable[[], Any], what: str) -> Any:
    """``call()`` (controller code: construction, reset), with anything that would end the process or the
    run by surprise (SystemExit, GeneratorExit, a KeyboardInterrupt no signal caused, a bare BaseException)
    turned into this run's ControllerContractError; ordinary exceptions and real Ctrl-C/SIGTERM pass."""
    try:
        return call()
    except Exception:
        raise
    except KeyboardInterrupt as exc:
        if interrupts.by_signal(exc):
            raise
        raise ControllerContractError(f"the controller raised KeyboardInterrupt in {what}") from None
    except BaseException as exc:  # SystemExit, GeneratorExit, a bare BaseException
        raise ControllerContractError(f"the controller raised {type(exc).__name__}({exc}) in {what}") from None


def conform(command: Any, n: int, k: int) -> np.ndarray:
    """What ``step`` returned, as the float64 array of n torques the loop applies. The rule (docs/
    controllers.md): a sequence or array of exactly n real numbers of any real dtype (a list, an int
    array) is converted to float64; anything else (another shape, a scalar, None) fails the run."""
    try:
        array = np.asarray(command)
    except Exception:  # a ragged list, say
        raise ControllerContractError(f"step returned {type(command).__name__} at step {k}, expected an array "
                                      f"of shape ({n},)") from None
    if array.dtype.kind not in "iuf" or array.shape != (n,):
        what = f"shape {array.shape}" if array.dtype.kind in "iufb" else f"{type(command).__name__}"
        raise ControllerContractError(f"step returned {what} (dtype {array.dtype}) at step {k}, expected a float "
                                      f"array of shape ({n},)")
    return array.astype(np.float64)


@dataclass
class EpisodeResult:
    spec: RunSpec
    t: np.ndarray
    signals: dict[str, np.ndarray]  # each (K, n): every step, or (long episodes with a sink) a preview
    step_time_ns: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    slack_used: np.ndarray
    summary: dict[str, Any] = field(default_factory=dict)


@dataclass
class Chunk:
    """One chunk of recorded steps (views into the loop's buffers: copy what you keep)."""

    start: int  # index of its first step in the episode
    t: np.ndarray
    signals: dict[str, np.ndarray]
    step_time_ns: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    slack_used: np.ndarray

    def rows(self, every: int) -> Chunk:
        """Its steps k with k % every == 0 (output.record_every)."""
        if every == 1:
            return self
        first = (-self.start) % every
        pick = slice(first, None, every)
        return Chunk(self.start + first, self.t[pick], {k: v[pick] for k, v in self.signals.items()},
                     self.step_time_ns[pick], self.status[pick], self.iterations[pick], self.slack_used[pick])

    def copy(self) -> Chunk:
        return Chunk(self.start, self.t.copy(), {k: v.copy() for k, v in self.signals.items()},
                     self.step_time_ns.copy(), self.status.copy(), self.iterations.copy(), self.slack_used.copy())


def _concatenate(chunks: list[Chunk]) -> Chunk:
    if len(chunks) == 1:
        return chunks[0]
    return Chunk(chunks[0].start, np.concatenate([c.t for c in chunks]),
                 {k: np.concatenate([c.signals[k] for c in chunks]) for k in chunks[0].signals},
                 *(np.concatenate([getattr(c, name) for c in chunks])
                   for name in ("step_time_ns", "status", "iterations", "slack_used")))


def disturbance_events(dist: Any, ts: float, n: int) -> list[tuple[int, np.ndarray]]:
    """disturbance.*: [(step, external joint torque from that step on)], empty when off."""
    if dist.magnitude == 0.0:
        return []
    torque = np.zeros(n)
    torque[int(dist.joint) - 1] = float(dist.magnitude)
    start = int(round(dist.start / ts))
    events = [(start, torque)]
    if dist.kind == "pulse":
        events.append((start + max(1, int(round(dist.duration / ts))), np.zeros(n)))
    return events


def _written_argument(step: Callable[..., Any], row: int, values: tuple[np.ndarray, ...]) -> str:
    """Which of q, qd, u_prev a controller's step wrote into (it raised the read-only error): the step called again
    with only that one read-only (the run fails anyway; the controller's state no longer matters)."""
    names = ("q", "qd", "u_prev")
    for index, name in enumerate(names):
        args = [v.copy() for v in values]
        args[index].flags.writeable = False
        try:
            step(row, *args)
        except ValueError as exc:
            if "read-only" in str(exc):
                return name
        except Exception:  # any other failure says nothing about the argument
            continue
    return "an argument (q, qd or u_prev)"


def chunk_steps(cfg: Any, ts: float, n_steps: int) -> int:
    return max(1, min(n_steps, int(round(float(cfg.output.chunk_seconds) / ts))))


def simulate_episode(cfg: Any, spec: RunSpec, plant: ArmPlant, controller: Any,
                     progress: Callable[[int], None] | None = None,
                     sink: Callable[[Chunk], None] | None = None) -> EpisodeResult:
    """Simulate one episode of ``spec`` on ``plant`` with ``controller`` (any object with the interface
    of ``controllers.base.Controller``; ``study.episode.run_episode`` builds both from a config).
    ``progress(k)`` is called every 1000 steps; ``sink(chunk)`` with every recorded chunk (without a
    sink the result holds every step in memory). The whole config is read here (duration, reference,
    metric, plant delay, disturbance, output chunking, seed): the loop is where they all meet."""
    ts = spec.ts
    n_steps = int(round(cfg.duration / ts))
    n = plant.n_joints
    reference = make_reference(cfg.reference)
    size = chunk_steps(cfg, ts, n_steps)
    lookahead = controller.lookahead
    if not (isinstance(lookahead, (int, np.integer)) and 0 <= lookahead <= n_steps + MAX_EXTRA_LOOKAHEAD):
        raise ControllerContractError(f"controller lookahead={lookahead!r} is not allowed: expected an integer in "
                                      f"[0, {n_steps + MAX_EXTRA_LOOKAHEAD}] (the reference rows it reads past a "
                                      "step; the table holds that many more rows)")
    # one period of the reference when the episode is longer than a chunk (bounded memory)
    table = ReferenceTable.build(reference, ts, n_steps, int(lookahead) + 1, periodic_after=size)
    period = table.period_steps
    begin = table.periodic_start  # a periodic table: step k >= begin + period reads begin + (k - begin) mod period
    wrap = begin + (period or 0)
    q0 = table.q[ReferenceTable.OFFSET].copy()
    plant.reset(q0)
    guarded(lambda: controller.reset(table, plant.q_seen.copy()), "reset")

    rec = {name: np.zeros((size, n)) for name in VECTOR_SIGNALS}
    off = ReferenceTable.OFFSET
    step_time = np.zeros(size, dtype=np.int64)
    status = np.zeros(size, dtype=np.int8)
    iterations = np.zeros(size, dtype=np.int32)
    slack = np.zeros(size, dtype=bool)
    q_true, qd_true, q_meas, qd_meas, torque_rec = (rec[k] for k in VECTOR_SIGNALS[2:])
    hardware = plant.torque_limit
    hardware_low = -hardware
    applied = plant.holding_torque()  # at rest before t = 0: the torque that held the arm at q(0)
    accumulator = metrics.EpisodeMetrics(n, cfg.metric, ts, hardware, STATUS_FALLBACK, spec.limits)
    kept: list[Chunk] = []
    stride = max(1, math.ceil(n_steps / PREVIEW_ROWS)) if (sink is not None and size < n_steps) else 1
    failure: str | None = None
    completed = True
    clock = time.perf_counter_ns
    # the loop's names bound once (attribute lookups are a measurable part of a 30 us step)
    measure, advance, check, step = plant.measure, plant.advance, plant.failure, controller.step
    # plant.actuation_delay: the plant gets the command of `delay` periods ago (a ring buffer); the
    # controller's u_prev stays its own last command
    delay = int(cfg.plant.actuation_delay)
    delayed = np.tile(applied, (max(delay, 1), 1))
    # disturbance.*: (step, external torque) events, applied by the plant from that step on
    events = disturbance_events(cfg.disturbance, ts, n)
    next_event = events[0][0] if events else -1
    # q_now, qd_now: what the controller receives (sensor.estimator); q_enc: the encoder (recorded as q_meas)
    q_now, qd_now, q_enc, q_sim, qd_sim = plant.q_seen, plant.qd_meas, plant.q_meas, plant.q_true, plant.qd_true
    # what the controller gets: read-only views of copies refreshed every step (a write raises; a controller that
    # switches the flag back on writes into the copy only: the plant and the recorder keep their numbers)
    q_copy, qd_copy, u_copy = q_now.copy(), qd_now.copy(), applied.copy()
    q_arg, qd_arg, u_arg = q_copy.view(), qd_copy.view(), u_copy.view()
    for view in (q_arg, qd_arg, u_arg):
        view.flags.writeable = False
    failed_at = None  # the step at which the run diverged
    # timing=measured / fixed (sim/timing.py): the command acts after the step's compute time; None: ideal, the
    # loop as it always was (the command acts at once, the step's wall time only recorded)
    mode = str(cfg.timing.mode)
    schedule = None if mode == "ideal" else CommandSchedule(plant.substeps, applied)
    physics_dt = float(cfg.plant.physics_dt)
    fixed_ns = int(round(float(cfg.timing.compute_delay) * 1e9)) if mode == "fixed" else 0
    measured = mode == "measured"
    io_steps = plant.io_latency
    if mode == "measured":  # the CPU time of this thread, not wall time: a descheduled process is not charged
        clock = time.thread_time_ns
    advance_runs = plant.advance_runs
    minimum, maximum, isfinite = np.minimum, np.maximum, math.isfinite
    ndarray, float64, shape = np.ndarray, np.float64, (n,)
    wall_start = time.perf_counter()
    start = 0
    raised: BaseException | None = None  # the controller's (or plant's) exception: the run fails after its steps
    while start < n_steps:
        # between the steps' loops a signal is held (the chunk's bookkeeping is never cut) and then stops the run
        with interrupts.held() as between:
            length = min(size, n_steps - start)
            rows = off + table.index(np.arange(start, start + length))
            rec["q_ref"][:length] = table.q[rows]
            rec["qd_ref"][:length] = table.qd[rows]
        if between.signum is not None:
            completed = False
            break
        i = -1
        try:
            for i, k in enumerate(range(start, start + length)):
                measure()  # refreshes q_now, qd_now in place (q_sim, qd_sim are MjData views)
                q_true[i] = q_sim
                qd_true[i] = qd_sim
                q_meas[i] = q_enc
                qd_meas[i] = qd_now
                q_copy[:] = q_now
                qd_copy[:] = qd_now
                u_copy[:] = applied
                t0 = clock()
                # the controller reads the reference table at k (or, periodic, at k's phase):
                # ReferenceTable.index inlined, a method call per step costs more
                command = step(k if period is None or k < wrap else begin + (k - begin) % period, q_arg, qd_arg,
                               u_arg)
                step_time[i] = clock() - t0
                status[i] = controller.status
                iterations[i] = controller.iterations
                slack[i] = controller.slack_used
                if type(command) is not ndarray or command.shape != shape or command.dtype != float64:
                    command = conform(command, n, k)
                # before the hardware limit (which would turn inf into a valid torque) and before MuJoCo
                # sees it (it would zero and warn)
                values = command.tolist()
                if not isfinite(sum(values)) and not all(map(isfinite, values)):  # per element: 1e308 is finite
                    failure = "non-finite torque from the controller"
                    failed_at = k
                    # the command is refused: the step is recorded with the torque the actuator holds (the last
                    # applied), so J and the rest stay numbers over the recorded steps
                    torque_rec[i] = delayed[k % delay] if delay else applied
                    break
                minimum(command, hardware, out=applied)  # the actuator's hardware limit
                maximum(applied, hardware_low, out=applied)
                if k == next_event:
                    plant.disturb(events[0][1])
                    events.pop(0)
                    next_event = events[0][0] if events else -1
                if schedule is not None:  # the command acts late: after the step's compute time (and I/O)
                    issued = delayed[k % delay] if delay else applied
                    late = lateness_steps(step_time[i] if measured else fixed_ns, physics_dt) + io_steps
                    runs = schedule.period_runs(k, issued, late)
                    if delay:
                        delayed[k % delay] = applied
                    torque_rec[i] = runs[-1][1]  # what the actuator holds at the period's end
                    advance_runs(runs)
                elif delay:
                    slot = delayed[k % delay]
                    torque_rec[i] = slot  # what the plant gets: the command of `delay` periods ago
                    advance(slot)
                    slot[:] = applied
                else:
                    torque_rec[i] = applied
                    advance(applied)
                failure = check()
                if failure is not None:
                    failed_at = k
                    break
                if progress is not None and k % 1000 == 999:
                    progress(1000)
        except KeyboardInterrupt as exc:
            if interrupts.by_signal(exc):
                # Ctrl-C / SIGTERM: keep what was recorded; the summary says completed: false, the caller stops
                completed = False
            else:  # raised by the controller, not by Ctrl-C or SIGTERM
                raised = ControllerContractError(f"the controller raised KeyboardInterrupt at step {start + i}")
            i -= 1  # step i was not (fully) recorded
        except Exception as exc:  # the run fails, with the steps before this one recorded (the caller writes them)
            raised = exc
            wrong = _bad_step_attribute(controller)
            if wrong is not None:  # (numpy's own message names no attribute)
                raised = ControllerContractError(f"{wrong} at step {start + i}")
            if isinstance(exc, ValueError) and "read-only" in str(exc):
                k = start + i
                name = _written_argument(step, k if period is None or k < wrap else begin + (k - begin) % period,
                                         (q_copy, qd_copy, u_copy))
                raised = ControllerContractError(f"the controller changed {name} in place at step {k}: q, qd and "
                                                 "u_prev are read-only (copy them to change them)")
            i -= 1
        except BaseException as exc:  # SystemExit, GeneratorExit, a bare BaseException: this run fails, recorded
            raised = ControllerContractError(f"the controller raised {type(exc).__name__}({exc}) at step "
                                             f"{start + i}")
            i -= 1
        if raised is None and i >= 0:
            # the per-step information, checked once per chunk (not cast silently: a float status, "yes" as slack)
            wrong = _bad_step_attribute(controller)
            if wrong is not None:
                raised = ControllerContractError(f"{wrong} (at step {start + i})")
                i = -1  # the chunk's steps carry that information: none of them is recorded
        # an episode interrupted at its very first step still records that step (as it always did); a failed
        # step is never recorded
        used = max(i + 1, 1) if start == 0 and raised is None else i + 1
        with interrupts.held() as caught:  # the chunk's metrics and file whole; a signal meanwhile then stops the run
            if used > 0:
                chunk = Chunk(start, (start + np.arange(used)) * ts, {name: a[:used] for name, a in rec.items()},
                              step_time[:used], status[:used], iterations[:used], slack[:used])
                accumulator.add(chunk.signals, chunk.step_time_ns, chunk.status, chunk.slack_used,
                                table.qd[off + table.index(start + used)])
                if sink is not None:
                    sink(chunk)
                    kept.append(chunk.rows(stride).copy())
                else:
                    kept.append(chunk.copy() if size < n_steps else chunk)
            start += used
        if caught.signum is not None:
            completed = False
        if failure is not None or not completed or raised is not None:
            break
    if raised is not None and not kept:  # it failed at its first step: nothing recorded (the caller records why)
        raise raised
    wall = time.perf_counter() - wall_start
    whole = _concatenate(kept)
    result = EpisodeResult(spec=spec, t=whole.t, signals=whole.signals, step_time_ns=whole.step_time_ns,
                           status=whole.status, iterations=whole.iterations, slack_used=whole.slack_used)
    result.summary = summarise(cfg, spec, accumulator, failure, completed, wall, failed_at)
    result.summary["controller_class"] = f"{type(controller).__module__}:{type(controller).__qualname__}"
    solves, skipped = getattr(controller, "qp_solves", None), getattr(controller, "qp_skipped", None)
    if isinstance(solves, int) and isinstance(skipped, int) and solves + skipped:
        # IMPC: the share of its QPs whose unconstrained minimiser was the solution (impc.fast_path, split joints)
        result.summary["qp_skipped_fraction"] = skipped / (solves + skipped)
    result.summary["seed"] = int(cfg.seed)
    # the horizon the controller was given, where it reads one (IMPC, a plugin class that says so or does not say)
    result.summary["horizon"] = spec.horizon if getattr(type(controller), "reads_horizon", True) else None
    result.summary["timing"] = mode
    if schedule is not None:
        # measured: step_time_us and deadline_misses are the controller thread's CPU time; fixed: wall time, and
        # every command is as late as timing.compute_delay says
        result.summary["step_time_clock"] = "thread_cpu" if mode == "measured" else "wall"
        result.summary["late_commands"] = schedule.late  # commands that acted only after the next instant
    if plant.randomized is not None:
        result.summary["randomized"] = plant.randomized  # the plant this seed drew
    if raised is not None:  # the exception, with this episode's record up to the failed step on it
        result.summary["completed"] = False
        result.summary["error"] = failure_reason(raised)
        raised.episode_result = result
        raise raised
    return result


def summarise(cfg: Any, spec: RunSpec, acc: metrics.EpisodeMetrics, failure: str | None, completed: bool,
              wall_time_s: float, failed_at: int | None = None) -> dict[str, Any]:
    lim = spec.limits
    simulated = round(acc.steps * spec.ts, 9)  # steps x ts without float noise (57.297, not 57.297000000000004)
    summary: dict[str, Any] = {
        "controller": spec.controller,
        # robot.name, or the model file's stem (arm3dof for robot=default, panda7, ...; "_elastic" appended)
        "robot": spec.robot.name if spec.robot is not None else robot_name(cfg.robot.model_path),
        "joints": len(lim.torque),
        "scenario": spec.scenario,
        "variant": spec.variant,
        "preset": str(cfg.preset),
        "horizon": spec.horizon if spec.controller == "impc" else None,
        "ts": spec.ts,
        "duration": float(cfg.duration),
        "simulated_s": simulated,
        "limits": lim.as_dict(),  # per joint
        "rms_error_deg": acc.rms_error_deg().tolist(),
        "rms_error_true_deg": acc.rms_error_true_deg().tolist(),
        "max_abs_error_deg": np.degrees(acc.max_abs_error).tolist(),
        # the score's own constants (metric.*), never a controller's parameters
        "cost_J": acc.cost_J(),
        "rms_delta_u": acc.rms_delta_u().tolist(),
        "max_abs_position": acc.max_abs["q_meas"].tolist(),
        "max_abs_velocity": acc.max_abs["qd_meas"].tolist(),
        "max_abs_torque": acc.max_abs["torque"].tolist(),
        # steps where the applied torque sits at the actuator's hardware limit (any joint / per joint)
        "hardware_limit_fraction": acc.at_limit_any / acc.steps,
        "hardware_limit_fraction_per_joint": (acc.at_limit_joint / acc.steps).tolist(),
        # the share of steps past each of the scenario's limits (any joint): Table I's input limit counts too, not
        # only the hardware's (a controller without constraint handling exceeds it without diverging)
        "limit_excess_fraction": {k: v / acc.steps for k, v in acc.beyond.items()} if acc.steps else None,
        "constraint_violation": {
            "position": metrics.limit_excess(acc.max_abs["q_meas"], np.asarray(lim.position)).tolist(),
            "velocity": metrics.limit_excess(acc.max_abs["qd_meas"], np.asarray(lim.velocity)).tolist(),
            "torque": metrics.limit_excess(acc.max_abs["torque"], np.asarray(lim.torque)).tolist(),
        },
        "diverged": failure is not None,
        "diverged_at_s": (failed_at if failed_at is not None else acc.steps - 1) * spec.ts
        if failure is not None else None,
        "divergence_reason": failure,
        # False only when the run was interrupted; a diverged episode is a complete record
        "completed": bool(completed),
        "step_time_us": acc.timing_stats_us(),
        "deadline_misses": acc.deadline_misses,
        "qp_failures": acc.fallbacks,
        "first_qp_failure_s": None if acc.first_fallback is None else acc.first_fallback * spec.ts,
        "slack_steps": acc.slack_steps,
        "wall_time_s": wall_time_s,
        "real_time_factor": simulated / wall_time_s if wall_time_s > 0 else None,
    }
    if acc.chunks > 1:  # drift over a long episode: the median step time of every chunk
        summary["step_time_p50_per_chunk_us"] = acc.chunk_p50_us
    if acc.steps > 1 and acc.torque_changes == 0 and acc.first_torque is not None and failure is None:
        # a controller that ignores its inputs (zero: no output at all) is no "ok" run to read numbers from
        value = ", ".join(f"{v:g}" for v in acc.first_torque)
        summary["warnings"] = [f"the torque never changed: ({value}) N m at every one of the {acc.steps} steps"]
    return summary
