"""Controllers behind one interface (``base.Controller``): TDC, TSMC, IMPC (with its math, ``impc_math``)
and the registry (``registry``: built-ins, entry-point plugins, ad hoc classes).

Layer: imports sim (reference table, status codes), qp, config and util; never study or results.
"""

from impc_bench.controllers.base import STATUS_FALLBACK, STATUS_OK, Controller
from impc_bench.controllers.impc import IMPC
from impc_bench.controllers.registry import (
    CONTROLLERS,
    available,
    build_controller,
    class_path,
    controller_class,
    controller_params,
    entry_points,
    load_class,
    register_class,
)
from impc_bench.controllers.tdc import TDC
from impc_bench.controllers.tsmc import TSMC

__all__ = ["CONTROLLERS", "Controller", "IMPC", "STATUS_FALLBACK", "STATUS_OK", "TDC", "TSMC", "available",
           "build_controller", "class_path", "controller_class", "controller_params", "display_name", "entry_points",
           "load_class",
           "register_class"]
