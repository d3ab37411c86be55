"""QP backend registry: native persistent backends plus every solver qpsolvers finds."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from functools import partial

from impc_bench.qp.base import SETTINGS_SOLVERS, QPBackend

NATIVE = {"daqp": ("daqp", "impc_bench.qp.daqp_backend", "DAQPBackend"),
          "proxsuite": ("proxsuite", "impc_bench.qp.proxsuite_backend", "ProxSuiteBackend")}
QPSOLVERS_PREFIX = "qpsolvers_"


def _import_whole(name: str):
    """Import a module whose import initialises native extensions (qpsolvers loads ProxSuite's nanobind module):
    a Ctrl-C or SIGTERM meanwhile is held back and raised after it (raised inside a nanobind module's
    initialisation it aborts the process, SIGABRT, no record)."""
    from impc_bench.util import interrupts

    with interrupts.deferred():
        return importlib.import_module(name)


def _qpsolvers_names() -> list[str]:
    if importlib.util.find_spec("qpsolvers") is None:
        return []
    return sorted(_import_whole("qpsolvers").available_solvers)


def reads_settings(name: str) -> bool:
    """Whether ``impc.solver=name`` is given ``impc.tolerance`` and ``impc.max_iterations``: the native backends
    and the qpsolvers solvers whose settings qpsolvers_backend.py names (quadprog, say, takes none)."""
    solver = name[len(QPSOLVERS_PREFIX):] if name.startswith(QPSOLVERS_PREFIX) else name
    return (name in NATIVE) or solver in SETTINGS_SOLVERS


def available_solvers() -> list[str]:
    """Names accepted by ``impc.solver``: native backends, qpsolvers' solvers (plain where the name
    is free, and always as ``qpsolvers_<name>``)."""
    names = [n for n, (module, _, _) in NATIVE.items() if importlib.util.find_spec(module) is not None]
    for solver in _qpsolvers_names():
        if solver not in NATIVE:
            names.append(solver)
        names.append(QPSOLVERS_PREFIX + solver)
    return names


def backend_factory(name: str) -> Callable[..., QPBackend]:
    if name in NATIVE:
        _, module, cls = NATIVE[name]
        return getattr(_import_whole(module), cls)
    solver = name[len(QPSOLVERS_PREFIX):] if name.startswith(QPSOLVERS_PREFIX) else name
    if solver not in _qpsolvers_names():
        raise ValueError(f"impc.solver={name!r} is not allowed: expected one of {available_solvers()}")
    from impc_bench.qp.qpsolvers_backend import QPSolversBackend

    return partial(QPSolversBackend, solver=solver)


__all__ = ["QPBackend", "available_solvers", "backend_factory"]
