"""The robot of a run: its MJCF model read once, checked, and what scenarios, plant and controllers need.

``Robot.from_config(cfg.robot)`` is built once per run (``study.plan.resolve_runs``) and handed on: the
scenario derivation reads its nominal model, the plant simulates a copy of it with ``robot.*``
variations applied, a controller that wants a model gets the nominal one. The file is parsed once per
process and file version (a cache keyed by path, size and modification time), so following one
override from ``simulate`` to the plant reads the MJCF once.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import mujoco

from impc_bench.config import LIMIT_KINDS, ConfigError, JointLimits, LimitsConfig, joint_limits
from impc_bench.util.paths import MODELS_DIR

DRIVABLE = "an MJCF with one motor actuator per hinge or slide joint, in joint order"


def model_file(model_path: str) -> str:
    """``robot.model_path`` as a file: as given, or a bare name from the package's models/ folder."""
    path = Path(model_path)
    if not path.is_file() and not path.is_absolute() and (MODELS_DIR / path).is_file():
        return str(MODELS_DIR / path)
    return str(path)


def robot_name(model_path: str) -> str:
    """The robot's name in summaries and tables: its MJCF file's stem (arm3dof is robot=default)."""
    return Path(model_file(model_path)).stem


def load_model(model_path: str) -> mujoco.MjModel:
    """Parse an MJCF file; MuJoCo's own parse message as a one-line ConfigError."""
    try:
        return mujoco.MjModel.from_xml_path(model_path)
    except ValueError as exc:
        raise ConfigError(f"robot.model_path={model_path!r}: {' '.join(str(exc).split())}") from exc


def _refuse(model_path: str, reason: str) -> None:
    raise ConfigError(f"robot.model_path={model_path!r} is not allowed: expected {DRIVABLE} ({reason})")


def check_drivable(model: mujoco.MjModel, model_path: str) -> int:
    """The number of joints n, after checking that the harness can drive the arm: only hinge or slide
    joints, each driven by exactly one motor actuator (torque, no position or velocity servo), listed
    in joint order, with a control range (the hardware limit)."""

    def name(kind: Any, index: int) -> str:
        return mujoco.mj_id2name(model, kind, index) or f"#{index}"

    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            kind = mujoco.mjtJoint(int(model.jnt_type[j])).name
            _refuse(model_path, f"joint {name(mujoco.mjtObj.mjOBJ_JOINT, j)!r} is {kind}")
    if model.njnt == 0:
        _refuse(model_path, "the model has no joint")
    driven = [int(model.actuator_trnid[a, 0]) for a in range(model.nu)]
    for a in range(model.nu):
        label = name(mujoco.mjtObj.mjOBJ_ACTUATOR, a)
        motor = (int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                 and int(model.actuator_biastype[a]) == int(mujoco.mjtBias.mjBIAS_NONE)
                 and int(model.actuator_dyntype[a]) == int(mujoco.mjtDyn.mjDYN_NONE))
        if not motor:
            _refuse(model_path, f"actuator {label!r} is not a motor: a position, velocity or other servo")
        if not bool(model.actuator_ctrllimited[a]):
            _refuse(model_path, f"actuator {label!r} has no ctrlrange: the hardware torque limit")
    for j in range(model.njnt):
        if driven.count(j) != 1:
            _refuse(model_path, f"joint {name(mujoco.mjtObj.mjOBJ_JOINT, j)!r} is driven by {driven.count(j)} "
                    "actuators")
    if driven != list(range(model.njnt)):
        _refuse(model_path, "the actuators are not in joint order")
    return int(model.njnt)


@lru_cache(maxsize=32)
def _read(file: str, size: int, mtime_ns: int) -> mujoco.MjModel:
    """The parsed model of one version of a file (size and mtime key the cache)."""
    return load_model(file)


def own_limits_set(limits: Any) -> bool:
    """Whether ``robot.limits`` sets any kind (null or all-null: the scenario files' limits apply)."""
    return limits is not None and any(getattr(limits, kind, None) is not None for kind in LIMIT_KINDS)


def _completed(limits: Any) -> LimitsConfig:
    """``robot.limits`` with each kind left null at Table I's Scenario-1 value (LimitsConfig's default)."""
    table1 = LimitsConfig()
    return LimitsConfig(**{kind: getattr(table1, kind) if getattr(limits, kind, None) is None
                           else getattr(limits, kind) for kind in LIMIT_KINDS})


@dataclass(frozen=True)
class Robot:
    """One arm: the nominal (unperturbed, as in its MJCF) model, its joints and its own limits.

    ``nominal`` is shared: never change it; ``model_copy()`` gives a model to modify (the plant's)."""

    model_path: str  # as configured (robot.model_path)
    file: str  # the MJCF file it names
    nominal: mujoco.MjModel
    n_joints: int
    joint_names: tuple[str, ...]
    #: the robot's own Scenario-1 limits (robot.limits), None when the scenario files' apply (Table I)
    own_limits: JointLimits | None = None

    @classmethod
    def load(cls, model_path: str, own_limits: Any = None) -> Robot:
        """The robot of ``model_path`` (a path, or a name in models/); ``own_limits``: robot.limits."""
        file = model_file(str(model_path))
        if not Path(file).is_file():
            raise ConfigError(f"robot.model_path={str(model_path)!r} is not allowed: expected an existing MJCF file "
                              "(a path, or a name in the package's models/ folder)")
        stat = os.stat(file)
        model = _read(file, stat.st_size, stat.st_mtime_ns)
        n = check_drivable(model, str(model_path))
        names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j + 1}" for j in range(n))
        limits = joint_limits("robot.limits", _completed(own_limits), n) if own_limits_set(own_limits) else None
        return cls(str(model_path), file, model, n, names, limits)

    @classmethod
    def from_config(cls, robot_cfg: Any) -> Robot:
        """From the ``robot`` section of a configuration (model_path and limits)."""
        return cls.load(str(robot_cfg.model_path), robot_cfg.limits)

    @property
    def name(self) -> str:
        """The model file's stem: arm3dof (robot=default), planar2, panda7, ..."""
        return Path(self.file).stem

    def model_copy(self) -> mujoco.MjModel:
        """A private copy of the nominal model (for a plant with robot.* variations, say)."""
        return copy.copy(self.nominal)

    def torque_limit(self) -> tuple[float, ...]:
        """The hardware torque limit per joint (the actuators' ctrlrange)."""
        return tuple(float(v) for v in self.nominal.actuator_ctrlrange[:, 1])


def joint_count(model_path: str) -> int:
    """The number of joints n of an MJCF arm the harness can drive (``check_drivable``)."""
    return Robot.load(model_path).n_joints
