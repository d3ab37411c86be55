"""Hydra callback: a sweep's jobs keep their records when the sweep is stopped, and at the end of a
multirun, a table of which jobs failed and why."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("impc_bench")


class SweepReport(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """A signal to the sweep's parent is passed on to its running jobs, which write their records;
        the parent waits for them before it exits 130 / 143 (util/interrupts.py)."""
        from impc_bench.study.launch import cancel_sweep_jobs
        from impc_bench.util import interrupts

        interrupts.started()  # the sweep's parent: from now on a signal is passed on and the records are kept
        target = str(config.hydra.launcher.get("_target_", ""))
        if target.endswith("BasicLauncher"):  # the jobs run in this process, one after another
            interrupts.hold_job_setup(sweep=True)
        # an earlier, interrupted run of this sweep left its stop marker: this run starts afresh
        (Path(str(config.hydra.sweep.dir)) / interrupts.STOPPING_MARKER).unlink(missing_ok=True)
        if "joblib" in target:
            interrupts.ignore_signals_in_joblib_workers()
        if "joblib" in target or target.endswith("LocalLauncher"):  # pool workers: our child processes
            sweep_dir = Path(str(config.hydra.sweep.dir))
            interrupts.set_forwarder(lambda signum: interrupts.forward_to_children(signum, sweep_dir))
            interrupts.set_sweep_folder(sweep_dir)  # (a job stopped while its folder was made: its record, app.py)
        elif target.endswith("SlurmLauncher"):  # Slurm jobs: scancel sends SIGTERM, KillWait later SIGKILL
            folder = Path(str(config.hydra.launcher.submitit_folder)).parent
            interrupts.set_forwarder(lambda signum: cancel_sweep_jobs(folder))

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        """A single run: Hydra makes its folder and writes .hydra/ and the log next; a signal meanwhile is held
        and handed to the run, which writes its record (util/interrupts.hold_job_setup)."""
        from impc_bench.util import interrupts

        interrupts.started()
        interrupts.hold_job_setup()

    def on_run_end(self, config: DictConfig, **kwargs: Any) -> None:
        from impc_bench.util import interrupts

        interrupts.end_job_holds()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from impc_bench.study.aggregate import collect
        from impc_bench.util import interrupts

        interrupts.set_forwarder(None)
        interrupts.end_job_holds()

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
