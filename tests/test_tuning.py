"""The tuning engine: Optuna studies with the failure rule as a constraint, an exact budget with several
workers on one journal storage, resumable and reproducible studies, spaces sized to the robot, any controller."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import optuna
import pytest
from conftest import make_cfg

from impc_bench.config import ConfigError
from impc_bench.study import storage, tuning
from impc_bench.study.search_space import assemble, parse_distribution, search_space

ROOT = Path(__file__).resolve().parent.parent
TINY = tuning.Settings(trials=6, duration=0.2, startup_trials=3)
PLUGIN = "plugin:examples.pid_gravity.pid_gravity:PIDGravity"


def test_spaces_follow_the_robots_joint_count():
    three = {p.key for p in search_space("tdc", 3)}
    seven = {p.key for p in search_space("tdc", 7)}
    assert three == {"omega_n", "zeta", "gbar.0", "gbar.1", "gbar.2"}
    assert {f"gbar.{j}" for j in range(7)} <= seven and "gbar.7" not in seven
    log = parse_distribution("tag(log, interval(3.0, 300.0))", "x")
    assert isinstance(log, optuna.distributions.FloatDistribution) and log.log and (log.low, log.high) == (3, 300)
    assert parse_distribution("choice(constant_decay, inverse_decay)", "x").choices == ("constant_decay",
                                                                                         "inverse_decay")
    assert assemble({"gbar.1": 2.0, "gbar.0": 1.0, "zeta": 0.5}) == {"gbar": [1.0, 2.0], "zeta": 0.5}
    with pytest.raises(ConfigError, match="interval"):
        parse_distribution("uniform(1, 2)", "tdc.zeta")
    with pytest.raises(ConfigError, match="search space"):
        search_space("nosuch", 3)


def test_trial_parameters_reach_the_controller_and_the_constraint_is_the_failure_rule():
    problem = tuning.Problem.build(tuning.Target("panda7", "tdc"), TINY)
    assert len(problem.space) == 2 + 7
    cfg = problem.configured({"gbar.6": 123.0, "omega_n": 9.0})[0]
    assert cfg.tdc.gbar[6] == 123.0 and cfg.tdc.omega_n == 9.0 and len(cfg.tdc.gbar) == 7
    good = tuning.Problem.build(tuning.Target("default", "tdc"), TINY).evaluate({})
    assert good["constraint"] <= 0 and good["rejected"] is None and good["cost_J"] > 0
    # a gain so high the torque sits at the hardware limit: infeasible, with its reason and a positive constraint
    bad = tuning.Problem.build(tuning.Target("default", "tdc"), TINY).evaluate({"omega_n": 60.0, "gbar.0": 3.0,
                                                                                 "gbar.1": 3.0, "gbar.2": 3.0})
    assert bad["constraint"] > 0 and bad["rejected"]


def _study(tmp_path: Path, target: tuning.Target, settings: tuning.Settings, name: str = "j") -> optuna.Study:
    return tuning.open_study(target, settings, tuning.storage_for(None, tmp_path / f"{name}.log"))


def test_constraints_reach_the_sampler(tmp_path):
    target = tuning.Target("default", "tdc")
    study = _study(tmp_path, target, TINY)
    tuning.run_worker(tuning.Problem.build(target, TINY), study)
    trials = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(trials) == TINY.trials
    for trial in trials:  # what TPE reads as feasibility: Trial.set_constraint's value
        assert trial.constraints == {"failure_rule": trial.user_attrs["constraint"]}


def test_one_worker_with_a_seed_reproduces_a_study(tmp_path):
    target = tuning.Target("default", "impc")
    params = []
    for name in ("a", "b"):
        study = _study(tmp_path, target, TINY, name)
        tuning.run_worker(tuning.Problem.build(target, TINY), study)
        params.append([t.params for t in study.get_trials()])
    assert params[0] == params[1]


def test_two_workers_on_one_journal_finish_the_exact_budget_and_a_rerun_adds_none(tmp_path):
    # IMPC: every trial of its space is feasible at 0.2 s, so a preset is written whichever worker draws which
    # trial (TDC's space gave one feasible trial in nine, and with two workers not always)
    args = [sys.executable, "scripts/tune.py", "--robots", "default", "--controllers", "impc", "--trials", "9",
            "--duration", "0.2", "--workers", "2", "--runs-dir", str(tmp_path / "runs"), "--results", str(tmp_path),
            "--preset-dir", str(tmp_path)]
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    journal = tmp_path / "runs" / "journal" / "default-impc.log"
    study = tuning.read_study(tuning.Target("default", "impc"), TINY, tuning.storage_for(None, journal))
    trials = study.get_trials()
    assert len(trials) == 9 and sorted(t.number for t in trials) == list(range(9))
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in trials)
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 9  # no trial duplicated
    rerun = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert len(study.get_trials()) == 9


def test_an_interrupted_study_continues_to_its_budget(tmp_path):
    target = tuning.Target("default", "tdc")
    study = _study(tmp_path, target, TINY)
    assert storage.claim(study) is not None  # a trial left RUNNING by a killed worker
    assert tuning.fail_stale(study) == 1
    tuning.run_worker(tuning.Problem.build(target, TINY), study)
    complete = study.get_trials(states=(optuna.trial.TrialState.COMPLETE,))
    assert len(complete) == TINY.trials
    (killed,) = study.get_trials(states=(optuna.trial.TrialState.FAIL,))
    assert killed.number == 0 and sorted(t.number for t in complete) == list(range(1, TINY.trials + 1))


def test_the_example_plugin_is_tuned_and_its_preset_loads(tmp_path):
    """... beside a built-in tuned before: its rows of pareto.csv and its preset section with its own
    provenance line stay as they were (issue 28: outputs merged, provenance per section)."""
    import pandas as pd

    pd.DataFrame([{"robot": "default", "controller": "tdc", "source": "search", "trial": 7, "cost_J": 0.5},
                  {"robot": "planar2", "controller": "impc", "source": "search", "trial": 3, "cost_J": 0.1}]
                 ).to_csv(tmp_path / "pareto.csv", index=False)
    (tmp_path / "tuned_default.yaml").write_text(
        "# @package _global_\n# Tuned presets of robot=default.\n# [tdc] tdc: found on 2026-01-01 at commit abc; "
        "250 trials\npreset: tuned\ntdc:\n  omega_n: 9.5\n")
    proc = subprocess.run([sys.executable, "scripts/tune.py", "--robots", "default", "--controllers", PLUGIN,
                           "--trials", "5", "--duration", "0.3", "--workers", "1", "--runs-dir", str(tmp_path / "r"),
                           "--results", str(tmp_path), "--preset-dir", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    preset = tmp_path / "tuned_default.yaml"
    path = "examples.pid_gravity.pid_gravity:PIDGravity"
    params = tuning.load_preset(preset, "plugin.presets")[path]
    assert set(params) == {"kp", "kd", "ki"} and all(len(v) == 3 for v in params.values())
    assert tuning.load_preset(preset, "plugin")["cls"] == path
    text = preset.read_text()
    assert "# [tdc] tdc: found on 2026-01-01 at commit abc; 250 trials" in text  # the built-in's line, untouched
    assert f"# [plugin.presets.{path}] " in text and tuning.load_preset(preset, "tdc") == {"omega_n": 9.5}
    assert "30 startup trials, so all 5 are random search" in text  # (5 trials, fewer than TPE's start-up)
    pareto = pd.read_csv(tmp_path / "pareto.csv")
    kept = pareto[pareto["controller"].isin(["tdc", "impc"])]
    assert sorted(zip(kept["robot"], kept["trial"])) == [("default", 7), ("planar2", 3)]
    assert (pareto["controller"] != "tdc").sum() > 2  # the plugin's trials beside them
    sys.path.insert(0, str(ROOT))
    from examples.pid_gravity.pid_gravity import PIDGravity
    from impc_bench import simulate

    run = simulate(PIDGravity, duration=0.3, params=params, overrides={"output.plots": False})
    assert run.summary["completed"] and run.config.plugin.params.kp == params["kp"]


def test_a_controller_without_a_space_is_refused_in_one_line(tmp_path):
    (tmp_path / "nospace.py").write_text("from impc_bench.controllers.tdc import TDC\n\nclass T(TDC):\n    pass\n")
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "tune.py"), "--robots", "default", "--controllers",
                           "plugin:nospace:T", "--trials", "2", "--results", str(tmp_path)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300, env={"PYTHONPATH": str(tmp_path),
                                                                            "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 2 and "search_space" in proc.stderr and "Traceback" not in proc.stderr
    assert make_cfg().preset == "paper"


def test_a_study_whose_every_trial_fails_exits_1_with_the_commonest_reason(tmp_path):
    """Issue 28: a broken plugin (its step raises) is no tuning with a warning: exit 1, the reason named."""
    (tmp_path / "broken_ctl.py").write_text(
        "import dataclasses\nimport numpy as np\nfrom impc_bench import Controller\n\n"
        "@dataclasses.dataclass\nclass P:\n    kp: float = 1.0\n\nclass Broken(Controller):\n    Params = P\n"
        "    search_space = {'kp': 'interval(1, 20)'}\n\n    def reset(self, reference, q0):\n        pass\n\n"
        "    def step(self, k, q, qd, u_prev):\n        raise RuntimeError('broken on purpose')\n")
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "tune.py"), "--robots", "default", "--controllers",
                           "plugin:broken_ctl:Broken", "--trials", "3", "--duration", "0.1", "--workers", "1",
                           "--runs-dir", str(tmp_path / "r"), "--results", str(tmp_path), "--preset-dir",
                           str(tmp_path)], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "every trial of default-Broken failed" in proc.stderr and "broken on purpose" in proc.stderr


class OverInput:
    """CTC (well inside every limit at the paper's parameters), with joint 1's torque set to 4.5 N m on every
    20th step: 5 % of the steps beyond Scenario 1's 4 N m input limit, none at the 5 N m hardware limit."""

    @staticmethod
    def make():
        from impc_bench.config.schema import CTCConfig
        from impc_bench.controllers.ctc import CTC

        class Spiky(CTC):
            name = "spiky"
            Params = CTCConfig
            search_space = {"omega_n": "interval(9.0, 11.0)"}

            def step(self, k, q, qd, u_prev):
                torque = super().step(k, q, qd, u_prev)
                if k % 20 == 0:
                    torque[0] = 4.5
                return torque

        return Spiky


Spiky = OverInput.make()


def test_a_controller_beyond_the_scenarios_input_limit_on_5_percent_of_steps_is_infeasible_under_the_scenario_rule():
    """limit_rule=scenario counts Table I's input limit (4 N m in Scenario 1), not only the hardware's 5 N m: the
    same trial is feasible under the paper's rule (hardware) and infeasible, with its reason, under scenario."""
    target = tuning.Target("default", f"plugin:{__name__}:Spiky")
    settings = TINY.replace(duration=1.0)
    paper = tuning.Problem.build(target, settings).evaluate({})
    assert paper["hardware_limit_fraction"] == 0.0 and paper["input_excess_fraction"] == pytest.approx(0.05)
    assert paper["constraint"] <= 0 and paper["rejected"] is None
    strict = tuning.Problem.build(target, settings.replace(limit_rule="scenario")).evaluate({})
    assert strict["constraint"] == pytest.approx(0.05 - settings.max_saturated_fraction)
    assert "beyond the scenario's input limit on 5.0% of steps" in strict["rejected"]
    with pytest.raises(ConfigError, match="limit_rule='clip' is not allowed"):
        settings.replace(limit_rule="clip").check()


def test_a_search_space_key_that_is_no_parameter_is_refused_naming_it():
    """A misspelt key of a plugin's search_space (kpp for kp) would be sampled, written to the preset and never
    read: refused in one line naming it and the parameters; a plugin that declares its parameters nowhere (no
    Params, no plugin.params) cannot have its space checked and is refused too."""
    sys.path.insert(0, str(ROOT))
    import examples.pid_gravity.pid_gravity as example

    class Misspelt(example.PIDGravity):
        search_space = {"kpp.*": "interval(1.0, 10.0)", "kd.*": "interval(0.1, 1.0)"}

    class Undeclared(Misspelt):
        Params = None
        search_space = {"kp.*": "interval(1.0, 10.0)"}

    for cls, needle in ((Misspelt, "key 'kpp' is not allowed: expected one of its parameters (gravity, kd, ki, kp"),
                        (Undeclared, "without its parameters: expected a Params dataclass")):
        example.__dict__[cls.__name__] = cls  # (importable by its path, as plugin:module:Class)
        with pytest.raises(ConfigError) as caught:
            tuning.Problem.build(tuning.Target("default", f"plugin:examples.pid_gravity.pid_gravity:{cls.__name__}"),
                                 TINY)
        assert needle in str(caught.value) and "\n" not in str(caught.value)
    assert len(tuning.Problem.build(tuning.Target("default", PLUGIN), TINY).space) == 9  # the example's own: kp, kd, ki


def test_several_ad_hoc_plugins_keep_their_presets_on_one_robot(tmp_path):
    """Two ad hoc classes tuned one after the other on one robot: the second run keeps the first's parameters and
    provenance line (plugin.presets, by module:Class); tuning=tuned with plugin.cls=<either> runs that class at its
    own tuned parameters, and what the user gives still wins."""
    (tmp_path / "two_pids.py").write_text("from examples.pid_gravity.pid_gravity import PIDGravity\n\n\n"
                                          "class First(PIDGravity):\n    name = 'first'\n\n\n"
                                          "class Second(PIDGravity):\n    name = 'second'\n")
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"}
    for name in ("plugin:two_pids:First", "plugin:two_pids:Second"):
        proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "tune.py"), "--robots", "default",
                               "--controllers", name, "--trials", "3", "--duration", "0.2", "--workers", "1",
                               "--runs-dir", str(tmp_path / "r"), "--results", str(tmp_path), "--preset-dir",
                               str(tmp_path)], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    preset = tmp_path / "tuned_default.yaml"
    presets = tuning.load_preset(preset, "plugin.presets")
    assert sorted(presets) == ["two_pids:First", "two_pids:Second"]
    assert all(set(v) == {"kp", "kd", "ki"} for v in presets.values())  # (the same seeded search: the same values)
    text = preset.read_text()
    # (each section's line names the class by its own ``name``, as every table does)
    assert "# [plugin.presets.two_pids:First] first: " in text and "# [plugin.presets.two_pids:Second] second: " in text
    from omegaconf import OmegaConf

    from impc_bench.controllers.registry import controller_params

    cfg = make_cfg("controller=plugin", "plugin.cls=two_pids:First")
    OmegaConf.update(cfg, "plugin.presets", presets, force_add=True, merge=False)  # (what tuning=tuned merges in)
    assert controller_params(cfg, "plugin")["kp"] == presets["two_pids:First"]["kp"]
    OmegaConf.update(cfg, "plugin.params", {"kp": [9.0, 9.0, 9.0]}, merge=False)
    assert controller_params(cfg, "plugin")["kp"] == [9.0, 9.0, 9.0]  # what the user gives wins


def test_tuning_one_plugin_beside_a_preset_file_of_the_one_header_format_keeps_every_builtins_provenance(
        tmp_path, monkeypatch):
    """conf/presets/ files written before provenance per section have one header for all their sections. Tuning one
    plugin beside such a file (the committed tuned_default.yaml, as a user tuning from the checkout) gives each
    built-in section its own line made of that header's words, loses none of them, and keeps their parameters;
    Fig. 13 is drawn from every study of the robot in pareto.csv (the built-ins' committed trials too), not only
    from this run's."""
    import pandas as pd

    from impc_bench.commands import tune
    from impc_bench.results import figures

    committed = Path(__file__).resolve().parent.parent / "conf" / "presets" / "tuned_default.yaml"
    (tmp_path / "tuned_default.yaml").write_text(committed.read_text())
    assert not any(line.startswith("# [") for line in committed.read_text().splitlines())  # the old format
    builtin = pd.read_csv(Path(__file__).resolve().parent.parent / "results" / "pareto.csv")
    builtin = builtin[builtin["robot"] == "default"]
    builtin.to_csv(tmp_path / "pareto.csv", index=False)
    drawn: list[pd.DataFrame] = []
    monkeypatch.setattr(figures, "pareto_figure", lambda table, path, robot=None: drawn.append(table))
    code = tune.main(["--robots", "default", "--controllers", PLUGIN, "--trials", "3", "--duration", "0.2",
                      "--workers", "1", "--runs-dir", str(tmp_path / "r"), "--results", str(tmp_path),
                      "--preset-dir", str(tmp_path)])
    assert code == 0
    text = (tmp_path / "tuned_default.yaml").read_text()
    for section in ("tdc", "tsmc", "impc", "ctc"):
        (line,) = [x for x in text.splitlines() if x.startswith(f"# [{section}] ")]
        # its pick line and the old header's common words (when, at which commit, the budget)
        assert f"{section}: trial " in line and "at commit 16782b3e5f" in line and "250 trials" in line, line
        assert tuning.load_preset(tmp_path / "tuned_default.yaml", section) == tuning.load_preset(committed, section)
    (table,) = drawn
    assert set(builtin["controller"]) < set(table["controller"])  # the built-ins and the plugin
    assert len(table[table["controller"].isin(set(builtin["controller"]))]) == len(builtin)
