"""The batch engine (issue 30): B episodes of one controller class in lockstep.

The B episodes are split into one group per thread (core), each stepped by its own Python thread: per control
step one in-thread ``mujoco.rollout`` call (``nthread=0``, the GIL released while it steps) steps the group's
plants through the physics steps of the period, so one group's numpy work overlaps the other's physics; the
encoders, the velocity estimate, the hardware limit,
the actuation delay, the current loop and the I/O latency are numpy over B; a controller class with a
``batch_stepper`` (TDC, TSMC, CTC) is stepped over B at once, any other (IMPC, plugins) is called episode by
episode (plugins need no change). Recording is chunked per episode exactly as in ``sim/episode.py``, and each
episode's metrics and summary are made by the same code, so an episode run here gives the numbers of its
single run bit for bit (tests/test_engine.py):

- every per-step operation is elementwise (no reduction across joints or episodes), so its rounding does not
  depend on B;
- ``mujoco.rollout`` starts the constraint solver of each call from zero (its ``warmstart0`` is not
  returned), which is ``plant.warmstart=period``, the default; with ``carry`` only B = 1 is exact (the one
  rollout's MjData then holds the warm start) and a larger batch is refused;
- a period in which MuJoCo stopped (a warning: the rollout freezes the state) or the state left its limits is
  stepped again in the episode's own MjData, whose ``failure()`` then gives the single run's reason.

Not batched (``refusal`` says why; ``study.episode.run_batch`` then runs those episodes one by one): the
Kalman estimator, and episodes that differ in control period, length, physics step or model size.
"""

from __future__ import annotations

import concurrent.futures
import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from impc_bench.config import RunSpec
from impc_bench.sim import metrics
from impc_bench.sim.episode import (
    MAX_EXTRA_LOOKAHEAD,
    VECTOR_SIGNALS,
    Chunk,
    ControllerContractError,
    EpisodeResult,
    _concatenate,
    chunk_steps,
    conform,
    disturbance_events,
    guarded,
    summarise,
)
from impc_bench.sim.plant import ArmPlant
from impc_bench.sim.reference import ReferenceTable, make_reference
from impc_bench.sim.status import STATUS_FALLBACK
from impc_bench.util import interrupts

FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
_POOLS: dict[tuple[int, int], Any] = {}
_LOCAL = threading.local()  # each Python thread's own in-thread rollout


def threads_default() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


#: the process that started mujoco.rollout's persistent thread pool (a C++ static of the module; bench-engine's floor)
#: or the engine's group threads: a process forked after that inherits the pool without its threads, where a
#: threaded call would wait for them forever, and tune's and benchmark's forked workers share the cores already
_POOL_OWNER: list[int] = []


def usable_threads(threads: int) -> int:
    """``threads``, or 1 in a process forked after this one's pool started (tune's and benchmark's workers):
    the single-threaded rollout runs in the calling thread and needs no pool."""
    if threads > 1 and _POOL_OWNER and _POOL_OWNER[0] != os.getpid():
        return 1
    return threads


def _pool(threads: int) -> Any:
    """One persistent rollout pool per thread count for the process (its threads are reused by every call)."""
    if threads > 1 and not _POOL_OWNER:
        _POOL_OWNER.append(os.getpid())
    key = (os.getpid(), threads)
    if key not in _POOLS:
        _POOLS[key] = rollout.Rollout(nthread=threads)
    return _POOLS[key]


def refusal(cfgs: Sequence[Any], specs: Sequence[RunSpec], plants: Sequence[ArmPlant]) -> str | None:
    """Why these episodes cannot run in one lockstep batch, or None."""
    if not plants:
        return "no episodes"
    first = plants[0]
    for cfg, spec, plant in zip(cfgs, specs, plants):
        if plant.kalman is not None:
            return "sensor.estimator=kalman is stepped by the single-episode loop"
        if str(cfg.timing.mode) != "ideal":
            # each controller's own step time decides when its command acts: measured one episode at a time
            # (a vectorised call's share of B episodes is not one controller's compute time)
            return f"timing={cfg.timing.mode} is stepped by the single-episode loop"
        if spec.ts != specs[0].ts or round(cfg.duration / spec.ts) != round(cfgs[0].duration / specs[0].ts):
            return "the episodes differ in control period or length"
        if plant.substeps != first.substeps or plant.model.opt.timestep != first.model.opt.timestep:
            return "the episodes differ in plant.physics_dt"
        if (plant.model.nq, plant.model.nv, plant.model.nu, plant.model.na) != (
                first.model.nq, first.model.nv, first.model.nu, first.model.na):
            return "the episodes' models differ in size"
        if int(cfg.plant.actuation_delay) != int(cfgs[0].plant.actuation_delay):
            return "the episodes differ in plant.actuation_delay"
        if chunk_steps(cfg, spec.ts, round(cfg.duration / spec.ts)) != chunk_steps(
                cfgs[0], specs[0].ts, round(cfgs[0].duration / specs[0].ts)):
            return "the episodes differ in output.chunk_seconds"
        if len(plants) > 1 and not plant.warmstart_period:
            return ("plant.warmstart=carry is exact only episode by episode (mujoco.rollout restarts the constraint "
                    "solver each call)")
    return None


def simulate_batch(cfgs: Sequence[Any], specs: Sequence[RunSpec], plants: Sequence[ArmPlant],
                   controllers: Sequence[Any], threads: int | None = None,
                   progress: Callable[[int], None] | None = None) -> list[EpisodeResult]:
    """Simulate B episodes (``refusal`` must be None) in lockstep; one EpisodeResult per episode, each what
    ``sim.episode.simulate_episode`` gives for it alone. ``progress(k)``: every 1000 steps of the batch.

    With T > 1 threads the B episodes are split into T groups of consecutive episodes, each run in lockstep by
    its own Python thread with a rollout on that thread (``mujoco.rollout`` with ``nthread=0`` releases the
    GIL while it steps): one group's numpy work runs while the other's physics does. A pool of T rollout
    threads per call costs a hand-off per control period (measured: 775 us per period for 64 plants at 1 ms
    against 350 us for two threads stepping 32 each), which capped the engine below 78 % of the physics."""
    why = refusal(cfgs, specs, plants)
    if why is not None:
        raise ValueError(f"these episodes cannot be batched: {why}")
    b_count = len(plants)
    count = usable_threads(max(1, min(threads or threads_default(), b_count)))
    if count == 1:
        return _simulate_lockstep(cfgs, specs, plants, controllers, progress, None)
    if not _POOL_OWNER:  # (a process forked from this one runs its batches on one thread: usable_threads)
        _POOL_OWNER.append(os.getpid())
    groups = [list(g) for g in np.array_split(np.arange(b_count), count) if len(g)]
    stop: list[int | None] = [None]  # a signum: the groups stop at their next period, as on a signal
    wall_start = time.perf_counter()

    def run(g: int, members: list[int]) -> list[EpisodeResult]:
        return _simulate_lockstep([cfgs[i] for i in members], [specs[i] for i in members],
                                  [plants[i] for i in members], [controllers[i] for i in members],
                                  progress if g == 0 else None, stop)

    with concurrent.futures.ThreadPoolExecutor(max_workers=len(groups)) as executor:
        futures = [executor.submit(run, g, members) for g, members in enumerate(groups)]
        try:
            # (the first failure at once: a group that raised stops the others now, not when they are done)
            done, _ = concurrent.futures.wait(futures, return_when=concurrent.futures.FIRST_EXCEPTION)
            failed = [future for future in futures if future in done and future.exception() is not None]
            if failed:
                failed[0].result()  # (raises it: the handler below stops the other groups)
            parts = [future.result() for future in futures]
        except KeyboardInterrupt as exc:  # Ctrl-C / SIGTERM reach this (the main) thread: the groups stop too
            stop[0] = getattr(exc, "signum", signal.SIGINT)
            concurrent.futures.wait(futures)
            if not interrupts.by_signal(exc):
                raise
            parts = [future.result() for future in futures]
        except BaseException:  # one group failed: the others stop, the failure is the batch's
            stop[0] = signal.SIGINT
            concurrent.futures.wait(futures)
            raise
    wall = (time.perf_counter() - wall_start) / b_count  # each episode's share of the batch's wall time
    results: list[EpisodeResult] = [None] * b_count  # type: ignore[list-item]
    for members, part in zip(groups, parts):
        for i, result in zip(members, part):
            summary = result.summary
            if summary.get("real_time_factor") is not None and summary["wall_time_s"] > 0:
                summary["real_time_factor"] *= summary["wall_time_s"] / wall
            summary["wall_time_s"] = wall
            summary["engine"] = {**summary["engine"], "batch": b_count, "threads": len(groups)}
            results[i] = result
    return results


def _in_thread_rollout() -> Any:
    """A rollout that steps on the calling thread (``nthread=0``: no pool, no hand-off), one per Python thread."""
    held = getattr(_LOCAL, "rollout", None)
    if held is None:
        held = _LOCAL.rollout = rollout.Rollout(nthread=0)
    return held


def _simulate_lockstep(cfgs: Sequence[Any], specs: Sequence[RunSpec], plants: Sequence[ArmPlant],
                       controllers: Sequence[Any], progress: Callable[[int], None] | None,
                       stop: list[int | None] | None) -> list[EpisodeResult]:
    """``simulate_batch``'s episodes in lockstep on the calling thread; ``stop[0]``, once a signum, stops them at
    the next period as that signal would."""
    b_count = len(plants)
    ts = specs[0].ts
    n_steps = int(round(cfgs[0].duration / ts))
    first = plants[0]
    n, nq, nv = first.n_joints, first.model.nq, first.model.nv
    size = chunk_steps(cfgs[0], ts, n_steps)
    substeps = first.substeps
    tables = []
    for cfg, controller in zip(cfgs, controllers):
        lookahead = controller.lookahead
        if not (isinstance(lookahead, (int, np.integer)) and 0 <= lookahead <= n_steps + MAX_EXTRA_LOOKAHEAD):
            raise ControllerContractError(f"controller lookahead={lookahead!r} is not allowed: expected an integer "
                                          f"in [0, {n_steps + MAX_EXTRA_LOOKAHEAD}] (the reference rows it reads "
                                          "past a step; the table holds that many more rows)")
        tables.append(ReferenceTable.build(make_reference(cfg.reference), ts, n_steps, int(lookahead) + 1,
                                           periodic_after=size))
    off = ReferenceTable.OFFSET
    for plant, table, controller in zip(plants, tables, controllers):
        plant.reset(table.q[off].copy())
        guarded(lambda c=controller, t=table, p=plant: c.reset(t, p.q_seen.copy()), "reset")
    stepper = type(controllers[0]).batch_stepper(list(controllers)) if all(
        type(c) is type(controllers[0]) for c in controllers) else None
    same_rows = len({(t.period_steps, t.periodic_start) for t in tables}) == 1

    # the state of all B plants, one row each (mujoco.rollout's layout: time, qpos, qvel, act, ...)
    nstate = mujoco.mj_stateSize(first.model, FULL)
    state = np.zeros((b_count, nstate))
    for b, plant in enumerate(plants):
        mujoco.mj_getState(plant.model, plant.data, state[b], FULL)
    qpos_at, qvel_at = 1, 1 + nq
    models = [p.model for p in plants]
    pool = _in_thread_rollout()
    datas = [mujoco.MjData(first.model)]
    watch, received = stop is not None, interrupts.received
    carry = not first.warmstart_period  # B = 1 only (refusal)
    disturbed = any(disturbance_events(c.disturbance, ts, n) for c in cfgs)
    control_spec = int(mujoco.mjtState.mjSTATE_CTRL) | (int(mujoco.mjtState.mjSTATE_QFRC_APPLIED) if disturbed else 0)
    ncontrol = mujoco.mj_stateSize(first.model, control_spec)
    control = np.zeros((b_count, substeps, ncontrol))
    qfrc = np.zeros((b_count, nv))
    out_state = np.zeros((b_count, substeps, nstate))

    # per-episode constants as (B, n) or (B, 1) operands of elementwise ops (the single run's operands, stacked)
    resolution = np.stack([p._resolution for p in plants])
    inv_ts = np.stack([p._inv_ts_vector for p in plants])
    hardware = np.stack([p.torque_limit for p in plants])
    hardware_low = -hardware
    noisy = np.array([p.noise_counts != 0.0 for p in plants])
    filtered = np.array([p.velocity_filter for p in plants])
    pole = np.array([[p._filter_pole] for p in plants])
    on_rotor = [p.encoder_on_rotor for p in plants]
    rotor_qpos = [p.rotor_qpos for p in plants]
    looped = np.array([p.current_loop for p in plants])
    loop_mean = np.array([[p._loop_mean] for p in plants])
    loop_pole = np.array([[p._loop_pole] for p in plants])
    latency = np.array([p.io_latency for p in plants])
    stepwise = bool(looped.any() or (latency > 0).any())
    motor = np.stack([p.motor_torque for p in plants])
    last_command = np.stack([p._last_command for p in plants])
    q_meas = np.stack([p.q_meas for p in plants])
    qd_meas = np.stack([p.qd_meas for p in plants])
    q_meas_prev = np.zeros_like(q_meas)
    filter_state = np.stack([p._filter_state for p in plants])
    angle = np.zeros((b_count, n))
    scratch = np.zeros((b_count, n))

    applied = np.stack([p.holding_torque() for p in plants])
    delay = int(cfgs[0].plant.actuation_delay)
    delayed = np.stack([np.tile(applied[b], (max(delay, 1), 1)) for b in range(b_count)])  # (B, delay, n)
    events = [disturbance_events(c.disturbance, ts, n) for c in cfgs]
    next_event = [e[0][0] if e else -1 for e in events]

    rec = {name: np.zeros((b_count, size, n)) for name in VECTOR_SIGNALS}
    step_time = np.zeros((b_count, size), dtype=np.int64)
    status = np.zeros((b_count, size), dtype=np.int8)
    iterations = np.zeros((b_count, size), dtype=np.int32)
    slack = np.zeros((b_count, size), dtype=bool)
    accumulators = [metrics.EpisodeMetrics(n, c.metric, ts, p.torque_limit, STATUS_FALLBACK, spec.limits)
                    for c, p, spec in zip(cfgs, plants, specs)]
    kept: list[list[Chunk]] = [[] for _ in range(b_count)]
    failure: list[str | None] = [None] * b_count
    failed_at: list[int | None] = [None] * b_count
    used = np.zeros(b_count, dtype=int)  # steps recorded in this chunk, per episode
    active = np.arange(b_count)  # the episodes still running
    completed = True
    clock = time.perf_counter_ns
    wall_start = time.perf_counter()
    limits = np.hstack([np.repeat(np.array([[p.divergence_position] for p in plants]), nq, axis=1),
                        np.repeat(np.array([[p.divergence_velocity] for p in plants]), nv, axis=1)])
    magnitude = np.zeros((b_count, nq + nv))
    expected_time = state[:, 0].copy()
    timestep = first.model.opt.timestep

    def measure(rows: np.ndarray, sel: slice | np.ndarray) -> None:
        """plant.measure for the given episodes (``sel``: them as a slice when all run): encoders (rounded counts,
        noise), backward difference, filter."""
        q_meas_prev[sel] = q_meas[sel]
        angle[sel] = state[sel, qpos_at:qpos_at + n]
        for b in rotor_rows:
            if still[b]:
                angle[b] = state[b, qpos_at + rotor_qpos[b]]
        np.divide(angle, resolution, out=scratch)
        for b in noisy_rows:
            if still[b]:
                scratch[b] += _noise_row(plants[b])
        np.rint(scratch, out=scratch)
        np.multiply(scratch, resolution, out=scratch)
        q_meas[sel] = scratch[sel]
        np.subtract(q_meas, q_meas_prev, out=scratch)
        np.multiply(scratch, inv_ts, out=scratch)
        pick = filter_rows if sel is whole else rows[filtered[rows]]
        if len(pick):
            raw = scratch[pick] * (1.0 - pole[pick])
            filter_state[pick] *= pole[pick]
            filter_state[pick] += raw
            scratch[pick] = filter_state[pick]
        qd_meas[sel] = scratch[sel]

    rotor_rows = [b for b in range(b_count) if on_rotor[b]]
    filter_rows = np.flatnonzero(filtered)
    noisy_rows = [b for b in range(b_count) if noisy[b]]
    whole = slice(None)
    still = np.ones(b_count, dtype=bool)  # still running (the rows of ``active``)
    event_steps = {step for e in events for step, _ in e}
    # what the stepper's controllers report per step (a vectorised controller has no solver: constant)
    constant_report = [(c.status, c.iterations, c.slack_used) for c in controllers]
    start = 0
    try:
        while start < n_steps and len(active):
            with interrupts.held() as between:
                length = min(size, n_steps - start)
                for b in active:
                    rows = off + tables[b].index(np.arange(start, start + length))
                    rec["q_ref"][b, :length] = tables[b].q[rows]
                    rec["qd_ref"][b, :length] = tables[b].qd[rows]
            if between.signum is not None:
                completed = False
                break
            used[:] = 0
            stopped = False
            try:
                sel: slice | np.ndarray = whole if len(active) == b_count else active
                for i, k in enumerate(range(start, start + length)):
                    if watch and (stop[0] is not None or received() is not None):  # (a thread of simulate_batch)
                        raise interrupts.Interrupted(stop[0] or received())
                    measure(active, sel)
                    rec["q_true"][sel, i] = state[sel, qpos_at:qpos_at + n]
                    rec["qd_true"][sel, i] = state[sel, qvel_at:qvel_at + n]
                    rec["q_meas"][sel, i] = q_meas[sel]
                    rec["qd_meas"][sel, i] = qd_meas[sel]
                    table_rows = [_row(tables[0], k)] * b_count if same_rows else [_row(t, k) for t in tables]
                    command = _commands(stepper, controllers, active, table_rows, same_rows, q_meas, qd_meas,
                                        applied, step_time, status, iterations, slack, i, n, k, clock,
                                        constant_report)
                    finite = np.isfinite(command).all(axis=1)  # (the single loop's test: any element non-finite)
                    if not finite.all():
                        for j in np.flatnonzero(~finite):
                            b = active[j]
                            failure[b], failed_at[b] = "non-finite torque from the controller", k
                            rec["torque"][b, i] = delayed[b, k % delay] if delay else applied[b]
                            used[b] = i + 1
                            still[b] = False
                        command, active = command[finite], active[finite]
                        sel = active
                    if not len(active):
                        break
                    np.minimum(command, hardware[sel], out=command)
                    np.maximum(command, hardware_low[sel], out=command)
                    applied[sel] = command
                    for b in (active if k in event_steps else ()):
                        if k == next_event[b]:
                            qfrc[b, :n] = events[b][0][1]
                            events[b].pop(0)
                            next_event[b] = events[b][0][0] if events[b] else -1
                    if delay:
                        slot = delayed[sel, k % delay].copy()
                        rec["torque"][sel, i] = slot
                        delayed[sel, k % delay] = applied[sel]
                    else:
                        slot = applied[sel].copy()
                        rec["torque"][sel, i] = slot
                    motor_before, last_before = (motor[sel].copy(), last_command[sel].copy()) if stepwise else (
                        motor[sel], last_command[sel])
                    _fill_controls(control, sel, slot, last_command, motor, looped, loop_mean, loop_pole,
                                   latency, stepwise, substeps, n, qfrc if disturbed else None)
                    before = state[sel].copy()
                    warm = plants[0].data.qacc_warmstart[None].copy() if carry else None
                    pool.rollout(models if len(active) == b_count else [models[b] for b in active], datas,
                                 before, control[sel], control_spec=control_spec, nstep=substeps,
                                 initial_warmstart=warm, state=out_state[:len(active)], skip_checks=True,
                                 chunk_size=max(1, -(-len(active) // len(datas))))
                    state[sel] = out_state[:len(active), -1]
                    if carry:
                        plants[0].data.qacc_warmstart[:] = datas[0].qacc_warmstart
                    for _ in range(substeps):  # mj_step adds the step to the time, once per physics step
                        expected_time += timestep
                    used[sel] = i + 1
                    # past a limit or not finite (a NaN fails <=), or MuJoCo stopped or reset the state (its time)
                    np.abs(state[sel, qpos_at:qvel_at + nv], out=magnitude[:len(active)])
                    inside = (magnitude[:len(active)] <= limits[sel]).all(axis=1)
                    suspect = ~inside | (state[sel, 0] != expected_time[sel])
                    if suspect.any():
                        keep = []
                        for j, b in enumerate(active):
                            if suspect[j]:
                                failure[b] = _replay_failure(plants[b], before[j], slot[j], qfrc[b] if disturbed
                                                             else None, motor_before[j], last_before[j], warm,
                                                             state, b)
                            if failure[b] is not None:
                                failed_at[b] = k
                                still[b] = False
                            else:
                                keep.append(j)
                        active = active[keep]
                        sel = active
                    if progress is not None and k % 1000 == 999:
                        progress(1000)
                    if not len(active):
                        break
            except KeyboardInterrupt as exc:
                if not interrupts.by_signal(exc):
                    raise ControllerContractError("the controller raised KeyboardInterrupt") from None
                completed = False
                stopped = True
            with interrupts.held() as caught:
                for b in range(b_count):
                    count = int(used[b]) if not (start == 0 and stopped) else max(int(used[b]), 1)
                    if count == 0 or (failure[b] is not None and failed_at[b] is not None and failed_at[b] < start):
                        continue
                    chunk = Chunk(start, (start + np.arange(count)) * ts,
                                  {name: a[b, :count] for name, a in rec.items()}, step_time[b, :count],
                                  status[b, :count], iterations[b, :count], slack[b, :count])
                    accumulators[b].add(chunk.signals, chunk.step_time_ns, chunk.status, chunk.slack_used,
                                        tables[b].qd[off + tables[b].index(start + count)])
                    kept[b].append(chunk.copy())
            start += length
            if caught.signum is not None:
                completed = False
            if not completed:
                break
    finally:
        for b, plant in enumerate(plants):  # the plants' MjData end where the batch left them
            mujoco.mj_setState(plant.model, plant.data, state[b], FULL)
    wall = (time.perf_counter() - wall_start) / b_count  # each episode's share of the batch's wall time
    results = []
    for b in range(b_count):
        whole = _concatenate(kept[b])
        result = EpisodeResult(spec=specs[b], t=whole.t, signals=whole.signals, step_time_ns=whole.step_time_ns,
                               status=whole.status, iterations=whole.iterations, slack_used=whole.slack_used)
        result.summary = summarise(cfgs[b], specs[b], accumulators[b], failure[b], completed, wall, failed_at[b])
        controller = controllers[b]
        result.summary["controller_class"] = f"{type(controller).__module__}:{type(controller).__qualname__}"
        solves, skipped = getattr(controller, "qp_solves", None), getattr(controller, "qp_skipped", None)
        if isinstance(solves, int) and isinstance(skipped, int) and solves + skipped:
            result.summary["qp_skipped_fraction"] = skipped / (solves + skipped)
        result.summary["seed"] = int(cfgs[b].seed)
        result.summary["horizon"] = specs[b].horizon if getattr(type(controller), "reads_horizon", True) else None
        result.summary["timing"] = "ideal"  # (refusal: the lockstep engine runs timing=ideal only)
        if plants[b].randomized is not None:
            result.summary["randomized"] = plants[b].randomized
        result.summary["engine"] = {"batch": b_count, "vectorised_controller": stepper is not None, "threads": 1}
        results.append(result)
    return results


def _row(table: ReferenceTable, k: int) -> int:
    """The table row step k reads (ReferenceTable.index for one step)."""
    if table.period_steps is None or k < table.periodic_start + table.period_steps:
        return k
    return table.periodic_start + (k - table.periodic_start) % table.period_steps


def _noise_row(plant: ArmPlant) -> np.ndarray:
    """The plant's next encoder-noise row, drawn from its generator in its blocks (as plant._read_encoders)."""
    if plant._noise_next == plant.NOISE_BLOCK:
        plant._rng.standard_normal(out=plant._noise)
        plant._noise *= plant.noise_counts
        plant._noise_next = 0
    row = plant._noise[plant._noise_next]
    plant._noise_next += 1
    return row


def _commands(stepper: Any, controllers: Sequence[Any], active: np.ndarray, table_rows: list[int], same_rows: bool,
              q: np.ndarray, qd: np.ndarray, applied: np.ndarray, step_time: np.ndarray, status: np.ndarray,
              iterations: np.ndarray, slack: np.ndarray, i: int, n: int, k: int, clock: Any,
              constant_report: list[tuple[int, int, bool]]) -> np.ndarray:
    """The active episodes' commands (len(active), n): the batch stepper's, or each controller's own step
    (read-only copies of its inputs, as the single loop gives them)."""
    if stepper is not None:
        sel = slice(None) if len(active) == len(q) else active
        q_in, qd_in, u_in = q[sel].copy(), qd[sel].copy(), applied[sel].copy()
        for array in (q_in, qd_in, u_in):
            array.flags.writeable = False
        t0 = clock()
        rows = None if same_rows else np.asarray(table_rows)[active]
        command = stepper.step(table_rows[0], rows, active, q_in, qd_in, u_in)
        if type(command) is not np.ndarray or command.shape != (len(active), n) or command.dtype != np.float64:
            command = np.array(command, dtype=float).reshape(len(active), n)
        command = command.copy()  # (the stepper's buffer: the engine clips in place)
        step_time[active, i] = (clock() - t0) // len(active)  # each episode's share of the call
        if i == 0 or constant_report is None:
            for b in active:
                status[b, :], iterations[b, :], slack[b, :] = constant_report[b]
        return command
    command = np.zeros((len(active), n))
    for j, b in enumerate(active):
        controller = controllers[b]
        q_arg, qd_arg, u_arg = q[b].copy(), qd[b].copy(), applied[b].copy()
        for array in (q_arg, qd_arg, u_arg):
            array.flags.writeable = False
        t0 = clock()
        out = controller.step(table_rows[b], q_arg, qd_arg, u_arg)
        step_time[b, i] = clock() - t0
        status[b, i], iterations[b, i], slack[b, i] = controller.status, controller.iterations, controller.slack_used
        if type(out) is not np.ndarray or out.shape != (n,) or out.dtype != np.float64:
            out = conform(out, n, k)
        command[j] = out
    return command


def _fill_controls(control: np.ndarray, active: np.ndarray, torque: np.ndarray, last_command: np.ndarray,
                   motor: np.ndarray, looped: np.ndarray, loop_mean: np.ndarray, loop_pole: np.ndarray,
                   latency: np.ndarray, stepwise: bool, substeps: int, n: int, qfrc: np.ndarray | None) -> None:
    """Each physics step's actuator command of the period (plant.advance / _advance_stepwise, over B)."""
    if qfrc is not None:
        control[active, :, n:] = qfrc[active][:, None, :]
    if not stepwise:
        control[active, :, :n] = torque[:, None, :]
        return
    m, last = motor[active], last_command[active]
    mean, pole, lat, loop = loop_mean[active], loop_pole[active], latency[active], looped[active]
    for step in range(substeps):
        command = np.where((step < lat)[:, None], last, torque)
        lagged = command + (m - command) * mean
        control[active, step, :n] = np.where(loop[:, None], lagged, command)
        m = np.where(loop[:, None], command + (m - command) * pole, command)
    motor[active] = m
    last_command[active] = torque


def _replay_failure(plant: ArmPlant, before: np.ndarray, torque: np.ndarray, qfrc: np.ndarray | None,
                    motor: np.ndarray, last_command: np.ndarray, warm: np.ndarray | None, state: np.ndarray,
                    b: int) -> str | None:
    """The period stepped again in the episode's own MjData from where it began (its current loop, its last
    command and its warm start as they were): the single run's verdict (``plant.failure()``: non-finite state,
    a limit, or MuJoCo's warning), and its state kept."""
    mujoco.mj_setState(plant.model, plant.data, before, FULL)
    plant.data.qacc_warmstart[:] = 0.0 if warm is None else warm[0]
    plant.motor_torque[:] = motor
    plant._last_command[:] = last_command
    for i in range(len(plant.data.warning)):
        plant.data.warning[i].number = 0
    if qfrc is not None:
        plant.data.qfrc_applied[:] = qfrc
    plant.advance(torque)
    verdict = plant.failure()
    mujoco.mj_getState(plant.model, plant.data, state[b], FULL)
    return verdict
