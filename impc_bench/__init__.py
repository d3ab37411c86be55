"""impc-bench: a MuJoCo benchmark of IMPC, TDC and TSMC (Wang et al., IEEE TCST 2022).

The public interface (docs/controllers.md): ``simulate`` (run an episode, get its data back),
``Controller`` (the base class of every controller), ``ReferenceTable`` (what a controller reads),
``check_controller`` (the contract, executable), ``ConfigError`` (bad settings).
"""

import sys

if sys.orig_argv[sys.orig_argv.index("-m") + 1:][:1] == ["impc_bench"] if "-m" in sys.orig_argv else False:
    # ``python -m impc_bench``: the command line's own process (never a notebook's or a script's import)
    from impc_bench.util._early import early_start

    early_start()

from typing import Any  # noqa: E402

__version__ = "0.1.0"
__all__ = ["simulate", "SimulationResult", "Controller", "ReferenceTable", "check_controller", "ConfigError",
           "STATUS_OK", "STATUS_FALLBACK"]

_EXPORTS = {
    "simulate": "impc_bench.api", "SimulationResult": "impc_bench.api",
    "Controller": "impc_bench.controllers.base", "STATUS_OK": "impc_bench.controllers.base",
    "STATUS_FALLBACK": "impc_bench.controllers.base", "ReferenceTable": "impc_bench.sim.reference",
    "check_controller": "impc_bench.testing", "ConfigError": "impc_bench.config",
}


def __getattr__(name: str) -> Any:  # imported on first use: `import impc_bench` stays light
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'impc_bench' has no attribute {name!r}")
