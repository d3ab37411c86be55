"""The budget held by the storage (study/storage.py): creation, atomic claims, stale trials, URL errors.
The PostgreSQL + Slurm versions of these run for real in .ci/cluster.sh."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from conftest import study_in_journal
from optuna.trial import TrialState

from impc_bench.config import ConfigError
from impc_bench.study import launch, storage, tuning

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _open(path: Path, budget: int = 5, local: bool = False, wait_s: float = 120.0) -> optuna.Study:
    return storage.create_or_load("s", storage.open_storage(None, path), ["minimize"],
                                  optuna.samplers.RandomSampler(seed=0), budget, local=local, wait_s=wait_s)


def test_the_creator_puts_the_budget_into_the_storage_once(tmp_path):
    first = _open(tmp_path / "j.log")
    second = _open(tmp_path / "j.log")  # a second worker: loads, adds nothing
    for study in (first, second):
        waiting = study.get_trials(states=(TrialState.WAITING,))
        assert len(waiting) == 5 and [t.number for t in waiting] == list(range(5))
        assert storage.budget_of(study) == 5


def test_claims_from_two_handles_never_share_a_trial_and_stop_at_the_budget(tmp_path):
    a, b = _open(tmp_path / "j.log"), _open(tmp_path / "j.log")
    claimed = []
    for _ in range(4):
        for study in (a, b):
            trial_id = storage.claim(study)
            if trial_id is not None:
                claimed.append(trial_id)
    assert len(claimed) == 5 and len(set(claimed)) == 5
    assert storage.claim(a) is None and storage.counted(b) == 5 and storage.running(a) == 5


def test_a_stale_trial_is_failed_and_replaced_exactly_once(tmp_path):
    a, b = _open(tmp_path / "j.log"), _open(tmp_path / "j.log")
    dead, alive = storage.claim(a), storage.claim(a)
    time.sleep(1.5)
    a._storage.set_trial_system_attr(alive, storage.HEARTBEAT_ATTR, time.time())  # alive beats, dead does not
    assert storage.fail_running(a, older_than_s=1e6) == 0
    assert storage.fail_running(b, older_than_s=1.0) + storage.fail_running(a, older_than_s=1.0) == 1
    states = {t._trial_id: t.state for t in a.get_trials()}
    assert states[dead] == TrialState.FAIL and states[alive] == TrialState.RUNNING
    waiting = a.get_trials(states=(TrialState.WAITING,))
    assert len(waiting) == 3 + 1  # the three never claimed and one replacement
    (replacement,) = [t for t in waiting if storage.REPLACES_ATTR in t.user_attrs]
    assert replacement.user_attrs[storage.REPLACES_ATTR] == a._storage.get_trial(dead).number
    assert storage.counted(a) == 1  # the live one; the failed one is not counted


def test_a_worker_waits_for_the_budget_and_refuses_another(tmp_path):
    path = tmp_path / "j.log"
    optuna.create_study(study_name="s", storage=storage.open_storage(None, path))  # no budget written
    with pytest.raises(ConfigError, match="has no budget"):
        _open(path, wait_s=0.5)
    adopted = _open(path, budget=3, local=True)  # a local run adopts it
    assert storage.budget_of(adopted) == 3 and len(adopted.get_trials(states=(TrialState.WAITING,))) == 3
    with pytest.raises(ConfigError, match="holds a budget of 3"):
        _open(path, budget=4)


def test_a_local_run_grows_the_budget_and_a_finished_study_runs_nothing(tmp_path):
    target, settings = tuning.Target("default", "tdc"), tuning.Settings(trials=2, duration=0.1, startup_trials=2)
    study = tuning.run_study(tuning.Problem.build(target, settings), tmp_path / "j.log", workers=1)
    assert len(study.get_trials(states=(TrialState.COMPLETE,))) == 2
    bigger = settings.replace(trials=3)
    study = tuning.run_study(tuning.Problem.build(target, bigger), tmp_path / "j.log", workers=1)
    assert sorted(t.number for t in study.get_trials(states=(TrialState.COMPLETE,))) == [0, 1, 2]
    study = tuning.run_study(tuning.Problem.build(target, bigger), tmp_path / "j.log", workers=1)
    assert len(study.get_trials()) == 3


def test_a_study_refuses_a_rerun_with_other_settings_naming_them(tmp_path):
    """A study's trials all share one protocol: a second run asking for another episode length or batch is
    refused naming the setting (the budget alone may grow), a rerun with the same settings is taken."""
    settings = {"duration": 10.0, "batch": 1, "episodes": [["reference=cosine"]]}

    def load(**changed):
        return storage.create_or_load("s", storage.open_storage(None, tmp_path / "j.log"), ["minimize"],
                                      optuna.samplers.RandomSampler(seed=0), 2, local=True,
                                      settings={**settings, **changed})

    assert load().user_attrs[storage.SETTINGS_ATTR] == settings
    assert storage.budget_of(load()) == 2
    for change, needle in (({"duration": 3.0}, "duration 10.0 (asked: 3.0)"), ({"batch": 4}, "batch 1 (asked: 4)"),
                           ({"episodes": [["reference=waypoints"]]}, "episodes")):
        with pytest.raises(ConfigError, match=r"was run with other settings: .*" + needle.split()[0]) as caught:
            load(**change)
        assert needle in str(caught.value) and "--fresh" in str(caught.value)
    assert tuning.Settings(duration=3.0, trials=9).recorded() == {**tuning.Settings(trials=1).recorded(),
                                                                   "duration": 3.0}


def test_a_killed_worker_process_is_replaced_by_another_worker(tmp_path):
    """Real processes on one journal: worker A is killed (SIGKILL) mid-trial; worker B, started later,
    fails A's trial once its heartbeat is stale and completes the budget."""
    args = [str(BIN / "impc-bench"), "tune", "--worker", "--robots", "default", "--controllers", "tdc", "--trials",
            "4", "--duration", "1.5", "--runs-dir", str(tmp_path), "--stale-after", "3"]
    env = dict(os.environ, MPLBACKEND="Agg")
    journal = tmp_path / "journal" / "default-tdc.log"
    first = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    study = None
    while time.time() < deadline:  # until A runs a trial
        study = study_in_journal(journal)
        if study is not None and storage.running(study):
            break
        time.sleep(0.1)
    assert study is not None and storage.running(study) == 1
    first.send_signal(signal.SIGKILL)
    first.wait(timeout=30)
    second = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr[-2000:]
    study = optuna.load_study(study_name="default-tdc", storage=storage.open_storage(None, journal))
    complete = study.get_trials(states=(TrialState.COMPLETE,))
    failed = study.get_trials(states=(TrialState.FAIL,))
    assert len(complete) == 4 and len(failed) == 1 and not study.get_trials(states=(TrialState.RUNNING,))
    assert [t.user_attrs.get(storage.REPLACES_ATTR) for t in complete].count(failed[0].number) == 1


@pytest.mark.parametrize(("url", "needle"), [
    ("bad-url", "expected an SQLAlchemy URL"),
    ("sqlite:////nonexistent/dir/x.db", "does not answer"),
    ("postgresql+psycopg2://u@localhost/x", "pip install 'psycopg2-binary'"),
    ("postgresql://u@localhost:1/x", "does not answer"),
])
def test_a_bad_storage_is_one_line_and_exit_2(url, needle, capsys):
    from impc_bench.commands import tune

    code = tune.main(["--storage", url, "--robots", "default", "--controllers", "tdc", "--trials", "1"])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_missing_driver_names_the_cluster_extra(monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_psycopg(name, *args, **kwargs):
        if name == "psycopg" or name.startswith("psycopg."):
            raise ImportError("No module named 'psycopg'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_psycopg)
    with pytest.raises(ConfigError, match=r"driver 'psycopg' is not installed; pip install 'impc-bench\[cluster\]'"):
        storage.check_url("postgresql://u@localhost/x")
    assert storage.normalized_url("postgresql://u@h/db") == "postgresql+psycopg://u@h/db"


@pytest.mark.parametrize(("argv", "needle"), [
    (["--workers", "0"], "--workers 0 is not allowed"),
    (["--workers", "-3"], "--workers -3 is not allowed"),
    (["--worker", "--index", "-1"], "--index -1 is not allowed"),
    (["--worker", "--controllers", "tdc,impc"], "--worker runs one study"),
    (["--collect-only", "--runs-dir", "typo-folder"], "nothing to collect"),
])
def test_bad_tune_flags_are_one_line_and_exit_2(argv, needle, capsys, tmp_path):
    from impc_bench.commands import tune

    argv = [str(tmp_path / a) if a == "typo-folder" else a for a in argv]
    code = tune.main(["--robots", "default", "--controllers", "tdc", "--results", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "pareto.csv").exists()  # nothing written


def test_the_launcher_refuses_what_it_cannot_do(monkeypatch, tmp_path):
    with pytest.raises(ConfigError, match="expected one of local, slurm"):
        launch.Launcher(kind="pbs").check()
    with pytest.raises(ConfigError, match="--workers 0"):
        launch.Launcher(workers=0).check()
    monkeypatch.setenv("PATH", str(tmp_path))  # no sbatch here
    with pytest.raises(ConfigError, match="sbatch"):
        launch.Launcher(kind="slurm").check()


def test_the_local_launcher_keeps_the_tasks_order():
    assert launch.Launcher(workers=2).map(abs, [-3, 1, -2, 5, -7]) == [3, 1, 2, 5, 7]
    overrides = launch.Launcher(kind="slurm", workers=3, partition="cpu", time_min=7).hydra_overrides()
    assert "hydra/launcher=submitit_slurm" in overrides and "hydra.launcher.partition=cpu" in overrides
    assert "hydra.launcher.array_parallelism=3" in overrides and "hydra.launcher.timeout_min=7" in overrides


def test_sigterm_to_a_worker_fails_its_trial_at_once_and_another_run_completes_the_budget(tmp_path):
    """scancel / preemption send SIGTERM: the worker fails its own trial (not counted), enqueues its
    replacement and exits 143; the next worker completes the budget without waiting for a heartbeat."""
    args = [str(BIN / "impc-bench"), "tune", "--worker", "--robots", "default", "--controllers", "tdc", "--trials",
            "3", "--duration", "30", "--runs-dir", str(tmp_path)]  # a trial ~1.7 s: the signal lands inside one
    env = dict(os.environ, MPLBACKEND="Agg")
    journal = tmp_path / "journal" / "default-tdc.log"
    worker = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        study = study_in_journal(journal)
        if study is not None and storage.running(study):
            break
        time.sleep(0.05)
    time.sleep(0.3)  # inside the episode
    worker.send_signal(signal.SIGTERM)
    _, err = worker.communicate(timeout=60)
    assert worker.returncode == 143 and "interrupted (SIGTERM)" in err, err[-2000:]
    study = optuna.load_study(study_name="default-tdc", storage=storage.open_storage(None, journal))
    (failed,) = study.get_trials(states=(TrialState.FAIL,))
    assert not study.get_trials(states=(TrialState.RUNNING,))
    again = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    study = optuna.load_study(study_name="default-tdc", storage=storage.open_storage(None, journal))
    complete = study.get_trials(states=(TrialState.COMPLETE,))
    assert len(complete) == 3 and [t.user_attrs.get(storage.REPLACES_ATTR) for t in complete].count(failed.number) == 1


def test_a_study_reports_its_count_the_time_taken_and_left_at_the_interval_asked(tmp_path, capsys):
    """run_study(progress=seconds): a line per interval with the complete trials, the minutes this run took and,
    once trials ran, the minutes left at its pace (the benchmark asks for one a minute)."""
    import re

    target, settings = tuning.Target("default", "tdc"), tuning.Settings(trials=6, duration=0.3, startup_trials=6)
    study = tuning.run_study(tuning.Problem.build(target, settings), tmp_path / "j.log", workers=2, progress=0.01)
    assert len(study.get_trials(states=(TrialState.COMPLETE,))) == 6
    lines = [x for x in capsys.readouterr().out.splitlines() if "trials (" in x]
    assert lines and all(re.fullmatch(r"  default-tdc: [0-6]/6 trials \(\d+ min(; about \d+ min left)?\)", x)
                         for x in lines), lines
    assert any("left" in x for x in lines)
