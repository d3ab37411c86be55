"""Issue 28's two user controllers (tests/data/user_controllers/): a linear MPC with time-delay estimation on
qpsolvers, registered as an entry point, and an LQR from scipy's DARE, ad hoc. Each keeps the contract on
every shipped robot, and both are tuned and benchmarked from the user's own folder, without PYTHONPATH and
without parameters passed by hand, under their own names."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "tests" / "data" / "user_controllers"
ROBOTS = ("default", "planar2", "panda7")
sys.path.insert(0, str(FIXTURES))

from tde_linear_mpc import TDELinearMPC, prediction  # noqa: E402
from tde_lqr import TDELQR, lqr_gain  # noqa: E402

from impc_bench import check_controller, simulate  # noqa: E402


def test_the_fixtures_math():
    """The LQR gain solves the Riccati equation (the closed loop's poles inside the unit circle, K = the
    one-step optimum of the DARE's P); the MPC's prediction is the double integrator rolled forward."""
    ts = 1e-3
    k = lqr_gain(ts, 1e4, 10.0, 1e-4)
    a, b = np.array([[1.0, ts], [0.0, 1.0]]), np.array([[0.5 * ts * ts], [ts]])
    assert np.all(np.abs(np.linalg.eigvals(a - b @ k)) < 1.0)
    sx, su = prediction(ts, 5)
    x0, w = np.array([0.1, -0.2]), np.array([1.0, -2.0, 0.5, 0.0, 3.0])
    x = x0.copy()
    for i in range(5):
        x = a @ x + b[:, 0] * w[i]
        assert np.allclose((sx @ x0 + su @ w)[2 * i:2 * i + 2], x)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("cls", [TDELinearMPC, TDELQR], ids=["linear_mpc", "lqr"])
def test_each_keeps_the_contract_on_every_robot_at_its_defaults(cls, robot):
    assert check_controller(cls, robot=robot, duration=0.3) == []
    run = simulate(cls, duration=0.5, overrides={"robot": robot, "output.plots": False})
    assert run.summary["completed"] and not run.summary["diverged"] and run.summary["name"] == cls.name
    assert max(run.summary["rms_error_deg"]) < 1.0  # it tracks (TDE + feedback), not merely runs


def test_the_mpc_keeps_the_input_limit_it_is_given():
    """Scenario 1's input limit (Table I: 4 N m): the MPC's box bounds keep every torque inside it (the LQR,
    unconstrained, promises nothing of the kind)."""
    run = simulate(TDELinearMPC, scenario="1", duration=0.5, overrides={"output.plots": False})
    assert max(run.summary["max_abs_torque"]) <= 4.0 + 1e-6


@pytest.mark.default_plant  # (the CLI, a subprocess, composes the default plant; simulate() here compares with it)
def test_both_are_tuned_and_benchmarked_from_their_folder_under_their_names(tmp_path):
    work = tmp_path / "mywork"
    work.mkdir()
    for module in ("tde_linear_mpc.py", "tde_lqr.py"):
        shutil.copy(FIXTURES / module, work / module)
    info = work / "tde_mpc-0.1.dist-info"  # the MPC registered as an entry point (as `pip install -e .` would)
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tde_mpc\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[impc_bench.controllers]\ntde_linear_mpc = tde_linear_mpc:TDELinearMPC\n")
    (work / "p.yaml").write_text(
        "name: mine\nrobots: [default, planar2, panda7]\ncontrollers: [tde_linear_mpc, 'plugin:tde_lqr:TDELQR', tdc]\n"
        "budget: {trials: 4, startup_trials: 2, seed: 0}\nmax_saturated_fraction: 1.0\n"
        "train: {duration: 0.1, sensing: {sensor.noise_counts: 0}, references: [{family: cosine}]}\n"
        "test: {duration: 0.1, sensing: [{sensor.noise_counts: 0}], references: "
        "[{family: multisine, seed: 11}, {family: waypoints, seed: 21}]}\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    command = str(Path(sys.executable).parent / "impc-bench")
    tune = subprocess.run([command, "tune", "--robots", "planar2", "--controllers",
                           "tde_linear_mpc,plugin:tde_lqr:TDELQR", "--trials", "6", "--duration", "0.1", "--workers",
                           "1"], cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert tune.returncode == 0, tune.stdout[-2000:] + tune.stderr[-2000:]
    pareto = pd.read_csv(work / "results" / "pareto.csv")
    assert set(pareto["controller"]) == {"tde_linear_mpc", "tde_lqr"}
    preset = (work / "presets" / "tuned_planar2.yaml").read_text()
    assert "tde_linear_mpc:" in preset and "tde_lqr:TDELQR" in preset  # its section; the ad hoc one's by path
    # tuning.dir: the folder's presets, from the CLI and the API alike; the user's own settings still win
    from impc_bench.study import tuning

    preset_file = work / "presets" / "tuned_planar2.yaml"
    lqr = tuning.load_preset(preset_file, "plugin.presets")["tde_lqr:TDELQR"]
    mpc = tuning.load_preset(preset_file, "tde_linear_mpc")
    for name, words in (("lqr", ["controller=plugin", "plugin.cls=tde_lqr:TDELQR"]),
                        ("mpc", ["controller=tde_linear_mpc"])):
        proc = subprocess.run([command, "run", *words, "robot=planar2", "tuning=tuned", "tuning.dir=presets",
                               "duration=0.1", f"hydra.run.dir={work / name}"], cwd=work, env=env, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
    ran = json.loads((work / "lqr" / "summary.json").read_text())
    alone = simulate(TDELQR, duration=0.1, params=lqr, overrides={"robot": "planar2", "output.plots": False})
    assert ran["cost_J"] == alone.summary["cost_J"] and ran["preset"] == "tuned"
    ran = json.loads((work / "mpc" / "summary.json").read_text())
    assert {k: ran["config"]["tde_linear_mpc"][k] for k in mpc} == mpc
    bench = subprocess.run([command, "benchmark", "--protocol", "p.yaml", "--workers", "1"], cwd=work, env=env,
                           capture_output=True, text=True, timeout=900)
    assert bench.returncode == 0, bench.stdout[-2000:] + bench.stderr[-2000:]
    board = pd.read_csv(work / "results" / "benchmark_mine" / "leaderboard.csv")
    assert set(board["controller"]) == {"tde_linear_mpc", "tde_lqr", "tdc"}
    assert set(board["robot"]) == set(ROBOTS)
    summary = (work / "results" / "benchmark_mine" / "SUMMARY.md").read_text()
    assert "tde_linear_mpc" in summary and "tde_lqr" in summary and "plugin" not in summary


def test_an_ad_hoc_run_is_called_by_its_class_s_name_in_the_table_and_runs_csv(tmp_path):
    shutil.copy(FIXTURES / "tde_lqr.py", tmp_path / "tde_lqr.py")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    command = str(Path(sys.executable).parent / "impc-bench")
    proc = subprocess.run([command, "run", "-m", "controller=plugin", "plugin.cls=tde_lqr:TDELQR", "duration=0.1",
                           "plugin.params.q_position=1000,2000", f"hydra.sweep.dir={tmp_path / 'sweep'}"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = [line.split()[0] for line in proc.stdout.splitlines() if line.startswith(("tde_lqr", "plugin"))]
    assert rows and set(rows) == {"tde_lqr"}, proc.stdout
    agg = subprocess.run([sys.executable, "-m", "impc_bench.aggregate", str(tmp_path / "sweep")], env=env,
                         capture_output=True, text=True, timeout=300)
    assert agg.returncode == 0, agg.stderr
    runs = pd.read_csv(tmp_path / "sweep" / "runs.csv")
    assert list(runs["name"]) == ["tde_lqr", "tde_lqr"] and set(runs["controller"]) == {"plugin"}


def test_a_presets_folder_is_refused_where_it_cannot_give_the_run_its_parameters(tmp_path):
    from impc_bench.config import ConfigError
    from impc_bench.study.compose import compose_config

    (tmp_path / "tuned_default.yaml").write_text("preset: tuned\ntdc:\n  omega_n: 12.5\n")
    cfg = compose_config(["controller=tdc", "tuning=tuned", f"tuning.dir={tmp_path}"])
    assert cfg.tdc.omega_n == 12.5 and cfg.tdc.gbar == [14.0, 32.0, 80.0]  # not the package's tuned TDC
    given = compose_config(["controller=tdc", "tuning=tuned", f"tuning.dir={tmp_path}", "tdc.omega_n=3"])
    assert given.tdc.omega_n == 3
    for words, needle in ((["controller=tdc", f"tuning.dir={tmp_path}"], "only tuning=tuned"),
                          (["controller=tdc", "tuning=tuned", f"tuning.dir={tmp_path}", "robot=planar2"],
                           "tuned_planar2.yaml does not exist"),
                          (["controller=impc", "tuning=tuned", f"tuning.dir={tmp_path}"], "has no impc section"),
                          (["controller=tdc", "tuning=tuned", "~presets"], "~presets")):
        with pytest.raises(ConfigError, match=needle) as caught:
            compose_config(words)
        assert "\n" not in str(caught.value)
