"""What a controller's tuning searches over, declared in one place and sized to the robot.

A controller's space is ``space:`` in ``conf/search/<name>.yaml`` (the built-ins, and any controller
whose name has a file there) or, for a plugin, its class attribute ``search_space``; both use the
syntax the Hydra override grammar parses::

    omega_n: tag(log, interval(2.0, 60.0))   # log-uniform on [2, 60]
    zeta: interval(0.4, 2.0)                 # uniform
    gbar.*: tag(log, interval(3.0, 300.0))   # one parameter per joint of the robot (7 on the Panda)
    law: choice(constant_decay, inverse_decay)

Keys are relative to the controller's parameter section (``tdc.``; ``plugin.params.`` for an ad hoc
plugin). Pure parsing: the distributions are Optuna's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import yaml
from optuna.distributions import BaseDistribution, CategoricalDistribution, FloatDistribution

from impc_bench.config import ConfigError
from impc_bench.util.paths import CONF_DIR

SEARCH_DIR = CONF_DIR / "search"
PER_JOINT = ".*"


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: its config key relative to the section (``gbar.2``), its distribution."""

    key: str
    distribution: BaseDistribution


def parse_distribution(text: str, where: str) -> BaseDistribution:
    """``tag(log, interval(a, b))``, ``interval(a, b)`` or ``choice(x, y, ...)`` as an Optuna distribution."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ChoiceSweep, IntervalSweep
    from hydra.errors import HydraException

    try:
        value = OverridesParser.create().parse_overrides([f"x={text}"])[0].value()
    except HydraException:
        raise ConfigError(f"{where}={text!r} is not allowed: expected interval(a, b), tag(log, interval(a, b)) "
                          "or choice(x, y, ...)") from None
    if isinstance(value, IntervalSweep):
        low, high, log = float(value.start), float(value.end), "log" in (value.tags or set())
        if not (low < high and (not log or low > 0)):
            raise ConfigError(f"{where}={text!r} is not allowed: expected low < high (and low > 0 for log)")
        return FloatDistribution(low, high, log=log)
    if isinstance(value, ChoiceSweep):
        return CategoricalDistribution([str(v) if not isinstance(v, (int, float, bool)) else v for v in value.list])
    raise ConfigError(f"{where}={text!r} is not allowed: expected interval(a, b), tag(log, interval(a, b)) or "
                      "choice(x, y, ...)")


def declared_space(name: str, cls: type | None = None) -> dict[str, str]:
    """The raw space of controller ``name``: conf/search/<name>.yaml's ``space``, else the class's
    ``search_space``; a ConfigError when neither declares one."""
    path = SEARCH_DIR / f"{name}.yaml"
    if path.is_file():
        data = yaml.safe_load(path.read_text()) or {}
        if not isinstance(data.get("space"), Mapping):
            raise ConfigError(f"conf/search/{name}.yaml is not allowed: expected a mapping 'space' of parameter: "
                              "distribution")
        return {str(k): str(v) for k, v in data["space"].items()}
    space = getattr(cls, "search_space", None) if cls is not None else None
    if isinstance(space, Mapping) and space:
        return {str(k): str(v) for k, v in space.items()}
    raise ConfigError(f"controller={name!r} is not allowed for tuning: expected a search space (conf/search/{name}"
                      ".yaml 'space', or a class attribute search_space = {'kp': 'tag(log, interval(1, 100))'})")


def search_space(name: str, n_joints: int, cls: type | None = None) -> list[Parameter]:
    """The parameters of ``name``'s search on a robot of ``n_joints`` joints (``key.*`` expanded)."""
    parameters = []
    for key, text in declared_space(name, cls).items():
        distribution = parse_distribution(text, f"{name} search space {key}")
        if key.endswith(PER_JOINT):
            base = key[: -len(PER_JOINT)]
            parameters += [Parameter(f"{base}.{j}", distribution) for j in range(n_joints)]
        else:
            parameters.append(Parameter(key, distribution))
    return parameters


def assemble(values: Mapping[str, Any]) -> dict[str, Any]:
    """Sampled values ``{"gbar.0": a, "gbar.1": b, "zeta": z}`` as section values ``{"gbar": [a, b], "zeta": z}``
    (a per-joint parameter becomes the whole list, in joint order)."""
    out: dict[str, Any] = {}
    lists: dict[str, dict[int, Any]] = {}
    for key, value in values.items():
        base, _, index = key.rpartition(".")
        if base and index.isdigit():
            lists.setdefault(base, {})[int(index)] = value
        else:
            out[key] = value
    for base, items in lists.items():
        out[base] = [items[j] for j in sorted(items)]
    return out
