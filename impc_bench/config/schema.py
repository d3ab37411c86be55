"""The configuration schema (Hydra structured configs): one dataclass per section, the user error
``ConfigError``, and the resolved per-run types ``JointLimits`` and ``RunSpec``.

Hydra/OmegaConf reject a value of the wrong type with their own message; ``config.checks`` adds the
range checks a type cannot express. Imports nothing of the simulation or the controllers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

# a name in the package's models/ folder (sim.robot.model_file resolves it): no machine path in summaries
DEFAULT_MODEL = "arm3dof.xml"
MAX_HORIZON = 200
SENSOR_ESTIMATORS = ("difference", "lowpass", "kalman")
CTC_MODELS = ("nominal", "plant")
KALMAN_JERK = 300.0  # sensor.kalman_jerk, rad s^-3 Hz^-1/2: results/noise_diagnosis.csv (jerk), docs/controllers.md


class ConfigError(ValueError):
    """A user error in the configuration; the CLI prints it as one line and exits with code 2."""


@dataclass
class LimitsConfig:
    """Table I: symmetric limits |q_i| <= position, |qdot_i| <= velocity, |tau_i| <= torque.

    Each is one number for every joint (Table I) or a list with one number per joint."""

    position: Any = 2.0  # rad
    velocity: Any = 2.0  # rad/s
    torque: Any = 4.0  # N m


@dataclass
class RobotLimitsConfig:
    """``robot.limits``: the robot's own Scenario-1 limits, each one number or one per joint; null
    (the default) leaves that kind to the scenario files (all null) or to Table I's Scenario 1."""

    position: Any = None  # rad
    velocity: Any = None  # rad/s
    torque: Any = None  # N m


@dataclass(frozen=True)
class JointLimits:
    """Resolved limits of one run: one value per joint (tuples, so a RunSpec stays hashable)."""

    position: tuple[float, ...]
    velocity: tuple[float, ...]
    torque: tuple[float, ...]

    def as_dict(self) -> dict[str, list[float]]:
        return {"position": list(self.position), "velocity": list(self.velocity), "torque": list(self.torque)}


LIMIT_KINDS = ("position", "velocity", "torque")


@dataclass
class DerivedScenarioConfig:
    """How Scenarios 2-5 tighten a robot's own Scenario-1 limits (``robot.limits``), in the spirit of
    Table I (impc_bench/sim/scenarios.py): on one joint, the limit is set to this fraction of what the
    reference needs there. Table I tightens joint 3 to 69 % (position, 1.1 of 1.6 rad) and 80 %
    (velocity, 0.8 of 1.01 rad/s) of the reference's peak; all three fractions default to 0.7."""

    position_fraction: float = 0.7  # of the reference's excursion from the start pose
    velocity_fraction: float = 0.7  # of the reference's peak speed
    torque_fraction: float = 0.7  # of the reference's peak torque above its gravity load (inverse dynamics)


@dataclass
class VariantConfig:
    """One run of a scenario; unset fields fall back to the scenario's / top-level values."""

    name: str = "main"
    limits: Optional[LimitsConfig] = None
    # which limits this variant tightens when the robot brings its own limits (robot.limits); null:
    # the scenario's `tighten`
    tighten: Optional[list[str]] = None
    horizon: Optional[int] = None
    ts: Optional[float] = None
    controllers: Optional[list[str]] = None


@dataclass
class ScenarioConfig:
    name: str = "1"
    description: str = ""
    controllers: list[str] = field(default_factory=lambda: ["impc", "tdc", "tsmc"])
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    # Empty: one run with the scenario's limits. Scenario 6 and the Ts sweep list several.
    variants: list[VariantConfig] = field(default_factory=list)
    # For a robot with its own limits (robot.limits set): the limits this scenario tightens, a subset
    # of ("position", "velocity", "torque"); `limits` above is then not used (Table I is the paper
    # arm's). Empty: the robot's own Scenario-1 limits.
    tighten: list[str] = field(default_factory=list)
    derive: DerivedScenarioConfig = field(default_factory=DerivedScenarioConfig)


@dataclass
class MultisineConfig:
    """``reference=multisine``: per joint a sum of ``harmonics`` sines of the base period, band-limited."""

    base_period: float = 10.0  # s: every frequency is a whole multiple of 1 / base_period (periodic)
    max_frequency_hz: float = 0.5  # band limit
    harmonics: int = 3  # sines per joint
    ramp: float = 2.5  # s: the smooth (quintic) envelope that starts the motion from rest


@dataclass
class WaypointsConfig:
    """``reference=waypoints``: minimum-jerk moves through ``count`` random waypoints and back, with rests."""

    count: int = 4  # waypoints per cycle (then back to the start pose)
    rest: float = 0.5  # s at each waypoint
    min_move: float = 0.5  # s: the shortest move


REFERENCE_FAMILIES = ("cosine", "multisine", "waypoints")


@dataclass
class ReferenceConfig:
    """The joint reference (impc_bench/sim/reference.py). ``cosine`` (the paper's, inferred from Section
    V-A): q_ref_i(t) = offset_i + A_i (1 - cos(2 pi t / T)). ``multisine`` and ``waypoints`` (drawn from
    ``seed``) move each joint over the same range [offset_i, offset_i + 2 A_i] no faster than the cosine's
    peak speed A_i 2 pi / T, start at rest at the offset and are periodic after a start-up."""

    family: str = "cosine"
    amplitude: list[float] = field(default_factory=lambda: [0.5, 0.2, 0.8])  # rad
    period: float = 5.0  # s
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # rad, q_ref(0) and the start pose
    seed: int = 0  # the families' draw (not the episode's seed: a reference is the same for every episode)
    multisine: MultisineConfig = field(default_factory=MultisineConfig)
    waypoints: WaypointsConfig = field(default_factory=WaypointsConfig)


TRANSMISSIONS = ("rigid", "elastic")


@dataclass
class TransmissionConfig:
    """robot.transmission: how each motor drives its link (docs/model.md). ``rigid``: one DoF per joint, the
    rotor inertia reflected onto it (the MJCF as written). ``elastic``: per joint a rotor DoF (the joint's
    armature, damping and Coulomb friction, on the motor side of the gear) coupled to the link by a torsional
    spring-damper (Spong's flexible-joint model): the torque acts on the rotor. Controllers still see n joints."""

    kind: str = "rigid"
    # N m/rad, link side, one number or one per joint (elastic only; the gear's catalogue stiffness)
    stiffness: Any = None
    # the spring's damping as a ratio of critical against the rotor's reflected inertia: d = 2 zeta sqrt(k J_r)
    damping_ratio: float = 0.05


@dataclass
class RobotConfig:
    """Variations of the simulated arm; the controllers' parameters never follow them."""

    model_path: str = DEFAULT_MODEL
    # The robot's own Scenario-1 limits (one number or a list per joint each). All null: the scenario
    # files' limits (Table I, the paper's arm). Any set: Scenarios 2-5 are derived from these
    # (scenario.tighten, scenario.derive; impc_bench/sim/scenarios.py); a kind left null takes Table I's
    # Scenario-1 value (2 rad, 2 rad/s, 4 N m).
    limits: Optional[RobotLimitsConfig] = field(default_factory=lambda: RobotLimitsConfig())
    payload_mass: float = 0.0  # kg, point mass at the tool tip
    mass_scale: float = 1.0  # scales every link mass and inertia
    friction_scale: float = 1.0  # scales viscous damping and Coulomb frictionloss
    # Per-joint factors on the MJCF's numbers (one number for every joint or a list of n; 1 = as written): the
    # Coulomb friction, the viscous friction and the reflected rotor inertia (armature) of each joint (its
    # rotor's in an elastic arm). The sensitivity study and the calibration vary them (docs/model.md).
    coulomb_scale: Any = 1.0
    viscous_scale: Any = 1.0
    rotor_inertia_scale: Any = 1.0
    # Relative spread s in [0, 1): each link's mass and inertia (one factor per link) and each joint's
    # viscous and Coulomb friction (one factor each) are multiplied by a factor drawn uniformly from
    # [1 - s, 1 + s] per episode from the seed; the drawn factors go into summary.json. 0 = off.
    randomize: float = 0.0
    transmission: TransmissionConfig = field(default_factory=TransmissionConfig)
    # the robot's name in summaries and tables; null: the model file's stem (arm3dof), with "_elastic" appended
    # for an elastic transmission
    name: Optional[str] = None


ENCODER_SIDES = ("motor", "link")


@dataclass
class SensorConfig:
    """Incremental encoder on the motor shaft behind the gear (Section V-A), and the velocity
    estimate every controller receives (part of the sensor model, the same for all controllers)."""

    # one number for every joint, or a list with one per joint
    encoder_counts_per_rev: Any = 2000
    gear_ratio: Any = 100.0
    # where the encoder sits: on the motor shaft (the paper's, Section V: "Mounted on each motor") or on the
    # link; the same with a rigid transmission, the rotor's angle with an elastic one
    encoder_side: str = "motor"
    # 0 = off: the backward difference of the quantised positions (the paper's setting). > 0: a
    # first-order low-pass of that difference with this cut-off [Hz], discretised exactly (ZOH).
    velocity_filter_hz: float = 0.0
    # Additive Gaussian encoder noise: standard deviation in counts, added before the rounding to
    # counts (drawn from the episode's seeded generator). 0 = off.
    noise_counts: float = 0.0
    # What every controller receives (impc_bench/sim/estimator.py, docs/controllers.md): one of
    # SENSOR_ESTIMATORS. difference: the encoder and its backward difference (low-passed when
    # velocity_filter_hz > 0, as before); lowpass: the same with velocity_filter_hz required > 0;
    # kalman: a steady-state Kalman filter per joint (constant-acceleration model) gives q, qdot.
    estimator: str = "difference"
    # kalman: the white jerk's spectral density j [rad s^-3 Hz^-1/2] (the process noise); see
    # docs/controllers.md for how it was chosen
    kalman_jerk: float = KALMAN_JERK


@dataclass
class PlantConfig:
    # s, the MuJoCo step; the control period is an integer multiple of it (the torque is held across the
    # steps of a period, the sensors read at the control instants). 0.125 ms: with the friction time constant
    # tied to it (below) every Table II quantity is within 5 % of the finest setting of the convergence study
    # (impc-bench convergence, results/convergence.csv, docs/model.md); RK4 because Euler is first order
    # (impc-bench check-integrator).
    physics_dt: float = 0.000125
    integrator: str = "RK4"  # MuJoCo integrator name: Euler, RK4, implicit, implicitfast
    # Coulomb friction is MuJoCo's friction loss: a constraint whose regularisation lets a joint under a load
    # below its Coulomb friction creep at a velocity proportional to the constraint's time constant
    # (docs/model.md). The time constant is tied to the physics step, tau_f = FRICTION_STEPS (4) x physics_dt x
    # friction_regularization, so the friction converges to hard Coulomb friction as the step shrinks. A factor
    # in [0.25, 1000]: 1 = four physics steps (the unit of the convergence study's x1, x0.5, x0.25), 0.25 = one
    # step (the smallest for which the regularised law holds: below it the creep rises again). The default,
    # 0.5 (two steps, 0.25 ms; MuJoCo's own smallest time constant, its "refsafe" bound of 2 x timestep), is the
    # convergence study's choice: at x1 TSMC's joint-2 error is 6-7 % off the finest setting (docs/model.md).
    friction_regularization: float = 0.5
    # Actuator dynamics, off by default. A first-order current (torque) loop of this bandwidth [Hz] between
    # the command and the motor torque (MuJoCo's exact first-order actuator filter; servo amplifiers of small
    # DC motors close it at 1-5 kHz). 0 = the torque follows the command at once.
    current_loop_hz: float = 0.0
    # I/O latency inside a control period [physics steps]: the command reaches the motor this many physics
    # steps after the sensors were read (a PCI card's conversion and transfer, tens to hundreds of us); the
    # previous command acts meanwhile. Less than one period (plant.actuation_delay counts whole periods).
    io_latency_steps: int = 0
    # MuJoCo's constraint solver (here: the friction losses) starts each step from the last step's
    # accelerations (its warm start). "period": from zero at the start of each control period, as
    # mujoco.rollout does for each call, so that an episode gives the same numbers in the batch engine
    # (sim/batch.py, issue 30) as alone; "carry": carried across periods (the loop before issue 30). Either
    # changes a step's result by rounding only (1e-21 rad); the encoder's rounding can turn that into one
    # count some seconds later, so the two give statistically, not bit-for-bit, the same episode.
    warmstart: str = "period"
    # Divergence: the episode stops when a joint goes this far (rad) or this fast (rad/s).
    divergence_position: float = 3.5
    divergence_velocity: float = 30.0
    # The applied torque lags the command by this many control periods (bus/driver transport
    # delay); the controller is not told (its u_prev is its own last command). 0 = none.
    actuation_delay: int = 0


TIMING_MODES = ("ideal", "measured", "fixed")


@dataclass
class TimingConfig:
    """When a command reaches the actuator (the ``timing`` group, sim/timing.py): ``ideal`` at the control
    instant whatever the step took (the paper's simulation practice, the default); ``measured`` after the
    controller's step time (the CPU time of its thread, rounded up to physics steps; later than one period
    is a deadline miss and the actuator holds the previous command); ``fixed`` after ``compute_delay``."""

    mode: str = "ideal"
    # s, the stated compute time of timing=fixed (read only there)
    compute_delay: float = 0.0


@dataclass
class PresetFolderConfig:
    """``tuning.dir``: with ``tuning=tuned``, the folder whose ``tuned_<robot>.yaml`` gives the tuned parameters
    (what ``impc-bench tune --preset-dir`` wrote) instead of the package's conf/presets/; null: those."""

    dir: Optional[str] = None


DISTURBANCE_KINDS = ("pulse", "step")


@dataclass
class DisturbanceConfig:
    """An external torque on one joint (not seen by the controller): ``magnitude`` N m from ``start``
    for ``duration`` s (pulse), or from ``start`` on (step). magnitude 0 = off."""

    kind: str = "pulse"
    joint: int = 1  # 1-based
    start: float = 5.0  # s
    duration: float = 0.1  # s, pulse only
    magnitude: float = 0.0  # N m


@dataclass
class TDCConfig:
    """Time-delay control, paper ref. [36]; gains from Section V-A.

    The error dynamics are set by omega_n and zeta (Section V-A: kP = omega_n^2, kD = 2 zeta
    omega_n; the paper's 8 rad/s and 1 give kP = 64, kD = 16). ``kp`` / ``kd``, when set, win
    over the value derived from omega_n and zeta (each on its own).
    """

    omega_n: float = 8.0  # rad/s
    zeta: float = 1.0
    kp: Optional[float] = None
    kd: Optional[float] = None
    gbar: list[float] = field(default_factory=lambda: [14.0, 32.0, 80.0])


@dataclass
class CTCConfig:
    """Computed-torque control from the controller's own MuJoCo model (controllers/ctc.py): the error
    dynamics as TDC's (kP = omega_n^2, kD = 2 zeta omega_n unless ``kp`` / ``kd`` are set). ``model``:
    ``nominal`` (the unperturbed robot file) or ``plant`` (the same robot.* variations as the plant: the
    oracle); one of CTC_MODELS."""

    omega_n: float = 8.0  # rad/s, TDC's paper value (Section V-A)
    zeta: float = 1.0
    kp: Optional[float] = None
    kd: Optional[float] = None
    model: str = "nominal"
    # Coulomb friction in h_hat: f_c sign(qdot_ref) (reference, default: sign(qdot) of the received velocity
    # sticks and slips, 3.5 deg RMS on joint 2 vs 0.048 in 5 s of Scenario 1), f_c sign(qdot) (velocity) or none
    coulomb: str = "reference"


TSMC_LAWS = ("constant_decay", "inverse_decay")


@dataclass
class TSMCConfig:
    """TDC with adaptive sliding mode, paper ref. [40]; see controllers/tsmc.py for the laws."""

    omega_n: float = 8.0  # rad/s, as TDC's
    zeta: float = 1.0
    kp: Optional[float] = None
    kd: Optional[float] = None
    gbar: list[float] = field(default_factory=lambda: [14.0, 32.0, 80.0])
    epsilon: list[float] = field(default_factory=lambda: [0.002, 0.001, 0.001])
    alpha: float = 50.0
    phi: float = 2.5e4
    # adaptive law of the switching gain K (controllers/tsmc.py): one of TSMC_LAWS
    law: str = "constant_decay"
    # optional ceiling on K (null = none); in the units of K (rad/s^2, scaled by gbar^-1 into N m)
    gain_max: Optional[float] = None


@dataclass
class MetricConfig:
    """Constants of the score: J of eq. (39) uses these, never a controller's own parameters.

    Defaults are the paper's IMPC weights and gbar (Section V-A), with which the paper scored all
    three controllers; changing ``impc.*`` therefore never rescales another controller's J.
    """

    q_weights: list[float] = field(default_factory=lambda: [500.0, 10.0, 50.0, 1.0])
    r_weights: list[float] = field(default_factory=lambda: [5.0, 5.0, 5.0])
    gbar: list[float] = field(default_factory=lambda: [14.0, 32.0, 80.0])


@dataclass
class IMPCConfig:
    """Incremental MPC, Section III-B; Q and R from Section V-A."""

    gbar: list[float] = field(default_factory=lambda: [14.0, 32.0, 80.0])
    # diag of Q in blocks (q, qdot, q_prev, qdot_prev), each applied to all three joints
    q_weights: list[float] = field(default_factory=lambda: [500.0, 10.0, 50.0, 1.0])
    r_weights: list[float] = field(default_factory=lambda: [5.0, 5.0, 5.0])
    solver: str = "daqp"
    # Soft state constraints (exact penalty): cost slack_linear*s + slack_quadratic*s^2 per slack.
    slack_linear: float = 1.0e5
    slack_quadratic: float = 10.0
    state_constraints: bool = True
    # Solve the separable OCP as one QP per joint (same optimum): true, false, or null = auto
    # (split from SPLIT_FROM_HORIZON on, where it is faster; measured in impc-bench bench-latency)
    split_joints: Optional[bool] = None
    # Primal feasibility tolerance of the QP, in the units of its rows (rad, rad/s, N m: rows are
    # scaled so; 1e-7 rad is 1/300 of an encoder count). Tighter values (1e-10) make DAQP refine
    # the near-singular working sets of long horizons at every step (N = 60: p99 3 ms vs 0.1 ms).
    tolerance: float = 1.0e-7
    max_iterations: int = 1000
    # The single QP's unconstrained minimiser (a precomputed linear map of the step's linear term) is its
    # solution whenever it satisfies every row strictly (KKT with no active row): the solver is then not
    # called. false: the solver at every step, the path before issue 30 bit for bit. (split_joints always
    # tests each joint's minimiser, within ``tolerance``, as it did before.)
    fast_path: bool = True


@dataclass
class PluginConfig:
    """``controller=plugin``: a controller class from the Python path and its parameters (a free
    mapping handed to the class as ``params``; docs/controllers.md)."""

    cls: str = ""  # "module:ClassName"
    params: dict[str, Any] = field(default_factory=dict)
    # tuned parameters of ad hoc classes by their "module:ClassName" (a tuned preset file writes them, several per
    # robot; the entry of ``cls`` is applied under ``params``); empty without tuning=tuned
    presets: dict[str, Any] = field(default_factory=dict)


@dataclass
class OutputConfig:
    plots: bool = True
    progress: bool = True  # tqdm bar when attached to a terminal
    # Reuse a run folder whose summary.json is complete and has the same config hash
    skip_existing: bool = False
    # timeseries.csv keeps every record_every-th step (the metrics always use every step)
    record_every: int = 1
    # recording memory: the loop's arrays hold this many seconds; full chunks go to disk and metrics
    chunk_seconds: float = 60.0
    # refuse (before simulating) a run estimated to take longer than max_wall_hours or to write more
    # than the free disk, unless allow_long
    allow_long: bool = False
    max_wall_hours: float = 1.0


@dataclass
class Config:
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    # Set by `controller=NAME`; None runs the scenario's own list.
    controllers: Optional[list[str]] = None
    ts: float = 0.001  # control (sampling) period, s
    horizon: int = 15
    duration: float = 30.0  # s
    seed: int = 0
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    tuning: PresetFolderConfig = field(default_factory=PresetFolderConfig)  # tuning.dir (the group: tuning=)
    # which parameter preset the controllers' sections started from (set by conf/tuning/)
    preset: str = "paper"
    metric: MetricConfig = field(default_factory=MetricConfig)
    tdc: TDCConfig = field(default_factory=TDCConfig)
    tsmc: TSMCConfig = field(default_factory=TSMCConfig)
    ctc: CTCConfig = field(default_factory=CTCConfig)
    impc: IMPCConfig = field(default_factory=IMPCConfig)
    plugin: PluginConfig = field(default_factory=PluginConfig)
    output: OutputConfig = field(default_factory=OutputConfig)


@dataclass(frozen=True)
class RunSpec:
    """One fully resolved episode: which controller, with which limits, horizon and period."""

    scenario: str
    variant: str
    controller: str
    limits: JointLimits
    horizon: int
    ts: float
    #: the run's ``sim.robot.Robot`` (built once per run by study.plan.resolve_runs); not part of the
    #: spec's identity
    robot: Any = field(default=None, compare=False, hash=False, repr=False)

    @property
    def label(self) -> str:
        return self.controller if self.variant == "main" else f"{self.variant}/{self.controller}"
