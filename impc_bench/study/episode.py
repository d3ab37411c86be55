"""One run executed: its robot, plant and controller built from the configuration, then the episode
loop (``sim.episode``). The one path every episode takes (the CLI, ``simulate``, tuning, scripts)."""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from impc_bench.config import RunSpec
from impc_bench.controllers.base import Controller
from impc_bench.controllers.registry import PLUGIN, build_controller, display_name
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
    return named(simulate_episode(cfg, spec, plant, controller, progress=progress, sink=sink), spec, controller)


def named(result: EpisodeResult, spec: RunSpec, controller: Controller) -> EpisodeResult:
    """An ad hoc plugin's summary gets ``name``: what tables, plots and CSVs call it (its class's ``name``, or
    the class name; ``registry.display_name``), beside ``controller`` ("plugin", its configuration section)."""
    if spec.controller == PLUGIN and result.summary:
        result.summary["name"] = display_name(type(controller), spec.controller)
    return result


def run_or_stop(cfg: Any, spec: RunSpec) -> EpisodeResult:
    """``run_episode`` for a study's loop: an episode that Ctrl-C or SIGTERM cut short (the loop keeps what it
    recorded and returns, completed: false) stops the study, raising ``Interrupted``, instead of being counted
    as a finished episode while the study goes on."""
    from impc_bench.util import interrupts

    result = run_episode(cfg, spec)
    if interrupts.received() is not None:
        raise interrupts.Interrupted(interrupts.received())
    return result


def raise_if_cut_short(summary: dict[str, Any]) -> dict[str, Any]:
    """``summary``, unless its episode stopped on SIGINT / SIGTERM (the loop keeps what it recorded and returns,
    completed: false): then ``Interrupted``, so that a study stops instead of taking it for a finished episode
    (``run_or_stop`` for the batch engine's results, whose episodes end together)."""
    if not summary.get("completed", True):
        from impc_bench.util import interrupts

        raise interrupts.Interrupted(interrupts.received() or signal.SIGINT)
    return summary


def run_batch(items: Sequence[tuple[Any, RunSpec]], threads: int | None = None, batch: int = 64,
              progress: Callable[[int], None] | None = None, lockstep_from: int = 2) -> list[EpisodeResult]:
    """Simulate many episodes, each as ``run_episode`` would (same numbers bit for bit): those of one
    controller class that the batch engine can step together (sim/batch.py ``refusal``) in lockstep batches
    of up to ``batch``, the others one by one. Results in the order of ``items``. ``lockstep_from``: the
    smallest group the engine steps (a lone episode is quicker in the single loop; 1 sends it through the
    engine too, as the tests do)."""
    from impc_bench.sim import batch as engine

    results: list[EpisodeResult | None] = [None] * len(items)
    built = []
    for cfg, spec in items:
        rng = np.random.default_rng(int(cfg.seed))
        robot = spec.robot if spec.robot is not None else Robot.from_config(cfg.robot)
        plant = ArmPlant(robot, cfg.robot, cfg.sensor, cfg.plant, spec.ts, rng)
        controller = guarded(lambda c=cfg, s=spec, p=plant: build_controller(c, s, p.n_joints, p.randomized),
                             "its construction")
        built.append((cfg, spec, plant, controller))
    groups: dict[Any, list[int]] = {}
    for index, (cfg, spec, plant, controller) in enumerate(built):
        key = (type(controller), spec.ts, round(cfg.duration / spec.ts), plant.substeps, plant.model.nq,
               int(cfg.plant.actuation_delay))
        groups.setdefault(key, []).append(index)
    for members in groups.values():
        for first in range(0, len(members), max(1, batch)):
            chunk = members[first:first + max(1, batch)]
            cfgs, specs, plants, controllers = (list(x) for x in zip(*(built[i] for i in chunk)))
            if len(chunk) >= lockstep_from and engine.refusal(cfgs, specs, plants) is None:
                for i, result in zip(chunk, engine.simulate_batch(cfgs, specs, plants, controllers, threads,
                                                                  progress=progress)):
                    results[i] = named(result, specs[chunk.index(i)], controllers[chunk.index(i)])
                continue
            for i in chunk:
                cfg, spec, plant, controller = built[i]
                results[i] = named(simulate_episode(cfg, spec, plant, controller, progress=progress), spec, controller)
    return [r for r in results if r is not None]
