import sys

from impc_bench.util import interrupts

interrupts.install()  # first: a Ctrl-C while the CLI's imports load is one line too
try:
    from impc_bench.app import cli
except (KeyboardInterrupt, ImportError) as exc:
    # a signal inside an extension module's initialisation (mujoco's) surfaces as its ImportError
    if not isinstance(exc, KeyboardInterrupt) and interrupts.received() is None:
        raise
    print("impc_bench: interrupted while starting; nothing was run", file=sys.stderr)
    sys.exit(interrupts.exit_code(getattr(exc, "signum", None) or interrupts.received()))

if __name__ == "__main__":
    try:
        cli()
        code: int | str | None = 0
    except SystemExit as exc:
        code = exc.code
    interrupts.exit_now(code)  # without the interpreter's teardown: a late signal is still 130 / 143
