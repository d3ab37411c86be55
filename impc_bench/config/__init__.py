"""Configuration: the schema (``schema``: one dataclass per section, ``ConfigError``, ``JointLimits``,
``RunSpec``) and the checks a type cannot express (``checks``).

Layer: imports only ``impc_bench.util``; nothing of the simulation or the controllers.
"""

from impc_bench.config.checks import (
    check_basics,
    check_finite,
    check_settings,
    is_multiple,
    joint_limits,
    per_joint,
    require,
)
from impc_bench.config.schema import (
    DEFAULT_MODEL,
    DISTURBANCE_KINDS,
    LIMIT_KINDS,
    MAX_HORIZON,
    REFERENCE_FAMILIES,
    TSMC_LAWS,
    Config,
    ConfigError,
    DerivedScenarioConfig,
    DisturbanceConfig,
    IMPCConfig,
    JointLimits,
    LimitsConfig,
    MetricConfig,
    MultisineConfig,
    OutputConfig,
    PlantConfig,
    PluginConfig,
    ReferenceConfig,
    RobotConfig,
    RobotLimitsConfig,
    RunSpec,
    ScenarioConfig,
    SensorConfig,
    TDCConfig,
    TSMCConfig,
    VariantConfig,
    WaypointsConfig,
)

__all__ = ["Config", "ConfigError", "DEFAULT_MODEL", "DISTURBANCE_KINDS", "DerivedScenarioConfig",
           "DisturbanceConfig", "IMPCConfig", "JointLimits", "LIMIT_KINDS", "LimitsConfig", "MAX_HORIZON",
           "MetricConfig", "MultisineConfig", "OutputConfig", "PlantConfig", "PluginConfig", "REFERENCE_FAMILIES",
           "ReferenceConfig", "RobotConfig", "RobotLimitsConfig", "RunSpec", "ScenarioConfig", "SensorConfig",
           "TDCConfig", "TSMCConfig", "TSMC_LAWS", "VariantConfig", "WaypointsConfig", "check_basics",
           "check_finite", "check_settings", "is_multiple", "joint_limits", "per_joint", "require"]
