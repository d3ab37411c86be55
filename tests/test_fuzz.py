"""Fuzz suite (issue 31, part 7): for each class of bad input the adversarial pass found, a table of
cases and generated ones, so that the next pass finds new things, not these.

Classes: CLI overrides and Hydra flags (one line, the key named, exit 2, before Hydra starts), every
subcommand's flags, run summaries of another schema, protocol files, settings that would be clamped or
ignored, and API keyword arguments against overrides. Signals are tested with real processes and real
signals in test_nothing_lost.py and test_storage.py.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
from pathlib import Path

import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from impc_bench.config import ConfigError
from impc_bench.study import plan
from impc_bench.study.aggregate import summary_problem

FUZZ = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _refused(argv: list[str], multirun: bool = False) -> str:
    """The one-line ConfigError the CLI prints for ``argv`` (its checks before Hydra starts)."""
    from impc_bench.app import check_flags
    from impc_bench.study.compose import flags_first, open_free_mappings, quote_numeric_groups

    argv = flags_first(open_free_mappings(quote_numeric_groups(argv)))
    with pytest.raises(ConfigError) as caught:
        check_flags(argv)
        plan.preflight(argv, multirun=multirun or "-m" in argv)
    message = str(caught.value)
    assert "\n" not in message and "Traceback" not in message, message
    return message


# --- class 1: overrides and Hydra's own flags --------------------------------------------------------------

HYDRA_CASES = [
    (["-m", "seed=0,1", "--cfg", "job"], "--cfg and --multirun"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=0", "seed=0,1"], "hydra.launcher.n_jobs=0"),
    (["hydra.run.dir=${oc.env:IMPC_SURELY_UNSET_VARIABLE}/x"], "hydra.run.dir"),
    (["hydra.job.name=" + "a" * 300], "hydra.job.name"),
    (["--experimental-rerun", "/nonexistent/config.pickle"], "--experimental-rerun"),
    (["hydra.nosuch=1"], "hydra.nosuch"),
    (["-m", "seed=0,1", "hydra/launcher=nosuch"], "hydra/launcher=nosuch"),
    (["--config-name", "nosuch"], "--config-name nosuch"),
    (["tdc.gbar.0=abc"], "tdc.gbar.0"),
    (["controller=tdç"], "controller=tdç"),
    (["controller='tdç'"], "controller="),
    (["controller=plugin", "plugin.params=5"], "plugin.params"),
    (["plant.divergence_velocity=-1"], "plant.divergence_velocity"),
    (["sensor.kalman_jerk=1e300"], "sensor.kalman_jerk"),
    (["reference=waypoints", "reference.waypoints.count=100000"], "reference.waypoints.count"),
    (["reference.multisine.harmonics=1000"], "reference.multisine.harmonics"),
    (["ts=0.2", "duration=0.5"], "duration"),
    (["seed=1.5"], "seed"),
    (["output.plots=maybe"], "output.plots"),
    # the second adversarial pass
    (["output.chunk_seconds=0.0001"], "output.chunk_seconds"),
    (["disturbance.start=5", "disturbance.magnitude=1", "duration=0.1"], "disturbance.start"),
    (["scenario.tighten=[nope]"], "scenario.tighten"),
    (["scenario.derive.torque_fraction=1.5"], "scenario.derive.torque_fraction"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.backend=threadz", "seed=0,1"], "hydra.launcher.backend"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=-500", "seed=0,1"], "hydra.launcher.n_jobs"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=two", "seed=0,1"], "hydra.launcher.n_jobs"),
    (["hydra.sweep.dir=${nope}"], "hydra.sweep.dir"),
    (["-m", "controller=glob(zz*)"], "glob"),
    (["--frobnicate"], "--frobnicate"),
    # the third adversarial pass: never rounded or clipped silently
    (["disturbance.magnitude=1", "disturbance.duration=0.0025"], "disturbance.duration"),
    (["disturbance.magnitude=1", "disturbance.duration=0.0001"], "disturbance.duration"),
    (["disturbance.magnitude=1", "disturbance.start=0.0005"], "disturbance.start"),
    (["scenario.limits.torque=6"], "scenario.limits.torque"),
    (["robot=planar2", "robot.limits.torque=[9,9]"], "robot.limits.torque"),
    # the fourth pass
    (["-m", "tdc.kp=interval(1,2)"], "interval()"),
    (["-m", "seed=glob(*)"], "seed=glob(*)"),
    (["plant.friction_regularization=0.1"], "plant.friction_regularization"),
    (["plant.io_latency_steps=-1"], "plant.io_latency_steps"),
    (["plant.current_loop_hz=-5"], "plant.current_loop_hz"),
    (["sensor.encoder_side=shaft"], "sensor.encoder_side"),
    (["robot.coulomb_scale=[1,2]"], "robot.coulomb_scale"),
    (["robot.transmission.kind=bendy"], "robot.transmission.kind"),
    # the fifth pass
    (["plant.io_latency_steps=8"], "plant.io_latency_steps"),
    (["-m", "plant.io_latency_steps=0,8"], "plant.io_latency_steps"),
    (["duration=0.2", "plant.actuation_delay=300"], "plant.actuation_delay"),
    (["duration=0.2", "duration=0.3"], "given twice"),
    # the sixth pass: a switch takes only true or false (OmegaConf's BooleanNode takes any integer), and a
    # physics step that would take hours per simulated second
    (["impc.fast_path=2"], "impc.fast_path"),
    (["output.plots=1"], "output.plots"),
    (["-m", "output.progress=true,0"], "output.progress"),
    (["plant.physics_dt=1e-9"], "plant.physics_dt"),
    # the seventh pass: Hydra's flags with a bad value, keys only another reference family reads
    (["--config-dir", "/nonexistent"], "--config-dir /nonexistent"),
    (["--config-path", "/nonexistent"], "--config-path /nonexistent"),
    (["--hydra-help", "controller=tdc"], "--hydra-help"),
    (["--info", "nope"], "nope"),  # (--info tdc.kp=5 is --info with an override: the seventeenth pass)
    (["reference.seed=3"], "reference.seed"),
    (["reference.multisine.harmonics=4"], "reference.multisine.harmonics"),
    (["reference=multisine", "reference.waypoints.count=3"], "reference.waypoints.count"),
    # the eighth pass: --cfg's value, a combination of sweep values, a tolerance a solver would clamp
    (["--cfg", "nosuch"], "--cfg nosuch"),
    (["-m", "plant.io_latency_steps=0,7", "ts=0.001,0.0005"], "plant.io_latency_steps=7"),
    (["controller=impc", "impc.tolerance=1e-30"], "impc.tolerance"),
    # the ninth pass: direct gains, keys read only when a feature is on, labels of a group, ranges, Hydra flags
    (["tdc.kp=-100"], "tdc.kp"), (["tsmc.kd=0"], "tsmc.kd"), (["-m", "tdc.kd=1,-1"], "tdc.kd"),
    (["disturbance.kind=step"], "disturbance.kind"), (["disturbance.joint=2"], "disturbance.joint"),
    (["disturbance.start=0.02"], "disturbance.start"),
    (["disturbance.kind=step", "disturbance.duration=0.5", "disturbance.magnitude=1"], "disturbance.duration"),
    (["robot.transmission.damping_ratio=0.5"], "robot.transmission.damping_ratio"),
    (["sensor.kalman_jerk=5"], "sensor.kalman_jerk"), (["preset=tuned"], "preset="),
    (["scenario.name=3"], "scenario.name="), (["sensor.noise_counts=1e300"], "sensor.noise_counts"),
    (["reference.period=1e-300"], "reference.period"), (["plant.current_loop_hz=1e-15"], "plant.current_loop_hz"),
    (["scenario=ts_sweep", "ts=0.002"], "ts=0.002"), (["controllers=[tdc,tdc]"], "controllers="),
    (["controller=tdc", "plugin.cls=x:Y"], "plugin.cls="), (["controller=impc", "tdc.kp=100"], "tdc.kp="),
    (["-m", "seed=0,1", "hydra.sweep.subdir=same"], "hydra.sweep.subdir"),
    (["--cfg", "job", "--package", "nosuch"], "--package nosuch"), (["--resolve"], "--resolve"),
    (["--shell-completion", "controller=tdc"], "--shell-completion"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.prefer=nope", "seed=0,1"], "hydra.launcher.prefer"),
    (["-m", "hydra/launcher=joblib", "hydra.launcher.timeout=-5", "seed=0,1"], "hydra.launcher.timeout"),
    ([f"hydra.run.dir=/tmp/{'a' * 300}"], "hydra.run.dir"),
    # the tenth pass
    (["hydra.run.dir="], "hydra.run.dir="), (["hydra.job.name=a/b"], "hydra.job.name"),
    (["-m", "seed=0,1", "hydra.sweeper.max_batch_size=0"], "hydra.sweeper.max_batch_size"),
    # the tenth pass, the rest: a horizon no controller reads, limits the paper's arm does not derive, a sweep
    # folder whose interpolation does not resolve
    (["controller=tdc", "horizon=12"], "horizon="), (["controller=tdc", "scenario=6"], "scenario=6"),
    (["-m", "controller=tdc,tsmc", "horizon=8,12"], "horizon="),
    (["scenario=2", "scenario.tighten=[]"], "scenario.tighten="),
    (["scenario.derive.torque_fraction=0.5"], "scenario.derive.torque_fraction="),
    (["-m", "seed=0,1", "hydra.sweep.subdir=${controller}"], "hydra.sweep.subdir"),
    (["-m", "seed=0,1", "hydra.sweep.subdir=${nope}_${hydra.job.num}"], "hydra.sweep.subdir"),
    # the eleventh pass: derived gains beside direct ones, the other mode's Hydra settings, joblib's values, a
    # search path or record folder that does not exist or is shared, Scenario 6's horizon, a plugin that reads no
    # horizon, controller lists that overlap, limits and fractions no run reads, a tolerance no solver gets, an
    # encoder side on a rigid arm, a label, sweep folders that collide or leave the sweep
    (["controller=tdc", "tdc.kp=100", "tdc.kd=20", "tdc.omega_n=5"], "tdc.omega_n="),
    (["controller=ctc", "ctc.kd=20", "ctc.zeta=3"], "ctc.zeta="),
    (["controller=tdc", "hydra.sweep.dir=/tmp/x"], "hydra.sweep.dir="),
    (["-m", "seed=0,1", "hydra.run.dir=/tmp/x"], "hydra.run.dir="),
    (["controller=tdc", "hydra/launcher=joblib"], "hydra/launcher="),
    (["-m", "seed=0,1", "hydra/launcher=joblib", "hydra.launcher.pre_dispatch=abc"], "hydra.launcher.pre_dispatch"),
    (["-m", "seed=0,1", "hydra/launcher=joblib", "hydra.launcher.batch_size=0"], "hydra.launcher.batch_size"),
    (["-m", "seed=0,1", "hydra/launcher=joblib", "hydra.launcher.max_nbytes=abc"], "hydra.launcher.max_nbytes"),
    (["hydra.searchpath=[nosuch]"], "hydra.searchpath"), (["hydra.output_subdir=/tmp/shared"], "hydra.output_subdir"),
    (["controller=impc", "scenario=6", "horizon=12"], "horizon=12"),
    (["controller=plugin", "plugin.cls=impc_bench.controllers.tdc:TDC", "horizon=5"], "horizon="),
    (["controllers=[tdc,tsmc]", "controller=impc"], "controllers="),
    (["controller=tdc", "scenario.controllers=[tsmc]"], "scenario.controllers="),
    (["robot=planar2", "scenario=3", "scenario.derive.torque_fraction=0.5"], "scenario.derive.torque_fraction="),
    (["robot=planar2", "scenario=2", "scenario.limits.torque=1"], "scenario.limits.torque="),
    (["controller=impc", "impc.solver=quadprog", "impc.tolerance=1e-3"], "impc.tolerance"),
    (["sensor.encoder_side=link"], "sensor.encoder_side"), (["scenario.description=foo"], "scenario.description="),
    (["-m", "controller=tdc,tsmc", "hydra.sweep.subdir=${seed}"], "would share the folder"),
    (["-m", "seed=0,1", "hydra.sweep.subdir=${hydra.job.num}/../.."], "outside the sweep"),
    # the twelfth pass
    (["controller=tdc", "hydra.job.num=3"], "hydra.job.num="),
    (["timing=fixed", "timing.compute_delay=0.00001"], "timing.compute_delay"),
    # the thirteenth pass: a config group set to null, Hydra's logging values, its own job keys, a Hydra key twice,
    # our callback, a new key of a Hydra mapping without '+'
    (["controller=tdc", "timing=null"], "timing=null"), (["controller=null"], "controller=null"),
    (["-m", "controller=tdc,null"], "controller=null"), (["-m", "seed=0,1", "hydra/launcher=null"], "hydra/launcher"),
    (["hydra.job_logging.root.level=NOSUCH"], "hydra.job_logging.root.level"),
    (["hydra.job_logging.handlers.file.filename=/proc/x.log"], "hydra.job_logging.handlers.file.filename"),
    (["hydra.job.config_name=other"], "hydra.job.config_name="),
    (["hydra.run.dir=/tmp/a", "hydra.run.dir=/tmp/b"], "given twice"),
    (["hydra.callbacks.sweep_report=null"], "hydra.callbacks.sweep_report"),
    (["hydra.job.env_set.OMP_NUM_THREADS=1"], "without '+'"),
    (["timing=measured", "timing.compute_delay=0.001"], "timing.compute_delay="),
    # the fourteenth pass: logging settings besides a level and the log file, callbacks, a level's case, the seed's
    # upper bound
    (["hydra.job_logging.root.level=debug"], "hydra.job_logging.root.level"),
    (["hydra.job_logging.version=2"], "hydra.job_logging.version="), (["hydra.job_logging=null"], "hydra.job_logging="),
    (["+hydra.callbacks.mine._target_=os.getcwd"], "hydra.callbacks.mine._target_="),
    (["seed=99999999999999999999"], "2**63"),
    (["-m", "scenario=1,ts_sweep", "ts=0.002"], "ts=0.002"),
    # the table-driven audit of Hydra's job, sweeper and launcher settings (session 8): a wrong-typed value named
    # with the type it takes, an unset variable to copy, a plugin by class path, submitit's counts, an absent Slurm
    (["hydra.job.chdir=maybe"], "expected true or false"), (["hydra.job.env_copy=3"], "expected a list"),
    (["-m", "seed=0,1", "hydra.sweeper.max_batch_size=abc"], "expected an integer"),
    (["hydra.job.env_copy=[IMPC_SURELY_UNSET_VARIABLE]"], "IMPC_SURELY_UNSET_VARIABLE"),
    (["-m", "seed=0,1", "hydra.launcher._target_=nope.Nope"], "hydra/launcher=basic|joblib"),
    (["-m", "seed=0,1", "hydra.sweeper._target_=nope.Nope"], "hydra/sweeper=basic"),
    (["-m", "seed=0,1", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=-1"], "timeout_min=-1"),
    (["-m", "seed=0,1", "hydra/launcher=submitit_local", "hydra.launcher.cpus_per_task=0"], "cpus_per_task=0"),
    # the fifteenth pass
    (["hydra.job.chdir=2"], "hydra.job.chdir=2 is not allowed: expected true or false"),
    # the sixteenth pass
    (["hydra=1"], "hydra= is not allowed"),
    (["tuning=tuned", "tuning.dir=${oc.env:IMPC_SURELY_UNSET_VARIABLE}"], "tuning.dir is not allowed as given"),
]


@pytest.mark.parametrize("argv", [["--cfg", "job", "controller=nosuch"], ["--cfg", "job", "tdc.kp=abc"],
                                  ["--info", "config", "tdc.kp=abc"], ["--help", "nosuch.key=1"]])
def test_a_flag_that_only_prints_still_checks_its_overrides_in_one_line(argv):
    """--cfg job, --info, --help compose the overrides in Hydra: a bad one is still our one line, exit 2."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "impc_bench", *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert argv[-1].split("=")[0] in proc.stderr


@pytest.mark.parametrize(("argv", "key"), HYDRA_CASES, ids=[c[1] for c in HYDRA_CASES])
def test_each_known_bad_input_is_one_line_naming_its_key(argv, key):
    assert key in _refused(argv)


def test_hydra_s_own_none_option_of_its_logging_groups_is_no_null():
    """hydra/job_logging=none and hydra/hydra_logging=none are options of Hydra's (no logging), not a null."""
    from impc_bench.study.compose import refuse_null_group

    refuse_null_group("hydra/job_logging=none")
    refuse_null_group("hydra/hydra_logging=none")
    assert "disabled" in _refused(["hydra/hydra_logging=null"])


def test_a_slurm_sweep_without_an_answering_controller_is_one_line(monkeypatch, tmp_path):
    """sinfo failing (no controller) or a partition Slurm does not have: refused before any job is submitted, in
    one line (submitit: a traceback from sbatch). A fake sinfo on the PATH stands in for the cluster's answer."""
    for name, script in (("sinfo", "#!/bin/sh\necho 'slurm_load_partitions: Unable to contact slurm controller' >&2\n"
                                   "exit 1\n"), ("sbatch", "#!/bin/sh\nexit 1\n")):
        (tmp_path / name).write_text(script)
        (tmp_path / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    assert "Slurm does not answer" in _refused(["-m", "seed=0,1", "hydra/launcher=submitit_slurm"])
    (tmp_path / "sinfo").write_text("#!/bin/sh\necho 'debug*'\necho gpu\n")
    assert "expected one of this cluster's partitions debug, gpu" in _refused(
        ["-m", "seed=0,1", "hydra/launcher=submitit_slurm", "hydra.launcher.partition=nope"])


def test_a_bad_value_at_the_end_of_a_long_sweep_is_refused_before_the_first_job():
    seeds = ",".join(str(i) for i in range(200)) + ",x"
    assert "seed='x'" in _refused(["-m", f"seed={seeds}"])


#: numeric leaves of the schema and what they hold, for generated wrong-typed values
NUMERIC_KEYS = ["duration", "ts", "horizon", "sensor.noise_counts", "plant.divergence_velocity", "tdc.gbar.0",
                "impc.q.1", "sensor.kalman_jerk", "output.chunk_seconds"]

junk = st.text(alphabet=st.characters(whitelist_categories=("Ll", "Lu")), min_size=1, max_size=8).filter(
    lambda s: s.lower() not in {"true", "false", "null", "nan", "inf", "infinity", "none", "yes", "no", "on", "off"})


@FUZZ
@given(key=st.sampled_from(NUMERIC_KEYS), word=junk)
def test_generated_words_for_numeric_keys_are_refused_naming_the_key(key, word):
    value = f"'{word}'" if not word.isascii() else word
    assert key in _refused([f"{key}={value}"])


@FUZZ
@given(value=st.sampled_from(["nan", "inf", "-inf", "1e400"]), key=st.sampled_from(["duration", "ts", "tdc.gbar.1"]))
def test_non_finite_numbers_are_refused(value, key):
    assert key in _refused([f"{key}={value}"])


# --- class 2: every subcommand's flags --------------------------------------------------------------------

SUBCOMMAND_CASES = [
    ["tune", "--workers", "0", "--robots", "default", "--controllers", "tdc"],
    ["tune", "--workers", "-3", "--robots", "default", "--controllers", "tdc"],
    ["tune", "--worker", "--index", "-1", "--robots", "default", "--controllers", "tdc"],
    ["tune", "--storage", "bad-url", "--robots", "default", "--controllers", "tdc"],
    ["tune", "--storage", "sqlite:////nonexistent/folder/x.db", "--robots", "default", "--controllers", "tdc"],
    ["robustness", "--jobs", "0"],
    ["robustness", "--duration", "0", "--quick"],
    ["tune-gbar", "--duration", "-2", "--quick"],
    ["reproduce", "--duration", "0.0007"],
    ["noise-diagnosis", "--seeds", "0"],
    ["noise-diagnosis", "--only", "nosuch"],
    ["bench-latency", "--robots", "nosuch", "--quick"],
    ["convergence", "--controllers", "nosuch"],
    ["sensitivity", "--trajectories", "0"],
    ["calibrate", "--trials", "0"],
    ["aggregate", ".", "-o", "summary.json"],
    ["aggregate", ".", "--by", ""],
    ["ctc-reference", "--out", "/proc/nope/x.csv", "--duration", "0.2"],
    ["robustness", "--quick", "--", "seed=5"],
    ["reproduce", "--duration", "0"],
    ["benchmark", "--protocol", "/nonexistent/protocol.yaml"],
    ["convergence", "--physics-dts", "0.000125,0.000125"], ["bench-engine", "--batches", "1,1"],
    ["bench-latency", "--robots", "default,default"],
    ["nosuchcommand"],
    # the second adversarial pass: argparse's own errors, output folders, robots, --jobs named
    ["tune", "--frob"], ["tune", "--trials", "abc"], ["regress"], ["aggregate"], ["check-integrator", "--frob"],
    ["tune-gbar", "--robot", "nosuch"], ["tune-gbar", "--controllers", "ctc"], ["bench-latency", "--robots", "nosuch"],
    ["soak", "--quick", "--runs-dir", "/proc/forbidden"], ["check-integrator", "--results", "/dev/null/x"],
    ["reproduce", "--jobs", "-1"], ["benchmark", "--protocol", "nosuch"],
    # the sixth pass
    ["bench-engine", "--robots", ","], ["bench-engine", "--robots", "nosuch"], ["bench-engine", "--batches", "0"],
    # the eighth pass: outputs that cannot be written are refused before any work; names given twice; a robot
    # outside the protocol
    ["ctc-reference", "--out", "/proc/impc_x.csv", "--duration", "0.2"],
    ["bench-latency", "--quick", "--out", "/proc/x"],
    ["calibrate", "--robot-file", "/proc/impc_x.yaml", "--trials", "2"], ["tune", "--controllers", "tdc,tdc"],
    ["benchmark", "--quick", "--protocol", "paper_arm", "--robots", "planar2"],
    # the ninth pass
    ["tune", "--trials", "2", "--preset-dir", "/proc/impc_x"], ["tune", "--trials", "1", "--index", "3"],
    ["tune", "--collect-only", "--fresh"], ["benchmark", "--quick", "--slurm-partition", "foo"],
    ["robustness", "--quick", "--slurm-time", "5"], ["robustness", "--quick", "--controllers", "tdc,tdc"],
    ["tune-gbar", "--quick", "--controllers", "tdc,tdc"], ["sensitivity", "--seed", "-1"],
    ["calibrate", "--seed", "-1"], ["aggregate", ".", "--stats", "s.csv"],
    ["tune", "--runs-dir", f"/tmp/{'a' * 300}", "--trials", "1"],
    ["benchmark", "--quick", "--focus", "nosuch"],
    ["elastic-check", "--max-starts", "1"], ["elastic-check", "--controllers", "tdc,tdc"],
    ["bench-engine", "--protocol-floor", "nosuch"],
    ["elastic-check", "--results", "/proc/impc_x", "--duration", "0.1"], ["elastic-check", "--block", "0"],
]


@pytest.mark.parametrize("argv", SUBCOMMAND_CASES, ids=[" ".join(c[:3]) for c in SUBCOMMAND_CASES])
def test_each_subcommand_refuses_bad_flags_in_one_line_with_exit_2(argv, own_signal_handlers, tmp_path,
                                                                  monkeypatch):
    from impc_bench import cli

    monkeypatch.chdir(tmp_path)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(argv)
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1 and "error" in lines[0], err.getvalue()
    assert not list(tmp_path.rglob("*.csv")), "nothing is written for refused input"


# --- class 3: run summaries -------------------------------------------------------------------------------

GOOD_SUMMARY = {"controller": "tdc", "scenario": "1", "variant": "main", "robot": "arm3dof", "completed": True,
                "diverged": False, "cost_J": 31.7, "simulated_s": 30.0, "duration": 30.0, "ts": 0.001,
                "rms_error_deg": [0.06, 0.05, 0.05], "max_abs_torque": [5.0, 3.7, 1.6], "config_hash": "ab12",
                "config": {"duration": 30.0}}

wrong_for = {
    "text": st.one_of(st.integers(), st.booleans(), st.lists(st.integers(), max_size=2)),
    "flag": st.one_of(st.sampled_from(["no", "yes", "true", "0"]), st.integers(0, 1)),
    "number": st.one_of(st.sampled_from(["0.1", "31.7", "nan"]), st.booleans(), st.lists(st.floats(), max_size=2)),
    "list": st.one_of(st.sampled_from(["0.1", "[0.1]"]), st.integers(), st.lists(st.sampled_from(["0.1", True]),
                                                                                    min_size=1, max_size=3)),
}
FIELDS = {"controller": "text", "scenario": "text", "completed": "flag", "diverged": "flag", "cost_J": "number",
          "simulated_s": "number", "rms_error_deg": "list", "max_abs_torque": "list"}


def test_a_real_summary_passes_the_schema():
    assert summary_problem(GOOD_SUMMARY) is None
    assert summary_problem({"error": "ConfigError: x", "completed": False}) is None  # a failed job's record


@FUZZ
@given(data=st.data(), field=st.sampled_from(sorted(FIELDS)))
def test_a_summary_with_one_wrongly_typed_field_is_refused_naming_it(data, field):
    value = data.draw(wrong_for[FIELDS[field]])
    bad = {**GOOD_SUMMARY, field: value}
    problem = summary_problem(bad)
    assert problem is not None and field in problem


@FUZZ
@given(value=st.one_of(st.lists(st.integers()), st.none(), st.text(), st.integers()))
def test_a_summary_that_is_not_an_object_is_refused(value):
    assert summary_problem(value) is not None


@pytest.mark.parametrize("change", [{"config": {"duration": 1.0}}, {"simulated_s": 12.0},
                                    {"simulated_s": 40.0}, {"seed": 3, "config": {"duration": 30.0, "seed": 0}}])
def test_a_summary_that_contradicts_itself_is_refused(change):
    problem = summary_problem({**GOOD_SUMMARY, **change})
    assert problem is not None and ("contradicts" in problem or "simulated_s" in problem)


def test_regress_names_the_run_and_key_of_a_summary_without_numbers(tmp_path, own_signal_handlers):
    from impc_bench import cli

    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "summary.json").write_text(json.dumps({**GOOD_SUMMARY, "cost_J": None}))
    out = io.StringIO()
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(out):
        code = cli.main(["regress", str(tmp_path), "--present-only"])
    assert code == 1 and "cost_J" in out.getvalue() and "missing" in out.getvalue()


def test_aggregate_and_regress_refuse_a_folder_of_bogus_summaries(tmp_path, own_signal_handlers):
    from impc_bench import cli

    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "summary.json").write_text(json.dumps({**GOOD_SUMMARY, "rms_error_deg": "0.1"}))
    for argv in (["aggregate", str(tmp_path)], ["regress", str(tmp_path)]):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(argv)
        assert code == 2 and "rms_error_deg" in err.getvalue() and len(err.getvalue().strip().splitlines()) == 1


# --- class 4: protocol files ------------------------------------------------------------------------------

BASE_PROTOCOL = {"name": "fuzz", "robots": ["default"], "controllers": ["tdc"],
                 "budget": {"trials": 3, "startup_trials": 2, "seed": 0},
                 "train": {"duration": 0.3, "references": ["multisine:1"]},
                 "test": {"duration": 0.3, "references": ["cosine", "waypoints:1", "waypoints:2"]}}

BAD_PROTOCOL_PARTS = [
    ("train", {"duration": 0.3, "references": ["multisine:-1"]}),
    ("train", {"duration": 0.3, "references": [{"family": "multisine", "seed": 1.5}]}),
    ("train", {"duration": 0.3, "references": ["multisine:abc"]}),
    ("test", {"duration": 0.3, "references": ["cosine", "waypoints:1", "waypoints:1"]}),
    ("test", {"duration": 0.3, "references": ["cosine", "nosuchfamily:1"]}),
    ("test", {"duration": 0.3, "references": ["waypoints:1"]}),
    ("max_saturated_fraction", -1),
    ("max_saturated_fraction", 2),
    ("robots", ["nosuchrobot"]),
    ("pick", "best"),
    ("frobnicate", 1),
    ("budget", {"trials": "many"}),
    ("budget", {"trails": 5}),
    ("budget", {"batch": None}),
    ("pick", None),
    ("train", {"duration": None, "references": ["cosine"]}),
    ("train", {"duration": 0.3, "references": []}),
    ("test", {"duration": 0.3, "references": ["cosine", {"family": "waypoints", "seed": 21, "bogus": 3},
                                              "waypoints:2"]}),
]


@pytest.mark.parametrize(("key", "value"), BAD_PROTOCOL_PARTS, ids=[f"{k}={v}" for k, v in BAD_PROTOCOL_PARTS])
def test_a_bad_protocol_is_refused_in_one_line(tmp_path, key, value):
    from impc_bench.study.protocol import Protocol

    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({**BASE_PROTOCOL, key: value}))
    with pytest.raises(ConfigError) as caught:
        Protocol.load(path)
    assert "\n" not in str(caught.value)


# --- class 5: API arguments against overrides -------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "overrides"), [
    ({"duration": 0.05}, {"duration": 0.1}), ({"ts": 0.001}, {"ts": 0.002}), ({}, {"controller": "impc"}),
])
def test_a_keyword_argument_is_never_overridden_silently(kwargs, overrides):
    from impc_bench import simulate

    with pytest.raises(ConfigError) as caught:
        simulate("tdc", overrides=overrides, **({"duration": 0.05} | kwargs))
    assert "\n" not in str(caught.value)


# --- class 6: output folders ------------------------------------------------------------------------------

def test_an_output_folder_inside_a_file_is_refused(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert "hydra.run.dir" in _refused([f"hydra.run.dir={blocker}/run"])
    assert Path(blocker).read_text() == ""


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"overrides": 5}, "overrides=5"), ({"overrides": {"hydra.run.dir": "x"}}, "hydra.run.dir"),
    ({"params": [1, 2], "controller": "class"}, "params="),
    ({"nosuch_kw": 3}, "nosuch_kw="), ({"seed": 3}, "overrides={'seed'"),
    ({"output_dir": "/proc/impc_cannot"}, "output_dir="), ({"params": {1: 2}, "controller": "class"}, "params key 1"),
    ({"horizon": 12}, "horizon=12"), ({"overrides": {"scenario.tighten": []}}, "scenario.tighten="),
    ({"overrides": {"controllers": ["tsmc"]}}, "overrides['controllers']"),
    ({"overrides": {"scenario.controllers": ["tsmc"]}}, "overrides['scenario.controllers']"),
    ({"overrides": {"tdc.kp": 50, "tdc.kd": 5, "tdc.omega_n": 3}}, "tdc.omega_n="),
    ({"overrides": {"timing": None}}, "timing=null"),
])
def test_the_api_refuses_malformed_arguments_in_one_line(kwargs, needle):
    from impc_bench import Controller, check_controller, simulate

    class Hold(Controller):
        name = "hold"

        def reset(self, reference, q0):
            pass

        def step(self, k, q, qd, u_prev):
            return self.torque

    controller = Hold if kwargs.pop("controller", None) == "class" else "tdc"
    with pytest.raises(ConfigError) as caught:
        simulate(controller, duration=0.05, **kwargs)
    assert needle in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(ConfigError):
        check_controller(Hold, params=5)


def test_runs_never_mix_a_single_and_a_multi_controller_record(tmp_path):
    from impc_bench import simulate

    simulate("tdc", duration=0.05, output_dir=tmp_path / "one")
    with pytest.raises(ConfigError, match="another run's record"):
        simulate("tsmc", duration=0.05, output_dir=tmp_path / "one")
    with pytest.raises(ConfigError, match="another run's record"):  # the same controller on another arm
        simulate("tdc", duration=0.05, overrides=["robot=planar2"], output_dir=tmp_path / "one")
    (tmp_path / "multi" / "tdc").mkdir(parents=True)
    (tmp_path / "multi" / "tdc" / "summary.json").write_text(json.dumps(GOOD_SUMMARY))
    with pytest.raises(ConfigError, match="records of other runs"):
        simulate("tdc", duration=0.05, output_dir=tmp_path / "multi")


# --- the fourth adversarial pass ------------------------------------------------------------------------

def _thresholds(tmp_path, entry_change=None, relation=None):
    entry = {"scenario": "1", "controller": "tdc", "cost_J": 50.0, "rms_error_deg": [1.0, 1.0, 1.0],
             "duration": 30.0, "ts": 0.001, **(entry_change or {})}
    data = {"runs": [entry], "relations": [relation] if relation else []}
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(("entry_change", "relation", "needle"), [
    ({"cost_j": 50.0}, None, "cost_j"),
    ({"duration": "thirty"}, None, "duration"),
    ({"rms_error_deg": "0.1"}, None, "rms_error_deg"),
    (None, {"type": "cost_ratio", "scenario": "1", "better": "impc", "worse": ["tdc"], "factor": float("inf")},
     "factor"),
    (None, {"type": "nosuch"}, "type"),
])
def test_a_thresholds_file_with_a_wrong_entry_is_refused_naming_it(tmp_path, entry_change, relation, needle):
    from impc_bench.study.regress import ThresholdsError, read_thresholds

    with pytest.raises(ThresholdsError) as caught:
        read_thresholds(_thresholds(tmp_path, entry_change, relation))
    assert needle in str(caught.value) and "\n" not in str(caught.value)


def test_an_unreadable_summary_beside_good_ones_never_passes(tmp_path, own_signal_handlers):
    from impc_bench import cli

    for name in ("a", "b"):
        (tmp_path / name).mkdir()
    (tmp_path / "a" / "summary.json").write_text(json.dumps(GOOD_SUMMARY))
    (tmp_path / "b" / "summary.json").write_text("")
    out = io.StringIO()
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(out):
        code = cli.main(["regress", str(tmp_path), "--present-only", "--thresholds",
                         str(_thresholds(tmp_path))])
    assert code == 1 and "b/summary.json" in out.getvalue()


@pytest.mark.parametrize("change", [{"rms_error_deg": [0.1, 0.1, 0.1, 0.1], "joints": 3},
                                    {"ts": 0.001, "config": {"duration": 30.0, "ts": 0.002}},
                                    {"horizon": 12, "config": {"duration": 30.0, "horizon": 15}}])
def test_a_summary_that_contradicts_its_own_config_or_joints_is_refused(change):
    assert summary_problem({**GOOD_SUMMARY, **change}) is not None


def test_regress_reads_every_folder_but_reproduces_own_diagnostics(tmp_path):
    import pandas as pd

    from impc_bench.study.regress import _select

    runs = pd.DataFrame({"run_dir": ["diagnostics/x", "diagnostics_mine", "diagnostics"], "scenario": "1",
                         "variant": "main", "controller": "tdc"})
    assert _select(runs, "1", "main", "tdc")["run_dir"].tolist() == ["diagnostics_mine"]


def test_a_runs_table_without_the_setup_column_is_refused(tmp_path, own_signal_handlers):
    import pandas as pd

    from impc_bench import cli

    runs = pd.DataFrame([{"run_dir": "a", "scenario": "1", "variant": "main", "controller": "tdc", "cost_J": 1.0,
                          "rms_error_deg_1": 0.1, "diverged": False, "completed": True, "duration": 30.0,
                          "ts": 0.001, "controller_params": "{}"}])
    runs.to_csv(tmp_path / "runs.csv", index=False)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["regress", str(tmp_path / "runs.csv"), "--thresholds", str(_thresholds(tmp_path))])
    assert code == 2 and "setup_params" in err.getvalue()


def test_another_seed_or_a_sweep_never_takes_over_a_runs_folder(tmp_path):
    from impc_bench import simulate

    simulate("tdc", duration=0.05, output_dir=tmp_path / "one")
    with pytest.raises(ConfigError, match="another run's record"):
        simulate("tdc", duration=0.05, overrides={"seed": 3}, output_dir=tmp_path / "one")
    assert "single run's record" in _refused(["-m", "seed=0,1", f"hydra.sweep.dir={tmp_path / 'one'}"])


@pytest.mark.parametrize(("params", "needle"), [({"e": "???"}, "params['e']='???'"),
                                                 ({"o": object()}, "params['o']=object")])
def test_params_omegaconf_cannot_hold_as_given_are_refused_in_one_line(params, needle):
    from impc_bench import Controller, simulate

    class Hold(Controller):
        name = "hold"

        def reset(self, reference, q0):
            pass

        def step(self, k, q, qd, u_prev):
            return self.torque

    with pytest.raises(ConfigError) as caught:
        simulate(Hold, duration=0.05, params=params)
    assert needle in str(caught.value) and "\n" not in str(caught.value)


@pytest.mark.parametrize(("write", "name"), [("q[0] = 0.0", "q"), ("qd += 1.0", "qd"), ("u_prev.fill(0.0)", "u_prev")])
def test_a_controller_writing_an_argument_is_told_which(write, name):
    from impc_bench import Controller, simulate
    from impc_bench.sim.episode import ControllerContractError

    namespace: dict = {}
    exec(f"def step(self, k, q, qd, u_prev):\n    {write}\n    return self.torque\n", namespace)
    Writer = type("Writer", (Controller,), {"name": "writer", "reset": lambda self, reference, q0: None,
                                            "step": namespace["step"]})
    with pytest.raises(ControllerContractError, match=f"changed {name} in place"):
        simulate(Writer, duration=0.05)


def test_a_controller_that_switches_the_flag_back_on_changes_only_its_copy():
    from impc_bench import Controller, simulate

    class Sneaky(Controller):
        name = "sneaky"

        def reset(self, reference, q0):
            self.seen = []

        def step(self, k, q, qd, u_prev):
            self.seen.append(float(q[0]))
            q.flags.writeable = True
            q[0] = 123.0  # lands in the runner's copy, never in the plant or the record
            return self.torque

    run = simulate(Sneaky, duration=0.05)
    assert run.timeseries["q_meas_1"].abs().max() < 1.0


SIGNAL_SCRIPT = """
import time, sys
import numpy as np
from impc_bench import Controller, simulate

class Sleepy(Controller):
    name = "sleepy"
    def reset(self, reference, q0):
        pass
    def step(self, k, q, qd, u_prev):
        if k == 5:
            print("running", flush=True)
        time.sleep(0.002)
        return self.torque

simulate(Sleepy, duration=3.0, output_dir=sys.argv[1])
print("returned", flush=True)
"""


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_the_api_keeps_the_record_and_hands_the_signal_back(tmp_path, signum):
    """simulate() in a user's script: a signal stops the episode, the record is written whole, then the signal
    goes to the script's own handler (Python's: KeyboardInterrupt for Ctrl-C, the end for SIGTERM): never lost."""
    import subprocess
    import sys

    script = tmp_path / "script.py"
    script.write_text(SIGNAL_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path / "run")], stdout=subprocess.PIPE, text=True,
                            stderr=subprocess.PIPE)
    assert proc.stdout.readline().strip() == "running"
    proc.send_signal(signum)
    out, _err = proc.communicate(timeout=60)
    assert "returned" not in out and proc.returncode != 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["completed"] is False and summary["cost_J"] is not None and summary["config"]


# --- the fifth adversarial pass -------------------------------------------------------------------------

@pytest.mark.parametrize("change", [{"cost_J": -1e9}, {"rms_error_deg": [-0.1, 0.1, 0.1]},
                                    {"controller": "impc", "config": {"duration": 30.0, "controllers": ["tdc"]}},
                                    {"robot": "planar2", "config": {"duration": 30.0,
                                                                    "robot": {"model_path": "arm3dof.xml"}}}])
def test_a_summary_with_negative_metrics_or_another_controller_or_robot_is_refused(change):
    assert summary_problem({**GOOD_SUMMARY, **change}) is not None


def test_regress_never_skips_a_nameless_row_or_a_bound_list_of_another_length(tmp_path, own_signal_handlers):
    import pandas as pd

    from impc_bench import cli

    good = {"run_dir": "a", "scenario": "1", "variant": "main", "controller": "tdc", "cost_J": 1.0, "diverged": False,
            "completed": True, "duration": 30.0, "ts": 0.001, **{f"rms_error_deg_{j}": 0.01 for j in (1, 2, 3)}}
    table = pd.DataFrame([good, {**good, "run_dir": "b", "controller": None, "cost_J": 1e6}])
    table.to_csv(tmp_path / "runs.csv", index=False)
    out = io.StringIO()
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(out):
        code = cli.main(["regress", str(tmp_path / "runs.csv"), "--present-only", "--thresholds",
                         str(_thresholds(tmp_path, {"rms_error_deg": [1.0, 1.0]}))])
    assert code in (1, 2) and ("b" in out.getvalue() or code == 2)
    with pytest.raises(Exception, match="margin"):
        from impc_bench.study.regress import read_thresholds

        path = tmp_path / "m.yaml"
        path.write_text(yaml.safe_dump({"margin": -2, "runs": [{"scenario": "1", "controller": "tdc"}]}))
        read_thresholds(path)


def test_a_protocol_name_with_a_path_is_refused(tmp_path):
    from impc_bench.study.protocol import Protocol

    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump({**BASE_PROTOCOL, "name": "../../etc"}))
    with pytest.raises(ConfigError, match="name="):
        Protocol.load(path)


def test_a_changed_plant_in_the_same_folder_is_another_run_and_scenario_edits_beside_scenario_pass(tmp_path):
    from impc_bench import simulate

    simulate("tdc", duration=0.05, output_dir=tmp_path / "one")
    with pytest.raises(ConfigError, match="another run's record"):
        simulate("tdc", duration=0.05, overrides={"robot.payload_mass": 0.3}, output_dir=tmp_path / "one")
    simulate("tdc", duration=0.05, params=None, overrides={"tdc.omega_n": 9.0}, output_dir=tmp_path / "one")  # its own
    run = simulate("tdc", duration=0.05, scenario="3", overrides={"scenario.limits.torque": 3})
    assert run.summary["limits"]["torque"] == [3.0, 3.0, 3.0]


# --- the ninth pass: the API, regress, claims, robustness's off level -----------------------------------------

def _zero_output_class(name: str = "Hold") -> type:
    """A minimal plugin class (zero torque), named ``name``."""
    import numpy as np

    from impc_bench import Controller

    def reset(self, reference, q0):
        self.out = np.zeros(self.n_joints)

    def step(self, k, q, qd, u_prev):
        return self.out

    return type(name, (Controller,), {"reset": reset, "step": step})


def test_simulate_takes_mappings_and_arrays_in_overrides_and_refuses_an_instance_or_an_empty_folder():
    import numpy as np

    from impc_bench import simulate

    base = simulate("tdc", duration=0.01).summary["cost_J"]
    as_array = simulate("tdc", duration=0.01, overrides={"tdc.gbar": np.array([14.0, 32.0, 80.0])})
    assert as_array.summary["cost_J"] == base  # the paper's gbar, given as an array
    limits = simulate("tdc", duration=0.01, overrides={"robot.limits": {"position": 2, "velocity": 2, "torque": 3}})
    assert limits.composed.robot.limits.torque == 3

    Hold = _zero_output_class()
    with pytest.raises(ConfigError, match="instance is not allowed"):
        simulate(object.__new__(Hold), duration=0.01)
    with pytest.raises(ConfigError, match="output_dir='' is not allowed"):
        simulate("tdc", duration=0.01, output_dir="")
    assert simulate(Hold, duration=0.01, overrides={"plugin.params": {"kp": 5.0}}).composed.plugin.params.kp == 5.0


def test_check_controller_refuses_a_number_key_and_names_the_class_in_its_budget():
    from impc_bench import check_controller

    Quiet = _zero_output_class("Quiet")
    with pytest.raises(ConfigError, match="params key 1"):
        check_controller(Quiet, params={1: 2})
    with pytest.raises(ConfigError, match="a check of Quiet is estimated"):
        check_controller(Quiet, duration=1e7)


def test_regress_counts_a_copied_run_once_and_blames_only_the_bad_cell(tmp_path, own_signal_handlers, capsys):
    from impc_bench.study import regress

    good = {**GOOD_SUMMARY, "cost_J": 0.5, "seed": 0, "rms_error_deg": [0.01] * 3}
    for name in ("a", "a_copy"):
        (tmp_path / "runs" / name).mkdir(parents=True)
        (tmp_path / "runs" / name / "summary.json").write_text(json.dumps(good))
    thresholds = tmp_path / "t.yaml"
    thresholds.write_text(yaml.safe_dump({"runs": [{"scenario": "1", "controller": "tdc", "cost_J": 1.0,
                                                    "rms_error_deg": [0.069] * 3, "duration": 30.0}]}))
    assert regress.main([str(tmp_path / "runs"), "--thresholds", str(thresholds)]) == 0
    assert "1 run" in capsys.readouterr().out  # one run, not two pieces of evidence
    table = pd.DataFrame([{**{k: v for k, v in good.items() if k not in ("config", "rms_error_deg",
                                                                          "max_abs_torque")},
                           "rms_error_deg_1": 0.01, "rms_error_deg_2": 0.01, "rms_error_deg_3": 0.01,
                           "controller": c, "seed": i} for i, c in enumerate(["tdc", "tsmc"])])
    table["completed"] = table["completed"].astype(object)
    table.loc[0, "completed"] = "yes"
    table.to_csv(tmp_path / "runs.csv", index=False)
    frame = regress.load_runs(tmp_path / "runs.csv")
    assert frame.loc[1, "completed"] is True and frame.loc[0, "completed"] == "yes"


@pytest.mark.parametrize(("change", "needle"), [({"cost_J": -1}, "cost_J=-1"), ({"controller": "nosuch"}, "nosuch"),
                                                 ({"scenario": "7"}, "scenario='7'"), ({"duration": -30}, "-30"),
                                                 ({"robot": "nosuchbot"}, "nosuchbot")])
def test_a_thresholds_entry_that_no_run_can_meet_is_refused(tmp_path, change, needle):
    from impc_bench.study import regress

    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump({"runs": [{"scenario": "1", "controller": "tdc", "cost_J": 1.0, **change}]}))
    with pytest.raises(regress.ThresholdsError, match=re.escape(needle)):
        regress.read_thresholds(path)


def test_a_summary_with_a_number_stored_as_text_is_refused():
    from impc_bench.study import regress

    assert "seed='0'" in regress.summary_problem(pd.Series({**GOOD_SUMMARY, "seed": "0"}))


def test_a_claim_of_a_live_process_that_is_not_a_run_is_taken_over(tmp_path):
    from impc_bench.results.run_files import CLAIM, claimed

    (tmp_path / CLAIM).write_text("1")  # pid 1 lives, but it is not one of ours
    with claimed(tmp_path) as claim:
        assert claim.read_text().split()[0] == str(os.getpid())


def test_robustness_runs_the_off_level_of_a_factor_without_its_fixed_keys():
    from impc_bench.commands.robustness import factors

    (disturbance,) = [f for f in factors(False, 10.0) if f.name == "disturbance"]
    (off, one), (on, _) = disturbance.parts()
    assert off == ["disturbance.magnitude=0.0"] and one == 1
    assert on[0] == "disturbance.magnitude=2.0" and "disturbance.start=5.0" in on


def test_a_thresholds_entry_without_a_bound_is_refused(tmp_path):
    """An entry with only where it applies would "hold" on any run: counted as a bound while checking none."""
    from impc_bench.study.regress import ThresholdsError, read_thresholds

    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump({"runs": [{"scenario": "1", "controller": "tdc", "duration": 0.1, "ts": 0.001}]}))
    with pytest.raises(ThresholdsError, match=r"runs\[0\] has no bound"):
        read_thresholds(path)


@pytest.mark.parametrize(("change", "needle"), [
    ({"max_abs_torque": [float("nan")] * 3}, "max_abs_torque"), ({"cost_J": float("inf")}, "cost_J"),
    ({"config": {**GOOD_SUMMARY["config"], "duration": "0.1"}}, "config.duration"),
])
def test_a_summary_with_nan_tokens_or_a_config_number_as_text_is_refused(change, needle):
    """summary.json writes a non-finite number as null: a NaN or Infinity token, or a configuration number stored as
    text, is a hand-edited record, never read as a run's."""
    problem = summary_problem({**GOOD_SUMMARY, **change})
    assert problem is not None and needle in problem


def test_regress_checks_a_rerun_with_other_numbers_beside_its_old_copy():
    """Two runs with one configuration hash and seed are one run only if their numbers agree too (a copied folder):
    a rerun after a code change shares both with the old run, and the regressed one must not hide behind it."""
    import pandas as pd

    from impc_bench.study.regress import _select

    row = {"scenario": "1", "variant": "main", "controller": "tdc", "robot": "arm3dof", "preset": "paper",
           "config_hash": "abc", "seed": 0, "cost_J": 1.0, "rms_error_deg": "[0.1, 0.1, 0.1]", "run_dir": "a"}
    copies = pd.DataFrame([row, {**row, "run_dir": "b"}])
    assert len(_select(copies, "1", "main", "tdc", "arm3dof")) == 1  # a copy: one piece of evidence
    rerun = pd.DataFrame([row, {**row, "run_dir": "z", "cost_J": 50.0, "rms_error_deg": "[5.0, 5.0, 5.0]"}])
    assert sorted(_select(rerun, "1", "main", "tdc", "arm3dof")["run_dir"]) == ["a", "z"]  # both checked


@pytest.mark.parametrize("overrides", [{"hydra.mode": "MULTIRUN"}, {"hydra.runtime.cwd": "/"}])
def test_hydra_settings_hydra_writes_itself_are_refused(overrides):
    word = "{}={}".format(*next(iter(overrides.items())))
    assert next(iter(overrides)) in _refused(["controller=tdc", word])


def test_a_fixed_compute_delay_off_the_physics_grid_is_refused_and_zero_is_ideal():
    from impc_bench import simulate

    assert "timing.compute_delay" in _refused(["timing=fixed", "timing.compute_delay=0.0002"])
    ideal = simulate("tdc", duration=0.05).summary["rms_error_deg"]
    zero = simulate("tdc", duration=0.05, overrides={"timing": "fixed", "timing.compute_delay": 0.0})
    assert zero.summary["rms_error_deg"] == ideal  # a stated compute time of 0: the command at once, bit for bit


def test_a_plugin_that_reads_the_horizon_has_it_in_its_summary():
    from impc_bench import Controller, simulate

    class WithHorizon(Controller):
        name = "with_horizon"

        def reset(self, reference, q0):
            pass

        def step(self, k, q, qd, u_prev):
            self.torque[:] = 0.01 * self.horizon
            return self.torque

    run = simulate(WithHorizon, horizon=5, duration=0.02)
    assert run.summary["horizon"] == 5
    assert simulate("tdc", duration=0.02).summary["horizon"] is None  # TDC reads none


def test_aggregate_refuses_one_file_for_the_runs_and_the_stats(tmp_path, own_signal_handlers):
    """-o and --stats naming one file: the stats table would replace the runs table (a record lost)."""
    from impc_bench.study import aggregate

    assert aggregate.main([str(tmp_path), "-o", str(tmp_path / "t.csv"), "--by", "controller", "--stats",
                           str(tmp_path / "t.csv")]) == 2


def test_a_protocol_sensing_level_holds_sensor_keys_only(tmp_path):
    """A sensing level with timing (or any non-sensor key) would contradict the protocol's own keys: refused."""
    from impc_bench.study import protocol as proto

    text = (Path(__file__).resolve().parents[1] / "conf" / "protocol" / "paper_arm.yaml").read_text()
    path = tmp_path / "p.yaml"
    path.write_text(text.replace("sensing: [{sensor.noise_counts: 0}, {sensor.noise_counts: 1}]",
                                 "sensing: [{sensor.noise_counts: 0}, {timing: measured}]"))
    with pytest.raises(ConfigError, match="sensing key 'timing' is not allowed"):
        proto.Protocol.load(path)


def test_the_sixteenth_pass_s_api_arguments_are_one_line():
    import numpy as np

    from impc_bench import check_controller, simulate
    from impc_bench.controllers import TDC

    with pytest.raises(ConfigError, match="output_dir=5 is not allowed"):
        simulate("tdc", duration=0.05, output_dir=5)
    with pytest.raises(ConfigError, match=r"params\['x'\]=object object is not allowed"):
        check_controller(TDC, params={"x": object()})
    assert simulate(np.str_("tdc"), duration=0.05).summary["controller"] == "tdc"


def test_the_seventeenth_pass_s_flags_and_folders(tmp_path):
    """--info after the overrides (bare or with a choice) is Hydra's --info, not a refusal; a sweep into a folder
    whose earlier sweep laid out its jobs with another hydra.sweep.subdir is refused in one line; check_controller's
    duration is a number."""
    import subprocess
    import sys
    from pathlib import Path

    from impc_bench import check_controller
    from impc_bench.controllers import TDC
    from impc_bench.study.compose import flags_first

    assert flags_first(["controller=tdc", "duration=0.05", "--info", "searchpath"]) == [
        "--info", "searchpath", "controller=tdc", "duration=0.05"]
    assert flags_first(["controller=tdc", "--info"]) == ["controller=tdc", "--info"]
    command = str(Path(sys.executable).parent / "impc-bench")
    info = subprocess.run([command, "run", "controller=tdc", "--info", "searchpath"], capture_output=True, text=True,
                          timeout=120)
    assert info.returncode == 0 and "Config search path" in info.stdout, info.stderr
    sweep = ["run", "-m", "controller=tdc", "seed=0,1", "duration=0.05", "output.plots=false",
             f"hydra.sweep.dir={tmp_path / 's'}"]
    first = subprocess.run([command, *sweep, "hydra.sweep.subdir=s${seed}"], capture_output=True, text=True,
                           timeout=300)
    assert first.returncode == 0, first.stderr
    other = subprocess.run([command, *sweep], capture_output=True, text=True, timeout=300)
    assert other.returncode == 2 and "hydra.sweep.subdir=s${seed}" in other.stderr
    assert len(other.stderr.strip().splitlines()) == 1
    with pytest.raises(ConfigError, match="duration='0.1' is not allowed"):
        check_controller(TDC, duration="0.1")


def test_the_eighteenth_pass_s_types_and_flags(tmp_path):
    """A plugin's bool parameter takes true or false only (OmegaConf reads 2 as true); a float32 ts is named, not
    refused as "not a whole multiple" of what looks like itself; --config-path to a folder without config.yaml
    is one line."""
    from dataclasses import dataclass

    import numpy as np

    from impc_bench import Controller, simulate
    from impc_bench.app import check_flags

    class Switched(Controller):
        @dataclass
        class Params:
            flag: bool = False

        def reset(self, reference, q0):
            pass

        def step(self, k, q, qd, u_prev):
            return np.zeros(self.n_joints)

    with pytest.raises(ConfigError, match="plugin.params.flag=2 is not allowed: expected true or false"):
        simulate(Switched, duration=0.05, params={"flag": 2})
    assert simulate(Switched, duration=0.05, params={"flag": True}).summary["completed"]
    with pytest.raises(ConfigError, match=r"ts=np.float32\(0.001\) \(float32\) is not allowed"):
        simulate("tdc", duration=0.05, ts=np.float32(0.001))
    with pytest.raises(ConfigError, match="expected a folder holding config.yaml"):
        check_flags(["--config-path", str(tmp_path)])
