from __future__ import annotations

import numpy as np
import pytest

from impc_bench.study import compose
from impc_bench.study.compose import make_cfg, register_configs

register_configs()

__all__ = ["make_cfg"]  # the tests' `from conftest import make_cfg`: the configuration as the CLI builds it

#: The physics step of the tests that check behaviour, records and math rather than the plant's numerics: the
#: default plant (0.125 ms, eight RK4 steps per period) would cost the suite 6-8x the physics of a 1 ms step
#: and CI its time budget. The default plant itself is checked where it matters, by the tests marked
#: ``default_plant`` (the full-length regression against conf/regression.yaml, convergence, elastic arms,
#: friction regularisation, the engine snapshot) and by every subprocess test (the CLI composes for itself).
TEST_PHYSICS_DT = "0.001"


def pytest_configure(config):
    config.addinivalue_line("markers", "default_plant: compose with the product's default plant.physics_dt")
    if not hasattr(config, "workerinput"):  # once, in the controller: the byte code of the package, written now,
        # so that the suite's few hundred CLI subprocesses load it instead of compiling every module anew (with
        # PYTHONDONTWRITEBYTECODE=1, as on CI's machines, nothing else writes it: 0.6 s of CPU per process)
        import compileall
        from pathlib import Path

        root = Path(__file__).resolve().parents[1]
        for folder in ("impc_bench", "scripts"):
            compileall.compile_dir(root / folder, quiet=1)


def _sets_physics_dt(overrides: list[str]) -> bool:
    return any(w.split("=", 1)[0].lstrip("+~") in ("plant.physics_dt", "plant", "ts") or w.startswith("ts=")
               for w in overrides)


@pytest.fixture(autouse=True)
def _coarse_physics_step(request, monkeypatch):
    """In-process compositions get plant.physics_dt=TEST_PHYSICS_DT unless the test is marked ``default_plant``
    or sets the step (or ts) itself."""
    if request.node.get_closest_marker("default_plant"):
        yield
        return
    original = compose.compose_overrides

    def coarse(overrides, *args, **kwargs):
        words = list(overrides)
        if not _sets_physics_dt(words):
            words.append(f"plant.physics_dt={TEST_PHYSICS_DT}")
        return original(words, *args, **kwargs)

    monkeypatch.setattr(compose, "compose_overrides", coarse)
    yield


@pytest.fixture
def cfg():
    return make_cfg()


@pytest.fixture
def rng():
    return np.random.default_rng(0)


#: the suite's longest tests (minutes each on 2 cores), started first: with pytest-xdist's load scheduling in
#: collection order, one of them starting last would run alone at the end while the other workers idle
LONGEST_FIRST = (
    "tests/test_install.py::test_the_wheel_runs_run_tune_benchmark_and_reproduce_in_an_empty_folder",
    "tests/test_regression.py::test_full_length_runs_meet_thresholds",
    "tests/test_trouble.py::test_robustness_quick_writes_csv_with_ci_and_figures",
    "tests/test_elastic.py::test_a_stiff_elastic_arm_is_the_rigid_arm",
    "tests/test_storage.py::test_sigterm_to_a_worker_fails_its_trial_at_once_and_another_run_completes_the_budget",
)


def pytest_collection_modifyitems(session, config, items):
    """Move LONGEST_FIRST to the front (the same order on every worker: xdist requires one collection)."""
    rank = {node: i for i, node in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("[")[0], len(rank)))


@pytest.fixture
def own_signal_handlers():
    """cli.main installs the CLI's handlers: give pytest its own back."""
    import signal

    saved = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGINT, saved[0])
    signal.signal(signal.SIGTERM, saved[1])


def study_in_journal(journal, name: str = "default-tdc"):
    """The study ``name`` of a journal another process is writing, or None until that process has created it
    (the file exists a moment before the study's record is in it: optuna's KeyError then)."""
    import optuna

    from impc_bench.study import storage

    if not journal.is_file():
        return None
    try:
        return optuna.load_study(study_name=name, storage=storage.open_storage(None, journal))
    except KeyError:
        return None
