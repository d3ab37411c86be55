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


ROTOR_SUFFIX = "_rotor"  # an elastic model's rotor joint and body: the link joint's name and this


def _elastic_spec(file: str, n: int, stiffness: tuple[float, ...], damping_ratio: float) -> mujoco.MjSpec:
    """The MJCF of ``file`` with an elastic transmission (Spong's flexible-joint model): per joint j a rotor body
    on the link's parent, at the joint, turning about the same axis, with a hinge that takes the joint's armature
    (the reflected rotor inertia), viscous and Coulomb friction (the gear's friction, on the motor side); the link
    joint keeps none of them; a fixed tendon q_rotor - q_link with stiffness k_j and damping
    d_j = 2 zeta sqrt(k_j armature_j) (robot.transmission.damping_ratio) couples the two; the motor drives the rotor.
    Rotor bodies come after every link body in MuJoCo's depth-first order, so the link joints keep qpos 0..n-1."""
    spec = mujoco.MjSpec.from_file(file)
    joints = list(spec.joints)[:n]
    motors = list(spec.actuators)
    for j, joint in enumerate(joints):
        body = joint.parent
        rotor = body.parent.add_body(name=f"{joint.name}{ROTOR_SUFFIX}", pos=body.pos, quat=body.quat)
        # the rotor's own mass is part of the link masses already; a negligible one keeps the body valid
        rotor.explicitinertial = True
        rotor.mass, rotor.inertia, rotor.ipos = 1e-6, [1e-9, 1e-9, 1e-9], joint.pos
        armature = float(joint.armature)
        rotor.add_joint(name=f"{joint.name}{ROTOR_SUFFIX}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=joint.axis,
                        pos=joint.pos, armature=armature, damping=joint.damping.copy(),
                        frictionloss=joint.frictionloss)
        joint.armature, joint.frictionloss = 0.0, 0.0
        joint.damping = [0.0, 0.0, 0.0]  # (MuJoCo's damping and stiffness are polynomial coefficients)
        k = float(stiffness[j])
        tendon = spec.add_tendon(name=f"{joint.name}_gear", stiffness=[k, 0.0, 0.0],
                                 damping=[2.0 * damping_ratio * (k * armature) ** 0.5, 0.0, 0.0])
        tendon.springlength = [0.0, 0.0]
        tendon.wrap_joint(f"{joint.name}{ROTOR_SUFFIX}", 1.0)
        tendon.wrap_joint(joint.name, -1.0)
        motors[j].target = f"{joint.name}{ROTOR_SUFFIX}"
    return spec


@lru_cache(maxsize=32)
def _elastic(file: str, size: int, mtime_ns: int, n: int, stiffness: tuple[float, ...],
             damping_ratio: float) -> mujoco.MjModel:
    return _elastic_spec(file, n, stiffness, damping_ratio).compile()


@dataclass(frozen=True)
class Transmission:
    """What robot.transmission makes of the MJCF: ``kind`` rigid or elastic, and for elastic the gear springs."""

    kind: str = "rigid"
    stiffness: tuple[float, ...] = ()
    damping_ratio: float = 0.0

    @classmethod
    def from_config(cls, cfg: Any, n: int) -> Transmission:
        from impc_bench.config import TRANSMISSIONS, per_joint
        from impc_bench.config.schema import TransmissionConfig

        if cfg is None:
            return cls()
        kind = str(cfg.kind)
        if kind not in TRANSMISSIONS:
            raise ConfigError(f"robot.transmission.kind={kind!r} is not allowed: expected one of {TRANSMISSIONS}")
        if kind == "rigid":
            if cfg.stiffness is not None:
                raise ConfigError("robot.transmission.stiffness is not allowed with robot.transmission.kind=rigid: "
                                  "expected null (or kind=elastic)")
            default = TransmissionConfig().damping_ratio
            if float(cfg.damping_ratio) != default:  # read by an elastic gear only: refused, not ignored
                raise ConfigError(f"robot.transmission.damping_ratio={cfg.damping_ratio!r} is not allowed with "
                                  f"robot.transmission.kind=rigid: expected its default {default} (only an elastic "
                                  "transmission has a spring to damp)")
            return cls()
        if cfg.stiffness is None:
            raise ConfigError("robot.transmission.stiffness=None is not allowed with kind=elastic: expected the gear's "
                              "torsional stiffness in N m/rad, one number or one per joint")
        stiffness = per_joint("robot.transmission.stiffness", cfg.stiffness, n)
        ratio = float(cfg.damping_ratio)
        if not 0.0 <= ratio <= 10.0:
            raise ConfigError(f"robot.transmission.damping_ratio={ratio!r} is not allowed: expected a number in "
                              "[0, 10]")
        return cls("elastic", tuple(float(v) for v in stiffness), ratio)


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
    #: robot.transmission: the simulated arm's (``plant_model``); ``nominal`` is always the rigid one
    transmission: Transmission = Transmission()
    #: robot.name: the label in summaries (None: the file's stem, "_elastic" appended for an elastic one)
    label: str | None = None

    @classmethod
    def load(cls, model_path: str, own_limits: Any = None, transmission: Any = None, label: str | None = None) -> Robot:
        """The robot of ``model_path`` (a path, or a name in models/); ``own_limits``: robot.limits;
        ``transmission``: robot.transmission; ``label``: robot.name."""
        file = model_file(str(model_path))
        if not Path(file).is_file():
            raise ConfigError(f"robot.model_path={str(model_path)!r} is not allowed: expected an existing MJCF file "
                              "(a path, or a name in the package's models/ folder)")
        stat = os.stat(file)
        model = _read(file, stat.st_size, stat.st_mtime_ns)
        n = check_drivable(model, str(model_path))
        names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j + 1}" for j in range(n))
        limits = joint_limits("robot.limits", _completed(own_limits), n) if own_limits_set(own_limits) else None
        return cls(str(model_path), file, model, n, names, limits, Transmission.from_config(transmission, n),
                   None if label is None else str(label))

    @classmethod
    def from_config(cls, robot_cfg: Any) -> Robot:
        """From the ``robot`` section of a configuration (model_path, limits, transmission, name)."""
        return cls.load(str(robot_cfg.model_path), robot_cfg.limits, getattr(robot_cfg, "transmission", None),
                        getattr(robot_cfg, "name", None))

    @property
    def name(self) -> str:
        """robot.name, or the model file's stem (arm3dof for robot=default, planar2, panda7, ...) with "_elastic"
        appended for an elastic transmission."""
        if self.label:
            return self.label
        stem = Path(self.file).stem
        return f"{stem}_elastic" if self.elastic else stem

    @property
    def elastic(self) -> bool:
        return self.transmission.kind == "elastic"

    def model_copy(self) -> mujoco.MjModel:
        """A private copy of the nominal (rigid) model: what a controller or a scenario derivation may know."""
        return copy.copy(self.nominal)

    def plant_model_copy(self) -> mujoco.MjModel:
        """A private copy of the simulated arm's model: the nominal one, or with an elastic transmission the
        model with rotor DoFs and gear springs (``_elastic_spec``). Its first n DoFs are the links."""
        if not self.elastic:
            return self.model_copy()
        stat = os.stat(self.file)
        return copy.copy(_elastic(self.file, stat.st_size, stat.st_mtime_ns, self.n_joints,
                                  self.transmission.stiffness, self.transmission.damping_ratio))

    def plant_spec(self) -> mujoco.MjSpec:
        """The simulated arm's model as an editable MjSpec (for actuator dynamics the plant compiles in)."""
        if self.elastic:
            return _elastic_spec(self.file, self.n_joints, self.transmission.stiffness,
                                 self.transmission.damping_ratio)
        return mujoco.MjSpec.from_file(self.file)

    def rotor_dofs(self, model: mujoco.MjModel) -> list[int]:
        """The DoF of each joint's rotor in a plant model (empty for a rigid one)."""
        if not self.elastic:
            return []
        return [int(model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{name}{ROTOR_SUFFIX}")])
                for name in self.joint_names]

    def torque_limit(self) -> tuple[float, ...]:
        """The hardware torque limit per joint (the actuators' ctrlrange)."""
        return tuple(float(v) for v in self.nominal.actuator_ctrlrange[:, 1])


def joint_count(model_path: str) -> int:
    """The number of joints n of an MJCF arm the harness can drive (``check_drivable``)."""
    return Robot.load(model_path).n_joints
