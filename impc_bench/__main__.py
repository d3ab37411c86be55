import sys

from impc_bench.util import interrupts

interrupts.install()  # first: a Ctrl-C while the CLI's imports load is one line too
interrupts.starting()  # until the first run begins: a signal ends the process at once (nothing was run)
if __name__ == "__main__":
    from impc_bench.commands.run_help import help_text, wants_fast_help

    if wants_fast_help(sys.argv[1:]):  # without Hydra's start (commands/run_help.py)
        print(help_text())
        interrupts.exit_now(0)
try:
    from impc_bench.app import cli
except (KeyboardInterrupt, ImportError) as exc:
    # a signal inside an extension module's initialisation (mujoco's) surfaces as its ImportError
    if not isinstance(exc, KeyboardInterrupt) and interrupts.received() is None:
        raise
    print("impc_bench: interrupted while starting; nothing was run", file=sys.stderr)
    sys.stderr.flush()
    # nothing was run, so no hook has anything to write: ended at once, without the interpreter's teardown and
    # exit hooks, in which a module whose import the signal cut short can still run (a CI dry run printed a
    # traceback there, an EOFError from code of a half-imported module)
    import os

    os._exit(interrupts.exit_code(getattr(exc, "signum", None) or interrupts.received()))

if __name__ == "__main__":
    try:
        cli()
        code: int | str | None = 0
    except SystemExit as exc:
        code = exc.code
    interrupts.exit_now(code)  # without the interpreter's teardown: a late signal is still 130 / 143
