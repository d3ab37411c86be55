"""Computation time that costs (the ``timing`` config group, docs/model.md "Timing").

The paper's Fig. 5 is about real-time capability: a controller whose step takes longer than it has
cannot be used at that sampling period. ``timing.mode`` says when a command reaches the actuator:

- ``ideal``: at the control instant whose measurements it used, whatever the step took (the paper's
  simulation practice and every result before issue 28; the loop does not look at the time at all);
- ``measured``: the controller's step time, the CPU time of its thread (``time.thread_time_ns``: a
  process descheduled by the operating system is not charged for it) after that instant, rounded up to
  whole physics steps;
- ``fixed``: ``timing.compute_delay`` seconds after it (a stated compute time, reproducible bit for bit).

The sensors are still sampled at every control instant and the controller called there (a hardware timer
starts each period); the actuator holds the newest command that has arrived. A command later than one
period is a **deadline miss**: its period ran on the previous command, and it takes effect in a later
period (unless a newer command arrived first, which supersedes it). The plant's own I/O latency
(``plant.io_latency_steps``) adds to the compute time; whole periods of transport delay
(``plant.actuation_delay``) come before both.

Where the paper is silent (it never overruns its 1 ms), the choices are: rounding up to physics steps
(a command cannot act inside a step before it exists), no skipped controller calls (the controller of
a real-time loop that overruns is usually restarted at the next tick, which this is), and the newest
command wins (a late command never undoes a newer one).
"""

from __future__ import annotations

import math

import numpy as np

from impc_bench.config.schema import TIMING_MODES

__all__ = ["TIMING_MODES", "CommandSchedule", "lateness_steps"]


def lateness_steps(compute_ns: int, physics_dt: float) -> int:
    """Physics steps from the control instant until a command computed in ``compute_ns`` acts (rounded up:
    a command does not exist before its computation ends)."""
    if compute_ns <= 0:
        return 0
    # (1e-9 of a step below a whole number is that number: 125000 ns at 0.125 ms is one step, not two)
    return max(0, math.ceil(compute_ns / (physics_dt * 1e9) - 1e-9))


class CommandSchedule:
    """The actuator's command at every physics step when commands arrive late (pure bookkeeping, no MuJoCo).

    ``period(k, command, late_steps)`` is called once per control period k with the command issued at its
    instant and its lateness in physics steps (compute time plus the plant's I/O latency); it returns the
    (substeps, n) array of commands the actuator holds over that period's physics steps."""

    def __init__(self, substeps: int, initial: np.ndarray) -> None:
        self.substeps = substeps
        self.current = np.array(initial, dtype=float)  # the command in effect
        self.current_issued = -1  # the control step that issued it (-1: the holding torque before t = 0)
        self.pending: list[tuple[int, int, np.ndarray]] = []  # (arrival physics step, issued at k, command)
        self.out = np.zeros((substeps, len(self.current)))
        self.late = 0  # commands that arrived after the next control instant (deadline misses)

    def period(self, k: int, command: np.ndarray, late_steps: int) -> np.ndarray:
        out = self.out
        step = 0
        for length, held in self.period_runs(k, command, late_steps):
            out[step:step + length] = held
            step += length
        return out

    def period_runs(self, k: int, command: np.ndarray, late_steps: int) -> list[tuple[int, np.ndarray]]:
        """``period`` as runs: [(physics steps, the command held over them), ...] in order, their lengths summing
        to ``substeps`` (the plant steps each run in one ``mj_step(..., nstep)`` call). A run ends where a
        pending command arrives (it may be superseded and change nothing: the next run then holds the same)."""
        substeps = self.substeps
        s0 = k * substeps
        if late_steps > substeps:  # (exactly one period: it acts from the next instant on, in time)
            self.late += 1
        self.pending.append((s0 + late_steps, k, command.copy()))
        self.pending.sort(key=lambda item: item[0])
        runs = []
        step = 0
        while step < substeps:
            while self.pending and self.pending[0][0] <= s0 + step:
                _, issued, arrived = self.pending.pop(0)
                if issued > self.current_issued:  # a late command never undoes a newer one
                    self.current, self.current_issued = arrived, issued
            end = min(substeps, self.pending[0][0] - s0) if self.pending else substeps
            runs.append((end - step, self.current))
            step = end
        return runs
