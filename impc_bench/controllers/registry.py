"""Controller registry: one module per controller behind the ``Controller`` interface.

Three sources, one lookup (``controller_class``):
- the built-ins (``CONTROLLERS``: impc, tdc, tsmc, ctc);
- installed packages that declare an entry point in the group ``impc_bench.controllers``
  (``name = "my_pkg.module:MyController"``): ``controller=name``, parameters under ``name.*``;
- ad hoc, ``controller=plugin plugin.cls=my_module:MyController plugin.params.kp=100``: any class on
  the Python path, its parameters a free mapping (``plugin.params``); or a class object handed to
  ``impc_bench.simulate`` (``register_class``).
The contract every controller follows is written down in docs/controllers.md and checked by
``impc_bench.testing.check_controller``.
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from importlib import metadata
from typing import Any

from impc_bench.config import ConfigError, RunSpec
from impc_bench.controllers.base import Controller, PlantVariations
from impc_bench.controllers.ctc import CTC
from impc_bench.controllers.impc import IMPC
from impc_bench.controllers.tdc import TDC
from impc_bench.controllers.tsmc import TSMC
from impc_bench.sim.robot import Robot

CONTROLLERS: dict[str, type[Controller]] = {cls.name: cls for cls in (IMPC, TDC, TSMC, CTC)}
ENTRY_POINT_GROUP = "impc_bench.controllers"
PLUGIN = "plugin"  # the ad hoc controller's name: its class from plugin.cls (or register_class)
_REGISTERED: dict[str, type[Controller]] = {}  # "module:qualname" -> class, for classes handed over as objects


@lru_cache(maxsize=1)
def reads_horizon(name: str, cfg: Any = None) -> bool:
    """Whether controller ``name`` reads the prediction horizon (``Controller.reads_horizon``). A plugin's class
    says so itself (with ``cfg``, to find it; a class without the attribute is assumed to: its constructor is
    given the horizon); without ``cfg`` a plugin is assumed to."""
    if name in CONTROLLERS:
        return CONTROLLERS[name].reads_horizon
    if cfg is None:
        return True
    return bool(getattr(controller_class(name, cfg), "reads_horizon", True))


def entry_points() -> dict[str, metadata.EntryPoint]:
    """Installed controller plugins by name (the ``impc_bench.controllers`` entry-point group)."""
    found = {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
    return {name: ep for name, ep in found.items() if name not in CONTROLLERS and name != PLUGIN}


def available() -> list[str]:
    return sorted([*CONTROLLERS, *entry_points(), PLUGIN])


def class_path(cls: type) -> str:
    """``module:qualname``; a class defined inside a function (``<locals>`` in its qualname) gets ``locals`` there,
    a path an override can carry (it is found through ``register_class``, in this process only)."""
    return f"{cls.__module__}:{cls.__qualname__.replace('<locals>', 'locals')}"


def register_class(cls: type[Controller]) -> str:
    """Make a class object (one defined in a notebook, say) usable as ``plugin.cls``; returns its path."""
    path = class_path(cls)
    _REGISTERED[path] = cls
    return path


def load_class(path: str, key: str = "plugin.cls") -> type[Controller]:
    """``"module:Class"`` -> the class; a ConfigError naming ``key`` when it cannot be had."""
    if path in _REGISTERED:
        return _REGISTERED[path]
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise ConfigError(f"{key}={path!r} is not allowed: expected 'module:ClassName' (importable from the "
                          "Python path, e.g. the current folder)")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except KeyboardInterrupt as exc:  # raised by the module (a real Ctrl-C comes from a signal)
        from impc_bench.util import interrupts

        if interrupts.by_signal(exc):
            raise
        raise ConfigError(f"{key}={path!r} cannot be loaded: KeyboardInterrupt raised at import") from None
    except (Exception, SystemExit) as exc:  # the plugin's own import error (or sys.exit), on one line
        raise ConfigError(f"{key}={path!r} cannot be loaded: {type(exc).__name__}: "
                          f"{' '.join(str(exc).split())}") from exc
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        raise ConfigError(f"{key}={path!r} is not allowed: expected a subclass of impc_bench.Controller, got {obj!r}")
    return obj


def controller_class(name: str, cfg: Any) -> type[Controller]:
    if name in CONTROLLERS:
        return CONTROLLERS[name]
    if name == PLUGIN:
        cls = load_class(str(cfg.plugin.cls))
        display_name(cls, PLUGIN)  # (a class whose `name` is no name is refused before it runs)
        return cls
    if name in entry_points():
        return load_class(entry_points()[name].value, key=f"entry point {ENTRY_POINT_GROUP}:{name}")
    raise ConfigError(f"controller={name!r} is not allowed: expected one of {available()}")


def display_name(cls: type, key: str) -> str:
    """What tables, plots and CSVs call a controller: the built-in's or entry point's name, and for an ad hoc
    plugin (``key`` "plugin") the ``name`` its class, or a class of the user's it extends, sets; else the class
    name (a subclass of a built-in that sets none is not that built-in)."""
    if key != PLUGIN:
        return key
    for base in cls.__mro__:
        if base in CONTROLLERS.values() or base is Controller:
            break
        if "name" in base.__dict__:
            given = base.__dict__["name"]
            if not isinstance(given, str) or not given.strip() or given != given.strip():
                raise ConfigError(f"{base.__name__}.name={given!r} is not allowed: expected a non-empty name (text, "
                                  "no surrounding spaces: what tables call the controller)")
            return given
    return cls.__name__


def default_params(cls: type, cfg: Any) -> Any | None:
    """The parameters a class starts from wherever it runs (entry point, ad hoc, a class object, simulate,
    check_controller): its ``Params`` dataclass (typed: an unknown or mistyped key is an error), or, for a
    subclass of a built-in without one, that built-in's section of ``cfg``; None for a class with neither."""
    import dataclasses

    from omegaconf import OmegaConf

    params_cls = getattr(cls, "Params", None)
    if params_cls is not None and dataclasses.is_dataclass(params_cls):
        return OmegaConf.structured(params_cls)
    for base in cls.__mro__:
        if base in CONTROLLERS.values():
            section = OmegaConf.create(OmegaConf.to_container(cfg[base.name], resolve=True))
            OmegaConf.set_struct(section, True)  # its keys only: a misspelt one is refused, not added
            return section
    return None


def with_defaults(cls: type, given: Any, cfg: Any, key: str = "plugin.params") -> Any:
    """``given`` (a mapping) over ``default_params(cls, cfg)``; without defaults ``given`` as it is. A key the
    defaults do not have, or a value of another type, is a ConfigError naming ``key``."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    from impc_bench.config import ConfigError

    defaults = default_params(cls, cfg)
    if defaults is None:
        return given
    for name, value in dict(given or {}).items():  # a switch takes true or false (OmegaConf reads 2 as true)
        if name in defaults and type(defaults._get_node(name)).__name__ == "BooleanNode" \
                and value is not None and not isinstance(value, bool):
            raise ConfigError(f"{key}.{name}={value!r} is not allowed: expected true or false")
    try:
        return OmegaConf.merge(defaults, OmegaConf.create(dict(given or {})))
    except OmegaConfBaseException as exc:
        allowed = ", ".join(sorted(str(k) for k in defaults))
        raise ConfigError(f"{key} is not allowed as given ({' '.join(str(exc).split()[:12])}): expected the "
                          f"parameters of {cls.__name__}: {allowed}") from None


def controller_params(cfg: Any, name: str, cls: type | None = None) -> Any:
    """The parameters a controller is built with: its config section; ad hoc (``plugin.params``) a plain
    dict of plain values (lists as lists, mappings as dicts), as the user gave them, over the class's defaults
    when it has them (``default_params``: then a config node, as for an entry point)."""
    if name == PLUGIN:
        from omegaconf import OmegaConf

        params = cfg.plugin.params
        given = OmegaConf.to_container(params, resolve=True) if OmegaConf.is_config(params) else dict(params or {})
        presets = OmegaConf.select(cfg, "plugin.presets", default=None)
        tuned = presets.get(str(cfg.plugin.cls)) if presets else None  # tuning=tuned: this class's entry
        if tuned:
            given = {**OmegaConf.to_container(tuned, resolve=True), **given}  # (what the user gives wins)
        return with_defaults(cls, given, cfg) if cls is not None else given
    return getattr(cfg, name)


def construct(cls: type[Controller], params: Any, spec: RunSpec, n_joints: int, robot: Robot | None = None,
              variations: PlantVariations | None = None) -> Controller:
    """``cls(params, ts, horizon, limits, n_joints)``, the 5-argument contract; a class with ``wants_robot``
    also gets ``robot=`` (the run's Robot) and ``plant_variations=`` (docs/controllers.md)."""
    if getattr(cls, "wants_robot", False):
        return cls(params, spec.ts, spec.horizon, spec.limits, n_joints, robot=robot, plant_variations=variations)
    return cls(params, spec.ts, spec.horizon, spec.limits, n_joints)


def build_controller(cfg: Any, spec: RunSpec, n_joints: int | None = None,
                     randomized: dict[str, Any] | None = None) -> Controller:
    """The controller of ``spec``, with its parameters from the top-level key of its name
    (n_joints: the joint count of the run's robot unless given; ``randomized``: the plant's drawn
    robot.randomize factors, for a controller with ``wants_robot``)."""
    cls = controller_class(spec.controller, cfg)
    robot = None
    if n_joints is None or getattr(cls, "wants_robot", False):
        robot = spec.robot if spec.robot is not None else Robot.from_config(cfg.robot)
        n_joints = robot.n_joints if n_joints is None else n_joints
    return construct(cls, controller_params(cfg, spec.controller, cls), spec, n_joints, robot,
                     PlantVariations(cfg.robot, randomized))
