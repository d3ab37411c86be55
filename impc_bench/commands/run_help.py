"""``python -m impc_bench --help`` without starting Hydra (Hydra's own help composes the whole configuration
first: about 2 s on this machine). Only the standard library and the schema's dataclasses are read here.

With overrides beside ``--help`` (``scenario=3 --help``) Hydra's help runs as before: it shows the
configuration those overrides compose. ``--hydra-help`` and ``--cfg job`` are Hydra's.
"""

from __future__ import annotations

import dataclasses

from impc_bench.util.paths import CONF_DIR

HELP_FLAGS = ("--help", "-h")

#: config groups that are read by commands, not chosen on the run's command line (study/compose.NOT_SELECTABLE)
_NOT_GROUPS = ("presets", "protocol", "search")

EXAMPLES = """\
  python -m impc_bench                                  Scenario 1: IMPC, TDC, TSMC, 30 s each
  python -m impc_bench scenario=3 horizon=12            Scenario 3 with N = 12
  python -m impc_bench controller=tdc duration=5        one controller
  python -m impc_bench tuning=tuned                     every controller at its equal-budget tuned preset
  python -m impc_bench robot=panda7 scenario=3          another arm
  python -m impc_bench -m controller=tdc,tsmc ts=0.001,0.005            a sweep
  python -m impc_bench -m hydra/launcher=joblib hydra.launcher.n_jobs=2 seed=0,1   a parallel sweep"""


def group_options() -> dict[str, list[str]]:
    """Every config group of conf/ a run chooses from, with its options (the files' names)."""
    groups = {}
    for folder in sorted(p for p in CONF_DIR.iterdir() if p.is_dir() and p.name not in _NOT_GROUPS):
        options = sorted(p.stem for p in folder.glob("*.yaml"))
        if options:
            groups[folder.name] = options
    return groups


def help_text() -> str:
    from impc_bench.config.schema import Config

    groups = group_options()
    width = max(map(len, groups))
    sections = sorted(f.name for f in dataclasses.fields(Config) if f.default_factory is not dataclasses.MISSING)
    plain = [f"{f.name}={f.default}" for f in dataclasses.fields(Config)
             if f.default is not dataclasses.MISSING and f.default is not None and f.name != "preset"]
    lines = ["usage: python -m impc_bench [group=option] [key=value ...] [-m]     (the same: impc-bench run ...)",
             "", "One experiment, or a sweep with -m (Hydra). Every key is checked before anything runs: a bad one "
             "is one line naming it, exit 2.", "", "examples:", EXAMPLES, "",
             "config groups (group=option):"]
    lines += [f"  {name:<{width}}  {', '.join(options)}" + (", or an installed plugin's name (entry point)"
                                                           if name == "controller" else "")
              for name, options in groups.items()]
    lines += ["", f"keys (defaults): {', '.join(plain)}",
              f"sections (section.key=value): {', '.join(s for s in sections if s != 'scenario')}",
              "  every key, its meaning and default: docs/cli.md", "",
              "  --cfg job       print the composed configuration (with your overrides) and exit",
              "  --hydra-help    Hydra's own flags (launchers, sweepers, run folders)",
              "  impc-bench --help   the other commands: reproduce, tune, benchmark, robustness, regress, ..."]
    return "\n".join(lines)


def wants_fast_help(argv: list[str]) -> bool:
    """Whether ``argv`` asks for the help and nothing else (no overrides to compose)."""
    return len(argv) == 1 and argv[0] in HELP_FLAGS
