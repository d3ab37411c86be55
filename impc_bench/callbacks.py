"""Hydra callback: at the end of a multirun, a table of which jobs failed and why."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("impc_bench")


class SweepReport(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from impc_bench.study.aggregate import collect

        root = Path(config.hydra.sweep.dir)
        if not root.is_dir():
            return
        frame = collect(root)
        if frame.empty:
            print(f"sweep {root}: no run wrote a summary.json")
            return
        bad = frame[frame["error"].notna() | ~frame["completed"].fillna(False).astype(bool)
                    | frame["diverged"].fillna(False).astype(bool)]
        print(f"sweep {root}: {len(frame)} runs, {len(bad)} failed or diverged")
        for _, row in bad.iterrows():
            why = row["error"] if isinstance(row["error"], str) else (
                f"diverged at {row['diverged_at_s']:.3f} s" if row["diverged"] else "incomplete")
            print(f"  {row['run_dir']}: {why}")
        if frame["error"].notna().any():
            # diverged runs are results; runs that failed to run make the sweep fail
            raise SystemExit(1)
