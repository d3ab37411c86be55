"""Throughput of the batch engine (sim/batch.py): episodes per second and real-time factor for batches of B
episodes, per controller and robot, at physics steps 1 ms and 0.25 ms, beside the physics-only floor
measured in the same run (one ``mujoco.rollout`` call stepping the same B plants through the whole episode
with the torque held, on a pool of the same number of threads), the engine's bound (the same motion stepped as
the engine steps it: a Python thread per group of plants, one in-thread call per control period, nothing between
the calls) and the single-episode loop (``run_episode`` one after the other).

    impc-bench bench-engine                               # results/bench_engine.csv (~6 min), docs/speed.md
    impc-bench bench-engine --controllers tdc --batches 1,64 --physics-dts 0.001 --duration 1
    impc-bench bench-engine --protocol-floor default      # its physics alone: results/protocol_floor_default.csv

Every episode of a batch is Scenario 1 at the paper's parameters with its own seed (numbers equal to its single
run: tests/test_engine.py); only wall-clock times are measured here, so the numbers depend on the machine and
its load (run it alone).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from impc_bench.util.arguments import ArgumentParser, describe, positive_float, positive_int, word_list
from impc_bench.util.paths import work_dir

CONTROLLERS = ("tdc", "tsmc", "ctc", "impc")
BATCHES = (1, 8, 64, 256)
PHYSICS_DTS = (0.001, 0.00025)
#: the single-episode loop is timed on this many episodes (its throughput does not depend on how many)
LOOP_EPISODES = 4


def _episodes(controller: str, robot: str, physics_dt: float, duration: float, count: int) -> list[tuple[Any, Any]]:
    from impc_bench.study.compose import compose_config
    from impc_bench.study.plan import resolve_runs

    items = []
    for seed in range(count):
        cfg = compose_config([f"controller={controller}", f"robot={robot}", f"duration={duration:g}",
                              f"plant.physics_dt={physics_dt:g}", f"seed={seed}", "output.plots=false"])
        (spec,) = resolve_runs(cfg)
        items.append((cfg, spec))
    return items


def _built(items: list[tuple[Any, Any]]) -> tuple[list, list, list, list]:
    import numpy as np

    from impc_bench.controllers.registry import build_controller
    from impc_bench.sim.plant import ArmPlant
    from impc_bench.sim.robot import Robot

    cfgs, specs, plants, controllers = [], [], [], []
    for cfg, spec in items:
        robot = spec.robot if spec.robot is not None else Robot.from_config(cfg.robot)
        plant = ArmPlant(robot, cfg.robot, cfg.sensor, cfg.plant, spec.ts, np.random.default_rng(int(cfg.seed)))
        cfgs.append(cfg)
        specs.append(spec)
        plants.append(plant)
        controllers.append(build_controller(cfg, spec, plant.n_joints, plant.randomized))
    return cfgs, specs, plants, controllers


def _open_loop(plants: list[Any], starts: list[Any], torques: list[Any], steps: int) -> tuple:
    """The plants reset to their starts and their state rows, and each episode's applied torques held to ``steps``
    periods (B, steps, n): what both timings below step."""
    import mujoco
    import numpy as np

    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    first = plants[0]
    for plant, q0 in zip(plants, starts):
        plant.reset(q0)
    state = np.zeros((len(plants), mujoco.mj_stateSize(first.model, full)))
    for b, plant in enumerate(plants):
        mujoco.mj_getState(plant.model, plant.data, state[b], full)
    held = np.stack([np.vstack([t, np.repeat(t[-1:], steps - len(t), axis=0)]) for t in torques])
    return state, held


def physics_only_seconds(plants: list[Any], starts: list[Any], torques: list[Any], steps: int,
                         threads: int) -> float:
    """Wall time of one mujoco.rollout call stepping every plant through ``steps`` control periods open loop, with
    the torques its closed-loop episode applied (the floor: the same motion's physics, no controller, no Python
    between the physics steps; a plant at rest under a constant torque would be cheaper than any real run)."""
    import mujoco
    import numpy as np

    from impc_bench.sim import batch

    state, held = _open_loop(plants, starts, torques, steps)
    count = batch.usable_threads(max(1, min(threads, len(plants))))
    pool, datas = batch._pool(count), [mujoco.MjData(plants[0].model) for _ in range(count)]
    substeps = plants[0].substeps
    control = np.ascontiguousarray(np.repeat(held, substeps, axis=1))
    t0 = time.perf_counter()
    pool.rollout([p.model for p in plants], datas, state, control, nstep=steps * substeps, skip_checks=True,
                 chunk_size=max(1, -(-len(plants) // count)))
    return time.perf_counter() - t0


def per_period_seconds(plants: list[Any], starts: list[Any], torques: list[Any], steps: int,
                       threads: int) -> float:
    """Wall time of the same open-loop motion as ``physics_only_seconds`` stepped the way the lockstep engine
    does (sim/batch.py): the plants split into one group per thread, each group stepped by its own Python
    thread with one in-thread ``mujoco.rollout`` call per control period (the state handed back, the warm start
    zero, as ``plant.warmstart=period``), with nothing between the calls. The engine's bound: what it would take
    with no controller, sensing, recording or checks at all."""
    import concurrent.futures

    import mujoco
    import numpy as np

    from impc_bench.sim import batch

    state, held = _open_loop(plants, starts, torques, steps)
    substeps = plants[0].substeps
    control = np.ascontiguousarray(np.repeat(held[:, :, None, :], substeps, axis=2))  # (B, steps, sub, n)
    count = batch.usable_threads(max(1, min(threads, len(plants))))
    groups = [list(g) for g in np.array_split(np.arange(len(plants)), count) if len(g)]

    def run(members: list[int]) -> None:
        roll, datas = batch._in_thread_rollout(), [mujoco.MjData(plants[0].model)]
        models = [plants[i].model for i in members]
        own, moves = state[members].copy(), control[members]
        out = np.zeros((len(members), substeps, state.shape[1]))
        period = np.zeros((len(members), substeps, control.shape[3]))
        for k in range(steps):
            period[:] = moves[:, k]
            roll.rollout(models, datas, own, period, nstep=substeps, state=out, skip_checks=True,
                         chunk_size=len(members))
            own[:] = out[:, -1]

    t0 = time.perf_counter()
    with concurrent.futures.ThreadPoolExecutor(max_workers=len(groups)) as executor:
        list(executor.map(run, groups))
    return time.perf_counter() - t0


def measure(controller: str, robot: str, physics_dt: float, batch_size: int, duration: float,
            threads: int) -> dict[str, Any]:
    from impc_bench.sim import batch
    from impc_bench.study.episode import run_episode

    items = _episodes(controller, robot, physics_dt, duration, batch_size)
    cfgs, specs, plants, controllers = _built(items)
    if batch.refusal(cfgs, specs, plants) is not None:
        raise RuntimeError(f"{controller} on {robot}: {batch.refusal(cfgs, specs, plants)}")
    t0 = time.perf_counter()
    results = batch.simulate_batch(cfgs, specs, plants, controllers, threads=threads)
    engine_s = time.perf_counter() - t0
    from impc_bench.util import interrupts

    if interrupts.received() is not None:  # stopped by a signal: no floor, no loop (the caller stops)
        return {}
    steps = round(duration / specs[0].ts)
    floor_s = physics_only_seconds(_built(items)[2], [r.signals["q_ref"][0] for r in results],
                                   [r.signals["torque"] for r in results], steps, threads)
    period_s = per_period_seconds(_built(items)[2], [r.signals["q_ref"][0] for r in results],
                                  [r.signals["torque"] for r in results], steps, threads)
    loop_items = items[:min(LOOP_EPISODES, batch_size)]
    t0 = time.perf_counter()
    for cfg, spec in loop_items:
        run_episode(cfg, spec)
    loop_s = (time.perf_counter() - t0) / len(loop_items)
    diverged = sum(bool(r.summary["diverged"]) for r in results)
    return {"controller": controller, "robot": robot, "batch": batch_size, "physics_dt": physics_dt,
            "duration_s": duration, "threads": batch.usable_threads(max(1, min(threads, batch_size))),
            "threads_requested": threads,
            "episodes_per_s": batch_size / engine_s, "physics_only_episodes_per_s": batch_size / floor_s,
            "loop_episodes_per_s": 1.0 / loop_s,
            "real_time_factor": batch_size * duration / engine_s,
            "share_of_physics_only": floor_s / engine_s, "speedup_over_loop": loop_s * batch_size / engine_s,
            "per_period_only_episodes_per_s": batch_size / period_s, "bound_share_of_physics_only": floor_s / period_s,
            "vectorised_controller": bool(results[0].summary["engine"]["vectorised_controller"]),
            "diverged": diverged}


def simulated_seconds(protocol: Any, robot: str, tests: Any | None) -> tuple[float, float, int, str]:
    """A protocol's simulated time on one robot: (training, test) seconds, the test episodes and where their
    count comes from. Training: every trial of every controller runs each training reference.
    Test: the episodes of a tests.csv of this protocol when given (its front points vary), otherwise the picks
    alone (one per controller, reference and sensing level: a lower bound). A protocol's references are already
    one per scenario (``Protocol.load`` expands them)."""
    train = protocol.trials * len(protocol.controllers) * len(protocol.train) * protocol.train_duration
    if tests is not None and (tests["robot"] == robot).any():
        episodes, source = int((tests["robot"] == robot).sum()), "tests.csv"
    else:
        episodes = len(protocol.controllers) * len(protocol.test) * len(protocol.test_sensing)
        source = "picks only"
    return train, episodes * protocol.test_duration, episodes, source


def _tests_of(tests_path: Path, protocol: Any) -> bool:
    """Whether a tests.csv is the protocol's full run: the protocol.yaml the benchmark wrote beside it says so (not
    --quick, and the settings the protocol file holds now; the name aside, which enters only the studies' names:
    results of an earlier version of the file are not its, those of a renamed file are)."""
    import yaml

    from impc_bench.study.protocol import record_differences

    record = tests_path.parent / "protocol.yaml"
    try:
        data = yaml.safe_load(record.read_text()) if record.is_file() else None
    except yaml.YAMLError:
        return False
    return isinstance(data, dict) and data.get("quick") is False and not record_differences(protocol, data)


def protocol_floor(protocol: Any, tests_path: Path, threads: int, batch_size: int = 64,
                   duration: float = 2.0) -> Any:
    """The wall time a protocol's physics alone takes on this machine: per robot its simulated seconds
    (``simulated_seconds``) over the physics-only rollout throughput at the default physics step (``measure``'s
    floor, TDC's closed-loop torques replayed open loop in one ``mujoco.rollout`` call on ``threads`` threads):
    no controller, no Python, no recording. A protocol cannot run faster than this with this physics."""
    import pandas as pd

    from impc_bench.config import PlantConfig
    from impc_bench.util import interrupts

    tests = pd.read_csv(tests_path) if tests_path.is_file() and _tests_of(tests_path, protocol) else None
    rows = []
    for robot in protocol.robots:
        row = measure("tdc", robot, PlantConfig.physics_dt, batch_size, duration, threads)
        if not row:  # stopped by a signal: a floor without all robots is no floor (nothing is written)
            raise interrupts.Interrupted(interrupts.received())
        rate = row["physics_only_episodes_per_s"] * duration  # simulated seconds per wall second
        train, test, episodes, source = simulated_seconds(protocol, robot, tests)
        rows.append({"protocol": protocol.name, "robot": robot, "physics_dt": PlantConfig.physics_dt,
                     "threads": row["threads"], "train_simulated_s": train, "test_episodes": episodes,
                     "test_episodes_from": source, "test_simulated_s": test,
                     "physics_only_simulated_s_per_s": rate, "physics_floor_s": (train + test) / rate,
                     "engine_simulated_s_per_s": row["real_time_factor"]})
        print(f"{robot:8s}: {train + test:9.0f} simulated s at {rate:6.1f} x real time (physics only) -> "
              f"{(train + test) / rate:7.0f} s", flush=True)
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    from impc_bench.sim.batch import threads_default
    from impc_bench.study.compose import group_choices
    from impc_bench.util.files import write_csv

    parser = ArgumentParser(prog="impc-bench bench-engine", description=describe(__doc__))
    parser.add_argument("--results", type=Path, default=work_dir() / "results", help="where bench_engine.csv goes")
    parser.add_argument("--controllers", type=word_list(CONTROLLERS), default=list(CONTROLLERS),
                        help=f"comma-separated, of {','.join(CONTROLLERS)}")
    parser.add_argument("--robots", type=word_list(group_choices("robot")), default=["default"],
                        help="comma-separated robot choices (conf/robot)")
    parser.add_argument("--batches", type=lambda s: [positive_int(v) for v in s.split(",")], default=list(BATCHES),
                        help="comma-separated batch sizes B")
    parser.add_argument("--physics-dts", type=lambda s: [positive_float(v) for v in s.split(",")],
                        default=list(PHYSICS_DTS), help="comma-separated physics steps [s]")
    parser.add_argument("--duration", type=positive_float, default=1.0, help="episode length [s]")
    parser.add_argument("--threads", type=positive_int, default=threads_default(),
                        help="rollout threads (default: the cores this process may use)")
    parser.add_argument("--protocol-floor", default=None, metavar="PROTOCOL",
                        help="instead: the physics-only wall time of this protocol's episodes (a conf/protocol/ name "
                             "or file; test episodes counted from --tests) -> results/protocol_floor_<name>.csv")
    parser.add_argument("--tests", type=Path, default=None,
                        help="a tests.csv of that protocol, for its number of test episodes per robot (default: the "
                             "protocol's results folder's, results/benchmark[_<name>]/tests.csv)")
    args = parser.parse_args(argv)
    if args.protocol_floor is not None:
        from impc_bench.config import ConfigError
        from impc_bench.study import protocol as proto

        try:
            protocol = proto.Protocol.load(args.protocol_floor)
        except ConfigError as exc:
            parser.error(str(exc).replace("--protocol ", "--protocol-floor ", 1))
        parser.writable("--results", args.results, folder=True)
        tests = args.tests or work_dir() / "results" / proto.results_folder(protocol.name) / "tests.csv"
        table = protocol_floor(protocol, tests, args.threads)
        name = protocol.name
        write_csv(args.results / f"protocol_floor_{name}.csv", table)
        total = float(table["physics_floor_s"].sum()) if len(table) else float("nan")
        print(f"{name}: the physics alone takes {total:.0f} s ({total / 60:.1f} min) on {args.threads} threads -> "
              f"{args.results / f'protocol_floor_{name}.csv'}")
        return 0
    for flag in ("controllers", "robots", "batches", "physics_dts"):
        parser.distinct(f"--{flag.replace('_', '-')}", getattr(args, flag))
    import pandas as pd

    from impc_bench.study.compose import compose_config
    from impc_bench.util import interrupts

    compose_config(["duration=1"])  # (the composition cached before the clock starts)
    rows = []
    for robot in args.robots:
        for dt in args.physics_dts:
            for controller in args.controllers:
                for size in args.batches:
                    row = measure(controller, robot, dt, size, args.duration, args.threads)
                    if interrupts.received() is not None:  # the batch stopped early: its numbers are not a measure
                        if rows:  # the measured ones are kept
                            args.results.mkdir(parents=True, exist_ok=True)
                            write_csv(args.results / "bench_engine.csv", pd.DataFrame(rows))
                            print(f"interrupted: {len(rows)} measured rows in {args.results / 'bench_engine.csv'}",
                                  file=sys.stderr)
                        raise interrupts.Interrupted(interrupts.received())
                    rows.append(row)
                    print(f"{controller:5s} {robot:8s} dt {dt * 1e3:5.3g} ms  B {size:4d}: "
                          f"{row['episodes_per_s']:8.2f} episodes/s (real time x{row['real_time_factor']:7.1f}), "
                          f"{100 * row['share_of_physics_only']:5.1f} % of physics only "
                          f"({row['physics_only_episodes_per_s']:.2f}/s; per-period calls alone "
                          f"{100 * row['bound_share_of_physics_only']:.1f} %), "
                          f"x{row['speedup_over_loop']:.2f} the loop",
                          flush=True)
    args.results.mkdir(parents=True, exist_ok=True)
    write_csv(args.results / "bench_engine.csv", pd.DataFrame(rows))
    print(f"wrote {args.results / 'bench_engine.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
