"""Ctrl-C (SIGINT) and SIGTERM (what Slurm preemption, a time limit and ``docker stop`` send) as one
exception, ``Interrupted``, so that every layer handles both the same way: the episode loop stops and
keeps what it recorded, the CLI writes a valid summary.json (``completed: false``) and exits 130 / 143.

``install()`` is called by the CLI only. Without it (a notebook, a script) a plain KeyboardInterrupt
stays what Python makes of Ctrl-C. With it, a KeyboardInterrupt that no signal caused was raised by
user code (a controller), and the episode loop records it as that run's failure instead.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

_state: dict[str, Any] = {"installed": False, "signal": None}

#: how long a sweep's parent waits for its running jobs to write their records after passing a signal on
FORWARD_WAIT_S = 60.0
#: signals after the first are held back while the record is written; one arriving this long (s) after the first,
#: and then another, stop the process at once (a record that takes this long to write is stuck)
ESCAPE_AFTER_S = 10.0


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    def __reduce__(self) -> tuple[type, tuple[int]]:
        # pickled by a pool worker back to the sweep's parent: an unpicklable one breaks the pool (loky kills
        # every other worker, records unwritten)
        return (Interrupted, (self.signum,))


def _handler(signum: int, frame: object) -> None:
    if _state.get("unwinding"):  # a signal after the first: the records are being written, it waits
        now = time.monotonic()
        since = _state.setdefault("unwinding_since", now)
        # a burst of signals (kill twice, a supervisor's repeats) waits for the record; only a user who insists
        # after the record had ESCAPE_AFTER_S to be written stops the process at once (docs/cli.md)
        _state["extra"] = _state.get("extra", 0) + (1 if now - since >= ESCAPE_AFTER_S else 0)
        if _state["extra"] >= 2:  # the third, late enough: the user insists, stop at once
            print("impc_bench: stopped at once (a third signal); a record being written may be incomplete",
                  file=sys.stderr)
            sys.stderr.flush()
            os._exit(exit_code(signum))
        return
    _state["signal"] = signum
    if _state.get("starting"):  # the CLI's start: nothing was run, nothing is left to record (``starting``)
        print(f"impc_bench: interrupted ({signal.Signals(signum).name}) while starting; nothing was run",
              file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        cleanup = _state.get("starting_cleanup")
        if cleanup is not None:
            with contextlib.suppress(Exception):
                cleanup()
        os._exit(exit_code(signum))
    if _state.get("holding"):  # inside held(): noted, raised (or acted on) when the block ends
        _state["held"] = signum
        _state["unwinding"] = not _state.get("forwarding")  # the caller stops: later signals wait for the record
        _state["unwinding_since"] = time.monotonic()
        return
    if _state.get("finished"):  # every record is written; only the interpreter's shutdown is left
        print(f"impc_bench: interrupted ({signal.Signals(signum).name}) after every record was written",
              file=sys.stderr)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(exit_code(signum))
    forwarder = _state.pop("forwarder", None)
    if forwarder is not None:  # a sweep's parent: its jobs write their records before it stops
        _state["holding"] = True  # a second signal meanwhile is noted, not raised inside the wait
        _state["forwarding"] = True
        try:
            forwarder(signum)
        except Exception as exc:  # the parent still stops; the jobs' own handlers still ran
            print(f"impc_bench: passing the signal on to the sweep's jobs failed: {exc}", file=sys.stderr)
        finally:
            _state["holding"] = False
            _state["forwarding"] = False
            _state["held"] = None
    _state["unwinding"] = True  # from now on a second signal is held back while the records are written
    _state["unwinding_since"] = time.monotonic()
    raise Interrupted(signum)


def install() -> tuple[Any, Any]:
    """SIGINT and SIGTERM raise ``Interrupted`` from now on (in the main thread); returns the handlers
    it replaced."""
    previous = signal.signal(signal.SIGINT, _handler), signal.signal(signal.SIGTERM, _handler)
    _state["signal"] = None  # (a notebook's earlier call may have seen one)
    _state["installed"] = True
    _state["finished"] = False
    _state["unwinding"] = False
    _state.pop("unwinding_since", None)
    _state["extra"] = 0
    _state["pid"] = os.getpid()
    return previous


def starting(cleanup: Callable[[], None] | None = None) -> None:
    """The command line's start (its imports, the overrides' checks, Hydra's composition): a signal now ends
    the process at once with one line and 130 / 143, after ``cleanup`` (the folder claims). Nothing was run,
    so there is nothing to record, and an exception raised into a library's import or its composition would
    come out as that library's error (an ImportError of a half-initialised extension, OmegaConf's wrapping),
    a traceback instead of the line (seen in CI). ``started`` ends this phase, before the first record."""
    _state["starting"] = True
    if cleanup is not None:
        _state["starting_cleanup"] = cleanup


def started() -> None:
    """The first run or sweep begins: from now on a signal raises ``Interrupted`` and the records are kept."""
    _state["starting"] = False
    _state.pop("starting_cleanup", None)


def hold_job_setup(sweep: bool = False) -> None:
    """Hydra is about to make a job's folder and write its .hydra/ and log, in this process (a run, or a
    sweep's in-process launcher): a signal now is held (``release_job_setup`` hands it to the job, which
    writes its record), so that no folder is left with .hydra/ and no summary.json. ``sweep``: held again
    between the jobs (``hold_between_jobs``)."""
    _state["holding"] = True
    _state["setup_hold"] = True
    _state["setup_hold_sweep"] = sweep


def release_job_setup() -> int | None:
    """The job's task begins: signals raise again; returns one that arrived during the setup (consumed)."""
    if not _state.get("setup_hold"):
        return None
    _state["holding"] = False
    _state["setup_hold"] = False
    signum, _state["held"] = _state.get("held"), None
    return signum  # type: ignore[no-any-return]


def hold_between_jobs() -> None:
    """A job of an in-process sweep ended with its record: hold signals again until the next job's task
    begins (or the sweep ends, ``end_job_holds``)."""
    if _state.get("setup_hold_sweep") and _state.get("signal") is None:
        _state["holding"] = True
        _state["setup_hold"] = True


def end_job_holds() -> None:
    """The run or sweep ended: a signal held since its last job stays what ``received()`` reports (the CLI
    exits 130 / 143 after its report)."""
    release_job_setup()
    _state["setup_hold_sweep"] = False


def raise_on_sigterm() -> None:
    """SIGTERM raises ``Interrupted`` in this process (a forked worker, whatever its parent installed)."""
    signal.signal(signal.SIGTERM, _handler)


def installed() -> bool:
    return bool(_state["installed"])


def installed_here() -> bool:
    """Whether ``install`` ran in this process (a forked child inherits the flag, not the need)."""
    return bool(_state["installed"]) and _state.get("pid") == os.getpid()


def uninstall(previous: tuple[Any, Any]) -> None:
    """Put back the handlers ``install`` returned (a sweep's worker between its jobs)."""
    signal.signal(signal.SIGINT, previous[0])
    signal.signal(signal.SIGTERM, previous[1])
    _state["installed"] = False


def finished() -> None:
    """Every record is written: a signal from now on (while a pool joins its threads, during the
    interpreter's shutdown) exits at once with 130 / 143 and one line, instead of a traceback, exit 0 or
    death by the signal. Python puts SIG_DFL back for handlers of its own as it finalises: the last
    exit hook ignores both signals instead, so that the last milliseconds cannot kill the process."""
    _state["finished"] = True


def exit_now(code: int | str | None) -> None:
    """End a command-line process: its exit hooks (logging's flush, a pool's shutdown) with a late
    signal still handled (``finished``), then ``os._exit`` without the interpreter's teardown, in which
    Python puts SIG_DFL back and a signal would kill the process (or be lost). For the console script and
    ``python -m impc_bench`` only, never in a process that goes on (a notebook, pytest)."""
    import atexit

    if isinstance(code, str):  # sys.exit("message"): Python prints it and exits 1
        print(code, file=sys.stderr)
        code = 1
    import threading

    finished()
    # what the interpreter's finalisation does first, in its order: join the threads and run their exit
    # hooks (a pool's shutdown, loky's is one), then the atexit hooks; only its teardown is skipped
    threading._shutdown()  # type: ignore[attr-defined]
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(int(code or 0))


def set_forwarder(forwarder: Callable[[int], None] | None) -> None:
    """What a sweep's parent does with a signal before it raises ``Interrupted``: pass it on to the
    running jobs and wait while they write their records (``forward_to_children``, or scancel)."""
    _state["forwarder"] = forwarder


def forget() -> None:
    """Clear the received signal (an API call that handled one hands it back to its caller)."""
    _state["signal"] = None
    _state["held"] = None
    _state["unwinding"] = False
    _state.pop("unwinding_since", None)
    _state["extra"] = 0


def received() -> int | None:
    """The signal that interrupted this process, if one did."""
    return _state["signal"]  # type: ignore[return-value]


def exit_code(signum: int | None = None) -> int:
    """The shell's convention: 128 + the signal's number (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum if signum is not None else (received() or signal.SIGINT))


def by_signal(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt came from a signal (not raised by user code). Without ``install``
    every KeyboardInterrupt counts as Ctrl-C."""
    return isinstance(exc, Interrupted) or not installed()


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back while the block runs (the last file of an interrupted run is written
    whole); a signal that arrived meanwhile is raised when it ends."""
    with held() as caught:
        yield
    if caught.signum is not None:
        raise Interrupted(caught.signum)


class Held:
    """What ``held()`` caught: the signal that arrived while the block ran (consumed), or None."""

    signum: int | None = None


@contextlib.contextmanager
def held() -> Iterator[Held]:
    """Hold SIGINT and SIGTERM back while the block runs (a chunk or a record is written whole), then
    report one that arrived meanwhile instead of raising: the caller reads ``.signum`` and stops cleanly
    (the signal is also what ``received()`` reports). With ``install`` the handler itself notes the signal
    (also one whose Python-level handler was already pending when the block began); without it (a
    notebook, a script) the signals are blocked in the main thread and consumed at the end."""
    import threading

    caught = Held()
    if threading.current_thread() is not threading.main_thread():
        # signals reach the main thread only, so nothing here can be cut by one; a signal the process received
        # (the batch engine's threads, sim/batch.py) is reported so that the caller stops as the main thread does
        # (and _state["holding"], the main thread's, is not touched from two threads at once)
        try:
            yield caught
        finally:
            caught.signum = received()
        return
    if installed():
        outer = bool(_state.get("holding"))
        _state["holding"] = True
        try:
            yield caught
        finally:
            _state["holding"] = outer
            if not outer and _state.get("held") is not None:
                caught.signum, _state["held"] = _state["held"], None  # type: ignore[assignment]
        return
    mask = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, mask)
    try:
        yield caught
    finally:
        pending = signal.sigpending() & mask
        for _ in pending:
            caught.signum = signal.sigwait(mask)
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def process_start(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks since boot, /proc/<pid>/stat field 22), or None: with the pid
    it names one process for good (a pid is reused, a pid and its start time are not)."""
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def holder_alive(pid: int, start: int | None) -> bool:
    """Whether the process that wrote a claim or marker (``pid``, and its ``start`` time when recorded) still runs:
    a live process with another start time is another process that reuses the pid; without a recorded start
    time the live process must be one of ours (its command line names impc_bench)."""
    if not process_alive(pid):
        return False
    if start is not None:
        return process_start(pid) == start
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
    except OSError:
        return False
    return b"impc" in command


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, exited but not yet reaped, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")


#: a sweep job's marker in its run folder while it runs in a pool worker (its pid): what the parent waits on
RUNNING_MARKER = ".impc-running"


def ignore_in_pool_worker() -> None:
    """A pool worker's initializer: SIGINT and SIGTERM ignored until a job installs its handlers (app.py).
    Ctrl-C at a terminal reaches every process of the group; an idle worker that died of it would make the
    pool kill the busy ones before they write their records."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def ignore_signals_in_joblib_workers() -> None:
    """Give joblib's loky pool (Hydra's joblib launcher makes it, with no initializer option)
    ``ignore_in_pool_worker`` as its workers' initializer."""
    import joblib._parallel_backends as backends
    import joblib.executor as executor

    original = executor.get_memmapping_executor
    if getattr(original, "_impc_wrapped", False):
        return

    def with_initializer(n_jobs: int, **kwargs: Any) -> Any:
        if kwargs.get("initializer") is None:
            kwargs["initializer"] = ignore_in_pool_worker
        return original(n_jobs, **kwargs)

    with_initializer._impc_wrapped = True  # type: ignore[attr-defined]
    executor.get_memmapping_executor = with_initializer
    backends.get_memmapping_executor = with_initializer


#: in a sweep folder once its parent was stopped: a job that starts after it does not run
STOPPING_MARKER = ".impc-stopping"


def forward_to_children(signum: int, sweep_dir: Path, wait_s: float = FORWARD_WAIT_S) -> None:
    """SIGTERM to every running job of the sweep (the pids in its ``RUNNING_MARKER`` files: a pool worker
    between jobs is left alone, since its death would make the pool kill the others), also to one that
    starts meanwhile; wait until none runs or ``wait_s`` passed. SIGTERM whatever came here: a job ends
    on both alike."""
    sweep_dir = Path(sweep_dir)
    with contextlib.suppress(OSError):
        (sweep_dir / STOPPING_MARKER).write_text(str(signum))
    signalled: set[int] = set()
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        running = {pid for pid in map(_marker_pid, sweep_dir.glob(f"*/{RUNNING_MARKER}")) if process_alive(pid)}
        if not running:
            return
        for pid in running - signalled:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGTERM)
            signalled.add(pid)
        time.sleep(0.05)


def set_sweep_folder(folder: Path | None) -> None:
    """The folder of the pool sweep this process runs (the CLI records its unstarted jobs when it is stopped)."""
    _state["sweep_folder"] = folder


def sweep_folder() -> Path | None:
    return _state.get("sweep_folder")  # type: ignore[return-value]


def marker_pid(marker: Path) -> int:
    """The pid a running marker holds (0 when it holds none)."""
    return _marker_pid(marker)


def _marker_pid(marker: Path) -> int:
    try:
        return int(marker.read_text().strip() or 0)
    except (OSError, ValueError):
        return 0
