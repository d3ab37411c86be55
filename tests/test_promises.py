"""Every surface keeps README's promises (docs/cli.md, "Errors"): bad settings are one line and exit 2
before any simulation; a failed run is exit 1 with one line and a recorded summary; Ctrl-C / SIGTERM
leave a valid summary.json and exit 130 / 143; the tools around the runs fail in one line too."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from test_cli import run_cli

from impc_bench import ConfigError, simulate
from impc_bench.study import regress
from impc_bench.testing import check_controller

ROOT = Path(__file__).resolve().parent.parent
PLUGIN = '''
import sys
import numpy as np
from impc_bench import Controller


class PD(Controller):
    name = "pd"

    def reset(self, reference, q0):
        self.ref = reference

    def step(self, k, q, qd, u_prev):
        self.torque[:] = 20.0 * (self.ref.q[k + 1] - q) - 2.0 * qd
        return self.torque


class Good(PD):
    pass


class InfOut(PD):
    def step(self, k, q, qd, u_prev):
        return np.full(self.n_joints, np.inf)


class WrongShapeOne(PD):
    def step(self, k, q, qd, u_prev):
        return np.zeros(1)


class ScalarOut(PD):
    def step(self, k, q, qd, u_prev):
        return 0.0


class NoneOut(PD):
    def step(self, k, q, qd, u_prev):
        return None


class ListOut(PD):
    def step(self, k, q, qd, u_prev):
        return list(super().step(k, q, qd, u_prev))


class IntOut(PD):
    def step(self, k, q, qd, u_prev):
        return np.zeros(self.n_joints, dtype=int)


class SysExitInStep(PD):
    def step(self, k, q, qd, u_prev):
        if k == 10:
            sys.exit(7)
        return super().step(k, q, qd, u_prev)


class KbdInStep(PD):
    def step(self, k, q, qd, u_prev):
        if k == 10:
            raise KeyboardInterrupt
        return super().step(k, q, qd, u_prev)


class HugeLookahead(PD):
    lookahead = 10**9


class ExitInit(PD):
    def __init__(self, *args, **kwargs):
        raise SystemExit(0)


class ExitReset(PD):
    def reset(self, reference, q0):
        raise SystemExit(3)


class KbdReset(PD):
    def reset(self, reference, q0):
        raise KeyboardInterrupt


class GenExit(PD):
    def step(self, k, q, qd, u_prev):
        raise GeneratorExit


class BaseExc(PD):
    def step(self, k, q, qd, u_prev):
        raise BaseException("bare")


class Huge(PD):
    def step(self, k, q, qd, u_prev):
        return np.full(self.n_joints, 1e308)
'''


@pytest.fixture()
def plugin_dir(tmp_path):
    (tmp_path / "advplug.py").write_text(PLUGIN)
    (tmp_path / "exitplug.py").write_text("import sys\nsys.exit(3)\n")
    return tmp_path


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def _one_line(proc: subprocess.CompletedProcess, code: int, *needles: str) -> str:
    assert proc.returncode == code, proc.stdout[-2000:] + proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    errors = [line for line in _lines(proc.stderr) if line.startswith("impc_bench")]
    assert len(errors) == 1, proc.stderr
    for needle in needles:
        assert needle in errors[0], errors[0]
    return errors[0]


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


# documented features that were refused -------------------------------------------------------------

@pytest.mark.parametrize("args,check", [
    (["controller=tdc", "robot.limits.torque=3"], lambda s: s["limits"]["torque"] == [3.0] * 3
     and s["limits"]["position"] == [2.0] * 3),
    (["controller=tdc", "robot.limits={position:2,velocity:2,torque:3}"], lambda s: s["limits"]["torque"] == [3.0] * 3),
    (["robot=panda7", "controller=tdc", "robot.limits.position=[2.8,1.7,2.8,3.0,2.8,3.7,2.8]"],
     lambda s: s["limits"]["position"][1] == 1.7),
    (["robot=panda7", "controller=tdc", "tdc.gbar.5=3"], lambda s: s["config"]["tdc"]["gbar"][5] == 3.0),
])
def test_documented_keys_work(tmp_path, args, check):
    proc = run_cli(tmp_path, "duration=0.1", "output.plots=false", *args)
    assert proc.returncode == 0, proc.stderr
    assert check(_summary(tmp_path / "run"))


@pytest.mark.parametrize("args,needles", [
    (["robot=planar2", "tdc.gbar.2=3"], ["tdc.gbar.2", "0..1"]),
    (["bogus.key=1"], ["bogus.key", "duration", "robot"]),
    (["controller=nosuch"], ["controller", "tsmc"]),
    (["robot=nonexistent"], ["robot", "panda7"]),
    (["+bogus=1"], ["+bogus=1"]),
    (["~duration"], ["~duration"]),
    (["duration=["], ["duration=["]),
    (["duration"], ["'duration'", "key=value"]),
    (["controller=plugin", "plugin.cls=x:Y", "plugin.params.x=[1,2"], ["plugin.params.x"]),
    (["duration=${nope}"], ["duration", "nope"]),
    (["tdc.kp=${oc.env:NOPE_IMPC_BENCH}"], ["tdc.kp", "NOPE_IMPC_BENCH"]),
    (["controller=plugin", "plugin.cls=advplug:Good", "plugin.params.x=${nonexistent.key}"], ["plugin.params.x"]),
    (["seed=-1"], ["seed", "[0, 2**63)"]),
    (["ts=0.001,0.002"], ["-m"]),
    (["controller=tdc", "controllers=[]"], ["controllers"]),
    (["preset=nosuch"], ["preset", "tuned"]),
    (["robot.payload_mass=1e30"], ["robot.payload_mass"]),
])
def test_bad_settings_are_one_line_exit_2(plugin_dir, args, needles):
    proc = run_cli(plugin_dir, "duration=0.1", *args)
    _one_line(proc, 2, *needles)
    assert not (plugin_dir / "run" / "summary.json").exists()  # nothing simulated


@pytest.mark.parametrize("args", [
    ["-m", "controller=tdc,tsmc", "tdc.kp=nan"],
    ["-m", "controller=tdc", "tdc.kp=1,nan"],
    ["-m", "controller=impc", "horizon=range(-1,1)"],
    ["-m", "controller=tdc,nosuch"],
    ["-m", "robot=panda7,planar2", "controller=tdc", "tdc.gbar.5=3"],
    ["-m", "controller=tdc", "seed=range(0,3,0)"],
    ["-m", "controller=tdc", "tdc.kp=glob(*)"],
])
def test_a_sweep_with_a_refused_value_stops_before_its_first_job(tmp_path, args):
    _one_line(run_cli(tmp_path, "duration=0.1", *args), 2)
    assert not list((tmp_path / "sweep").glob("*/summary.json"))


def test_api_refuses_in_one_line():
    with pytest.raises(ConfigError, match="bogus.key is not a known key: expected a key under one of .*duration"):
        simulate("tdc", duration=0.1, overrides={"bogus.key": 1})
    with pytest.raises(ConfigError, match="tdc.kp"):
        simulate("tdc", duration=0.1, overrides={"tdc.kp": "${nope}"})


# controllers that break the contract ----------------------------------------------------------------

@pytest.mark.parametrize("cls,code,needle", [
    ("advplug:InfOut", 0, None),
    ("advplug:WrongShapeOne", 1, "shape (1,)"),
    ("advplug:ScalarOut", 1, "shape ()"),
    ("advplug:NoneOut", 1, "NoneType"),
    ("advplug:SysExitInStep", 1, "SystemExit(7)"),
    ("advplug:KbdInStep", 1, "KeyboardInterrupt"),
    ("advplug:HugeLookahead", 1, "lookahead"),
    ("advplug:ExitInit", 1, "SystemExit"),
    ("advplug:ExitReset", 1, "SystemExit"),
    ("advplug:KbdReset", 1, "KeyboardInterrupt"),
    ("advplug:GenExit", 1, "GeneratorExit"),
    ("advplug:BaseExc", 1, "BaseException"),
])
def test_contract_breakers_are_caught(plugin_dir, cls, code, needle):
    proc = run_cli(plugin_dir, "duration=0.3", "output.plots=false", "controller=plugin", f"plugin.cls={cls}")
    summary = _summary(plugin_dir / "run")
    if code == 0:  # a non-finite torque ends the episode at once, before the hardware limit clips it
        assert proc.returncode == 0, proc.stderr
        assert summary["divergence_reason"] == "non-finite torque from the controller"
        assert summary["diverged_at_s"] == 0.0
    else:
        _one_line(proc, 1, needle)
        assert needle in summary["error"] and not summary["completed"]
    assert not list((plugin_dir / "run").glob(".timeseries.csv*"))


@pytest.mark.parametrize("cls", ["advplug:ListOut", "advplug:IntOut"])
def test_lists_and_int_arrays_of_n_are_converted(plugin_dir, cls):
    proc = run_cli(plugin_dir, "duration=0.2", "output.plots=false", "controller=plugin", f"plugin.cls={cls}")
    assert proc.returncode == 0, proc.stderr
    assert _summary(plugin_dir / "run")["completed"]


def test_a_plugin_module_that_exits_at_import_is_one_line(plugin_dir):
    _one_line(run_cli(plugin_dir, "controller=plugin", "plugin.cls=exitplug:X"), 2, "plugin.cls", "SystemExit")
    (plugin_dir / "kbdplug.py").write_text("raise KeyboardInterrupt\n")
    _one_line(run_cli(plugin_dir, "controller=plugin", "plugin.cls=kbdplug:X"), 2, "plugin.cls", "KeyboardInterrupt")


def test_huge_torques_diverge_without_warnings_on_the_terminal(plugin_dir):
    proc = run_cli(plugin_dir, "duration=0.3", "output.plots=false", "controller=plugin", "plugin.cls=advplug:Huge")
    assert proc.returncode == 0 and "Warning" not in proc.stderr, proc.stderr


def test_a_sweep_goes_on_past_a_controller_that_exits(plugin_dir):
    proc = run_cli(plugin_dir, "-m", "duration=0.2", "output.plots=false", "controller=plugin",
                   "plugin.cls=advplug:Good,advplug:SysExitInStep,advplug:IntOut")
    assert proc.returncode == 1
    summaries = [json.loads(p.read_text()) for p in sorted((plugin_dir / "sweep").glob("*/summary.json"))]
    assert len(summaries) == 3 and sum("error" in s for s in summaries) == 1 and summaries[2]["completed"]


def test_a_broken_entry_point_plugin_breaks_only_its_runs(tmp_path):
    (tmp_path / "badplug.py").write_text(
        "from dataclasses import dataclass\nfrom impc_bench.controllers.tdc import TDC\n\n"
        "class Bad(TDC):\n    @dataclass\n    class Params:\n        gains: list = None\n")
    info = tmp_path / "badplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: badplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[impc_bench.controllers]\nbadplug = badplug:Bad\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path), MPLBACKEND="Agg")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={tmp_path / 'run'}",
                               "duration=0.1", "output.plots=false", *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=120)

    assert cli("controller=tdc").returncode == 0
    _one_line(cli("controller=badplug"), 2, "badplug", "Params")


@pytest.mark.parametrize("cls,needle,absent", [
    ("KbdInStep", "KeyboardInterrupt", None), ("SysExitInStep", "SystemExit", None),
    ("WrongShapeOne", "shape (1,)", "state kept"), ("ScalarOut", "shape ()", "different output"),
    ("NoneOut", "NoneType", "state kept"),
    ("ExitInit", "SystemExit", None), ("KbdReset", "KeyboardInterrupt", None),
])
def test_check_controller_reports_the_real_problem_only(plugin_dir, cls, needle, absent, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin_dir))
    import importlib

    module = importlib.import_module("advplug")
    problems = check_controller(getattr(module, cls), duration=0.3)
    assert any(needle in p for p in problems), problems
    assert absent is None or not any(absent in p for p in problems), problems


# interrupts and termination ----------------------------------------------------------------------------

def _interrupt(tmp_path: Path, sig: int, after_s: float, *args: str) -> subprocess.CompletedProcess:
    """Start the CLI, send ``sig`` after ``after_s`` seconds; the process as it ended."""
    proc = subprocess.Popen([sys.executable, "-m", "impc_bench", f"hydra.run.dir={tmp_path / 'run'}", *args],
                            cwd=tmp_path, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            env=dict(os.environ, MPLBACKEND="Agg"),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(after_s)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize("sig,after_s,args", [
    (signal.SIGINT, 0.3, ["duration=2"]),  # start-up (imports)
    (signal.SIGINT, 3.0, ["controller=tdc", "duration=300"]),  # the loop or a chunk write
    (signal.SIGTERM, 3.0, ["controller=impc", "duration=100"]),  # what Slurm and docker stop send
    (signal.SIGINT, 2.5, ["controller=impc", "duration=30"]),  # about when its files and plots are written
])
def test_an_interrupt_anywhere_leaves_a_valid_record(tmp_path, sig, after_s, args):
    proc = _interrupt(tmp_path, sig, after_s, *args)
    code = 128 + int(sig)
    summaries = [_summary(p.parent) for p in (tmp_path / "run").rglob("summary.json")]
    if proc.returncode in (0, -int(sig)) and summaries and all(s.get("completed") for s in summaries):
        return  # the run had finished (a fast machine); a signal during interpreter exit ends it by default
    _one_line(proc, code, "interrupted")
    for csv in (tmp_path / "run").rglob("timeseries.csv"):
        summary = _summary(csv.parent)  # never a CSV without a summary
        assert summary["completed"] is False
    assert not list((tmp_path / "run").rglob(".timeseries.csv*")) and not list((tmp_path / "run").rglob(".summary*"))


# tools around the runs ---------------------------------------------------------------------------------

def _tool(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=120,
                          env=dict(os.environ, MPLBACKEND="Agg"))


def test_robustness_refuses_an_unknown_controller_up_front(tmp_path):
    proc = _tool("scripts/robustness.py", "--quick", "--controllers", "nosuch", "--runs-dir", str(tmp_path))
    assert proc.returncode == 2 and "nosuch" in proc.stderr and "Traceback" not in proc.stderr
    assert not list(tmp_path.rglob("summary.json"))


@pytest.fixture(scope="module")
def run_folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("agg")
    proc = run_cli(root, "controller=tdc", "duration=0.1", "output.plots=false")
    assert proc.returncode == 0, proc.stderr
    for name, text in (("list", "[1,2]"), ("null", "null"), ("string", '"hello"'), ("broken", "{")):
        (root / "run" / name).mkdir()
        (root / "run" / name / "summary.json").write_text(text)
    (root / "run" / "adir" / "summary.json").mkdir(parents=True)
    return root / "run"


def test_aggregate_skips_unreadable_summaries(run_folders):
    proc = _tool("-m", "impc_bench.aggregate", str(run_folders))
    assert proc.returncode == 0 and "Traceback" not in proc.stderr
    assert sum("unreadable summary.json" in line for line in _lines(proc.stderr)) == 5
    import pandas as pd

    assert len(pd.read_csv(run_folders / "runs.csv")) == 1


@pytest.mark.parametrize("args,needle", [(["-o", "/proc/x.csv"], "/proc/x.csv"), (["--by", "nosuch.key"], "--by")])
def test_aggregate_fails_in_one_line(run_folders, args, needle):
    proc = _tool("-m", "impc_bench.aggregate", str(run_folders), *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert [line for line in _lines(proc.stderr) if "error" in line][0].count(needle) >= 1


@pytest.mark.parametrize("what", ["empty", "missing_thresholds", "bad_yaml", "no_bounds"])
def test_regress_fails_in_one_line(tmp_path, run_folders, what):
    args = {"empty": [str(tmp_path)], "missing_thresholds": [str(run_folders), "--thresholds", "nope.yaml"],
            "bad_yaml": [str(run_folders), "--thresholds", str(tmp_path / "bad.yaml")],
            "no_bounds": [str(run_folders), "--thresholds", str(tmp_path / "none.yaml")]}[what]
    (tmp_path / "bad.yaml").write_text("runs: [\n")
    (tmp_path / "none.yaml").write_text("{}\n")
    proc = _tool("-m", "impc_bench.regress", *args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(_lines(proc.stderr)) == 1


def test_regress_present_only_and_labels(run_folders, tmp_path):
    # short runs against the 30 s thresholds: refused in one line, never "passed"
    proc = _tool("-m", "impc_bench.regress", str(run_folders), "--present-only")
    assert proc.returncode == 2 and "has duration=0.1 (thresholds: 30.0)" in proc.stderr, proc.stdout + proc.stderr
    thresholds = yaml.safe_load(regress.DEFAULT_THRESHOLDS.read_text())
    for entry in thresholds["runs"]:
        entry["duration"] = 0.1
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(thresholds))
    everything = _tool("-m", "impc_bench.regress", str(run_folders), "--thresholds", str(tmp_path / "short.yaml"))
    assert everything.returncode == 1 and "arm3dof:1/main/impc (paper preset)" in everything.stdout


@pytest.mark.parametrize("where", ["unwritable", "file", "bad_summary"])
def test_output_folder_problems_are_one_line(tmp_path, where):
    (tmp_path / "afile").write_text("x")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "summary.json").write_text("[1]")
    folder = {"unwritable": "/proc/impc_bench_nope", "file": str(tmp_path / "afile"), "bad_summary": "bad"}[where]
    proc = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                           "duration=0.1", "output.plots=false", "output.skip_existing=true"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    if where == "bad_summary":  # an unreadable previous summary is not reused: the run is made anew
        assert proc.returncode == 0, proc.stderr
        assert _summary(tmp_path / "bad")["completed"]
    else:
        _one_line(proc, 2, "hydra.run.dir")


# files ---------------------------------------------------------------------------------------------------

def test_config_hash_does_not_depend_on_where_the_model_lies(tmp_path):
    from conftest import make_cfg

    from impc_bench.results.run_files import config_hash, portable_model_path

    copy = tmp_path / "arm3dof.xml"
    copy.write_bytes((ROOT / "models" / "arm3dof.xml").read_bytes())
    here = make_cfg()
    there = make_cfg(f"robot.model_path={copy}")
    absolute = make_cfg(f"robot.model_path={ROOT / 'models' / 'arm3dof.xml'}")
    assert config_hash(here, "tdc") == config_hash(there, "tdc") == config_hash(absolute, "tdc")
    assert portable_model_path(str(ROOT / "models" / "arm3dof.xml")) == "arm3dof.xml"
    copy.write_text(copy.read_text().replace('mass="1.0"', 'mass="1.1"', 1))
    assert config_hash(make_cfg(f"robot.model_path={copy}"), "tdc") != config_hash(here, "tdc")


def test_written_files_follow_the_umask(tmp_path):
    proc = run_cli(tmp_path, "controller=tdc", "duration=0.1")
    assert proc.returncode == 0, proc.stderr
    mask = os.umask(0)
    os.umask(mask)
    for name in ("summary.json", "timeseries.csv", "tracking.png"):
        assert (tmp_path / "run" / name).stat().st_mode & 0o777 == 0o666 & ~mask, name
