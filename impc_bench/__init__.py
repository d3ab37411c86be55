"""impc-bench: a MuJoCo benchmark of IMPC, TDC and TSMC (Wang et al., IEEE TCST 2022).

The public interface (docs/controllers.md): ``simulate`` (run an episode, get its data back),
``Controller`` (the base class of every controller), ``ReferenceTable`` (what a controller reads),
``check_controller`` (the contract, executable), ``ConfigError`` (bad settings).
"""

from typing import Any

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
