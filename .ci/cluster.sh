#!/usr/bin/env bash
# The cluster path, for real (docs/cluster.md is written from this file): a one-node Slurm and a
# PostgreSQL server on localhost (.ci/services.sh), then four checks against them:
#   1. `impc-bench tune --worker` as a 3-task Slurm array on PostgreSQL: exactly N trials, numbered
#      0..N-1, no parameters duplicated;
#   2. the same with one array task cancelled mid-trial (scancel: SIGTERM) and the array resubmitted: the
#      study still ends at exactly N complete trials, the cancelled trial FAIL and not counted;
#   3. a Hydra submitit_slurm multirun of 2 jobs, collected by `impc-bench aggregate`; and one of 2 long
#      jobs stopped with SIGTERM: exit 143, each job's record written;
#   4. `impc-bench benchmark --quick --launcher slurm`: its leaderboard equals the local one.
# Then the services stop. Run from the repository root with the venv of .ci/run (.venv).
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
PY="$PWD/.venv/bin/python"
BENCH="$PWD/.venv/bin/impc-bench"
WORK=$(mktemp -d /var/tmp/impc-cluster.XXXXXX)
N=10
t0=$(date +%s)
step() { echo "cluster [$(( $(date +%s) - t0 )) s] $*"; }

SERVICES="$PWD/.ci/services.sh"
"$PY" -c "import psycopg, submitit, hydra_plugins.hydra_submitit_launcher" 2>/dev/null \
    || .venv/bin/pip install --quiet -e '.[cluster]' > "$WORK/pip.log" 2>&1 || { cat "$WORK/pip.log"; exit 1; }
trap 'bash "$SERVICES" stop; rm -rf "$WORK"' EXIT
bash "$SERVICES" start | tee "$WORK/services.log"
STORAGE=$(sed -n 's/^services: storage //p' "$WORK/services.log")
PARTITION=ci
cd "$WORK"

wait_for() {  # until Slurm holds none of these jobs
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do sleep 1; done
}

worker_script() {  # $1: the controller whose study the array shares; $2: its trials' episode length [s]
    cat > "worker_$1.sh" <<EOF
#!/usr/bin/env bash
cd "$WORK"
exec "$BENCH" tune --worker --robots default --controllers $1 --trials $N --duration $2 --storage '$STORAGE' \
    --stale-after 8
EOF
}

check_study() {  # $1: study name; $2: how many FAIL trials are expected
    "$PY" - "$STORAGE" "$1" "$N" "$2" <<'EOF'
import sys
import optuna
from impc_bench.study.storage import REPLACES_ATTR, normalized_url
url, name, n, failed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
study = optuna.load_study(study_name=name, storage=normalized_url(url))
by_state = {s: [t for t in study.get_trials() if t.state == s] for s in optuna.trial.TrialState}
complete, fail = by_state[optuna.trial.TrialState.COMPLETE], by_state[optuna.trial.TrialState.FAIL]
left = by_state[optuna.trial.TrialState.RUNNING] + by_state[optuna.trial.TrialState.WAITING]
params = {tuple(sorted(t.params.items())) for t in complete}
numbers = sorted(t.number for t in complete)
assert len(complete) == n, f"{name}: {len(complete)} complete trials, expected {n}"
assert not left, f"{name}: {len(left)} trials left running or waiting"
assert len(params) == n, f"{name}: {n - len(params)} complete trials repeat another's parameters"
assert len(fail) == failed, f"{name}: {len(fail)} failed trials, expected {failed}"
if failed == 0:
    assert numbers == list(range(n)), f"{name}: numbers {numbers}"
else:  # each killed trial replaced by one trial appended at the end
    replaced = sorted(t.user_attrs[REPLACES_ATTR] for t in complete if REPLACES_ATTR in t.user_attrs)
    assert replaced == sorted(t.number for t in fail), f"{name}: replacements {replaced} for {[t.number for t in fail]}"
    assert numbers == sorted(set(range(n + failed)) - {t.number for t in fail}), numbers
print(f"  {name}: {len(complete)} complete trials numbered {numbers[0]}..{numbers[-1]}, {len(fail)} failed "
      f"({[t.number for t in fail]}), parameters all distinct")
EOF
}

step "1/4 a 3-task array of tune workers sharing one PostgreSQL study ($N trials)"
worker_script tdc 0.5
job=$(sbatch --parsable --array=0-2 --partition=$PARTITION -o "tdc_%a.out" worker_tdc.sh)
wait_for "$job"
cat tdc_*.out | grep '^worker' | sed 's/^/  /'
check_study default-tdc 0

step "2/4 the same with task 1 cancelled mid-trial (scancel), then the array resubmitted"
worker_script tsmc 5  # trials of 5 s (about 2.5 s each on the 0.125 ms plant): the cancel lands inside one
job=$(sbatch --parsable --array=0-2 --partition=$PARTITION -o "tsmc_%a.out" worker_tsmc.sh)
"$PY" - "$STORAGE" <<'EOF'  # until task 1's worker is in the middle of a trial
import sys, time
import optuna
from impc_bench.study.storage import WORKER_ATTR, normalized_url
deadline = time.time() + 120
while time.time() < deadline:
    try:
        study = optuna.load_study(study_name="default-tsmc", storage=normalized_url(sys.argv[1]))
        mine = [t for t in study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
                if (t.system_attrs.get(WORKER_ATTR) or {}).get("slurm_task") == "1"]
        done = len(study.get_trials(states=(optuna.trial.TrialState.COMPLETE,)))
        # early in its trial (about 2.5 s long): scancel's SIGTERM lands before that trial ends (a trial found late
        # in its run finished before the signal once, and the worker stopped between trials, failing none)
        if mine and done >= 2 and 0.1 < time.time() - mine[0].datetime_start.timestamp() < 0.8:
            break
    except KeyError:
        pass
    time.sleep(0.05)
EOF
scancel "${job}_1"  # SIGTERM, as Slurm sends it: the worker fails its trial, which another worker runs again
step "  cancelled task ${job}_1 mid-trial"
wait_for "$job"
job2=$(sbatch --parsable --array=0-2 --partition=$PARTITION -o "tsmc_again_%a.out" worker_tsmc.sh)
wait_for "$job2"
cat tsmc_*.out | grep '^worker' | sed 's/^/  /'
"$PY" - "$STORAGE" <<'EOF'
import sys
import optuna
from impc_bench.study.storage import normalized_url
study = optuna.load_study(study_name="default-tsmc", storage=normalized_url(sys.argv[1]))
fail = study.get_trials(states=(optuna.trial.TrialState.FAIL,))
print(f"  the cancelled worker left {len(fail)} failed trial(s): {[t.number for t in fail]}")
open("killed_count", "w").write(str(len(fail)))
EOF
check_study default-tsmc "$(cat killed_count)"
[ "$(cat killed_count)" -eq 1 ] || { echo "cluster: expected exactly the cancelled trial failed" >&2; exit 1; }
grep -q "interrupted (SIGTERM)" tsmc_1.out || { echo "cluster: task 1 did not stop on SIGTERM" >&2; cat tsmc_1.out; exit 1; }

step "3/4 a Hydra submitit_slurm multirun of 2 jobs, collected by aggregate"
"$BENCH" run -m hydra/launcher=submitit_slurm hydra.launcher.partition=$PARTITION hydra.launcher.timeout_min=10 \
    hydra.launcher.cpus_per_task=1 "hydra.launcher.submitit_folder=$WORK/submitit/%j" hydra.sweep.dir="$WORK/sweep" \
    controller=tdc,tsmc duration=0.5 output.plots=false > sweep.log 2>&1 || { cat sweep.log; exit 1; }
"$BENCH" aggregate "$WORK/sweep" -o sweep.csv
"$PY" - <<'EOF'
import pandas as pd
runs = pd.read_csv("sweep.csv")
assert len(runs) == 2 and set(runs["controller"]) == {"tdc", "tsmc"}, runs
assert "error" not in runs or runs["error"].isna().all(), runs
print(f"  2 Slurm jobs collected: {', '.join(runs['controller'])}")
EOF

step "3/4 (b) the same sweep of long runs stopped (SIGTERM to its process): each Slurm job keeps its record"
"$BENCH" run -m hydra/launcher=submitit_slurm hydra.launcher.partition=$PARTITION hydra.launcher.timeout_min=10 \
    hydra.launcher.cpus_per_task=1 "hydra.launcher.submitit_folder=$WORK/submitit_stopped/%j" \
    hydra.sweep.dir="$WORK/sweep_stopped" controller=tdc,tsmc duration=600 output.chunk_seconds=1 \
    output.plots=false > stopped.log 2>&1 &
sweep_pid=$!
for _ in $(seq 1 240); do  # until both jobs' episode loops run (their first chunks are written)
    [ "$(find "$WORK/sweep_stopped" -name '.timeseries.csv*' -size +0 2>/dev/null | wc -l)" -ge 2 ] && break
    sleep 0.5
done
kill -TERM "$sweep_pid"
rc=0; wait "$sweep_pid" || rc=$?
[ "$rc" -eq 143 ] || { echo "cluster: the stopped sweep exited $rc, expected 143" >&2; cat stopped.log; exit 1; }
"$PY" - "$WORK/sweep_stopped" <<'EOF'
import json, sys
from pathlib import Path
sweep = Path(sys.argv[1])
summaries = [json.loads(p.read_text()) for p in sweep.glob("*/summary.json")]
assert len(summaries) == 2, sorted(str(p) for p in sweep.rglob("*"))
for s in summaries:
    assert s["completed"] is False and s["simulated_s"] > 0 and s["rms_error_deg"] and s["config_hash"], s
assert not list(sweep.glob("*/.impc-running")) and not list(sweep.glob("*/.timeseries.csv*"))
print("  stopped: " + ", ".join(f"{s['controller']} kept {s['simulated_s']:.1f} s" for s in summaries))
EOF

step "4/4 benchmark --quick: local, then --launcher slurm on the same studies"
# (scenario1: ideal timing, so that both runs give the same numbers; the default's measured timing acts on each
# machine's CPU time)
"$BENCH" benchmark --quick --protocol scenario1 --robots default --controllers impc,tdc --runs-dir runs \
    --results local > bench_local.log 2>&1 || { cat bench_local.log; exit 1; }
"$BENCH" benchmark --quick --protocol scenario1 --robots default --controllers impc,tdc --runs-dir runs \
    --results slurm --launcher slurm \
    --slurm-partition $PARTITION > bench_slurm.log 2>&1 || { cat bench_slurm.log; exit 1; }
grep "slurm:" bench_slurm.log || true
"$PY" - <<'EOF'
import pandas as pd
for name in ("leaderboard.csv", "tests.csv"):
    local, slurm = pd.read_csv(f"local/{name}"), pd.read_csv(f"slurm/{name}")
    # every column but the measured step times (wall clock) and the ranks made from them
    keep = [c for c in local.columns if not c.startswith("step_time")]
    pd.testing.assert_frame_equal(local[keep], slurm[keep])
    print(f"  {name}: {len(local)} rows equal in {len(keep)} columns (step times are wall clock)")
EOF
step "done"
