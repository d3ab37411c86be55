"""Where a study's episodes run: local processes, or Slurm jobs through submitit (``--launcher slurm``).

One object, two uses:
- ``Launcher.map(fn, tasks)``: independent tasks (a benchmark's test episodes) in order; local: a
  forked process pool; slurm: the tasks cut into contiguous chunks, one array job per chunk
  (``submitit.AutoExecutor.map_array``), results gathered in the tasks' order. Every task is
  deterministic (its own seed), so the results equal a local run's whatever the chunking.
- ``Launcher.hydra_overrides()``: the same choice for the studies that are Hydra multiruns (reproduce,
  robustness): the joblib launcher, or hydra-submitit-launcher's ``submitit_slurm``.

Slurm needs the ``cluster`` extra (submitit, hydra-submitit-launcher) and ``sbatch`` on the PATH; the
jobs run the same Python on a shared file system (the submitit folder, the results).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import shutil
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from impc_bench.config import ConfigError

LAUNCHERS = ("local", "slurm")
#: BLAS single-threaded in every job: the jobs are the parallelism
SINGLE_THREADED_SETUP = ["export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 MPLBACKEND=Agg"]


def check_slurm(partition: str | None, partition_key: str, launcher_key: str) -> None:
    """Slurm answers (``sinfo``) and has ``partition`` (None: its default): a ConfigError in one line where
    submitit's submission would fail in a traceback (sbatch: "Unable to contact slurm controller")."""
    import subprocess

    try:
        proc = subprocess.run(["sinfo", "--noheader", "--format=%P"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ConfigError(f"{launcher_key} is not allowed here: Slurm does not answer (sinfo: {exc})") from None
    if proc.returncode != 0:
        reason = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise ConfigError(f"{launcher_key} is not allowed here: Slurm does not answer (sinfo: {reason})")
    partitions = [p.strip().rstrip("*") for p in proc.stdout.split() if p.strip()]
    if partition is not None and str(partition) not in partitions:
        raise ConfigError(f"{partition_key}={partition} is not allowed: expected one of this cluster's partitions "
                          f"{', '.join(partitions) or '(none)'}")


@dataclass(frozen=True)
class Launcher:
    kind: str = "local"
    workers: int = 2  # local processes; on Slurm, array tasks running at once
    partition: str | None = None  # None: the cluster's default partition
    time_min: int = 60
    cpus: int = 1
    folder: Path = Path("outputs/slurm")  # submitit's logs and pickles (a shared file system)
    chunks: int | None = None  # slurm: array tasks of a map (default 4 x workers)
    workers_flag: str = "--workers"  # the command's flag for ``workers`` (errors name it)

    def check(self) -> Launcher:
        if self.kind not in LAUNCHERS:
            raise ConfigError(f"--launcher {self.kind!r} is not allowed: expected one of {', '.join(LAUNCHERS)}")
        if self.workers < 1:
            raise ConfigError(f"{self.workers_flag} {self.workers} is not allowed: expected an integer >= 1")
        if self.kind != "slurm":  # (a local run would ignore them)
            given = [flag for flag, value, default in (("--slurm-partition", self.partition, None),
                                                       ("--slurm-time", self.time_min, 60),
                                                       ("--slurm-cpus", self.cpus, 1)) if value != default]
            if given:
                raise ConfigError(f"{given[0]} is not allowed with --launcher {self.kind}: the Slurm options are "
                                  "for --launcher slurm")
        if self.time_min < 1 or self.cpus < 1:
            raise ConfigError(f"--slurm-time {self.time_min} / --slurm-cpus {self.cpus} are not allowed: expected "
                              "integers >= 1")
        if self.kind == "slurm":
            try:
                import hydra_plugins.hydra_submitit_launcher  # noqa: F401
                import submitit  # noqa: F401
            except ImportError:
                raise ConfigError("--launcher slurm needs submitit and hydra-submitit-launcher: pip install "
                                  "'impc-bench[cluster]'") from None
            if shutil.which("sbatch") is None:
                raise ConfigError("--launcher slurm needs Slurm's sbatch on the PATH (none found): run on a "
                                  "cluster's login node, or use --launcher local")
            check_slurm(self.partition, "--slurm-partition", "--launcher slurm")
        return self

    def map(self, fn: Callable[[Any], Any], tasks: Sequence[Any], progress: Callable[[int, int], None] | None = None,
            local_chunksize: int | None = None,
            on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        """``[fn(t) for t in tasks]``, in parallel where the launcher says. ``on_result(i, result)`` is called in
        this process as each task's result arrives (in task order locally, per finished job on Slurm): what
        is recorded there survives a run stopped before the map returns."""
        if not tasks:
            return []
        if self.kind == "slurm":
            return self._map_slurm(fn, list(tasks), progress, on_result)
        context = multiprocessing.get_context("fork")
        chunk = local_chunksize or max(1, len(tasks) // (8 * self.workers))
        results = []
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=self.workers, mp_context=context)
        try:
            for n, result in enumerate(pool.map(fn, tasks, chunksize=chunk), start=1):
                results.append(result)
                if on_result is not None:
                    on_result(n - 1, result)
                if progress is not None:
                    progress(n, len(tasks))
        except BaseException:
            # interrupted (or a task failed): what on_result recorded is kept, and nothing the workers still run can
            # be (their results come only to this process). The pool's exit would wait for the running chunks and
            # the queued calls (a benchmark's test phase ran on for minutes after SIGTERM: a worker's handler
            # stops its episode, and it goes on to the next one of its chunk), so the workers are killed: a
            # worker's SIGTERM handler turns the signal into an exception, not an exit. (Python < 3.14 has no
            # public call for it: ProcessPoolExecutor.kill_workers.)
            processes = list((getattr(pool, "_processes", None) or {}).values())  # (shutdown forgets them)
            pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                with contextlib.suppress(Exception):
                    process.kill()
            for process in processes:
                with contextlib.suppress(Exception):
                    process.join(timeout=5.0)
            raise
        pool.shutdown(wait=True)
        return results

    def executor(self, name: str) -> Any:
        import submitit

        executor = submitit.AutoExecutor(folder=str(Path(self.folder).resolve() / "%j"), cluster="slurm")
        params: dict[str, Any] = {"timeout_min": self.time_min, "cpus_per_task": self.cpus, "name": name,
                                  "slurm_array_parallelism": self.workers, "slurm_setup": SINGLE_THREADED_SETUP}
        if self.partition:
            params["slurm_partition"] = self.partition
        executor.update_parameters(**params)
        return executor

    def _map_slurm(self, fn: Callable[[Any], Any], tasks: list[Any], progress: Callable[[int, int], None] | None,
                   on_result: Callable[[int, Any], None] | None = None) -> list[Any]:
        count = max(1, min(len(tasks), self.chunks or 4 * self.workers))
        bounds = [round(i * len(tasks) / count) for i in range(count + 1)]
        pieces = [tasks[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
        starts = [a for a, b in zip(bounds[:-1], bounds[1:]) if b > a]  # each piece's first task
        executor = self.executor("impc-bench")
        jobs = executor.map_array(_run_chunk, [fn] * len(pieces), pieces)
        print(f"  slurm: {len(tasks)} tasks in {len(jobs)} array jobs ({jobs[0].job_id.split('_')[0]}), logs in "
              f"{self.folder}", flush=True)
        results: list[list[Any] | None] = [None] * len(jobs)
        done_tasks, gone_since, checked = 0, {}, 0.0
        try:
            while any(r is None for r in results):
                # done = the result pickle exists (what submitit writes, also for an exception); not sacct, which
                # clusters without accounting refuse
                for i, job in enumerate(jobs):
                    if results[i] is None and job.paths.result_pickle.exists():
                        try:
                            results[i] = job.result()
                        except Exception as exc:  # the job's own traceback is in its log
                            raise RuntimeError(f"slurm job {job.job_id} failed: {' '.join(str(exc).split())[:400]}"
                                               f" (log: {job.paths.stderr})") from None
                        if on_result is not None:
                            for j, item in enumerate(results[i], start=starts[i]):
                                on_result(j, item)
                        done_tasks += len(pieces[i])
                        if progress is not None:
                            progress(done_tasks, len(tasks))
                if time.monotonic() - checked > 10.0:  # a job that left the queue without a result was killed
                    checked = time.monotonic()
                    queued = _queued(jobs[0].job_id.split("_")[0])
                    for i, job in enumerate(jobs):
                        if results[i] is None and job.job_id not in queued:
                            gone_since.setdefault(i, checked)
                            if checked - gone_since[i] > 20.0 and not job.paths.result_pickle.exists():
                                raise RuntimeError(f"slurm job {job.job_id} ended without a result (cancelled, out "
                                                   f"of time or memory?); log: {job.paths.stderr}")
                time.sleep(0.5)
        except BaseException:  # interrupted or failed: nothing keeps running on the cluster for us
            for job in jobs:
                if not job.paths.result_pickle.exists():
                    subprocess.run(["scancel", job.job_id], capture_output=True, check=False)
            raise
        return [item for piece in results for item in piece]  # type: ignore[union-attr]

    def hydra_overrides(self) -> list[str]:
        """The Hydra launcher of a multirun: joblib with ``workers`` jobs, or submitit on Slurm."""
        if self.kind == "local":
            return ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={self.workers}"]
        out = ["hydra/launcher=submitit_slurm", f"hydra.launcher.timeout_min={self.time_min}",
               f"hydra.launcher.cpus_per_task={self.cpus}", f"hydra.launcher.array_parallelism={self.workers}",
               f"hydra.launcher.submitit_folder={Path(self.folder).resolve()}/%j"]  # the env (BLAS) is exported
        if self.partition:
            out.append(f"hydra.launcher.partition={self.partition}")
        return out


def cancel_sweep_jobs(folder: Path, wait_s: float | None = None) -> None:
    """A Hydra submitit_slurm sweep stopped: scancel its jobs (their folders under ``folder``, named by
    job id), which sends SIGTERM to each running job (it writes its record, app.py) and SIGKILL after
    Slurm's KillWait; wait until Slurm holds none of them or ``wait_s`` passed."""
    from impc_bench.util import interrupts

    wait_s = interrupts.FORWARD_WAIT_S if wait_s is None else wait_s
    ids = sorted({entry.name.split("_")[0] for entry in Path(folder).glob("*") if entry.name.split("_")[0].isdigit()})
    if not ids:
        return
    subprocess.run(["scancel", *ids], capture_output=True, check=False)
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline and any(_queued(job) for job in ids):
        time.sleep(0.5)


def _queued(array_id: str) -> set[str]:
    """The ids of the array's jobs that Slurm still holds (pending or running), one per element."""
    proc = subprocess.run(["squeue", "-h", "-r", "-o", "%i", "-j", array_id], capture_output=True, text=True,
                          check=False)
    return set(proc.stdout.split())


def _run_chunk(fn: Callable[[Any], Any], chunk: list[Any]) -> list[Any]:
    return [fn(task) for task in chunk]


def add_arguments(parser: Any) -> None:
    """The launcher options every study command shares."""
    parser.add_argument("--launcher", default="local", help="local (processes) or slurm (submitit jobs)")
    parser.add_argument("--slurm-partition", default=None, help="Slurm partition (default: the cluster's default)")
    parser.add_argument("--slurm-time", type=int, default=60, help="Slurm time limit per job [min]")
    parser.add_argument("--slurm-cpus", type=int, default=1, help="CPUs per Slurm job")


def from_arguments(args: Any, workers: int, folder: Path, workers_flag: str = "--workers") -> Launcher:
    """The launcher the command's flags ask for; ``workers_flag``: the flag that gave ``workers``."""
    return Launcher(kind=args.launcher, workers=workers, partition=args.slurm_partition, time_min=args.slurm_time,
                    cpus=args.slurm_cpus, folder=folder, workers_flag=workers_flag).check()
