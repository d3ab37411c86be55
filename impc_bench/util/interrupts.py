"""Ctrl-C (SIGINT) and SIGTERM (what Slurm preemption, a time limit and ``docker stop`` send) as one
exception, ``Interrupted``, so that every layer handles both the same way: the episode loop stops and
keeps what it recorded, the CLI writes a valid summary.json (``completed: false``) and exits 130 / 143.

``install()`` is called by the CLI only. Without it (a notebook, a script) a plain KeyboardInterrupt
stays what Python makes of Ctrl-C. With it, a KeyboardInterrupt that no signal caused was raised by
user code (a controller), and the episode loop records it as that run's failure instead.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator

_state: dict[str, int | bool | None] = {"installed": False, "signal": None}


class Interrupted(KeyboardInterrupt):
    """A SIGINT or SIGTERM arrived; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _handler(signum: int, frame: object) -> None:
    _state["signal"] = signum
    if _state.get("holding"):  # inside held(): noted, raised (or acted on) when the block ends
        _state["held"] = signum
        return
    raise Interrupted(signum)


def install() -> None:
    """SIGINT and SIGTERM raise ``Interrupted`` from now on (in the main thread)."""
    signal.signal(signal.SIGINT, _handler)
    signal.signal(signal.SIGTERM, _handler)
    _state["installed"] = True


def installed() -> bool:
    return bool(_state["installed"])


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
    if threading.current_thread() is not threading.main_thread():
        yield caught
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
