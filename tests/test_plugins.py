"""Controllers from outside the package: ad hoc and entry-point plugins, the Python API, the contract."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from impc_bench import ConfigError, Controller, check_controller, simulate
from impc_bench.controllers import IMPC, TDC, TSMC

ROOT = Path(__file__).resolve().parent.parent

PLUGIN_MODULE = '''
from dataclasses import dataclass

import numpy as np
from impc_bench import Controller, ReferenceTable


class PD(Controller):
    name = "pd"

    @dataclass
    class Params:  # typed parameters for the entry-point route (myplug.kp=...)
        kp: float = 50.0
        kd: float = 5.0

    def __init__(self, params, ts, horizon, limits, n_joints=3):
        super().__init__(params, ts, horizon, limits, n_joints)
        self.kp, self.kd = float(params.get("kp", 50.0)), float(params.get("kd", 5.0))

    def reset(self, reference, q0):
        self.reference = reference

    def step(self, k, q, qd, u_prev):
        i = k + ReferenceTable.OFFSET
        self.torque[:] = self.kp * (self.reference.q[i] - q) + self.kd * (self.reference.qd[i] - qd)
        return self.torque


class Raising(PD):
    def step(self, k, q, qd, u_prev):
        if k == 20:
            raise ValueError("plugin bug at step 20")
        return super().step(k, q, qd, u_prev)
'''


@pytest.fixture
def plugin_dir(tmp_path):
    (tmp_path / "myplug.py").write_text(PLUGIN_MODULE)
    return tmp_path


def cli(cwd: Path, *args: str, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    import os

    env = dict(os.environ, MPLBACKEND="Agg")
    if pythonpath is not None:
        env["PYTHONPATH"] = f"{pythonpath}{os.pathsep}{env.get('PYTHONPATH', '')}"
    flags = [a for a in args if a.startswith("-")]
    overrides = [a for a in args if not a.startswith("-")]
    folder = (f"hydra.sweep.dir={cwd / 'sweep'}" if {"-m", "--multirun"} & set(flags)
              else f"hydra.run.dir={cwd / 'run'}")
    return subprocess.run([sys.executable, "-m", "impc_bench", *flags, folder, *overrides], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def test_ad_hoc_plugin_runs_like_a_builtin(plugin_dir):
    proc = cli(plugin_dir, "controller=plugin", "plugin.cls=myplug:PD", "plugin.params.kp=100", "duration=0.3")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((plugin_dir / "run" / "summary.json").read_text())
    assert summary["controller"] == "plugin" and summary["controller_class"] == "myplug:PD"
    assert summary["config"]["plugin"]["params"] == {"kp": 100} and summary["completed"]
    frame = pd.read_csv(plugin_dir / "run" / "timeseries.csv")
    assert len(frame) == 300 and (frame["controller_time_us"] > 0).all()  # timed and recorded
    assert (plugin_dir / "run" / "tracking.png").is_file()


def test_ad_hoc_plugin_sweeps(plugin_dir):
    proc = cli(plugin_dir, "-m", "controller=plugin", "plugin.cls=myplug:PD", "plugin.params.kp=50,100",
               "duration=0.2")
    assert proc.returncode == 0, proc.stderr
    gains = sorted(json.loads(p.read_text())["config"]["plugin"]["params"]["kp"]
                   for p in (plugin_dir / "sweep").glob("*/summary.json"))
    assert gains == [50, 100]


@pytest.mark.parametrize("cls,needle", [("nosuchmodule:PD", "No module named"), ("myplug:Nope", "Nope"),
                                        ("myplug", "module:ClassName"), ("numpy:ndarray", "subclass"),
                                        ("", "module:ClassName")])
def test_bad_plugin_class_is_one_line_exit_2(plugin_dir, cls, needle):
    proc = cli(plugin_dir, "controller=plugin", f"plugin.cls={cls}", "duration=0.2")
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "plugin.cls" in lines[0] and needle in lines[0], proc.stderr


def test_a_plugins_exception_is_recorded_exit_1(plugin_dir):
    """The run's record keeps the 20 steps before the exception (their metrics, timeseries rows), the
    configuration, hash and provenance (fifteenth pass); simulate(output_dir=) writes the same record and a
    failure before the first step (the constructor) is recorded with its configuration too."""
    proc = cli(plugin_dir, "controller=plugin", "plugin.cls=myplug:Raising", "duration=0.2")
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "plugin bug at step 20" in proc.stderr
    summary = json.loads((plugin_dir / "run" / "summary.json").read_text())
    assert "plugin bug" in summary["error"] and summary["completed"] is False
    assert summary["simulated_s"] == pytest.approx(0.02) and summary["cost_J"] is not None
    assert {"config", "config_hash", "provenance"} <= set(summary)
    assert len(pd.read_csv(plugin_dir / "run" / "timeseries.csv")) == 20
    sys.path.insert(0, str(plugin_dir))
    try:
        import myplug

        with pytest.raises(ValueError, match="plugin bug at step 20"):
            simulate(myplug.Raising, duration=0.2, output_dir=plugin_dir / "api")
        again = json.loads((plugin_dir / "api" / "summary.json").read_text())
        assert again["error"] == summary["error"] and again["cost_J"] == summary["cost_J"]

        class Unbuildable(myplug.PD):
            def __init__(self, *args, **kwargs):
                raise RuntimeError("no hardware")

        with pytest.raises(RuntimeError, match="no hardware"):
            simulate(Unbuildable, duration=0.2, output_dir=plugin_dir / "api2")
        record = json.loads((plugin_dir / "api2" / "summary.json").read_text())
        assert record["error"] == "RuntimeError: no hardware" and "config_hash" in record and "config" in record
    finally:
        sys.path.remove(str(plugin_dir))
        sys.modules.pop("myplug", None)


def test_entry_point_plugin(plugin_dir):
    info = plugin_dir / "myplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: myplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[impc_bench.controllers]\nmypd = myplug:PD\n")
    proc = cli(plugin_dir, "controller=mypd", "mypd.kp=80", "duration=0.2", pythonpath=plugin_dir)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((plugin_dir / "run" / "summary.json").read_text())
    assert summary["controller"] == "mypd" and summary["config"]["mypd"] == {"kp": 80.0, "kd": 5.0}
    bad = cli(plugin_dir, "controller=mypd", "mypd.kp=abc", "duration=0.2", pythonpath=plugin_dir)
    assert bad.returncode == 2 and "mypd.kp" in bad.stderr  # typed by the plugin's Params dataclass


@pytest.mark.default_plant  # (the CLI, a subprocess, composes the default plant)
def test_simulate_returns_the_clis_numbers(tmp_path):
    run = simulate("tdc", duration=0.5, overrides={"tdc.omega_n": 10.0})
    assert set(run.timeseries.columns) >= {"t", "q_ref_1", "torque_3", "controller_time_us"}
    assert len(run.timeseries) == 500 and run.config.tdc.omega_n == 10.0
    proc = cli(tmp_path, "controller=tdc", "duration=0.5", "tdc.omega_n=10")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert run.summary["cost_J"] == summary["cost_J"] and run.summary["config_hash"] == summary["config_hash"]
    fig = run.plot()
    assert len(fig.axes) == 6


def test_simulate_a_class_and_write_files(tmp_path):
    sys.path.insert(0, str(ROOT / "examples" / "pid_gravity"))
    try:
        from pid_gravity import PIDGravity
    finally:
        sys.path.pop(0)
    run = simulate(PIDGravity, scenario=3, duration=0.3, params={"kp": [50, 30, 10]}, output_dir=tmp_path / "out",
                   overrides={"robot.payload_mass": 0.3})
    assert run.summary["controller_class"].endswith("PIDGravity") and run.summary["scenario"] == "3"
    assert run.config.robot.payload_mass == 0.3 and list(run.config.plugin.params.kp) == [50, 30, 10]
    assert {p.name for p in (tmp_path / "out").iterdir()} >= {"summary.json", "timeseries.csv", "tracking.png"}


@pytest.mark.parametrize("kwargs,needle", [({"overrides": {"tdc.kp": "abc"}}, "tdc.kp"),
                                           ({"overrides": {"robot.nosuch": 1}}, "robot.nosuch"),
                                           ({"duration": -1}, "duration"), ({"scenario": "9"}, "scenario"),
                                           ({"params": {"kp": 1}}, "params")])
def test_simulate_bad_settings_raise_config_error(kwargs, needle):
    with pytest.raises(ConfigError) as info:
        simulate("tdc", **kwargs)
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("cls", [TDC, TSMC, IMPC])
def test_builtins_keep_the_contract(cls):
    assert check_controller(cls) == []


class _Base(Controller):
    name = "base"

    def reset(self, reference, q0):
        self.reference = reference

    def pd(self, k, q):
        self.torque[:] = 20.0 * (self.reference.q[k + 1] - q)
        return self.torque


class WrongShape(_Base):
    def step(self, k, q, qd, u_prev):
        return np.zeros(2)


class NonFinite(_Base):
    def step(self, k, q, qd, u_prev):
        return np.full(3, np.nan) if k == 10 else self.pd(k, q)


class ChangesInputs(_Base):
    def step(self, k, q, qd, u_prev):
        qd[:] = 0.0
        return self.pd(k, q)


class KeepsState(_Base):
    calls = 0  # class-level state: survives reset and new instances

    def step(self, k, q, qd, u_prev):
        KeepsState.calls += 1
        return self.pd(k, q) + 1e-3 * KeepsState.calls


class KeepsInstanceState(_Base):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = 0  # set once, never in reset

    def step(self, k, q, qd, u_prev):
        self.calls += 1
        return self.pd(k, q) + 1e-3 * self.calls


class Leaks(_Base):
    def reset(self, reference, q0):
        super().reset(reference, q0)
        self.log = []

    def step(self, k, q, qd, u_prev):
        self.log.append(q.copy())
        return self.pd(k, q)


class Slow(_Base):
    def step(self, k, q, qd, u_prev):
        import time

        time.sleep(0.0015)
        return self.pd(k, q)


@pytest.mark.parametrize("cls,needle", [(WrongShape, "shape (2,)"), (NonFinite, "non-finite"),
                                        (ChangesInputs, "in place"), (KeepsState, "state kept outside the instance"),
                                        (KeepsInstanceState, "state kept across reset"),
                                        (Leaks, "memory grows"), (Slow, "more than the control period")])
def test_check_controller_reports_each_broken_rule(cls, needle):
    problems = check_controller(cls, duration=0.5)
    assert any(needle in p for p in problems), problems
    with pytest.raises(AssertionError):
        check_controller(cls, duration=0.5, raise_on_problem=True)


def test_worked_example_runs(tmp_path):
    proc = subprocess.run([sys.executable, "examples/pid_gravity/compare.py", "--duration", "0.5", "--out",
                           str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(tmp_path / "comparison.csv")
    assert list(table["controller"]) == ["impc", "tdc", "tsmc", "pid_gravity"]
    assert (tmp_path / "comparison.png").stat().st_size > 10_000


def test_a_controller_whose_torque_never_changes_is_flagged_by_the_checker_and_the_run():
    """Issue 28: a constant (here zero) output is no "ok" run: check_controller says so, and the run's summary
    carries a warning that the CLI's status shows; a real controller gets neither."""
    import numpy as np

    from impc_bench import Controller, check_controller, simulate

    class Zero(Controller):
        def reset(self, reference, q0):
            self.out = np.zeros(self.n_joints)

        def step(self, k, q, qd, u_prev):
            return self.out

    (problem,) = check_controller(Zero, duration=0.2, robot="planar2")
    assert problem.startswith("the torque never changes: (0, 0) N m")
    assert "warnings" in simulate(Zero, duration=0.05).summary
    assert "warnings" not in simulate("tdc", duration=0.05).summary


def test_a_class_s_defaults_apply_on_every_path_and_a_misspelt_parameter_is_refused():
    """Issue 28: a Params dataclass, or the section of the built-in a class extends, gives its defaults ad
    hoc, as a class object in simulate() and in check_controller, as for an entry point; a key it does not
    have is refused, never passed on silently."""
    from dataclasses import dataclass

    import numpy as np

    from impc_bench import Controller, check_controller, simulate
    from impc_bench.config import ConfigError
    from impc_bench.controllers.tdc import TDC

    class MyTDC(TDC):  # no Params of its own: TDC's section
        pass

    assert simulate(MyTDC, duration=0.1).summary["cost_J"] == simulate("tdc", duration=0.1).summary["cost_J"]
    assert check_controller(MyTDC, duration=0.2) == []
    with pytest.raises(ConfigError, match="omgea_n"):
        simulate(MyTDC, duration=0.1, params={"omgea_n": 12.0})

    class Typed(Controller):
        @dataclass
        class Params:
            gain: float = 3.0

        def reset(self, reference, q0):
            self.seen = float(self.params.gain)

        def step(self, k, q, qd, u_prev):
            return np.full(self.n_joints, 0.0) - self.seen * qd

    assert simulate(Typed, duration=0.05).summary["completed"]
    with pytest.raises(ConfigError, match="gain"):
        simulate(Typed, duration=0.05, params={"gian": 1.0})


@pytest.mark.parametrize(("attribute", "value", "needle"), [
    ("status", 2, "status=2"), ("status", 0.9, "status=0.9"), ("status", -1, "status=-1"),
    ("iterations", 2.5, "iterations=2.5"), ("iterations", -5, "iterations=-5"),
    ("slack_used", "yes", "slack_used='yes'"), ("slack_used", "no", "slack_used='no'")])
def test_per_step_information_is_checked_not_cast(attribute, value, needle):
    """Sixteenth pass: status, iterations and slack_used are never cast ("yes" is no bool, 0.9 no status): the
    run fails naming the attribute and what it takes, and check_controller says so."""
    from impc_bench.sim.episode import ControllerContractError

    class Odd(TDC):
        def step(self, k, q, qd, u_prev):
            out = super().step(k, q, qd, u_prev)
            setattr(self, attribute, value)
            return out

    with pytest.raises(ControllerContractError, match=needle.replace(".", "\\.")):
        simulate(Odd, duration=0.05)
    assert any(attribute in line for line in check_controller(Odd, duration=0.1))


@pytest.mark.parametrize("name", ["", 5, " padded "])
def test_a_class_whose_name_is_no_name_is_refused(name):
    class Named(TDC):
        pass

    Named.name = name
    with pytest.raises(ConfigError, match="Named.name="):
        simulate(Named, duration=0.05)
