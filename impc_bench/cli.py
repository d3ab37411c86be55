"""``impc-bench``: one command, subcommands over the same library (the way Optuna's CLI is built).

    impc-bench run [overrides]             one run or a sweep (the Hydra CLI; ``python -m impc_bench`` is the same)
    impc-bench reproduce [--quick]         Table II, Figs. 3-15, REPORT.md under ./results
    impc-bench tune / benchmark / robustness / aggregate / regress / ...

Every subcommand writes under the current folder by default (``./results``, ``./outputs``) and can
import a controller module from it (``plugin:module:Class``), as ``python -m impc_bench`` can. Each
subcommand is imported only when it is called, so ``impc-bench --help`` stays fast.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

#: name -> (module, one-line description); the module's ``main(argv) -> int``
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("impc_bench.app", "one run or a Hydra sweep: impc-bench run scenario=3 horizon=12 (docs/cli.md)"),
    "reproduce": ("impc_bench.commands.reproduce", "Table II, Figs. 3-15, REPORT.md (docs/results.md)"),
    "tune": ("impc_bench.commands.tune", "equal-budget tuning with Optuna, presets, Pareto fronts (docs/tuning.md)"),
    "benchmark": ("impc_bench.commands.benchmark", "the held-out benchmark protocol (docs/benchmark.md)"),
    "robustness": ("impc_bench.commands.robustness", "noise, delay, plant spread, disturbances (docs/robustness.md)"),
    "aggregate": ("impc_bench.study.aggregate", "one CSV of many runs' summaries"),
    "regress": ("impc_bench.study.regress", "check runs against conf/regression.yaml (docs/results.md)"),
    "tune-gbar": ("impc_bench.commands.tune_gbar", "the paper's gbar procedure, automated"),
    "ctc-reference": ("impc_bench.commands.ctc_reference", "computed torque beside the paper's controllers"),
    "noise-diagnosis": ("impc_bench.commands.noise_diagnosis", "where encoder noise enters each controller"),
    "check-integrator": ("impc_bench.commands.check_integrator", "integrator and time step against a fine reference"),
    "convergence": ("impc_bench.commands.convergence", "every Table II quantity over physics steps and friction "
                    "regularisations (docs/model.md)"),
    "sensitivity": ("impc_bench.commands.sensitivity", "Morris screening of the plant space: what decides the numbers"),
    "elastic-check": ("impc_bench.commands.elastic_check", "the elastic arm with x1000 gear stiffness against the "
                      "rigid arm (docs/model.md)"),
    "calibrate": ("impc_bench.commands.calibrate", "fit a labelled calibrated arm to Table II's TDC and IMPC rows"),
    "bench-latency": ("impc_bench.commands.bench_latency", "controller step times and throughput (docs/speed.md)"),
    "bench-engine": ("impc_bench.commands.bench_engine", "batch engine throughput against the physics-only rollout "
                     "(docs/speed.md)"),
    "bench-timing": ("impc_bench.commands.bench_timing", "controller CPU time (timing=measured) with and without a "
                     "concurrent load (docs/speed.md)"),
    "soak": ("impc_bench.commands.soak", "long episodes: memory and output size stay bounded"),
}


def usage() -> str:
    width = max(map(len, SUBCOMMANDS))
    lines = ["usage: impc-bench <command> [options]   (impc-bench <command> --help for its options)", "",
             "commands:"]
    lines += [f"  {name:<{width}}  {text}" for name, (_, text) in SUBCOMMANDS.items()]
    return "\n".join(lines)


def current_folder_importable() -> None:
    """A console script's ``sys.path`` starts with its bin folder, not the current one; put the current
    folder first, as ``python -m`` does, so that ``plugin:my_module:MyController`` is found there."""
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)


def _run(argv: list[str]) -> int:
    """The Hydra CLI reads ``sys.argv``: hand it the overrides as ``python -m impc_bench`` would get them."""
    from impc_bench.util import interrupts

    interrupts.install()
    interrupts.starting()  # until the first run begins: a signal ends the process at once (nothing was run)
    from impc_bench.commands.run_help import help_text, wants_fast_help

    if wants_fast_help(argv):  # without Hydra's start (commands/run_help.py)
        print(help_text())
        return 0
    sys.argv = [sys.argv[0], *argv]
    try:
        from impc_bench.app import cli
    except ImportError:  # a signal inside an extension module's initialisation surfaces as its ImportError
        if interrupts.received() is None:
            raise
        raise interrupts.Interrupted(interrupts.received()) from None
    cli()
    return 0


def command(name: str) -> Callable[[list[str]], int]:
    if name == "run":
        return _run
    import importlib

    return importlib.import_module(SUBCOMMANDS[name][0]).main


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in SUBCOMMANDS:
        print(f"impc-bench: error: command {name!r} is not allowed: expected one of {', '.join(SUBCOMMANDS)}",
              file=sys.stderr)
        return 2
    current_folder_importable()
    from impc_bench.util import interrupts

    interrupts.install()  # SIGTERM as Ctrl-C: each subcommand stops its workers and keeps what it recorded
    from impc_bench.config import ConfigError

    try:
        if name != "run":
            check_output_flags(rest)
        code = command(name)(rest)
    except KeyboardInterrupt as exc:  # a subcommand without its own handler: one line, the shell's code
        code = interrupted(name, getattr(exc, "signum", None))
    except ConfigError as exc:
        print(f"impc-bench {name}: error: {exc}", file=sys.stderr)
        code = 2
    except SystemExit as exc:  # argparse's one-line error (util/arguments.py), a command's own exit
        if isinstance(exc.code, str):
            print(exc.code, file=sys.stderr)
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except Exception:
        if interrupts.received() is None:
            raise
        code = interrupted(name)  # a library turned the signal into its own error (OmegaConf wraps it)
    if code == 0 and interrupts.received() is not None:  # the signal came after the work was done
        code = interrupted(name)
    return int(code or 0)


def interrupted(name: str, signum: int | None = None) -> int:
    from impc_bench.util import interrupts

    code = interrupts.exit_code(signum)
    print(f"impc-bench {name}: interrupted ({'SIGTERM' if code == 143 else 'SIGINT'})", file=sys.stderr)
    return code


#: flags of the subcommands that name where they write (a folder, or a file for -o/--output/--stats)
OUTPUT_FLAGS = {"--results": False, "--runs-dir": False, "--preset-dir": False, "--output": True, "-o": True,
                "--stats": True}


def check_output_flags(rest: list[str]) -> None:
    """ConfigError (one line) when a folder or file a subcommand would write cannot be made: a file in the
    way, an ancestor that is not a writable folder. Checked before any work, not after it."""
    import tempfile
    from pathlib import Path

    from impc_bench.config import ConfigError

    for i, word in enumerate(rest):
        flag, _, value = word.partition("=")
        if flag not in OUTPUT_FLAGS:
            continue
        value = value or (rest[i + 1] if i + 1 < len(rest) else "")
        if not value or value.startswith("-"):
            continue
        from impc_bench.util.files import path_problem

        too_long = path_problem(value)
        if too_long:
            raise ConfigError(f"{flag} {value[:60]}... is not allowed: {too_long}")
        target = Path(value)
        probe = target.parent if OUTPUT_FLAGS[flag] else target
        if OUTPUT_FLAGS[flag] and target.is_dir():
            raise ConfigError(f"{flag} {value} is not allowed: expected a file name, not a folder")
        while not probe.exists() and probe != probe.parent:
            probe = probe.parent
        if not probe.is_dir():
            raise ConfigError(f"{flag} {value} is not allowed: {probe} is a file, expected a folder")
        try:  # a real attempt: root passes os.access where the file system says no (/proc)
            tempfile.TemporaryFile(dir=probe).close()
        except OSError as exc:
            raise ConfigError(f"{flag} {value} is not allowed: {probe} cannot be written ({exc.strerror or exc})") \
                from None


def entry() -> None:
    """The ``impc-bench`` console script: ``main``, then the process ends without the interpreter's
    teardown (util/interrupts.exit_now), so that a signal in its last moments is still 130 / 143."""
    from impc_bench.util import interrupts
    from impc_bench.util._early import early_start

    early_start()  # (a signal before main installs its handling: one line; MuJoCo's OpenGL bindings not loaded)
    try:
        code: int | str | None = main()
    except SystemExit as exc:
        code = exc.code
    interrupts.exit_now(code)


if __name__ == "__main__":
    entry()
