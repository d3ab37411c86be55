"""The reference families per robot (docs/model.md, "Reference families"): results/fig15_reference_families.png
and its CSV, drawn from each robot's composed configuration."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from impc_bench.results.plots import save  # noqa: E402
from impc_bench.util.files import write_csv  # noqa: E402

FAMILIES = ("cosine", "multisine", "waypoints")


def families_figure(robots: list[str], path: Path, seed: int = 1, seconds: float = 20.0) -> None:
    """One row per robot, one column per family (seed ``seed``): every joint's q_ref(t) - offset."""
    from impc_bench.sim.reference import make_reference
    from impc_bench.study.compose import compose_config

    fig, axes = plt.subplots(len(robots), len(FAMILIES), figsize=(4.6 * len(FAMILIES), 2.4 * len(robots) + 0.8),
                             sharex=True, squeeze=False)
    t = np.linspace(0.0, seconds, 2001)
    table = {"t": t}
    for r, robot in enumerate(robots):
        for c, family in enumerate(FAMILIES):
            cfg = compose_config([f"robot={robot}", f"reference={family}", f"reference.seed={seed}"])
            reference = make_reference(cfg.reference)
            q, _, _ = reference.sample(t)
            ax = axes[r, c]
            for j in range(q.shape[1]):
                relative = q[:, j] - q[0, j]
                ax.plot(t, relative, lw=0.9, label=f"joint {j + 1}")
                table[f"{robot}|{family}|joint {j + 1}"] = relative
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(family + ("" if family == "cosine" else f" (seed {seed})"), fontsize=10)
            if c == 0:
                ax.set_ylabel(f"{robot}\nq_ref - q_ref(0) [rad]", fontsize=9)
            if r == len(robots) - 1:
                ax.set_xlabel("time [s]")
        axes[r, -1].legend(fontsize=6, loc="upper right", ncol=2)
    fig.suptitle("Reference families per robot: the same range and peak speed as the robot's cosine", fontsize=11)
    fig.tight_layout()
    save(fig, path)
    write_csv(Path(path).with_suffix(".csv"), pd.DataFrame(table), float_format="%.6g")
