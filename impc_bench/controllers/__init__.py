"""Controller registry: one module per controller behind the ``Controller`` interface."""

from __future__ import annotations

from typing import Any

from impc_bench.config import RunSpec
from impc_bench.controllers.base import STATUS_FALLBACK, STATUS_OK, Controller
from impc_bench.controllers.impc import IMPC
from impc_bench.controllers.tdc import TDC
from impc_bench.controllers.tsmc import TSMC

CONTROLLERS: dict[str, type[Controller]] = {cls.name: cls for cls in (IMPC, TDC, TSMC)}


def build_controller(cfg: Any, spec: RunSpec, n_joints: int = 3) -> Controller:
    """The controller of ``spec``, with its parameters from the top-level key of its name."""
    cls = CONTROLLERS[spec.controller]
    return cls(getattr(cfg, spec.controller), spec.ts, spec.horizon, spec.limits, n_joints)


__all__ = ["CONTROLLERS", "Controller", "STATUS_OK", "STATUS_FALLBACK", "build_controller"]
