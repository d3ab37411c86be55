"""What a tuning trial returns to the sweeper, and when a trial counts as failed (pure functions).

A trial is one episode; its objectives are computed from its summary (the fixed metric, never a
controller's own parameters). Used by ``app.main`` when ``objectives`` is set (conf/search/).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

#: a trial fails when the applied torque sits at the actuator's hardware limit on more steps than this
MAX_SATURATED_FRACTION = 0.01

OBJECTIVES: dict[str, Callable[[Mapping[str, Any]], float]] = {
    # RMS tracking error, mean over joints [deg] (measured positions, as Table II)
    "rms_error_mean_deg": lambda s: sum(s["rms_error_deg"]) / len(s["rms_error_deg"]),
    # RMS of the applied torque increment, mean over joints [N m]: smoothness
    "rms_delta_u_mean": lambda s: sum(s["rms_delta_u"]) / len(s["rms_delta_u"]),
    # J of eq. (39) with the fixed metric constants
    "cost_J": lambda s: s["cost_J"],
}


class TrialRejected(RuntimeError):
    """Raised by the task function so that the sweeper records the trial as failed."""


def rejection(summary: Mapping[str, Any], max_saturated: float = MAX_SATURATED_FRACTION) -> str | None:
    """Why a trial's episode does not count (diverged, failed, saturated), or None."""
    if "error" in summary:
        return f"run failed: {summary['error']}"
    if summary.get("diverged"):
        return f"diverged at {summary['diverged_at_s']:.3f} s ({summary['divergence_reason']})"
    if not summary.get("completed", False):
        return "incomplete"
    fraction = summary["hardware_limit_fraction"]
    if fraction > max_saturated:
        return (f"torque at the hardware limit on {100 * fraction:.2f} % of steps "
                f"(more than {100 * max_saturated:g} %)")
    return None


def objective_values(summary: Mapping[str, Any], names: list[str]) -> tuple[float, ...]:
    return tuple(float(OBJECTIVES[name](summary)) for name in names)
