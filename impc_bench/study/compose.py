"""A configuration composed from overrides: the schema with the installed plugins' sections, the
override checks that turn Hydra's multi-line errors into one line, and ``compose_config`` (what the CLI
builds from the same overrides, for the Python API).

Here the schema (``config``) meets the controller registry (``controllers``): the schema module itself
knows no controller.
"""

from __future__ import annotations

import re
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig

from impc_bench.config import Config, ConfigError
from impc_bench.util.paths import PACKAGE_ROOT

_SCHEMA: list[type] = []


def schema() -> type:
    """The configuration schema: ``Config`` plus one section per installed controller plugin (entry
    point group ``impc_bench.controllers``), typed by the plugin's ``Params`` dataclass if it has one,
    a free mapping otherwise. Built once per process."""
    if _SCHEMA:
        return _SCHEMA[0]
    import dataclasses

    from impc_bench.controllers.registry import entry_points, load_class

    extra = []
    for name in sorted(entry_points()):
        try:
            params = getattr(load_class(entry_points()[name].value, key=f"entry point {name}"), "Params", None)
        except ConfigError:
            params = None  # reported when the controller is used
        kind = params if dataclasses.is_dataclass(params) else dict[str, Any]
        extra.append((name, kind, dataclasses.field(default_factory=params if kind is params else dict)))
    _SCHEMA.append(dataclasses.make_dataclass("Config", extra, bases=(Config,)) if extra else Config)
    return _SCHEMA[0]


def register_configs() -> None:
    from impc_bench.controllers.registry import entry_points

    store = ConfigStore.instance()
    store.store(name="base_config", node=schema())
    for name in entry_points():  # controller=<plugin name> like a built-in
        store.store(group="controller", name=name, node={"controllers": [name]}, package="_global_")


_NUMERIC_GROUP = re.compile(r"^(scenario)=(\d+(?:,\d+)*)$")


def quote_numeric_groups(argv: list[str]) -> list[str]:
    """``scenario=3`` -> ``scenario='3'``: Hydra's override parser turns a bare 3 into an int, which
    it then refuses as a config-group choice (a known Hydra limitation)."""
    fixed = []
    for arg in argv:
        match = _NUMERIC_GROUP.match(arg)
        if match:
            arg = f"{match.group(1)}=" + ",".join(f"'{v}'" for v in match.group(2).split(","))
        fixed.append(arg)
    return fixed


def _free_mapping(schema: Any, key: str) -> bool:
    """Whether ``key`` lies inside a Dict[str, Any] field of the schema (plugin.params, a plugin's
    untyped section), where any key is allowed."""
    from omegaconf import OmegaConf

    parts = key.split(".")
    for i in range(1, len(parts)):
        node = OmegaConf.select(schema, ".".join(parts[:i]))
        if OmegaConf.is_dict(node) and node._metadata.object_type is dict:
            return True
    return False


def check_override_values(argv: list[str]) -> str | None:
    """One line naming the key, if a ``key=value`` override (or one value of a ``key=a,b`` sweep)
    does not fit the schema's type or names no key; None otherwise. Hydra would otherwise report
    it as a multi-line error with exit code 1, once per sweep job."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import OverrideType
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    full_schema = schema()
    groups = {path.name for path in (PACKAGE_ROOT / "conf").iterdir() if path.is_dir()}
    candidates = [a for a in argv if "=" in a and not a.startswith("-")]
    try:
        overrides = OverridesParser.create().parse_overrides(candidates)
    except HydraException:
        return None  # a syntax error: Hydra reports it
    structure = OmegaConf.structured(full_schema)
    for override in overrides:
        key = override.key_or_group
        group_choice = "/" in key or ("." not in key and key in groups | {"hydra"})
        if override.type != OverrideType.CHANGE or override.package is not None or group_choice \
                or key.startswith("hydra."):
            continue  # group choices, Hydra's own keys and +/~ overrides: Hydra checks them
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(structure, parent) if parent else structure
        if _free_mapping(structure, key):
            continue  # plugin.params.* (a free mapping handed to a plugin): any key
        if OmegaConf.is_list(node):  # one element of a per-joint list: tdc.gbar.0=20
            if not (leaf.isdigit() and int(leaf) < len(node)):
                return f"{key} is not a known key: {parent} has elements 0..{len(node) - 1}"
        elif node is None or not OmegaConf.is_dict(node) or leaf not in node:
            known = ", ".join(sorted(node)) if node is not None and OmegaConf.is_dict(node) else "see --cfg job"
            return f"{key} is not a known key: expected one of {known}"
        if override.is_sweep_override():
            if not override.is_choice_sweep():
                continue  # range()/interval() sweeps: Hydra checks them per job
            values = override.value().list
        else:
            values = [override.value()]
        for value in values:
            trial = OmegaConf.structured(full_schema)
            try:
                OmegaConf.update(trial, key, value, merge=True)
            except OmegaConfBaseException as exc:
                reason = str(exc).splitlines()[0]
                return f"{key}={value!r} is not allowed: {reason}"
    return None


def open_free_mappings(argv: list[str]) -> list[str]:
    """``plugin.params.kp=100`` -> ``++plugin.params.kp=100``: keys inside a free mapping (a plugin's
    parameters) are added or overridden without the user typing Hydra's ``++``."""
    from omegaconf import OmegaConf

    structure = OmegaConf.structured(schema())
    fixed = []
    for arg in argv:
        key = arg.split("=", 1)[0]
        if "=" in arg and not arg.startswith(("+", "~", "-")) and "." in key and _free_mapping(structure, key):
            arg = "++" + arg
        fixed.append(arg)
    return fixed


def compose_config(overrides: list[str]) -> DictConfig:
    """The configuration the CLI would build from these overrides; ``ConfigError`` (the CLI's one-line
    message) for an unknown key, a value of the wrong type or an unknown config-group choice."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    overrides = open_free_mappings(quote_numeric_groups(overrides))
    problem = check_override_values(overrides)
    if problem is not None:
        raise ConfigError(problem)
    register_configs()
    if GlobalHydra.instance().is_initialized():  # e.g. called from inside a Hydra app
        GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(PACKAGE_ROOT / "conf"), version_base="1.3"):
            return compose("config", overrides=overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(" ".join(str(exc).split())) from exc
