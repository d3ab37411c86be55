"""Per-step IMPC latency for every QP backend, horizon and scenario, plus episode throughput.

    impc-bench bench-latency                 # full benchmark (~5 min), run it alone
    impc-bench bench-latency --quick         # tiny setting, for the test suite
    impc-bench bench-latency --robots panda7 # one robot (conf/robot/ names)

For each robot (the paper's arm over N = 8-60, the 7-joint Panda at N = 8, 15, 30), scenario
(1: reachable, 3: constraints active) and horizon, one closed-loop DAQP episode
records the measured states; then every backend's controller replays exactly those steps
(``controller.step`` with the recorded q, qdot and previous torque: everything the controller
does per step), timed with perf_counter_ns. The floor is the unconstrained closed-form first move
of the same cost (one mat-vec for g, one for -H^-1 g). DAQP (one QP and split) and the floor are
replayed 9 times, in 9 passes over all points, and the median of each statistic is kept (this 2-core
VM's timings vary between runs, and in phases of up to ~1.7x for seconds). Writes
results/bench_latency.csv and .png, results/bench_throughput.csv (real-time factor of full
30 s episodes per robot and controller) and results/bench_machine.json.
"""

from __future__ import annotations

import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from impc_bench.util.arguments import ArgumentParser, describe
from impc_bench.util.paths import work_dir

SLOW_US = 2000.0


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from impc_bench.results.run_files import provenance

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), **provenance()}


def percentiles(ns: np.ndarray, period: float) -> dict:
    us = ns / 1e3
    return {"p50_us": np.percentile(us, 50), "p90_us": np.percentile(us, 90), "p99_us": np.percentile(us, 99),
            "max_us": us.max(), "deadline_misses": int((us > period * 1e6).sum()), "steps": len(us)}


def replay(cfg, spec, table, q, qd, u, solver, stride, clock) -> tuple[np.ndarray, int]:
    """Time ``solver``'s controller on the recorded steps (every ``stride``-th); (times in ns, failures)."""
    from impc_bench.controllers import build_controller

    ctrl = build_controller(cfg, spec)
    ctrl.reset(table, q[0].copy())
    steps = len(q)
    times = np.zeros(len(range(1, steps, stride)), dtype=np.int64)
    failures = 0
    n = q.shape[1]
    if solver == "unconstrained":
        qp = ctrl.qp
        first = -np.linalg.solve(qp.hessian, np.eye(qp.n_variables))[:n]  # rows of -H^-1
        g = np.zeros(qp.n_variables)
        p = np.zeros(5 * n)
        du = np.zeros(n)
        for i, k in enumerate(range(1, steps, stride)):
            t0 = clock()
            p[:n], p[n:2 * n], p[2 * n:3 * n], p[3 * n:4 * n], p[4 * n:] = q[k], qd[k], q[k - 1], qd[k - 1], u[k - 1]
            np.dot(qp.linear_map, p, out=g)
            g += ctrl.g_ref[k]
            np.dot(first, g, out=du)
            times[i] = clock() - t0
        return times, 0
    ctrl.step(0, q[0], qd[0], np.zeros(n))
    for i, k in enumerate(range(1, steps, stride)):
        if stride > 1:  # the controller's memory of x(k-1) must match the replayed step
            ctrl._p[:2 * n] = np.concatenate([q[k - 1], qd[k - 1]])
        t0 = clock()
        ctrl.step(k, q[k], qd[k], u[k - 1])
        times[i] = clock() - t0
        failures += ctrl.status != 0
    return times, failures


def bench_latency(robots, scenarios, horizons, duration, generic_stride, repeats=1) -> pd.DataFrame:
    """``horizons``: robot name -> the horizons measured on it."""
    from impc_bench.controllers.impc import splits_joints
    from impc_bench.qp import available_solvers
    from impc_bench.sim.reference import CosineReference, ReferenceTable
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    natives = [s for s in ("daqp", "proxsuite") if s in available_solvers()]
    generic = [s for s in available_solvers() if s.startswith("qpsolvers_")]
    repeated = ("daqp", "daqp_split", "unconstrained")  # replayed `repeats` times, median kept
    rows, stats, points = [], {}, {}
    too_slow: set[str] = set()  # backends whose p50 passed SLOW_US: larger N are skipped, not waited for
    clock = time.perf_counter_ns

    def run(point, solver: str) -> int:
        cfg, spec, table, q, qd, u = points[point]
        cfg.impc.solver = "daqp" if solver in ("unconstrained", "daqp_split") else solver
        cfg.impc.split_joints = solver == "daqp_split"  # one QP per joint, same optimum
        # every step for DAQP and the floor; a sample of the steps for the slow backends
        stride = 1 if solver in repeated else generic_stride
        times, failures = replay(cfg, spec, table, q, qd, u, solver, stride, clock)
        stats.setdefault((point, solver), []).append(percentiles(times, spec.ts))
        return failures

    # first pass: every backend once, in order
    for robot, scenario in ((r, s) for r in robots for s in scenarios):
        too_slow.clear()
        for horizon in horizons[robot]:
            cfg = make_cfg(f"robot={robot}", f"scenario='{scenario}'", "controller=impc", f"horizon={horizon}",
                           f"duration={duration}")
            spec = resolve_runs(cfg)[0]
            n = len(cfg.reference.offset)
            # what the default configuration runs at this horizon (split_joints = null: auto)
            default = "daqp_split" if splits_joints(cfg.impc.split_joints, horizon, n) else "daqp"
            recorded = run_or_stop(cfg, spec).signals
            q, qd, u = recorded["q_meas"], recorded["qd_meas"], recorded["torque"]
            table = ReferenceTable.build(CosineReference.from_config(cfg.reference), spec.ts, len(q), horizon + 2)
            point = (robot, scenario, horizon)
            points[point] = (cfg, spec, table, q, qd, u)
            for solver in natives + ["daqp_split"] + generic + ["unconstrained"]:
                if solver in too_slow:
                    continue
                failures = run(point, solver)
                first = stats[(point, solver)][0]
                label = {"daqp": "daqp (native)", "proxsuite": "proxsuite (native)",
                         "daqp_split": "daqp (native, split_joints)"}.get(solver, solver)
                rows.append({"robot": robot, "joints": n, "scenario": scenario, "horizon": horizon,
                             "backend": label, "solver": solver,
                             "is_default": solver == default, "tolerance": float(cfg.impc.tolerance),
                             "qp_failures": failures})
                mark = "  (default)" if solver == default else ""
                print(f"  {robot} scenario {scenario} N={horizon:<3d} {label:<28s} p50 {first['p50_us']:8.1f} us  "
                      f"p99 {first['p99_us']:8.1f} us  fails {failures}{mark}", flush=True)
                if first["p50_us"] > SLOW_US:
                    too_slow.add(solver)
                    print(f"    {label}: p50 over {SLOW_US / 1000:.0f} ms, larger horizons skipped", flush=True)
    # further passes of the repeated backends over all points: a slow phase of the machine then
    # hits one repeat of many points instead of every repeat of one point
    for r in range(1, repeats):
        print(f"  repeat {r + 1}/{repeats} of {', '.join(repeated)} over all points", flush=True)
        for point in points:
            for solver in repeated:
                run(point, solver)
    for row in rows:
        measured = stats[((row["robot"], row["scenario"], row["horizon"]), row.pop("solver"))]
        row.update({key: float(np.median([m[key] for m in measured])) for key in measured[0]})
        row["repeats"] = len(measured)
    frame = pd.DataFrame(rows)
    print("  default configuration, medians over the repeats:")
    for _, row in frame[frame["is_default"]].iterrows():
        print(f"    {row['robot']} scenario {row['scenario']} N={row['horizon']:<3d} {row['backend']:<28s} "
              f"p50 {row['p50_us']:8.1f} us  p99 {row['p99_us']:8.1f} us", flush=True)
    return frame


def bench_throughput(robots, duration: float, repeats: int = 1) -> pd.DataFrame:
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    rows = []
    for robot, controller in ((r, c) for r in robots for c in ("impc", "tdc", "tsmc")):
        cfg = make_cfg(f"robot={robot}", f"controller={controller}", f"duration={duration}")
        runs = [run_or_stop(cfg, resolve_runs(cfg)[0]).summary for _ in range(repeats)]
        wall = float(np.median([r["wall_time_s"] for r in runs]))
        rows.append({"robot": robot, "controller": controller, "scenario": "1", "duration_s": duration,
                     "repeats": repeats,
                     "wall_time_s": wall, "real_time_factor": duration / wall,
                     "real_time_factor_min": min(r["real_time_factor"] for r in runs),
                     "real_time_factor_max": max(r["real_time_factor"] for r in runs),
                     "step_p50_us": float(np.median([r["step_time_us"]["p50"] for r in runs])),
                     "step_p99_us": float(np.median([r["step_time_us"]["p99"] for r in runs]))})
        print(f"  {robot} {controller}: {duration:.0f} s simulated in {wall:.2f} s, median of {repeats} "
              f"(real-time factor {duration / wall:.1f})", flush=True)
    return pd.DataFrame(rows)


def bare_loop_rtf(duration: float, repeats: int) -> float:
    """Real-time factor of the bare TDC loop (measure, control, physics; no recording, no checks,
    no timing): the floor under the harness's own throughput on this machine."""
    from impc_bench.controllers import build_controller
    from impc_bench.sim.plant import ArmPlant
    from impc_bench.sim.reference import CosineReference, ReferenceTable
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.plan import resolve_runs

    cfg = make_cfg("controller=tdc", f"duration={duration}")
    spec = resolve_runs(cfg)[0]
    steps = int(round(duration / spec.ts))
    walls = []
    for _ in range(repeats):
        plant, ctrl = ArmPlant.from_config(cfg, spec.ts), build_controller(cfg, spec)
        q0 = np.asarray(cfg.reference.offset, float)
        ctrl.reset(ReferenceTable.build(CosineReference.from_config(cfg.reference), spec.ts, steps, 3), q0)
        plant.reset(q0)
        applied = plant.holding_torque()
        start = time.perf_counter()
        for k in range(steps):
            plant.measure()
            applied[:] = ctrl.step(k, plant.q_meas, plant.qd_meas, applied)
            plant.advance(applied)
        walls.append(time.perf_counter() - start)
    return duration / float(np.median(walls))


def plot(frame: pd.DataFrame, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from impc_bench.results.plots import save

    robots = list(dict.fromkeys(frame["robot"]))
    scenarios = list(dict.fromkeys(frame["scenario"]))
    # one row per robot, one column per scenario
    fig, axes = plt.subplots(len(robots), len(scenarios), figsize=(6.5 * len(scenarios), 4.2 * len(robots)),
                             sharey=True, squeeze=False)
    panels = [(r, sc) for r in robots for sc in scenarios]
    for ax, (robot, scenario) in zip(axes.ravel(), panels):
        part = frame[(frame["robot"] == robot) & (frame["scenario"] == scenario)]
        for i, (backend, rows) in enumerate(part.groupby("backend", sort=False)):
            color = f"C{i}"
            ax.plot(rows["horizon"], rows["p99_us"], "o-", color=color, label=f"{backend} p99")
            ax.plot(rows["horizon"], rows["p50_us"], "x--", color=color, lw=0.8)
        default = part[part["is_default"]].sort_values("horizon")  # what the default configuration runs
        ax.plot(default["horizon"], default["p99_us"], "-", color="k", lw=6, alpha=0.15, zorder=0,
                label="default configuration (auto split) p99")
        ax.axhline(1000, color="k", lw=1)
        ax.axhline(200, color="k", ls=":", lw=1)
        ax.text(part["horizon"].min(), 1050, "1 ms period", fontsize=8)
        ax.text(part["horizon"].min(), 210, "0.2 ms", fontsize=8)
        ax.set_yscale("log")
        ax.set_xlabel("horizon N")
        ax.set_title(f"{robot} ({part['joints'].iloc[0]} joints), Scenario {scenario}"
                     + (" (constraints active)" if str(scenario) == "3" else " (reachable)"), fontsize=10)
        ax.grid(alpha=0.3, which="both")
    for row in axes:
        row[0].set_ylabel("IMPC step time [us] (solid p99, dashed p50)")
    axes[0][-1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="impc-bench bench-latency", description=describe(__doc__))
    parser.add_argument("--quick", action="store_true", help="tiny setting (seconds), for tests")
    parser.add_argument("--out", type=Path, default=work_dir() / "results")
    parser.add_argument("--robots", default="default,panda7", help="conf/robot/ names, comma-separated")
    args = parser.parse_args(argv)
    parser.writable("--out", args.out, folder=True)
    from impc_bench.util.files import write_csv, write_json

    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    parser.distinct("--robots", robots)
    from impc_bench.util.paths import CONF_DIR

    known = sorted(p.stem for p in (CONF_DIR / "robot").glob("*.yaml"))
    wrong = [r for r in robots if r not in known]
    if wrong or not robots:  # before anything runs or prints
        parser.error(f"--robots {args.robots} is not allowed: expected comma-separated names of {', '.join(known)}")
    if args.quick:
        scenarios, duration, stride, episode, repeats = ["3"], 0.3, 10, 0.3, 1
        horizons = {robot: [5, 8] for robot in robots}
    else:
        scenarios, duration, stride, episode, repeats = ["1", "3"], 6.0, 20, 30.0, 9
        # the paper's arm over the whole horizon range; other arms at the paper's N = 15 and around it
        horizons = {robot: [8, 12, 15, 30, 60] if robot == "default" else [8, 15, 30] for robot in robots}
    start = time.time()
    info = machine()  # before anything is written: the provenance's dirty flag is about the code
    print("latency (replayed closed-loop steps):")
    latency = bench_latency(robots, scenarios, horizons, duration, stride, repeats)
    print("episode throughput (Scenario 1, physics included):")
    throughput = bench_throughput(robots, episode, min(repeats, 5))
    bare = bare_loop_rtf(episode, min(repeats, 5))
    print(f"  bare TDC loop (measure + control + physics only): real-time factor {bare:.1f}", flush=True)
    bare_row = {"robot": "default", "controller": "tdc (bare loop, no recording)", "scenario": "1",
                "duration_s": episode, "real_time_factor": bare}
    throughput = pd.concat([throughput, pd.DataFrame([bare_row])])
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(args.out / "bench_latency.csv", latency, float_format="%.2f")
    write_csv(args.out / "bench_throughput.csv", throughput, float_format="%.3f")
    plot(latency, args.out / "bench_latency.png")
    write_json(args.out / "bench_machine.json", {**info, "benchmark_wall_s": round(time.time() - start, 1),
                                                  "quick": args.quick})
    print(f"done in {time.time() - start:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
