"""The 10-run snapshot of the simulation's numbers (issue 30): for each run, SHA-256 digests of its recorded
arrays (q_true, q_meas, qd_meas, torque) and its J, as the single-episode loop gives them.
tests/test_engine.py checks that the loop and the batch engine with B = 1 both still give exactly these.

    python scripts/engine_snapshot.py            # print the digests
    python scripts/engine_snapshot.py --write    # tests/data/engine_snapshot.json (after an intended change of
                                                 # the numerics: say in the commit which and why)
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SNAPSHOT = ROOT / "tests" / "data" / "engine_snapshot.json"
SIGNALS = ("q_true", "q_meas", "qd_meas", "torque")
#: 10 runs over the controllers, arms and plant options (0.5 s each); IMPC without its fast path (exact)
RUNS: list[list[str]] = [
    ["controller=tdc"],
    ["controller=tsmc"],
    ["controller=impc", "impc.fast_path=false"],
    ["controller=ctc"],
    ["controller=tdc", "sensor.noise_counts=0.8", "seed=3"],
    ["controller=tdc", "plant.current_loop_hz=2000", "plant.io_latency_steps=2", "plant.actuation_delay=1"],
    ["controller=tsmc", "robot=arm3dof_elastic"],
    ["controller=tdc", "robot=planar2"],
    ["controller=impc", "impc.fast_path=false", "robot=panda7"],
    ["controller=tdc", "plant.warmstart=carry", "scenario='3'"],
]


def digest(result) -> dict[str, str]:
    out = {name: hashlib.sha256(result.signals[name].astype("<f8").tobytes()).hexdigest()[:32] for name in SIGNALS}
    out["cost_J"] = repr(float(result.summary["cost_J"]))
    return out


def items() -> list:
    from impc_bench.study.compose import compose_config
    from impc_bench.study.plan import resolve_runs

    out = []
    for words in RUNS:
        # the plant the snapshot was taken on: the friction time constant of four physics steps (the default
        # before the convergence study moved it to two, docs/model.md), so the snapshot still pins today's engine
        cfg = compose_config([*words, "duration=0.5", "plant.friction_regularization=1"])
        (spec,) = resolve_runs(cfg)
        out.append((cfg, spec))
    return out


def main(argv: list[str]) -> int:
    from impc_bench.study.episode import run_episode

    table = {" ".join(words): digest(run_episode(cfg, spec)) for words, (cfg, spec) in zip(RUNS, items())}
    print(json.dumps(table, indent=1))
    if "--write" in argv:
        SNAPSHOT.parent.mkdir(parents=True, exist_ok=True)
        SNAPSHOT.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n")
        print(f"wrote {SNAPSHOT}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
