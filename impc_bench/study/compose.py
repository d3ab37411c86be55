"""A configuration composed from overrides: the schema with the installed plugins' sections, the
override checks that turn Hydra's multi-line errors into one line, and ``compose_config`` (what the CLI
builds from the same overrides, for the Python API).

Here the schema (``config``) meets the controller registry (``controllers``): the schema module itself
knows no controller.
"""

from __future__ import annotations

import copy
import math
import os
import re
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf, open_dict

from impc_bench.config import Config, ConfigError
from impc_bench.util.paths import CONF_DIR

_SCHEMA: list[type] = []


#: installed plugins whose section could not be typed: name -> the one-line reason (raised when used)
BROKEN_PLUGINS: dict[str, str] = {}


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
        if dataclasses.is_dataclass(params):
            try:  # a Params dataclass OmegaConf cannot type (e.g. `gains: list = None`) breaks only its plugin
                OmegaConf.structured(params)
            except Exception as exc:
                BROKEN_PLUGINS[name] = (f"controller={name!r} is not allowed: its Params dataclass "
                                        f"({params.__module__}.{params.__qualname__}) is not a valid structured "
                                        f"config: {' '.join(str(exc).splitlines()[0].split())}")
                params = None
        kind = params if dataclasses.is_dataclass(params) else dict[str, Any]
        extra.append((name, kind, dataclasses.field(default_factory=params if kind is params else dict)))
    _SCHEMA.append(dataclasses.make_dataclass("Config", extra, bases=(Config,)) if extra else Config)
    return _SCHEMA[0]


def register_configs() -> None:
    from omegaconf import OmegaConf

    from impc_bench.controllers.registry import entry_points

    if not OmegaConf.has_resolver("impc_pid"):  # the process id in run and sweep folder names: unique folders
        OmegaConf.register_new_resolver("impc_pid", lambda: str(os.getpid()), use_cache=True)
    store = ConfigStore.instance()
    store.store(name="base_config", node=schema())
    for name in entry_points():  # controller=<plugin name> like a built-in
        store.store(group="controller", name=name, node={"controllers": [name]}, package="_global_")


_NUMERIC_GROUP = re.compile(r"^(scenario)=([\w.-]+(?:,[\w.-]+)*)$")


def quote_numeric_groups(argv: list[str]) -> list[str]:
    """``scenario=3`` -> ``scenario='3'``: Hydra's override parser turns a bare 3 into an int, which
    it then refuses as a config-group choice (a known Hydra limitation)."""
    fixed = []
    for arg in argv:
        match = _NUMERIC_GROUP.match(arg)
        if match and any(v.isdigit() for v in match.group(2).split(",")):  # (scenario=1,ts_sweep too)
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


def _mapping_itself(schema: Any, key: str) -> bool:
    """Whether ``key`` is a Dict[str, Any] field itself (``plugin.params={kp: 5}`` sets it whole)."""
    from omegaconf import OmegaConf

    node = OmegaConf.select(schema, key)
    return OmegaConf.is_dict(node) and node._metadata.object_type is dict


#: at most this many values of one sweep are composed and resolved before it starts (the rest are typed)
MAX_CHECKED_VALUES = 64

#: folders of conf/ that are not choices on the command line, and what to use instead
NOT_SELECTABLE = {
    "search": "the searches run through impc-bench tune (impc-bench tune --controllers tdc; docs/tuning.md)",
    "presets": "tuning=tuned selects the chosen robot's preset (conf/presets/tuned_<robot>.yaml)",
    # labels the chosen group writes: set by hand they would name a preset or scenario the run does not use
    "preset": "it records which preset tuning= chose; choose one with tuning=paper or tuning=tuned",
    "scenario.name": "it names the chosen scenario in the records; choose one with scenario=<name> (its limits "
                     "come with it)",
}

#: Hydra's command-line flags that take the next word as their value (that word is not an override)
_FLAGS_WITH_VALUE = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                     "--config-dir", "-cd", "--experimental-rerun", "--shell-completion"}


#: ``--info``'s optional value (Hydra: ``--info [all|config|...]``)
INFO_CHOICES = ("all", "config", "defaults", "defaults-tree", "plugins", "searchpath")


def _takes_value(word: str, following: str | None) -> bool:
    """Whether ``following`` is the value of the flag ``word`` (``--info``'s only when it is one of its choices)."""
    if word in ("--info", "-i"):
        return following in INFO_CHOICES
    return word in _FLAGS_WITH_VALUE


def flags_first(argv: list[str]) -> list[str]:
    """Hydra's flags (and their values) before the overrides: Hydra's parser refuses overrides that
    follow a flag which follows an override (``a=1 -m b=2``)."""
    flags, last, skip = [], [], False
    for i, word in enumerate(argv):
        if skip or word.startswith("-"):
            following = argv[i + 1] if i + 1 < len(argv) else None
            if word in ("--info", "-i") and following not in INFO_CHOICES:
                last.append(word)  # a bare --info goes last: Hydra's parser would take an override as its value
                continue
            flags.append(word)
            skip = not skip and _takes_value(word, following)
    return flags + override_words(argv) + last


def override_words(argv: list[str]) -> list[str]:
    """The words of ``argv`` that are overrides (not Hydra's flags, nor a flag's value)."""
    words, skip = [], False
    for i, word in enumerate(argv):
        if skip:
            skip = False
        elif word.startswith("-"):
            skip = _takes_value(word, argv[i + 1] if i + 1 < len(argv) else None)
        else:
            words.append(word)
    return words


def group_choices(group: str) -> list[str]:
    """The options of a config group: its files in conf/<group>/ (and the installed plugins' names for
    ``controller``)."""
    from impc_bench.controllers.registry import entry_points

    folder = CONF_DIR / group
    names = sorted(p.stem for p in folder.glob("*.yaml"))
    return sorted(set(names) | set(entry_points())) if group == "controller" else names


def hydra_group_options(group: str) -> list[str]:
    """The options of one of Hydra's own groups (``hydra/launcher``: basic, joblib, submitit_local, ...)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path

    loader = ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))
    return list(loader.get_group_options(group))


def parse_override(word: str) -> Any:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_overrides([word])[0]
    except HydraException as exc:
        reason = next((line for line in str(exc).splitlines()[1:] if line.strip() and "hydra.cc" not in line),
                      str(exc).splitlines()[0])
        if not word.isascii():  # Hydra's grammar takes letters beyond ASCII only inside quotes
            key, _, value = word.partition("=")
            raise ConfigError(f"{word!r} is not a valid override: a value with characters beyond ASCII must be "
                              f"quoted: {key}='{value}'") from None
        raise ConfigError(f"{word!r} is not a valid override: expected key=value ({reason.strip()})") from None


def _values(override: Any) -> list[Any] | None:
    """Every value an override takes (a sweep's too); a ConfigError for interval()/tag() sweeps (a sampler's)."""
    from hydra.core.override_parser.types import ChoiceSweep, QuotedString, RangeSweep

    if not override.is_sweep_override():
        return [override.value()]
    value = override.value()
    if isinstance(value, ChoiceSweep):
        return [v.text if isinstance(v, QuotedString) else v for v in value.list]
    if isinstance(value, RangeSweep):
        if value.step == 0:
            raise ConfigError(f"{override.input_line!r} is not allowed: expected range(start, stop, step) with "
                              "step != 0")
        values = list(override.sweep_iterator())
        if not values:
            raise ConfigError(f"{override.input_line!r} is not allowed: expected a range with at least one value")
        return values
    from hydra.core.override_parser.types import Glob

    if isinstance(value, Glob):  # glob(t*) over a config group: the choices it matches, as Hydra expands it
        group = override.key_or_group.split("/")[0].split(".")[0]
        if (CONF_DIR / group).is_dir():
            choices = value.filter(group_choices(group))
            if not choices:
                raise ConfigError(f"{override.input_line!r} is not allowed: the glob matches none of "
                                  f"{group_choices(group)}")
            return choices
    # interval(), tag(), a glob over a value: a sampler's sweep, which Hydra's basic sweeper cannot run
    raise ConfigError(f"{override.input_line!r} is not allowed: interval(), tag() and glob() over values are for "
                      "sampling sweepers (Optuna, Ax); a sweep here is a list a,b,c, range(start, stop, step) or "
                      "a glob over a config group")


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    return True


def _declared_dataclass(structure: Any, path: str) -> type | None:
    """The dataclass a None-valued Optional[Dataclass] field of the schema is declared with, if any."""
    import dataclasses
    import typing

    from omegaconf import OmegaConf

    parent, _, leaf = path.rpartition(".")
    node = OmegaConf.select(structure, parent) if parent else structure
    if not OmegaConf.is_dict(node):
        return None
    kind = node._get_node(leaf)._metadata.ref_type if leaf in node else None
    for arg in typing.get_args(kind) or (kind,):
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _open_none_parents(structure: Any, key: str) -> None:
    """Give every None-valued structured parent of ``key`` its default instance (OmegaConf cannot set a
    key inside a None node), so ``robot.limits.torque=3`` checks against LimitsConfig's fields."""
    from omegaconf import OmegaConf

    parts = key.split(".")
    for i in range(1, len(parts)):
        path = ".".join(parts[:i])
        if OmegaConf.select(structure, path) is None:
            kind = _declared_dataclass(structure, path)
            if kind is None:
                return
            OmegaConf.update(structure, path, OmegaConf.structured(kind()), merge=False)


_STRUCTURES: dict[int, Any] = {}


def _structure() -> Any:
    """The schema as an OmegaConf structure, built once per schema (OmegaConf.structured takes ~0.1 s). Read
    it only; ``_writable`` gives a copy to change."""
    from omegaconf import OmegaConf

    full_schema = schema()
    if id(full_schema) not in _STRUCTURES:
        _STRUCTURES.clear()
        _STRUCTURES[id(full_schema)] = OmegaConf.structured(full_schema)
    return _STRUCTURES[id(full_schema)]


def _writable() -> Any:
    return copy.deepcopy(_structure())


def _has_none_parent(structure: Any, key: str) -> bool:
    from omegaconf import OmegaConf

    parts = key.split(".")
    return any(OmegaConf.select(structure, ".".join(parts[:i])) is None for i in range(1, len(parts)))


def _value_node(structure: Any, key: str) -> Any:
    """The schema's value node at ``key`` (a ValueNode), or None when ``key`` names none."""
    from omegaconf import OmegaConf
    from omegaconf.nodes import ValueNode

    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(structure, parent) if parent else structure
    if not OmegaConf.is_dict(node) or leaf not in node:
        return None
    target = node._get_node(leaf)
    return target if isinstance(target, ValueNode) else None


def _leaf_accepts(structure: Any, key: str, value: Any) -> bool:
    """Whether the schema's value node at ``key`` takes ``value`` (a copy of that one node is set, as
    OmegaConf.update would set it); False also when that cannot be told this way (then the whole update is
    tried)."""
    target = _value_node(structure, key)
    if target is None or isinstance(value, (list, dict)):
        return False
    try:
        copy.deepcopy(target)._set_value(value)
    except Exception:
        return False
    return True


def _boolean_leaf(structure: Any, key: str) -> bool:
    """Whether the schema's value node at ``key`` is a switch (a BooleanNode)."""
    from omegaconf.nodes import BooleanNode

    return isinstance(_value_node(structure, key), BooleanNode)


def check_override_values(argv: list[str], lengths: Any = None) -> str | None:
    """One line naming the key, if an override (or one value of a sweep) names no key or group option,
    does not fit the schema's type, is not finite, or would add or delete a key; None otherwise. Hydra
    would otherwise report it as a multi-line error with exit code 1, once per sweep job.

    ``lengths``: a composed configuration whose lists give the valid element indices (``tdc.gbar.5`` on
    a 7-joint robot); default: the schema's."""
    from hydra.core.override_parser.types import OverrideType
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    groups = {path.name for path in CONF_DIR.iterdir() if path.is_dir()}
    try:
        overrides = [(word, parse_override(word)) for word in override_words(argv)]
    except ConfigError as exc:
        return str(exc)
    structure = _structure()
    top_level = ", ".join(sorted(k for k in structure if k != "objectives"))
    for word, override in overrides:
        key = override.key_or_group
        if key == "hydra" or key.startswith(("hydra.", "hydra/")):
            continue  # Hydra's own settings: Hydra checks them
        values = _values(override)
        if override.type == OverrideType.DEL:
            return f"{word!r} is not allowed: deleting a key (~key) is not supported; set it to another value"
        if key in NOT_SELECTABLE:
            return f"{key}= is not allowed: {NOT_SELECTABLE[key]}"
        if "/" in key or ("." not in key and key in groups):  # a config-group choice: scenario=3, robot=panda7
            group = key.split("/")[0]
            choices = group_choices(group)
            for value in values or []:
                if str(value) not in choices and value is not None:
                    return f"{key}={value!r} is not allowed: expected one of {choices}"
            continue
        if _free_mapping(structure, key):
            continue  # plugin.params.* (a free mapping handed to a plugin): any key
        if _mapping_itself(structure, key):  # plugin.params={kp: 5}: the mapping whole
            bad = [v for v in values or [] if not isinstance(v, dict)]
            if bad:
                return (f"{key}={bad[0]!r} is not allowed: expected a mapping, {key}={{name: value, ...}}, or one "
                        f"entry, {key}.name=value")
            continue
        if override.type != OverrideType.CHANGE:
            return (f"{word!r} is not allowed: '+'/'++' adds a key the configuration does not have; set an "
                    f"existing key with {key}=value (keys: {top_level})")
        parent, _, leaf = key.rpartition(".")
        probe = structure
        if _has_none_parent(structure, key):
            probe = _writable()
            _open_none_parents(probe, key)
        node = OmegaConf.select(probe, parent) if parent else probe
        if OmegaConf.is_list(node):  # one element of a per-joint list: tdc.gbar.0=20
            sized = OmegaConf.select(lengths, parent) if lengths is not None else node
            size = len(sized) if OmegaConf.is_list(sized) else len(node)
            if not (leaf.isdigit() and int(leaf) < size):
                return f"{key} is not a known key: {parent} has elements 0..{size - 1}"
        elif node is None or not OmegaConf.is_dict(node) or leaf not in node:
            if node is not None and OmegaConf.is_dict(node):
                return f"{key} is not a known key: expected one of {', '.join(sorted(node))}"
            return f"{key} is not a known key: expected a key under one of {top_level}"
        for value in values or []:
            if not _finite(value):
                return f"{key}={value!r} is not allowed: expected a finite number"
            if OmegaConf.is_list(node):  # an element: a number where the list holds numbers
                numeric = len(node) > 0 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in node)
                if numeric and (isinstance(value, bool) or not isinstance(value, (int, float))):
                    return f"{key}={value!r} is not allowed: expected a number (an element of {parent})"
                continue
            if _boolean_leaf(probe, key) and not isinstance(value, bool) and value is not None:
                # OmegaConf's BooleanNode takes any integer (2 -> True): a switch takes only true or false
                return f"{key}={value!r} is not allowed: expected true or false"
            if probe is structure and _leaf_accepts(structure, key, value):
                continue  # (the common case without copying the schema; a refusal's message comes from below)
            trial = _writable()
            _open_none_parents(trial, key)
            try:
                OmegaConf.update(trial, key, value, merge=True)
            except OmegaConfBaseException as exc:
                reason = str(exc).splitlines()[0]
                kind = re.search(r"could not be converted to (Integer|Float|Boolean)|(is not a valid bool)", reason)
                if kind:
                    reason = {"Integer": "expected an integer", "Float": "expected a number",
                              "Boolean": "expected true or false"}[kind.group(1) or "Boolean"]
                return f"{key}={value!r} is not allowed: {reason}"
    return None


def sweep_representatives(argv: list[str]) -> list[list[str]]:
    """Single-run override lists that validate the sweep of ``argv`` before any job runs: every job itself when
    the sweep has at most MAX_CHECKED_VALUES; else every value of every sweep once (the other sweeps at their
    first value)."""
    words = override_words(argv)
    parsed = [(parse_override(w), w) for w in words]
    firsts = []
    for override, word in parsed:
        values = _values(override) if not (override.key_or_group or "").startswith("hydra") else None
        firsts.append(word if values is None or not override.is_sweep_override()
                      else f"{override.get_key_element()}={_render(values[0])}")
    swept = [(i, override) for i, (override, _word) in enumerate(parsed)
             if not override.key_or_group.startswith("hydra") and override.is_sweep_override()]
    lists = [_values(override) or [] for _, override in swept]
    if swept and math.prod(len(values) for values in lists) <= MAX_CHECKED_VALUES:
        # a small sweep: every job itself (a combination can fail where each value alone is fine:
        # plant.io_latency_steps=7 with ts=0.0005)
        import itertools

        combos = []
        for choice in itertools.product(*lists):
            words = list(firsts)
            for (i, override), value in zip(swept, choice):
                words[i] = f"{override.get_key_element()}={_render(value)}"
            combos.append(words)
    else:
        combos = [firsts]
        for (i, override), values in zip(swept, lists):
            values = values[1:]
            if override.is_range_sweep() and len(values) > 2:  # a range's checks are monotone: its ends suffice
                values = [values[-1]]
            for value in values[:MAX_CHECKED_VALUES]:
                combos.append(firsts[:i] + [f"{override.get_key_element()}={_render(value)}"] + firsts[i + 1:])
    return [[w for w in combo if not w.split("=")[0].lstrip("+~").startswith("hydra")] for combo in combos]


def _render(value: Any) -> str:
    """A parsed override value back as override text."""
    import json

    if isinstance(value, str):
        return repr(value) if value.replace(".", "").replace("_", "").replace("-", "").isalnum() else json.dumps(value)
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return repr(value)


def open_free_mappings(argv: list[str]) -> list[str]:
    """``plugin.params.kp=100`` -> ``++plugin.params.kp=100``: keys inside a free mapping (a plugin's
    parameters) are added or overridden without the user typing Hydra's ``++``."""
    structure = _structure()
    fixed = []
    for arg in argv:
        key = arg.split("=", 1)[0]
        if "=" in arg and not arg.startswith(("+", "~", "-")) and "." in key and (
                _free_mapping(structure, key) or _mapping_itself(structure, key)):
            arg = "++" + arg
        fixed.append(arg)
    return fixed


def _is_group(key: str) -> bool:
    groups = {path.name for path in CONF_DIR.iterdir() if path.is_dir()}
    return not key.startswith("hydra") and ("/" in key or ("." not in key and key in groups))


def _hydra_compose(overrides: list[str]) -> DictConfig:
    """Hydra's own composition (initialised for this call, as a Hydra app may hold the global instance)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    register_configs()
    if GlobalHydra.instance().is_initialized():  # e.g. called from inside a Hydra app
        GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return compose("config", overrides=overrides)
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from exc


#: composed configurations of group choices (robot=, scenario=, ...) by (choices, conf files, plugins): a
#: second simulate() with other values composes nothing (issue 30, part 3)
_COMPOSED: dict[tuple[Any, ...], DictConfig] = {}
_COMPOSED_MAX = 64


def _conf_fingerprint() -> tuple[Any, ...]:
    """What a composition reads besides the overrides: the conf files (a calibration rewrites one) and the
    installed plugins (their schema sections)."""
    from impc_bench.controllers.registry import entry_points

    files = []
    for root, _dirs, names in os.walk(CONF_DIR):
        for name in names:
            stat = os.stat(os.path.join(root, name))
            files.append((root, name, stat.st_mtime_ns, stat.st_size))
    return tuple(sorted(files)), tuple(sorted(entry_points())), id(schema())


def preset_folder_words(overrides: list[str]) -> list[str]:
    """``overrides`` with ``~presets`` added where ``tuning.dir=`` names a folder: the package's tuned presets
    are then not composed, and ``apply_preset_folder`` merges the folder's instead."""
    given = [w.split("=", 1)[1].strip().strip("'\"") for w in overrides if w.split("=", 1)[0].strip() == "tuning.dir"]
    if given and given[-1].lower() not in ("null", "none", "~", "") and "~presets" not in overrides:
        return [*overrides, "~presets"]
    return overrides


def apply_preset_folder(cfg: DictConfig, robot: str, overrides: list[str] = ()) -> DictConfig:
    """``tuning.dir``: merge ``<dir>/tuned_<robot>.yaml`` (a preset file ``impc-bench tune --preset-dir`` wrote)
    into ``cfg``, in place; a ConfigError in one line for a folder without it, a file that is no preset, or
    ``tuning.dir`` without ``tuning=tuned``."""
    from omegaconf.errors import OmegaConfBaseException

    try:
        folder = OmegaConf.select(cfg, "tuning.dir")
    except OmegaConfBaseException as exc:  # an interpolation that does not resolve (${oc.env:UNSET})
        raise ConfigError(f"tuning.dir is not allowed as given: {hydra_error_line(exc)[:200]}") from None
    if folder is None:
        return cfg
    if str(cfg.preset) != "tuned":
        raise ConfigError(f"tuning.dir={folder} is not allowed with tuning={cfg.preset}: only tuning=tuned reads a "
                          "presets folder")
    path = Path(str(folder)).expanduser() / f"tuned_{robot}.yaml"
    if not path.is_file():
        raise ConfigError(f"tuning.dir={folder} is not allowed with robot={robot}: {path} does not exist "
                          f"(impc-bench tune --robots {robot} --preset-dir {folder} writes it)")
    try:
        loaded = OmegaConf.load(path)
    except Exception as exc:  # noqa: BLE001 (yaml's errors: any of several types)
        raise ConfigError(f"tuning.dir={folder}: {path} is not allowed: not a YAML mapping "
                          f"({' '.join(str(exc).split())[:160]})") from None
    if not isinstance(loaded, DictConfig) or loaded.get("preset") != "tuned":
        raise ConfigError(f"tuning.dir={folder}: {path} is not allowed: expected a preset file of impc-bench tune "
                          "(preset: tuned and one section per controller)")
    names = list(cfg.get("controllers") or cfg.scenario.get("controllers") or [])
    for name in names:  # a controller the folder has no section for would run untuned, labelled "tuned"
        found = (str(cfg.plugin.cls) in (OmegaConf.select(loaded, "plugin.presets") or {})) if name == "plugin" \
            else name in loaded
        if not found:
            what = f"plugin.presets.{cfg.plugin.cls}" if name == "plugin" else name
            given = f"plugin:{cfg.plugin.cls}" if name == "plugin" else name
            raise ConfigError(f"tuning.dir={folder} is not allowed for {name} on robot={robot}: {path} has no "
                              f"{what} section (impc-bench tune --robots {robot} --controllers {given} --preset-dir "
                              f"{folder} writes it)")
    try:
        with open_dict(cfg.plugin):  # (plugin.presets: a mapping of the user's module:Class paths)
            merged = OmegaConf.merge(cfg, loaded)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"tuning.dir={folder}: {path} is not allowed: {hydra_error_line(exc)[:200]}") from None
    for key in merged:
        cfg[key] = merged[key]
    # what the user gave still wins, as over the package's presets (Hydra applies overrides after the defaults)
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra.core.override_parser.overrides_parser import OverridesParser

    values = [w for w in overrides if not _is_group(w.split("=", 1)[0].lstrip("+~")) and not w.startswith("hydra")]
    ConfigLoaderImpl._apply_overrides_to_config(OverridesParser.create().parse_overrides(values), cfg)
    return cfg


def _robot_choice(overrides: list[str]) -> str:
    chosen = [w.split("=", 1)[1].strip().strip("'\"") for w in overrides if w.split("=", 1)[0].strip() == "robot"]
    return chosen[-1] if chosen else "default"


def compose_overrides(overrides: list[str], cache: bool = True, read_only: bool = False) -> DictConfig:
    """``_compose_overrides`` of ``overrides`` and a ``tuning.dir`` folder's presets merged in."""
    overrides = preset_folder_words(overrides)
    cfg = _compose_overrides(overrides, cache=cache, read_only=read_only)
    if any(w.split("=", 1)[0].strip() == "tuning.dir" for w in overrides):
        cfg = apply_preset_folder(copy.deepcopy(cfg) if read_only else cfg, _robot_choice(overrides), overrides)
    return cfg


def _compose_overrides(overrides: list[str], cache: bool = True, read_only: bool = False) -> DictConfig:
    """Hydra's composition of ``overrides``. With ``cache`` the config groups' part is composed once per
    process and choice of groups, and the value overrides are applied to a copy by Hydra's own step
    (``ConfigLoaderImpl._apply_overrides_to_config``, which its composition runs last, on the struct-mode
    config): the same configuration, in milliseconds. A sweep, a ``hydra.`` key, or any override Hydra's
    parser reads as a group choice takes the uncached path, so that Hydra's errors stay its own. ``read_only``:
    the cached configuration itself when there is nothing to apply (the caller must not change it)."""
    if not cache:
        return _hydra_compose(overrides)
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    group_words = [w for w in overrides if _is_group(w.split("=", 1)[0].lstrip("+~"))]
    value_words = [w for w in overrides if w not in group_words]
    try:
        parsed = OverridesParser.create().parse_overrides(value_words)
    except HydraException:
        return _hydra_compose(overrides)  # Hydra's own message for a malformed override
    if any(o.is_sweep_override() or o.is_hydra_override() or o.key_or_group.startswith("hydra") for o in parsed):
        return _hydra_compose(overrides)
    key = (tuple(group_words), _conf_fingerprint())
    base = _COMPOSED.get(key)
    if base is None:
        base = _hydra_compose(group_words)
        if len(_COMPOSED) >= _COMPOSED_MAX:
            _COMPOSED.pop(next(iter(_COMPOSED)))
        _COMPOSED[key] = base
    if read_only and not parsed:
        return base
    cfg = copy.deepcopy(base)
    try:
        ConfigLoaderImpl._apply_overrides_to_config(parsed, cfg)
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from exc
    return cfg


def hydra_error_line(exc: BaseException) -> str:
    """Hydra's or OmegaConf's multi-line report as one line: an unknown group choice as ``group=choice is
    not allowed: expected one of ...``, anything else joined."""
    text = " ".join(str(exc).split())
    missing = re.search(r"Could not find '([^']+)/([^'/]+)'.*?Available options in '[^']+':(.*?)(?: Config search"
                        r" path|$)", text)
    if missing:
        return (f"{missing.group(1)}={missing.group(2)} is not allowed: expected one of "
                f"{', '.join(missing.group(3).split())}")
    return text.split(" Config search path")[0]


def refuse_null_group(word: str) -> None:
    """A config group set to null (``timing=null``, ``controller=tdc,null``, ``hydra/launcher=null``): Hydra fails
    with a raw ValueError traceback; a ConfigError naming the group's options instead."""
    key = word.split("=", 1)[0].lstrip("+~").strip()
    groups = {path.name for path in CONF_DIR.iterdir() if path.is_dir()}
    if "=" not in word or not (key in groups or key.startswith("hydra/")):
        return
    value = word.split("=", 1)[1].strip()
    if "," in value:  # a sweep of choices: each one
        try:
            values = _values(parse_override(word)) or []
        except ConfigError:
            values = []
        if any(v is None for v in values):
            value = "null"
    hydra_options = hydra_group_options(key) if key.startswith("hydra/") else []
    if value.lower() in ("null", "none", "~", "") and value not in hydra_options:  # (Hydra's logging has "none")
        choices = ", ".join(group_choices(key) if key in groups else hydra_options) or "a name of Hydra's group"
        hint = " (leave controller= out to run the scenario's list)" if key == "controller" else ""
        raise ConfigError(f"{key}={value} is not allowed: a config group takes one of its options: {choices}{hint}")


def check_overrides(argv: list[str]) -> None:
    """``ConfigError`` (one line) for any override of ``argv`` that is malformed, names no key or group
    option, has a wrong type or a non-finite value, or indexes past a list of the chosen robot, and a key given
    twice (Hydra would keep the last value without a word)."""
    without = [w for w in argv if w != "~presets"]
    if len(without) < len(argv) and preset_folder_words(without) != without:
        argv = without  # (what tuning.dir= adds itself: the folder's presets instead of the package's)
    seen: dict[str, str] = {}
    for word in override_words(argv):
        key = word.split("=", 1)[0].lstrip("+~").strip()
        if "=" not in word:
            continue
        if key in seen:  # (a hydra.* key too: Hydra keeps the last value without a word)
            raise ConfigError(f"{key}= is given twice ({seen[key]!r} and {word!r}): expected each key once")
        seen[key] = word
        refuse_null_group(word)
        if key.startswith("hydra"):
            continue
    group_words = [w for w in override_words(argv) if _is_group(w.split("=")[0].lstrip("+~"))]
    problem = check_override_values(group_words)
    if problem is None:  # list lengths (per-joint lists) from the chosen groups: robot=panda7 has 7
        problem = check_override_values(argv, lengths=compose_overrides(sweep_representatives(group_words)[0],
                                                                        read_only=True))
    if problem is not None:
        raise ConfigError(problem)


def compose_config(overrides: list[str]) -> DictConfig:
    """The configuration the CLI would build from these overrides; ``ConfigError`` (the CLI's one-line
    message) for an unknown key, a value of the wrong type or an unknown config-group choice."""
    overrides = open_free_mappings(quote_numeric_groups(overrides))
    check_overrides(overrides)
    return compose_overrides(overrides)


def make_cfg(*overrides: str) -> DictConfig:
    """The composed configuration of these overrides, exactly as the CLI would build it (no override check)."""
    return compose_overrides(list(overrides))
