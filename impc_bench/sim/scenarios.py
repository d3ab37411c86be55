"""Scenarios 1-5 for any robot: Table I's tightenings derived from the robot's own numbers.

The paper's arm keeps Table I exactly (conf/scenario/*.yaml). A robot that brings its own
Scenario-1 limits (``robot.limits``) gets Scenarios 2-5 in the spirit of Table I, each tightening
one limit on one joint so that it binds (``scenario.tighten``):

- position (Scenarios 3, 5): on the joint whose reference travels farthest away from zero, the
  limit is |q_start| + f_p * (max|q_ref| - |q_start|) (Table I: joint 3, 1.1 of 1.6 rad, f = 0.69);
- velocity (Scenario 4): on the joint with the largest peak reference speed, f_v * that peak
  (Table I: joint 3, 0.8 of 1.01 rad/s, f = 0.80);
- torque (Scenarios 2, 5): the demand is the inverse dynamics of the nominal model along the
  reference (rigid body, gravity, viscous and Coulomb friction), the torque a perfect tracker would
  need, and its static part the largest gravity load along the reference. The limit is set
  between them, hold + f_tau * (demand - hold), on the joint whose dynamic margin (demand - hold)
  is the largest share of its Scenario-1 limit: the limit binds when the reference accelerates,
  and the arm can still hold itself (a limit below the gravity load drops the arm, which is not
  Table I's Scenario 2: there the limit is 2 N m against a 0.6 N m gravity load on joint 2).
  robot.* variations do not move the scenario.

Every other joint keeps its Scenario-1 limit. The fractions are ``scenario.derive.*`` (0.7).
Pure functions apart from ``reference_demand``, which evaluates the robot's nominal model (cached).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from impc_bench.config import LIMIT_KINDS, ConfigError, JointLimits
from impc_bench.sim.reference import CosineReference
from impc_bench.sim.robot import Robot


def reference_peaks(reference: CosineReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|q_start|, max_t |q_ref|, max_t |qdot_ref|) per joint of q_ref = offset + A (1 - cos)."""
    start = np.abs(reference.offset)
    far = np.abs(reference.offset + 2.0 * reference.amplitude)
    return start, np.maximum(start, far), np.abs(reference.amplitude) * 2.0 * np.pi / reference.period


@lru_cache(maxsize=16)
def _demand(model_file: str, amplitude: tuple, offset: tuple, period: float, samples: int) -> tuple:
    import mujoco

    model = Robot.load(model_file).model_copy()  # a copy: its Coulomb friction is zeroed below
    data = mujoco.MjData(model)
    reference = CosineReference(np.array(amplitude), period, np.array(offset))
    t = np.linspace(0.0, period, samples, endpoint=False)
    q, qd, qdd = reference.sample(t)
    qdd[0] = reference.amplitude * (2.0 * np.pi / period) ** 2  # the t = 0 row: the motion has started
    peak, hold = np.zeros(model.nv), np.zeros(model.nv)
    coulomb = model.dof_frictionloss.copy()
    model.dof_frictionloss[:] = 0.0  # added below as the kinetic value, not the solver's soft constraint
    for k in range(samples):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(model, data)  # M qdd + C qdot + G + viscous damping
        np.maximum(peak, np.abs(data.qfrc_inverse + coulomb * np.sign(qd[k])), out=peak)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)  # the gravity load at this pose: bias force at rest
        np.maximum(hold, np.abs(data.qfrc_bias), out=hold)
    return tuple(float(v) for v in peak), tuple(float(v) for v in hold)


def reference_demand(robot: Robot | str, reference: CosineReference,
                     samples: int = 2000) -> tuple[np.ndarray, np.ndarray]:
    """(peak joint torque the reference needs, peak gravity load along it) [N m] on the nominal model of
    ``robot`` (a Robot, or its model file), over one period at ``samples`` points."""
    file = robot.file if isinstance(robot, Robot) else str(robot)
    peak, hold = _demand(file, tuple(reference.amplitude.tolist()), tuple(reference.offset.tolist()),
                         float(reference.period), int(samples))
    return np.array(peak), np.array(hold)


def derive_limits(base: JointLimits, tighten: list[str], reference: CosineReference,
                  demand: tuple[np.ndarray, np.ndarray] | None, position_fraction: float, velocity_fraction: float,
                  torque_fraction: float, key: str = "scenario.tighten") -> JointLimits:
    """The robot's Scenario-1 limits ``base`` with each kind in ``tighten`` set to bind on one joint."""
    unknown = [k for k in tighten if k not in LIMIT_KINDS]
    if unknown:
        raise ConfigError(f"{key}={list(tighten)!r} is not allowed: expected a subset of {list(LIMIT_KINDS)}")
    position, velocity, torque = (np.array(base.position), np.array(base.velocity), np.array(base.torque))
    start, far, speed = reference_peaks(reference)
    if "position" in tighten:
        travel = far - start
        if not (travel > 0).any():
            raise ConfigError(f"{key}={list(tighten)!r} is not allowed: expected a reference that moves away from "
                              "q = 0 on some joint (a symmetric position limit cannot bind otherwise)")
        j = int(np.argmax(travel))
        position[j] = min(position[j], start[j] + position_fraction * travel[j])
    if "velocity" in tighten:
        j = int(np.argmax(speed))
        velocity[j] = min(velocity[j], velocity_fraction * speed[j])
    if "torque" in tighten:
        if demand is None:
            raise ValueError("torque tightening needs the reference's torque demand")
        peak, hold = demand
        margin = (peak - hold) / torque
        if not (margin > 0).any():
            raise ConfigError(f"{key}={list(tighten)!r} is not allowed: expected a reference that needs more than "
                              "its gravity load on some joint (a torque limit cannot bind there without dropping "
                              "the arm)")
        j = int(np.argmax(margin))
        torque[j] = min(torque[j], hold[j] + torque_fraction * (peak[j] - hold[j]))
    return JointLimits(tuple(position.tolist()), tuple(velocity.tolist()), tuple(torque.tolist()))


#: a drawn reference stays within these shares of the robot's Scenario-1 limits (``check_reference``)
REFERENCE_MARGIN = {"position": 0.95, "velocity": 0.95, "torque": 0.9}


def reference_extremes(robot: Robot, reference: Any, samples_per_s: int = 200,
                       until: float | None = None) -> dict[str, np.ndarray]:
    """Per joint: max |q|, max |qdot| and the peak joint torque the nominal model needs (inverse dynamics,
    rigid body, gravity, viscous and kinetic Coulomb friction) over the reference's start-up and one period, or
    only up to ``until`` [s] when that is shorter (what an episode reads: a 1e6 s rest would be 2e8 samples)."""
    span = float(reference.periodic_from) + float(reference.period)
    if until is not None:
        span = min(span, float(until))
    series = reference_series(robot, reference, span, samples_per_s)
    return {kind: values.max(axis=0) for kind, values in series.items()}


def reference_series(robot: Robot, reference: Any, span: float, samples_per_s: int = 200) -> dict[str, np.ndarray]:
    """|q|, |qdot| and the joint torque the nominal model needs to follow the reference exactly (inverse
    dynamics: rigid body, gravity, viscous and kinetic Coulomb friction), sampled over [0, span] s: arrays
    (samples, n) per kind (position, velocity, torque)."""
    import mujoco

    t = np.linspace(0.0, span, max(2, int(span * samples_per_s)) + 1)
    q, qd, qdd = reference.sample(t)
    model = robot.model_copy()
    coulomb = model.dof_frictionloss.copy()
    model.dof_frictionloss[:] = 0.0
    data = mujoco.MjData(model)
    torque = np.zeros((len(t), model.nv))
    for k in range(len(t)):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(model, data)
        np.abs(data.qfrc_inverse + coulomb * np.sign(qd[k]), out=torque[k])
    gear = model.actuator_gear[:, 0]
    return {"position": np.abs(q), "velocity": np.abs(qd), "torque": torque / gear}


def demand_beyond(series: dict[str, np.ndarray], limits: JointLimits) -> dict[str, float]:
    """The share of the samples of ``reference_series`` at which the reference itself is beyond each of the
    scenario's limits on some joint: its position and velocity, and the torque the nominal arm needs to follow
    it. A controller that tracks the reference closely must exceed a limit about as often; one whose torque
    stays inside the input limit cannot track it there."""
    return {kind: float((values > np.asarray(getattr(limits, kind))).any(axis=1).mean())
            for kind, values in series.items()}


def torque_beyond_by_joint(series: dict[str, np.ndarray], limits: JointLimits) -> np.ndarray:
    """Per joint, the share of the samples of ``reference_series`` at which the torque the nominal arm needs
    exceeds that joint's input limit (``demand_beyond``'s torque share is that of any joint)."""
    return (series["torque"] > np.asarray(limits.torque)).mean(axis=0)


def check_reference(robot: Robot, reference: Any, limits: JointLimits, key: str, until: float | None = None) -> None:
    """A drawn reference inside the robot's Scenario-1 limits with a margin (``REFERENCE_MARGIN``) and
    within its torque capability over what an episode of ``until`` seconds reads (None: a whole period); else a
    ConfigError naming the joint and the numbers."""
    peaks = reference_extremes(robot, reference, until=until)
    for kind, share in REFERENCE_MARGIN.items():
        bound = share * np.asarray(getattr(limits, kind))
        over = np.flatnonzero(peaks[kind] > bound)
        if over.size:
            j = int(over[0])
            unit = {"position": "rad", "velocity": "rad/s", "torque": "N m"}[kind]
            raise ConfigError(f"{key} is not allowed: expected a trajectory within {share:.0%} of the robot's "
                              f"{kind} limit; joint {j + 1} reaches {peaks[kind][j]:.3g} {unit} of "
                              f"{getattr(limits, kind)[j]:.3g} (another seed, or smaller reference.amplitude)")
