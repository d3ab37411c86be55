"""What a command-line process of impc-bench does before anything else is imported."""

from __future__ import annotations

import os
import signal


def _stop_at_once(signum: int, frame: object) -> None:
    os.write(2, f"impc_bench: interrupted ({signal.Signals(signum).name}) while starting; nothing was run\n"
             .encode())
    os._exit(128 + signum)


def early_start() -> None:
    """A signal while the package itself loads (before util/interrupts.py takes over in ``__main__``) ends the
    process with one line and 130 / 143, not Python's KeyboardInterrupt traceback; and MuJoCo's OpenGL
    bindings are not loaded. impc-bench never renders, and ``import mujoco`` would otherwise load glfw,
    which starts a Python child process to read its version: a Ctrl-C reaches that child too (the same
    process group), and it printed a BrokenPipeError traceback after the parent had ended (seen in a stress
    run). A ``MUJOCO_GL`` the user set is kept."""
    os.environ.setdefault("MUJOCO_GL", "disable")
    signal.signal(signal.SIGINT, _stop_at_once)
    signal.signal(signal.SIGTERM, _stop_at_once)
