"""One run executed: its robot, plant and controller built from the configuration, then the episode
loop (``sim.episode``). The one path every episode takes (the CLI, ``simulate``, tuning, scripts)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from impc_bench.config import RunSpec
from impc_bench.controllers.base import Controller
from impc_bench.controllers.registry import build_controller
from impc_bench.sim.episode import Chunk, EpisodeResult, guarded, simulate_episode
from impc_bench.sim.plant import ArmPlant
from impc_bench.sim.robot import Robot


def run_episode(cfg: Any, spec: RunSpec, progress: Callable[[int], None] | None = None,
                sink: Callable[[Chunk], None] | None = None, controller: Controller | None = None) -> EpisodeResult:
    """Simulate one episode of ``spec``. ``progress(k)`` is called every 1000 steps; ``sink(chunk)``
    with every recorded chunk (without a sink the result holds every step in memory). ``controller``:
    an already built controller (``testing.check_controller``); default: the one ``spec`` names."""
    rng = np.random.default_rng(int(cfg.seed))  # the episode's one generator (plant spread, encoder noise)
    robot = spec.robot if spec.robot is not None else Robot.from_config(cfg.robot)
    plant = ArmPlant(robot, cfg.robot, cfg.sensor, cfg.plant, spec.ts, rng)
    if controller is None:
        controller = guarded(lambda: build_controller(cfg, spec, plant.n_joints, plant.randomized), "its construction")
    return simulate_episode(cfg, spec, plant, controller, progress=progress, sink=sink)
