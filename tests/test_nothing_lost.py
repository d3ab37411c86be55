"""Nothing lost (issue 31): one folder per run, even for runs started in the same second, and a run never
writes into a folder that holds another run's record."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _start(cwd: Path, *overrides: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "impc_bench", "duration=0.05", "output.plots=false", *overrides],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_runs_and_sweeps_started_together_get_their_own_folders(tmp_path):
    procs = [_start(tmp_path, f"controller={c}") for c in ("tdc", "tsmc", "tdc")]
    procs += [_start(tmp_path, "-m", "controller=tdc,ctc") for _ in range(2)]
    for proc in procs:
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err[-2000:]
    runs = sorted((tmp_path / "outputs").glob("*/*/summary.json"))
    assert len(runs) == 3 and len({p.parent for p in runs}) == 3
    assert sorted(json.loads(p.read_text())["controller"] for p in runs) == ["tdc", "tdc", "tsmc"]
    sweeps = sorted((tmp_path / "multirun").glob("*/*"))
    assert len(sweeps) == 2 and all(len(list(s.glob("*/summary.json"))) == 2 for s in sweeps)


def test_a_run_refuses_a_folder_holding_another_runs_record(tmp_path):
    folder = tmp_path / "run"
    first = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                            "duration=0.05", "output.plots=false"], capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    record = (folder / "summary.json").read_text()
    second = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tsmc",
                             "duration=0.05", "output.plots=false"], capture_output=True, text=True, timeout=300)
    lines = [line for line in second.stderr.splitlines() if line.strip()]
    assert second.returncode == 2 and len(lines) == 1 and "holds another run's record" in lines[0]
    assert (folder / "summary.json").read_text() == record  # TDC's record untouched
    again = subprocess.run([sys.executable, "-m", "impc_bench", f"hydra.run.dir={folder}", "controller=tdc",
                            "duration=0.05", "output.plots=false", "tdc.omega_n=12"], capture_output=True, text=True,
                           timeout=300)
    assert again.returncode == 0 and json.loads((folder / "summary.json").read_text())["config"]["tdc"][
        "omega_n"] == 12  # the same run with other parameters replaces its own record
