"""Optuna storages that many workers share, and a budget that the storage itself holds.

**Storages.** A journal file (the default, one per study) or an RDB URL. ``postgresql://`` means
psycopg 3 (the ``cluster`` extra; written ``postgresql+psycopg://`` so that SQLAlchemy 2.0 and 2.1
agree); a URL whose driver is missing, that does not parse, or whose database does not answer is a
``ConfigError`` of one line naming what to install or check, before any trial runs.

**The budget.** The worker that creates a study (``optuna.create_study`` succeeds for exactly one of
many concurrent creators: a unique study name in an RDB, the first create record in a journal) puts the
budget into it as N *waiting* trials (``Study.enqueue_trial({})``, no parameter fixed: the sampler
samples them), then records ``budget = N`` in the study's user attributes. Workers claim a waiting
trial by moving it to RUNNING, which both storages do atomically (``set_trial_state_values`` returns
False, or raises, for every claimant but one), so N workers run exactly N trials, numbered 0..N-1,
with no lock of ours and no shared file system beyond the storage.

**Killed workers.** A running trial records a heartbeat (a system attribute, every
``stale_after / 4`` s). A trial whose heartbeat is older than ``stale_after`` is failed by whichever
worker sees it first; the one whose state change succeeds (again atomic) enqueues one replacement, so
the study still ends at N complete trials and the killed one is FAIL, not counted. A worker leaves
when no trial waits and none runs. A local run (``tuning.run_study``), with no other worker live,
fails every RUNNING trial at its start at once, as before.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from pathlib import Path
from typing import Any

import optuna
from optuna.trial import TrialState

from impc_bench.config import ConfigError

BUDGET_ATTR = "budget"
#: the user attr holding the settings every trial of a study is run with (create_or_load)
SETTINGS_ATTR = "settings"
HEARTBEAT_ATTR = "impc_bench:heartbeat"
WORKER_ATTR = "impc_bench:worker"
REPLACES_ATTR = "replaces_trial"
#: a running trial whose heartbeat is older than this is a killed worker's [s] (config: --stale-after)
STALE_AFTER_S = 120.0
#: how long a worker waits for the study's creator to write the budget [s]
CREATOR_WAIT_S = 120.0

#: a URL's driver -> the pip requirement that brings it
DRIVER_PACKAGES = {"psycopg": "impc-bench[cluster]", "psycopg2": "psycopg2-binary",
                   "pymysql": "pymysql", "mysqldb": "mysqlclient", "asyncpg": "asyncpg"}


def normalized_url(url: str) -> str:
    """``postgresql://`` -> ``postgresql+psycopg://`` (psycopg 3, the cluster extra); anything else as given."""
    for plain in ("postgresql://", "postgres://"):
        if url.startswith(plain):
            return "postgresql+psycopg://" + url[len(plain):]
    return url


def check_url(url: str, timeout_s: float = 10.0, must_exist: bool = False) -> str:
    """The normalised URL, after checking that it parses, that its driver imports and that the database
    answers; a one-line ``ConfigError`` otherwise. ``must_exist``: an SQLite file must be there already
    (reading a study must not create a database)."""
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError, SQLAlchemyError

    url = normalized_url(url)
    shown = _redacted(url)
    try:
        parsed = make_url(url)
        dialect = parsed.get_dialect()
    except (ArgumentError, NoSuchModuleError, ValueError) as exc:
        raise ConfigError(f"--storage {shown!r} is not allowed: expected an SQLAlchemy URL such as "
                          "postgresql://user@host/db or sqlite:///studies.db, or no --storage (a journal file) "
                          f"({' '.join(str(exc).split())})") from None
    try:
        dialect.import_dbapi()
    except ImportError:
        driver = parsed.get_driver_name()
        package = DRIVER_PACKAGES.get(driver, driver)
        raise ConfigError(f"--storage {shown!r}: its driver {driver!r} is not installed; pip install "
                          f"'{package}'") from None
    if parsed.get_backend_name() == "sqlite":
        if parsed.database in (None, "", ":memory:"):
            raise ConfigError(f"--storage {shown!r} is not allowed: an in-memory SQLite database is not shared "
                              "between workers (nor kept); expected a file, sqlite:///studies.db")
        if must_exist and not Path(parsed.database).is_file():
            raise ConfigError(f"--storage {shown!r}: no database file {parsed.database} (nothing to collect)")
    connect_args = {"connect_timeout": int(max(1, timeout_s))} if parsed.get_backend_name() == "postgresql" else {}
    try:
        engine = create_engine(parsed, connect_args=connect_args)
        with engine.connect() as connection:
            connection.execute(text("SELECT 1"))
        engine.dispose()
    except SQLAlchemyError as exc:
        reason = " ".join(str(getattr(exc, "orig", None) or exc).split())[:300]
        raise ConfigError(f"--storage {shown!r}: the database does not answer ({reason}); check the URL, "
                          "that the server runs and that the database exists") from None
    return url


def _redacted(url: str) -> str:
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - only for the message
        return url


def open_storage(url: str | None, journal: Path) -> optuna.storages.BaseStorage:
    """An RDB storage for ``url`` (checked, ``check_url``), or the journal file (created with its folder)."""
    if url:
        from optuna.storages import RDBStorage
        from sqlalchemy.exc import IntegrityError, ProgrammingError

        for attempt in range(5):
            try:
                return RDBStorage(normalized_url(url))
            except ImportError as exc:
                raise ConfigError(f"--storage {_redacted(url)!r}: {' '.join(str(exc).split())}; pip install "
                                  "'impc-bench[cluster]'") from None
            except (IntegrityError, ProgrammingError):
                # workers starting together on a new database race to create Optuna's tables; one wins
                if attempt == 4:
                    raise
                time.sleep(0.5 * (attempt + 1))
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    journal.parent.mkdir(parents=True, exist_ok=True)
    return JournalStorage(JournalFileBackend(str(journal)))


def create_or_load(name: str, storage: Any, directions: list[str], sampler: Any, budget: int, local: bool,
                   wait_s: float = CREATOR_WAIT_S, settings: dict[str, Any] | None = None) -> optuna.Study:
    """The study ``name``, created with ``budget`` waiting trials by whichever caller creates it first.
    ``local``: no other worker is live (a local run), so an existing study is brought to ``budget``
    (``adopt``); else (a cluster worker) it waits for the creator to have written the budget, and a
    different ``budget`` from the study's is refused. ``settings``: what every trial of the study is run
    with (episode length, scenario, batch, ...), recorded by the creator; a caller asking for other settings
    is refused (one line naming them), so one study never mixes trials of two protocols."""
    try:
        study = optuna.create_study(study_name=name, storage=storage, directions=directions, sampler=sampler)
    except optuna.exceptions.DuplicatedStudyError:
        study = optuna.load_study(study_name=name, storage=storage, sampler=sampler)
    else:
        if settings is not None:  # (before the budget: a worker that sees the budget sees the settings)
            study.set_user_attr(SETTINGS_ATTR, settings)
        for _ in range(budget):
            study.enqueue_trial({}, skip_if_exists=False)
        study.set_user_attr(BUDGET_ATTR, int(budget))
        return study
    check_settings(name, study, settings)
    if local:
        adopt(study, budget)
        return study
    deadline = time.monotonic() + wait_s
    while budget_of(study) is None:
        if time.monotonic() > deadline:
            raise ConfigError(f"study {name!r} has no budget after {wait_s:.0f} s (its creator died while writing "
                              "it, or the study predates the storage budget): run it once without --worker, or "
                              "start it anew with --fresh")
        time.sleep(0.5)
    if budget_of(study) != budget:
        raise ConfigError(f"--trials {budget} is not allowed for study {name!r}: it holds a budget of "
                          f"{budget_of(study)} (every worker of a study asks for the same)")
    return study


def check_settings(name: str, study: optuna.Study, settings: dict[str, Any] | None) -> None:
    """A ConfigError naming every setting in which ``settings`` differ from those the study recorded (a
    study of before this record has none: nothing to compare)."""
    recorded = study.user_attrs.get(SETTINGS_ATTR)
    if settings is None or recorded is None:
        return
    asked = json.loads(json.dumps(settings))  # (as the storage holds it: tuples as lists)
    changed = [key for key in sorted(set(recorded) | set(asked)) if recorded.get(key) != asked.get(key)]
    if changed:
        pairs = ", ".join(f"{key} {recorded.get(key)!r} (asked: {asked.get(key)!r})" for key in changed)
        raise ConfigError(f"study {name!r} was run with other settings: {pairs}; run it with the same settings, "
                          "or start it anew with --fresh")


def budget_of(study: optuna.Study) -> int | None:
    value = study.user_attrs.get(BUDGET_ATTR)
    return None if value is None else int(value)


def counted(study: optuna.Study) -> int:
    """Trials toward the budget: finished, or being run by a worker."""
    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING)))


def adopt(study: optuna.Study, budget: int) -> int:
    """Bring the study's waiting trials to ``budget`` minus what is complete or running (only where no
    other worker is live: a local run, or a study of the journal era without a budget). Returns how many
    it enqueued. A budget can grow this way; it never shrinks (finished trials stay)."""
    waiting = len(study.get_trials(deepcopy=False, states=(TrialState.WAITING,)))
    missing = budget - counted(study) - waiting
    for _ in range(max(0, missing)):
        study.enqueue_trial({}, skip_if_exists=False)
    study.set_user_attr(BUDGET_ATTR, int(max(budget, budget_of(study) or 0)))
    return max(0, missing)


def fail_running(study: optuna.Study, older_than_s: float | None = None) -> int:
    """Fail RUNNING trials (all of them, or those whose heartbeat is older than ``older_than_s``) and
    enqueue one replacement for each trial this call failed; returns how many."""
    now = time.time()
    failed = 0
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if older_than_s is not None:
            beat = trial.system_attrs.get(HEARTBEAT_ATTR)
            started = trial.datetime_start.timestamp() if trial.datetime_start else now
            if now - max(float(beat) if beat is not None else started, started) <= older_than_s:
                continue
        try:
            changed = study._storage.set_trial_state_values(trial._trial_id, state=TrialState.FAIL)
        except optuna.exceptions.UpdateFinishedTrialError:
            changed = False  # another worker failed or finished it first
        if changed:
            study.enqueue_trial({}, user_attrs={REPLACES_ATTR: trial.number}, skip_if_exists=False)
            failed += 1
    return failed


def fail_running_trial(study: optuna.Study, trial_id: int) -> None:
    """The worker's own trial, interrupted: FAIL at once (not counted) and one replacement enqueued, so no
    other worker has to wait for its heartbeat to go stale. A trial already finished is left as it is."""
    try:
        changed = study._storage.set_trial_state_values(trial_id, state=TrialState.FAIL)
    except optuna.exceptions.UpdateFinishedTrialError:
        changed = False
    if changed:
        number = study._storage.get_trial(trial_id).number
        study.enqueue_trial({}, user_attrs={REPLACES_ATTR: number}, skip_if_exists=False)


def claim(study: optuna.Study) -> int | None:
    """A waiting trial's id, now RUNNING and ours (the storage's atomic state change), or None."""
    storage = study._storage
    for trial in study.get_trials(deepcopy=False, states=(TrialState.WAITING,)):
        try:
            if storage.set_trial_state_values(trial._trial_id, state=TrialState.RUNNING):
                storage.set_trial_system_attr(trial._trial_id, HEARTBEAT_ATTR, time.time())
                storage.set_trial_system_attr(trial._trial_id, WORKER_ATTR, {  # who runs it (diagnosis, CI)
                    "host": socket.gethostname(), "pid": os.getpid(),
                    "slurm_task": os.environ.get("SLURM_ARRAY_TASK_ID")})
                return trial._trial_id
        except optuna.exceptions.UpdateFinishedTrialError:
            continue
    return None


def running(study: optuna.Study) -> int:
    return len(study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)))


class Heartbeat:
    """Records a running trial's heartbeat every ``interval_s`` from a background thread (``with``)."""

    def __init__(self, study: optuna.Study, trial_id: int, interval_s: float) -> None:
        self._storage, self._trial_id, self._interval = study._storage, trial_id, interval_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, daemon=True)

    def _beat(self) -> None:
        while not self._stop.wait(self._interval):
            try:
                self._storage.set_trial_system_attr(self._trial_id, HEARTBEAT_ATTR, time.time())
            except Exception:  # noqa: BLE001 - finished meanwhile, or a passing storage fault: the next beat tries
                pass

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
