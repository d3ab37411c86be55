"""The plausible plant space of the paper's arm (issue 27, parts 3, 4 and 6): the factors the sensitivity study
screens and the calibration fits, each with its bounds and the reason for them, and what a point of the space
does to a configuration (overrides of robot=arm3dof_elastic). One episode per controller and point, Scenario 1
at the paper presets; every quantity of Table II and every Scenario-1 claim's margin (study/claims.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

#: the arm every point starts from: the paper's, with elastic gears and motor-side encoders
BASE_ROBOT = "arm3dof_elastic"
#: the cited gear stiffness of arm3dof_elastic (conf/robot/arm3dof_elastic.yaml), N m/rad
BASE_STIFFNESS = (4700.0, 3400.0, 1000.0)
TABLE2_CONTROLLERS = ("impc", "tdc", "tsmc", "ctc")
#: the paper's Table II (1e-2 deg) and J of eq. (39) (Section V-B)
PAPER = {"tdc": (2.38, 1.50, 8.56, 16.2475), "tsmc": (1.36, 1.16, 3.05, 16.1185), "impc": (1.17, 0.68, 3.93, 3.3716)}


@dataclass(frozen=True)
class Factor:
    name: str
    low: float
    high: float
    scale: str  # "log" (uniform in log), "linear", "int" (whole numbers low..high), "choice" (low or high)
    why: str

    def value(self, unit: float) -> float:
        """The factor's value at ``unit`` in [0, 1] (Morris levels, or a calibration trial's draw)."""
        unit = min(max(float(unit), 0.0), 1.0)
        if self.scale == "log":
            return math.exp(math.log(self.low) + unit * (math.log(self.high) - math.log(self.low)))
        if self.scale == "int":
            return float(min(int(self.low + unit * (self.high - self.low + 1)), int(self.high)))
        if self.scale == "choice":
            return self.high if unit >= 0.5 else self.low
        return self.low + unit * (self.high - self.low)


FACTORS: tuple[Factor, ...] = (
    Factor("coulomb_1", 0.5, 2.0, "log", "joint-1 Coulomb friction x the published small-arm value (1.3 N m): "
           "harmonic-drive friction varies about 2x with lubricant temperature and load (Harmonic Drive catalogue, "
           "no-load running torque curves)"),
    Factor("coulomb_2", 0.5, 2.0, "log", "joint-2 Coulomb friction x 1.5 N m, as joint 1"),
    Factor("coulomb_3", 0.5, 2.0, "log", "joint-3 Coulomb friction x 0.5 N m, as joint 1"),
    Factor("viscous", 0.5, 2.0, "log", "viscous friction of every joint x the published values, as Coulomb"),
    Factor("rotor_inertia", 0.8, 1.25, "log", "reflected rotor inertia x the catalogue rotor's: the gear's input "
           "inertia and the motor variant add up to about 25 %"),
    Factor("gear_stiffness", 0.3, 20.0, "log", "gear stiffness x the RSF-B catalogue values: a planetary gearhead "
           "of the same size is about 3x softer; x20 is nearly rigid"),
    Factor("current_loop_hz", 300.0, 5000.0, "log", "current-loop bandwidth of a small DC-motor servo amplifier"),
    Factor("io_latency_steps", 0.0, 6.0, "int", "I/O latency of a PCI card: 0-750 us (0.125 ms physics steps)"),
    Factor("encoder_counts", 2000.0, 8000.0, "choice", "2000 counts per motor revolution (the paper) read x1 or "
           "in quadrature x4"),
    Factor("noise_counts", 0.0, 1.0, "linear", "encoder noise, standard deviation in counts (0 = ideal)"),
)
FACTOR_NAMES = tuple(f.name for f in FACTORS)


def values(units: Sequence[float]) -> dict[str, float]:
    """A point of the space from unit coordinates (one per factor, FACTORS' order)."""
    if len(units) != len(FACTORS):
        raise ValueError(f"expected {len(FACTORS)} unit coordinates, got {len(units)}")
    return {f.name: f.value(u) for f, u in zip(FACTORS, units)}


def overrides(point: Mapping[str, float]) -> list[str]:
    """The configuration overrides of a point (robot=arm3dof_elastic plus robot, sensor and plant keys)."""
    stiffness = ",".join(repr(round(k * point["gear_stiffness"], 6)) for k in BASE_STIFFNESS)
    return [f"robot={BASE_ROBOT}",
            f"robot.coulomb_scale=[{point['coulomb_1']!r},{point['coulomb_2']!r},{point['coulomb_3']!r}]",
            f"robot.viscous_scale={point['viscous']!r}", f"robot.rotor_inertia_scale={point['rotor_inertia']!r}",
            f"robot.transmission.stiffness=[{stiffness}]", f"plant.current_loop_hz={point['current_loop_hz']!r}",
            f"plant.io_latency_steps={int(point['io_latency_steps'])}",
            f"sensor.encoder_counts_per_rev={int(point['encoder_counts'])}",
            f"sensor.noise_counts={point['noise_counts']!r}"]


def evaluate(point: Mapping[str, float], controllers: Sequence[str] = TABLE2_CONTROLLERS, duration: float = 10.0,
             extra: Sequence[str] = ()) -> dict[str, Any]:
    """Scenario 1 at the paper presets on the plant of ``point``, one episode per controller: the Table II
    quantities as ``<controller>_rms_<j>`` (1e-2 deg) and ``<controller>_J``, the claims' margins and verdicts
    (with IMPC, TDC and TSMC run), and ``diverged`` (how many controllers diverged)."""
    from impc_bench.study.claims import claim_margins
    from impc_bench.study.compose import make_cfg
    from impc_bench.study.episode import run_or_stop
    from impc_bench.study.plan import resolve_runs

    out: dict[str, Any] = {}
    summaries = {}
    diverged = 0
    for controller in controllers:
        cfg = make_cfg(f"controller={controller}", f"duration={duration!r}", *overrides(point), *extra)
        summary = run_or_stop(cfg, resolve_runs(cfg)[0]).summary
        summaries[controller] = summary
        diverged += bool(summary["diverged"])
        for j, value in enumerate(summary["rms_error_deg"], start=1):
            out[f"{controller}_rms_{j}"] = 100.0 * value if not summary["diverged"] else math.nan
        out[f"{controller}_J"] = summary["cost_J"] if not summary["diverged"] and summary["cost_J"] is not None \
            else math.nan
    out["diverged"] = diverged
    if all(c in summaries for c in ("impc", "tdc", "tsmc")):
        margins = claim_margins(summaries["impc"], summaries["tdc"], summaries["tsmc"])
        for name, margin in margins.items():
            out[f"claim_{name}"] = margin
    return out


def misfit(quantities: Mapping[str, float], fitted: Sequence[str] = ("tdc", "impc")) -> dict[str, float]:
    """The squared log ratio to the paper per fitted quantity (TDC's and IMPC's rows of Table II: 3 RMS + J each)
    and their sum ``misfit``; a quantity without a number (a diverged run) counts as a ratio of 100."""
    parts: dict[str, float] = {}
    for controller in fitted:
        paper = PAPER[controller]
        for j in range(3):
            parts[f"{controller}_rms_{j + 1}"] = _squared_log(quantities.get(f"{controller}_rms_{j + 1}"), paper[j])
        parts[f"{controller}_J"] = _squared_log(quantities.get(f"{controller}_J"), paper[3])
    parts["misfit"] = float(sum(parts.values()))
    return parts


def _squared_log(value: Any, paper: float) -> float:
    if value is None or not math.isfinite(float(value)) or float(value) <= 0:
        return math.log(100.0) ** 2
    return (math.log(float(value)) - math.log(paper)) ** 2
