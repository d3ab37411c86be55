"""Installed, not checked out: a wheel built from this tree, in a fresh venv, runs the main commands in an
empty folder and writes only there (README, "Set up and run"; docs/results.md). Also the ``impc-bench``
command's own surface: its subcommands, one-line errors, the current folder importable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _env(venv_bin: Path) -> dict[str, str]:
    """Nothing of the checkout: no PYTHONPATH, the venv's bin first."""
    return {"PATH": f"{venv_bin}:/usr/bin:/bin", "HOME": os.environ.get("HOME", "/tmp"), "MPLBACKEND": "Agg",
            "OMP_NUM_THREADS": "1", "LANG": "C.UTF-8"}


def _run(venv_bin: Path, cwd: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(venv_bin / "impc-bench"), *args], cwd=cwd, env=_env(venv_bin), capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"impc-bench {' '.join(args)}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _files(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


def test_the_wheel_runs_run_tune_benchmark_and_reproduce_in_an_empty_folder(tmp_path):
    dist = tmp_path / "dist"
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(dist), str(ROOT)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = dist.glob("impc_bench-*.whl")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    # the dependencies: this environment's, seen through a .pth line (installing them anew takes a minute of
    # CI; a fresh install of everything is .ci/run's own first step). pip still resolves the wheel's declared
    # requirements against them, and installs impc_bench itself from the wheel.
    purelib = "import sysconfig; print(sysconfig.get_path('purelib'))"
    site = subprocess.run([str(venv / "bin" / "python"), "-c", purelib], capture_output=True, text=True,
                          check=True).stdout.strip()
    ours = subprocess.run([sys.executable, "-c", purelib], capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "dependencies.pth").write_text(ours + "\n")
    install = subprocess.run([str(venv / "bin" / "pip"), "install", "--quiet", str(wheel)], capture_output=True,
                             text=True, timeout=900)
    assert install.returncode == 0, install.stderr[-3000:]
    venv_bin = venv / "bin"
    where = subprocess.run([str(venv_bin / "python"), "-c", "import impc_bench, sys; print(impc_bench.__file__)"],
                           cwd=tmp_path, env=_env(venv_bin), capture_output=True, text=True, check=True)
    package = Path(where.stdout.strip()).parent
    assert package.is_relative_to(venv) and (package / "conf" / "config.yaml").is_file()  # not the checkout
    assert (package / "models" / "arm3dof.xml").is_file() and (package / "conf" / "regression.yaml").is_file()
    installed_before = _files(package)
    work = tmp_path / "empty"
    work.mkdir()

    _run(venv_bin, work, "run", "controller=tdc", "duration=1")
    (summary,) = work.glob("outputs/*/*/summary.json")
    record = json.loads(summary.read_text())
    assert record["completed"] and record["controller"] == "tdc" and record["config"]["robot"]["model_path"]

    proc = _run(venv_bin, work, "tune", "--trials", "4", "--duration", "1", "--robots", "default",
                "--controllers", "tdc,impc")
    pareto = pd.read_csv(work / "results" / "pareto.csv")
    assert (pareto[pareto["source"] == "search"].groupby("controller").size() == 4).all()
    assert (work / "presets" / "tuned_default.yaml").is_file() and (work / "outputs" / "tuning" / "journal").is_dir()
    assert "presets in" in proc.stdout

    # a quick protocol on one of its robots and two controllers, its test episodes in the batch engine (scenario1:
    # the default's four scenarios and measured timing cost four times as much, and the lockstep engine runs
    # ideal timing only)
    _run(venv_bin, work, "benchmark", "--quick", "--protocol", "scenario1", "--robots", "planar2", "--controllers",
         "impc,tdc", "--batch", "4")
    bench = work / "results" / "benchmark_scenario1"  # a protocol other than default: its own folder
    board = pd.read_csv(bench / "leaderboard.csv")
    assert set(board["robot"]) == {"planar2"} and "impc" in set(board["controller"])
    assert {"cost_J_mean", "cost_J_lo", "cost_J_hi", "cost_J_rank", "cost_J_ratio", "feasible_trials"} <= set(
        board.columns)
    assert set(board["sensing"]) == {"sensor.noise_counts=0", "sensor.noise_counts=1"}
    fronts = pd.read_csv(bench / "fronts.csv")
    assert {"robot", "controller", "trial", "train_cost_J", "pareto", "pick"} <= set(fronts.columns)
    assert (bench / "fig_benchmark_planar2.png").stat().st_size > 10_000
    assert "Do the paper's claims survive" in (bench / "SUMMARY.md").read_text()

    # the robots step on the paper arm alone (every arm in full: the committed results)
    proc = _run(venv_bin, work, "reproduce", "--quick", "--robots", "default")
    results = work / "results"
    table = pd.read_csv(results / "table2.csv")
    assert "CTC_not_in_paper" in table.columns
    assert list(table["quantity"])[-1] == "cost_J" and table.loc[3, "IMPC_paper"] == pytest.approx(3.3716)
    for n in range(3, 13):
        png = sorted(results.glob(f"fig{n:02d}_*.png"))
        assert len(png) == 1, n
        data = pd.read_csv(png[0].with_suffix(".csv"))
        assert "t" in data.columns and data.shape[1] >= 2 and len(data) > 10
    report = (results / "REPORT.md").read_text()
    assert "Smoke-test run" in report and "| J, eq. (39) |" in report
    assert "[17/17]" in proc.stdout and "done in" in proc.stdout  # progress and total wall time
    runs = pd.read_csv(results / "runs.csv")
    # paper episodes, tuned presets, diagnostics (friction/encoder, filter), timing, and per robot of
    # conf/robot/ Scenario 1 x 4 controllers (CTC too) at both presets + Scenarios 2-5 with IMPC; CTC at the
    # paper gains on the paper arm
    from impc_bench.commands.reproduce import HELD_OUT_ROBOTS, ROBOTS, robot_episodes

    arms = ["default"]
    total = 17 + 4 + 1 + 12 + 6 + 1 + robot_episodes(arms)
    assert len(runs) == total and runs["error"].isna().all()
    robots = pd.read_csv(results / "robots.csv", dtype={"scenario": str})
    assert set(robots["robot"]) == {"arm3dof"} and len(robots) == robot_episodes(arms)
    assert {"arm3dof_elastic", "arm3dof_calibrated"} == set(HELD_OUT_ROBOTS) and set(arms) < set(ROBOTS)
    assert set(robots["preset"]) == {"paper", "tuned"}
    assert (results / "fig14_robots.png").stat().st_size > 10_000 and "## Other arms" in report
    assert (runs["preset"] == "tuned").sum() == 4 + 4  # the paper arm at its presets, and in the robots step
    timing = pd.read_csv(results / "reproduce_timing.csv")  # a fresh runs folder: everything executed
    assert timing.loc[0, "runs"] == total and timing.loc[0, "runs_executed"] == total
    assert timing.loc[0, "wall_time_s"] > 0
    tuning_table = pd.read_csv(results / "tuning.csv")
    assert set(zip(tuning_table["controller"], tuning_table["preset"])) == {
        (c, p) for c in ("tdc", "tsmc", "impc", "ctc") for p in ("paper", "tuned")}
    assert (results / "fig03t_s1_tuned_tracking_errors.png").is_file()

    written = {p.relative_to(work).parts[0] for p in work.rglob("*") if p.is_file()}
    assert written == {"outputs", "results", "presets"}  # everything under the current folder ...
    after = _files(package)
    changed = sorted(k for k in after if "__pycache__" not in k and installed_before.get(k) != after[k])
    assert not changed, f"the commands wrote into the installed package: {changed}"  # ... and nothing else


def test_help_lists_every_subcommand_and_a_wrong_one_is_one_line():
    from impc_bench.cli import SUBCOMMANDS

    proc = subprocess.run([str(BIN / "impc-bench"), "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for name in SUBCOMMANDS:
        assert f"  {name} " in proc.stdout
    bad = subprocess.run([str(BIN / "impc-bench"), "tunes"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "'tunes'" in bad.stderr
    for name in ("run", "tune"):  # the console script end to end: Hydra's help and argparse's
        sub = subprocess.run([str(BIN / "impc-bench"), name, "--help"], capture_output=True, text=True, timeout=120)
        text = (sub.stdout + sub.stderr).lower()
        assert sub.returncode == 0 and ("usage" in text or "powered by hydra" in text), name


def test_the_run_help_names_every_group_option_and_section_without_starting_hydra():
    """``python -m impc_bench --help`` is printed without Hydra (commands/run_help.py): it must still name
    every option Hydra would list and every section of the schema; with overrides, Hydra's help runs."""
    import dataclasses

    from impc_bench.config.schema import Config
    from impc_bench.study.compose import NOT_SELECTABLE, group_choices
    from impc_bench.util.paths import CONF_DIR

    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "impc_bench", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.startswith("usage: python -m impc_bench")
    assert " hydra" not in proc.stderr and "mujoco" not in proc.stderr  # (-X importtime: what was imported)
    groups = {p.name for p in CONF_DIR.iterdir() if p.is_dir() and p.name != "protocol"} - set(NOT_SELECTABLE)
    lines = {line.split()[0]: line for line in proc.stdout.splitlines() if line.startswith("  ") and line.split()}
    for group in groups:
        assert all(option in lines[group] for option in group_choices(group)), group
    for section in (f.name for f in dataclasses.fields(Config) if f.default_factory is not dataclasses.MISSING):
        assert section == "scenario" or section in proc.stdout, section
    composed = subprocess.run([sys.executable, "-m", "impc_bench", "scenario=3", "--help"], capture_output=True,
                              text=True, timeout=120)
    assert composed.returncode == 0 and "powered by Hydra" in composed.stdout and "name: '3'" in composed.stdout


@pytest.mark.parametrize("name", [n for n in __import__("impc_bench.cli").cli.SUBCOMMANDS if n != "run"])
def test_every_subcommand_answers_help(name, capsys):
    """--help: the usage, the module docstring's whole first paragraph as the description (not an empty or cut
    line) and a flag's default where its text does not say it."""
    import importlib

    from impc_bench.cli import SUBCOMMANDS, command
    from impc_bench.util.arguments import describe

    with pytest.raises(SystemExit) as done:
        command(name)(["--help"])
    out = capsys.readouterr().out
    assert done.value.code == 0 and f"usage: impc-bench {name}" in out
    description = describe(importlib.import_module(SUBCOMMANDS[name][0]).__doc__)
    assert len(description) > 20 and description.endswith((".", ")"))
    assert "".join(description.split()) in "".join(out.split())  # (argparse wraps, also after a hyphen)
    assert "(default: None)" not in out and "(default: False)" not in out


PLUGIN = '''
import dataclasses

import numpy as np

from impc_bench import Controller, ReferenceTable


@dataclasses.dataclass
class MineParams:
    kp: float = 20.0


class Mine(Controller):
    name = "mine"
    Params = MineParams
    search_space = {"kp": "interval(5.0, 50.0)"}

    def __init__(self, params, ts, horizon, limits, n_joints=3):
        super().__init__(params, ts, horizon, limits, n_joints)
        self.kp = float(dict(params).get("kp", 20.0))
        self.reference = None

    def reset(self, reference, q0):
        self.reference = reference

    def step(self, k, q, qd, u_prev):
        i = k + ReferenceTable.OFFSET
        np.multiply(self.kp, self.reference.q[i] - q, out=self.torque)
        self.torque -= 0.5 * qd
        return self.torque
'''


def test_the_current_folder_is_importable_on_every_subcommand(tmp_path):
    """A researcher's module beside them, no PYTHONPATH: run, tune and benchmark import it."""
    (tmp_path / "my_controllers.py").write_text(PLUGIN)
    env = _env(BIN)
    base = [str(BIN / "impc-bench")]
    run = subprocess.run([*base, "run", "controller=plugin", "plugin.cls=my_controllers:Mine", "duration=0.05",
                          "output.plots=false"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    tune = subprocess.run([*base, "tune", "--robots", "default", "--controllers", "plugin:my_controllers:Mine",
                           "--trials", "2", "--duration", "0.1", "--workers", "1"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert tune.returncode == 0, tune.stderr[-2000:]
    assert (tmp_path / "results" / "pareto.csv").is_file() and (tmp_path / "presets" / "tuned_default.yaml").is_file()
    check = subprocess.run([*base, "benchmark", "--quick", "--robots", "default", "--controllers",
                            "plugin:my_controllers:Mine", "--fresh", "--nosuch"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=300)
    assert check.returncode == 2 and "--nosuch" in check.stderr  # argparse: one usage line and the error


def test_a_folder_outside_the_checkout_gets_its_own_results(tmp_path):
    """The default output folders follow the current folder (not the package's)."""
    from impc_bench.commands import tune

    os.chdir(tmp_path)
    try:
        assert tune.default_preset_dir() == tmp_path / "presets"
        assert tune.arguments([]).results == tmp_path / "results"
    finally:
        os.chdir(ROOT)
    os.chdir(ROOT)
    try:
        assert tune.default_preset_dir() == ROOT / "conf" / "presets"  # the checkout's own, committed presets
    finally:
        os.chdir(ROOT)
