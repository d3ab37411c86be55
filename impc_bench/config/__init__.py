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
    CTC_MODELS,
    DEFAULT_MODEL,
    DISTURBANCE_KINDS,
    LIMIT_KINDS,
    MAX_HORIZON,
    REFERENCE_FAMILIES,
    SENSOR_ESTIMATORS,
    TSMC_LAWS,
    Config,
    ConfigError,
    CTCConfig,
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

__all__ = ["CTCConfig", "CTC_MODELS", "SENSOR_ESTIMATORS", "Config",
           "ConfigError", "DEFAULT_MODEL", "DISTURBANCE_KINDS", "DerivedScenarioConfig",
           "DisturbanceConfig", "IMPCConfig", "JointLimits", "LIMIT_KINDS", "LimitsConfig", "MAX_HORIZON",
           "MetricConfig", "MultisineConfig", "OutputConfig", "PlantConfig", "PluginConfig", "REFERENCE_FAMILIES",
           "ReferenceConfig", "RobotConfig", "RobotLimitsConfig", "RunSpec", "ScenarioConfig", "SensorConfig",
           "TDCConfig", "TSMCConfig", "TSMC_LAWS", "VariantConfig", "WaypointsConfig", "check_basics",
           "check_finite", "check_settings", "is_multiple", "joint_limits", "per_joint", "require"]
