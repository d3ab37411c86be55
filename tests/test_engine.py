"""Issue 30: the speed-ups change no result. The cached composition is Hydra's, the batched engine's
episodes are their single runs, IMPC's fast path is the QP's solution."""

from __future__ import annotations

import os
import time

import pytest
from omegaconf import OmegaConf

from impc_bench.config import ConfigError
from impc_bench.study import compose

CASES = [
    ["controller=tdc"],
    ["controller=tdc", "seed=3"],
    ["scenario='3'", "plant.physics_dt=0.0005", "controller=impc", "horizon=12"],
    ["robot=panda7", "controller=tsmc"],
    ["robot=arm3dof_elastic", "sensor.encoder_side=link"],
    ["controller=tdc", "tdc.gbar=[1,2,3]"],
    ["+plant.newkey=1"],
    ["~seed"],
    ["++seed=4"],
    ["nokey=1"],
    ["plant.physics_dt=abc"],
    ["seed=1,2"],
    ["controller=nope"],
    ["tdc.gbar=[1,2"],
]


def _outcome(overrides: list[str], cache: bool) -> tuple[str, bool | None]:
    try:
        cfg = compose.compose_overrides(overrides, cache=cache)
    except ConfigError as exc:
        return f"ConfigError: {exc}", None
    return OmegaConf.to_yaml(cfg), OmegaConf.is_struct(cfg)


@pytest.mark.parametrize("overrides", CASES, ids=[" ".join(c) for c in CASES])
def test_the_cached_composition_is_hydras(overrides):
    """Same configuration (values, struct mode) or the same one-line error as Hydra composing from scratch,
    on the first (caching) call and on the second (cached) one."""
    fresh = _outcome(overrides, cache=False)
    assert _outcome(overrides, cache=True) == fresh
    assert _outcome(overrides, cache=True) == fresh


def test_a_cached_configuration_is_a_copy():
    """A caller that edits its configuration cannot change the next caller's."""
    first = compose.compose_overrides(["controller=tdc"])
    first.seed = 12345
    first.tdc.gbar[0] = -1.0
    second = compose.compose_overrides(["controller=tdc"])
    assert second.seed != 12345 and second.tdc.gbar[0] != -1.0


def test_an_edited_conf_file_is_read_again(tmp_path, monkeypatch):
    """The cache is keyed on the conf files: a rewritten robot file (as `calibrate` writes one) is composed
    anew in the same process."""
    import shutil

    conf = tmp_path / "conf"
    shutil.copytree(compose.CONF_DIR, conf)
    monkeypatch.setattr(compose, "CONF_DIR", conf)
    before = compose.compose_overrides(["controller=tdc"]).seed
    text = (conf / "config.yaml").read_text()
    assert f"seed: {before}" in text
    (conf / "config.yaml").write_text(text.replace(f"seed: {before}", f"seed: {before + 7}"))
    os.utime(conf / "config.yaml", ns=(time.time_ns() + 10**9, time.time_ns() + 10**9))
    assert compose.compose_overrides(["controller=tdc"]).seed == before + 7


def _replay(fast_path: bool, frame, cfg_words: list[str]):
    """IMPC's torques for the recorded measurements of ``frame`` (open loop: both paths see the same inputs)."""
    import numpy as np

    from impc_bench.controllers import build_controller
    from impc_bench.sim.reference import CosineReference, ReferenceTable
    from impc_bench.study.plan import resolve_runs

    cfg = compose.compose_config([*cfg_words, f"impc.fast_path={str(fast_path).lower()}"])
    (spec,) = resolve_runs(cfg)
    controller = build_controller(cfg, spec)
    steps = len(frame)
    table = ReferenceTable.build(CosineReference.from_config(cfg.reference), spec.ts, steps,
                                 controller.lookahead + 2)
    q = frame[[f"q_meas_{j}" for j in (1, 2, 3)]].to_numpy()
    qd = frame[[f"qd_meas_{j}" for j in (1, 2, 3)]].to_numpy()
    u = frame[[f"torque_{j}" for j in (1, 2, 3)]].to_numpy()
    controller.reset(table, q[0])
    out = np.zeros_like(u)
    for k in range(steps):
        out[k] = controller.step(k, q[k], qd[k], u[k - 1] if k else np.zeros(3))
    return out, controller


def test_the_fast_path_is_the_qps_solution_where_constraints_bind():
    """Scenario 3 (the limits bind): fed the same measurements, the fast path's torques equal the solver's
    at every step to 1e-9 N m, and both branches are taken (steps skipped and steps solved)."""
    import numpy as np

    from impc_bench import simulate

    words = ["scenario='3'", "controller=impc", "duration=3"]
    frame = simulate("impc", scenario="3", duration=3, overrides=["impc.fast_path=false"]).timeseries
    solver, reference = _replay(False, frame, words)
    fast, controller = _replay(True, frame, words)
    np.testing.assert_allclose(fast, solver, rtol=0, atol=1e-9)
    assert controller.qp_skipped > 100 and controller.qp_solves > 100, (controller.qp_skipped, controller.qp_solves)
    assert reference.qp_skipped == 0 and reference.qp_solves == len(frame)


def test_the_summary_reports_the_share_of_skipped_solves():
    from impc_bench import simulate

    on = simulate("impc", duration=0.5).summary
    off = simulate("impc", duration=0.5, overrides=["impc.fast_path=false"]).summary
    assert 0.5 < on["qp_skipped_fraction"] <= 1.0
    assert off["qp_skipped_fraction"] == 0.0
    assert on["rms_error_deg"] == pytest.approx(off["rms_error_deg"], rel=1e-9)


# --- the batch engine (sim/batch.py) -------------------------------------------------------------------------

SUMMARY_NUMBERS = ("rms_error_deg", "rms_error_true_deg", "max_abs_error_deg", "cost_J", "rms_delta_u",
                   "max_abs_torque", "hardware_limit_fraction", "diverged", "diverged_at_s", "divergence_reason",
                   "completed", "qp_failures", "slack_steps", "simulated_s")


def _items(words_per_episode: list[list[str]]):
    from impc_bench.study.plan import resolve_runs

    items = []
    for words in words_per_episode:
        cfg = compose.compose_config(words)
        (spec,) = resolve_runs(cfg)
        items.append((cfg, spec))
    return items


def _assert_batch_equals_single(words_per_episode: list[list[str]], threads: int | None = None):
    """Every episode of the batch gives its single run's recorded signals and summary numbers bit for bit."""
    import numpy as np

    from impc_bench.study.episode import run_batch, run_episode

    items = _items(words_per_episode)
    batched = run_batch(items, threads=threads, lockstep_from=1)  # (also a batch of one through the engine)
    assert len(batched) == len(items)
    for (cfg, spec), result in zip(items, batched):
        alone = run_episode(cfg, spec)
        for name, values in alone.signals.items():
            assert np.array_equal(values, result.signals[name]), (name, words_per_episode)
        assert np.array_equal(alone.status, result.status) and np.array_equal(alone.iterations, result.iterations)
        for key in SUMMARY_NUMBERS:
            assert alone.summary[key] == result.summary[key], (key, alone.summary[key], result.summary[key])
    return batched


@pytest.mark.parametrize("controller", ["tdc", "impc", "tsmc", "ctc"])
def test_a_batch_of_one_is_the_single_run(controller):
    (result,) = _assert_batch_equals_single([[f"controller={controller}", "duration=0.6"]])
    assert result.summary["engine"]["batch"] == 1  # (the engine's path, not the loop's)


def test_batched_tdc_episodes_with_other_gains_seeds_and_sensing_are_their_single_runs():
    """Lockstep over four TDC episodes that differ in gains, encoder noise (each its own seeded generator),
    velocity filter and reference: vectorised TDC, numpy encoders."""
    runs = [["controller=tdc", "duration=0.6", f"tdc.gbar=[{14 + 3 * b},{32 + b},{80 - b}]", f"seed={b}"]
            for b in range(4)]
    runs[1] += ["sensor.noise_counts=0.7"]
    runs[2] += ["sensor.noise_counts=0.3", "sensor.velocity_filter_hz=150"]
    runs[3] += ["reference.amplitude=[0.3,0.1,0.4]"]
    batched = _assert_batch_equals_single(runs, threads=2)
    assert all(r.summary["engine"] == {"batch": 4, "vectorised_controller": True, "threads": 2} for r in batched)


def test_batched_episodes_with_actuator_dynamics_and_disturbances_are_their_single_runs():
    """Current loop, I/O latency, an actuation delay and a disturbance pulse, on TSMC (vectorised)."""
    base = ["controller=tsmc", "duration=0.5", "plant.actuation_delay=1", "plant.physics_dt=0.000125"]
    _assert_batch_equals_single([
        base,
        [*base, "plant.current_loop_hz=2000", "plant.io_latency_steps=3"],
        [*base, "disturbance.magnitude=1.5", "disturbance.start=0.1", "disturbance.kind=pulse",
         "disturbance.duration=0.05", "disturbance.joint=2"],
    ])


@pytest.mark.parametrize("law", ["constant_decay", "inverse_decay"])
def test_batched_tsmc_episodes_are_their_single_runs_bit_for_bit(law):
    """Vectorised TSMC (its adaptive gains, integral sliding variable, boundary layer) over episodes that
    differ in every sliding-mode parameter, the noise, the gain ceiling and the reference; one diverges early
    and the others go on without it."""
    base = ["controller=tsmc", "duration=0.8", f"tsmc.law={law}"]
    runs = [[*base, "tsmc.epsilon=[0.003,0.002,0.001]", "tsmc.alpha=30", "tsmc.phi=2e4"],
            [*base, "sensor.noise_counts=0.5", "seed=3", "tsmc.gain_max=2"],
            [*base, "plant.divergence_velocity=0.3"],
            [*base, "reference.amplitude=[0.3,0.1,0.4]", "tsmc.omega_n=12"],
            [*base, "tsmc.zeta=0.8", "tsmc.gbar=[15,40,70]"]]
    batched = _assert_batch_equals_single(runs)
    assert all(r.summary["engine"]["vectorised_controller"] for r in batched)
    assert batched[2].summary["diverged"] and not batched[0].summary["diverged"]
    assert 0 < len(batched[2].t) < len(batched[0].t) == 800


@pytest.mark.parametrize("coulomb", ["reference", "velocity", "none"])
def test_batched_ctc_episodes_are_their_single_runs_bit_for_bit(coulomb):
    """CTC's stepper (its elementwise terms over B, each episode's model evaluated in turn) over episodes of
    other gains, noise, models (nominal and the varied plant's) and references; one, pushed by a pulse,
    diverges early."""
    base = ["controller=ctc", "duration=0.6", f"ctc.coulomb={coulomb}"]
    runs = [base, [*base, "ctc.omega_n=12", "sensor.noise_counts=0.5", "seed=2"],
            [*base, "ctc.model=plant", "robot.payload_mass=0.3"],
            [*base, "plant.divergence_velocity=0.3", "disturbance.magnitude=20", "disturbance.start=0.1",
             "disturbance.kind=pulse", "disturbance.duration=0.05"],
            [*base, "reference.amplitude=[0.3,0.1,0.4]", "ctc.zeta=0.8"]]
    batched = _assert_batch_equals_single(runs)
    assert all(r.summary["engine"]["vectorised_controller"] for r in batched)
    assert batched[3].summary["diverged"] and not batched[0].summary["diverged"]


@pytest.mark.parametrize("controller", ["tdc", "tsmc"])
def test_episodes_whose_tables_wrap_apart_are_looped_and_still_their_single_runs(controller):
    """References of other periods in episodes longer than a chunk (periodic tables of other lengths): the
    vectorised steppers need tables of one shape, so the engine calls each episode's own step."""
    base = [f"controller={controller}", "duration=0.8", "output.chunk_seconds=0.2"]
    runs = [[*base, f"reference.period={period}"] for period in (0.3, 0.5, 5.0)]
    runs.append([*base, "reference.period=0.4", "plant.divergence_velocity=0.3"])
    batched = _assert_batch_equals_single(runs)
    assert batched[3].summary["diverged"] and not any(r.summary["engine"]["vectorised_controller"] for r in batched)


def test_batched_elastic_arm_episodes_are_their_single_runs():
    runs = [["robot=arm3dof_elastic", "controller=tdc", "duration=0.4", f"tdc.omega_n={w}"] for w in (6, 8, 10)]
    runs[2] += ["sensor.encoder_side=link"]
    _assert_batch_equals_single(runs)


def _nan_plugin():
    """A PD controller (a plugin: looped over by the engine) that returns NaN from its parameter ``at`` on."""
    import numpy as np

    from impc_bench.controllers import Controller

    class NaNAfter(Controller):
        name = "nan_after"

        def reset(self, reference, q0):
            self.reference = reference

        def step(self, k, q, qd, u_prev):
            if k >= int(self.params.get("at", 10**9)):
                return np.full(3, np.nan)
            self.torque[:] = 40.0 * (self.reference.q[k + 1] - q) - 2.0 * qd
            return self.torque

    return NaNAfter


def test_a_diverging_and_a_non_finite_episode_stop_as_alone_while_the_others_go_on():
    """Failures inside a batch stop at their own step with their single runs' records, the others go on: a
    state past its limit (the period is stepped again in the episode's own MjData for the single run's reason)
    among TDC episodes, and a plugin's NaN torque among plugin episodes (looped over)."""
    from impc_bench.controllers import register_class

    path = register_class(_nan_plugin())
    plugin = ["controller=plugin", f"plugin.cls={path}", "duration=0.8"]
    runs = [["controller=tdc", "duration=1.5"],
            ["controller=tdc", "duration=1.5", "plant.divergence_velocity=0.5"],
            [*plugin], [*plugin, "++plugin.params.at=300"]]
    batched = _assert_batch_equals_single(runs)
    assert not batched[0].summary["diverged"] and not batched[2].summary["diverged"]
    assert batched[1].summary["diverged"] and "velocity" in batched[1].summary["divergence_reason"]
    assert batched[3].summary["divergence_reason"] == "non-finite torque from the controller"
    assert len(batched[3].t) == 301 and len(batched[2].t) == 800


def test_plant_warmstart_carry_is_batched_only_alone():
    """carry: mujoco.rollout cannot hand the warm start back, so two such episodes are run one by one (and each
    still equals its single run); a batch of one carries it exactly."""
    from impc_bench.sim import batch
    from impc_bench.sim.plant import ArmPlant

    items = _items([["controller=tdc", "plant.warmstart=carry", "duration=0.3"]] * 2)
    plants = [ArmPlant.from_config(cfg, spec.ts) for cfg, spec in items]
    assert "warmstart=carry" in batch.refusal([c for c, _ in items], [s for _, s in items], plants)
    _assert_batch_equals_single([["controller=tdc", "plant.warmstart=carry", "duration=0.6"]])
    _assert_batch_equals_single([["controller=tdc", "plant.warmstart=carry", "duration=0.3", f"seed={s}"]
                                 for s in (0, 1)])


def test_a_batched_tuning_run_is_the_trial_by_trial_run(tmp_path):
    """tune's batch (settings.batch = 3): the random start-up trials are sampled as one at a time and their
    episodes, run in lockstep, score what they score alone: the same parameters and objectives, trial for trial;
    the batch size is recorded on each trial."""
    from impc_bench.study import tuning

    tables = {}
    for batch in (1, 3):
        settings = tuning.Settings.from_file(trials=6, duration=0.4, batch=batch)
        problem = tuning.Problem.build(tuning.Target("default", "tdc"), settings)
        study = tuning.run_study(problem, tmp_path / f"b{batch}.log", workers=1)
        trials = sorted(study.trials, key=lambda t: t.number)
        assert len(trials) == 6 and all(t.state.name == "COMPLETE" for t in trials)
        tables[batch] = [(t.params, t.values, t.user_attrs["cost_J"]) for t in trials]
        if batch > 1:
            assert {t.user_attrs["batch"] for t in trials} == {3}
    assert tables[1] == tables[3]


def test_a_bad_batch_size_is_one_line():
    from impc_bench.study import tuning

    for bad in (0, -2, 1.5, True):
        with pytest.raises(ConfigError, match="batch="):
            tuning.Settings.from_file(batch=bad).check()


def test_the_protocols_test_episodes_batched_score_what_they_score_alone():
    """benchmark's test episodes of one kind (reference, sensing level) over several front points: in the
    batch engine each point's test metrics are those of its single episode (step times aside)."""
    from impc_bench.study import protocol as proto
    from impc_bench.study import tuning

    problem = tuning.Problem.build(tuning.Target("default", "tdc"), tuning.Settings.from_file(trials=2,
                                                                                             duration=0.4))
    points = [{"gbar.0": 14.0 + 10 * i, "omega_n": 6.0 + i} for i in range(3)]
    reference = proto.ReferenceSpec("multisine", 11)
    together = proto.evaluate_points(problem, points, reference, ("sensor.noise_counts=1",), 0.5)
    alone = [proto.evaluate_point(problem, p, reference, ("sensor.noise_counts=1",), 0.5) for p in points]
    for a, b in zip(alone, together):
        assert {k: v for k, v in a.items() if not k.startswith("step_time_")} == {
            k: v for k, v in b.items() if not k.startswith("step_time_")}  # (the clock's numbers differ)
    assert len({t["cost_J"] for t in together}) == 3


def _snapshot_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "engine_snapshot.py"
    spec = importlib.util.spec_from_file_location("engine_snapshot", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.default_plant
def test_the_loop_and_a_batch_of_one_give_the_ten_run_snapshot():
    """tests/data/engine_snapshot.json (scripts/engine_snapshot.py): the single loop and the batch engine at B = 1
    give these runs' recorded arrays and J bit for bit."""
    import json

    from impc_bench.study.episode import run_batch, run_episode

    snap = _snapshot_module()
    expected = json.loads(snap.SNAPSHOT.read_text())
    items = snap.items()
    assert len(items) == 10 == len(expected)
    for words, (cfg, spec) in zip(snap.RUNS, items):
        key = " ".join(words)
        assert snap.digest(run_episode(cfg, spec)) == expected[key], key
        (engine,) = run_batch([(cfg, spec)], lockstep_from=1)
        assert engine.summary["engine"]["batch"] == 1 and snap.digest(engine) == expected[key], key


def test_impc_with_its_fast_path_gives_the_snapshot_torques_to_1e_9():
    """The snapshot's IMPC runs with impc.fast_path on: torques within 1e-9 N m of the solver's path."""
    import numpy as np

    from impc_bench.study.episode import run_episode
    from impc_bench.study.plan import resolve_runs

    for words in (["controller=impc"], ["controller=impc", "robot=panda7"]):
        runs = []
        for fast in ("true", "false"):
            cfg = compose.compose_config([*words, f"impc.fast_path={fast}", "duration=0.5"])
            runs.append(run_episode(cfg, resolve_runs(cfg)[0]))
        np.testing.assert_allclose(runs[0].signals["torque"], runs[1].signals["torque"], rtol=0, atol=1e-9)
        assert runs[0].summary["qp_skipped_fraction"] > 0.5


def test_a_batched_benchmark_with_one_worker_does_not_hang(tmp_path):
    """One worker tunes in the main process (its batches start mujoco.rollout's thread pool there); the test
    episodes then run in forked workers, which inherit the pool without its threads: they must step on one
    thread, not wait for the pool forever (it hung, deaf to Ctrl-C; found by the fifth adversarial pass)."""
    import subprocess
    import sys
    from pathlib import Path

    (tmp_path / "p.yaml").write_text(
        "name: p\nrobots: [default]\ncontrollers: [tdc]\nbudget: {trials: 4, startup_trials: 2, seed: 0, batch: 2}\n"
        "max_saturated_fraction: 1.0\ntrain: {duration: 0.05, sensing: {sensor.noise_counts: 0}, references: "
        "[{family: cosine}]}\ntest: {duration: 0.05, sensing: [{sensor.noise_counts: 0}], references: "
        "[{family: multisine, seed: 11}, {family: waypoints, seed: 21}]}\n")
    proc = subprocess.run([str(Path(sys.executable).parent / "impc-bench"), "benchmark", "--workers", "1",
                           "--protocol", str(tmp_path / "p.yaml"), "--runs-dir", str(tmp_path / "runs"),
                           "--results", str(tmp_path / "results")], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert (tmp_path / "results" / "leaderboard.csv").is_file()


def test_a_protocols_simulated_time_counts_every_training_trial_and_test_episode():
    """bench-engine --protocol-floor: training is trials x controllers x references (one per scenario) x duration; the
    test episodes come from the protocol's own full tests.csv (their front points vary), else the picks alone."""
    import pandas as pd

    from impc_bench.commands.bench_engine import simulated_seconds
    from impc_bench.study.protocol import Protocol

    scenario1, default = Protocol.load("scenario1"), Protocol.load("default")
    train, test, episodes, source = simulated_seconds(scenario1, "planar2", None)
    assert train == 250 * 4 * 2 * 1 * 5.0 and (episodes, source) == (4 * 6 * 2, "picks only")
    assert test == episodes * 10.0
    train4, _, episodes4, _ = simulated_seconds(default, "planar2", None)
    assert train4 == 4 * train and episodes4 == 4 * episodes  # four scenarios
    tests = pd.DataFrame({"robot": ["planar2"] * 7 + ["panda7"] * 3})
    assert simulated_seconds(scenario1, "planar2", tests)[2:] == (7, "tests.csv")
    assert simulated_seconds(scenario1, "default", tests)[3] == "picks only"
    # the committed tests.csv was made as `default` with what is now scenario1.yaml: its episodes count for
    # scenario1 (the settings match, the name enters only the studies' names), not for today's default
    from pathlib import Path

    from impc_bench.commands.bench_engine import _tests_of

    committed = Path(__file__).resolve().parents[1] / "results" / "benchmark_scenario1" / "tests.csv"
    assert _tests_of(committed, scenario1) and not _tests_of(committed, default)


def test_a_signal_stops_every_thread_of_a_batch_with_what_each_recorded(tmp_path):
    """SIGTERM to a process running a two-thread batch (the CLI's handler installed): both groups stop at their
    next period, every episode comes back completed: false with the steps it recorded, at once (not after the
    60 s episodes), and the process knows the signal."""
    import subprocess
    import sys

    script = tmp_path / "stop.py"
    script.write_text(
        "import os, signal, threading, time\n"
        "from impc_bench.util import interrupts\n"
        "interrupts.install()\n"
        "from impc_bench.study.compose import make_cfg\n"
        "from impc_bench.study.episode import run_batch\n"
        "from impc_bench.study.plan import resolve_runs\n"
        "items = []\n"
        "for b in range(4):\n"
        "    cfg = make_cfg('controller=tdc', 'duration=60', f'seed={b}', 'plant.physics_dt=0.001')\n"
        "    items.append((cfg, resolve_runs(cfg)[0]))\n"
        "threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGTERM)).start()\n"
        "t0 = time.time()\n"
        "results = run_batch(items, threads=2, lockstep_from=1)\n"
        "print(time.time() - t0, interrupts.received(), results[0].summary['engine']['threads'])\n"
        "for r in results:\n"
        "    print(r.summary['completed'], len(r.signals['torque']))\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    first, *rows = proc.stdout.split("\n")[:5]
    seconds, signum, threads = first.split()
    assert float(seconds) < 20 and int(signum) == 15 and threads == "2"
    for row in rows:
        completed, steps = row.split()
        assert completed == "False" and 0 < int(steps) < 60_000


def test_a_group_that_raises_stops_the_batch_at_once():
    """One episode's controller raises in a two-thread batch: the batch raises that error at once, and the other
    group stops at its next period instead of running its 600 s episodes to their end."""
    from impc_bench.commands import bench_engine
    from impc_bench.controllers.tdc import TDC
    from impc_bench.sim.batch import simulate_batch

    class Raising(TDC):
        def step(self, k, q, qd, u_prev):
            if k == 100:
                raise RuntimeError("boom at step 100")
            return super().step(k, q, qd, u_prev)

    items = bench_engine._episodes("tdc", "default", 0.001, 600.0, 4)
    cfgs, specs, plants, controllers = bench_engine._built(items)
    controllers[3].__class__ = Raising  # (the last group's last episode; the batch then steps each in turn)
    t0 = time.perf_counter()
    with pytest.raises(RuntimeError, match="boom at step 100"):
        simulate_batch(cfgs, specs, plants, controllers, threads=2)
    assert time.perf_counter() - t0 < 5.0  # (the other group's episodes alone take over 10 s)
