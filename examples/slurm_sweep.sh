#!/usr/bin/env bash
# The (beta, Gs) map of Fig. 7 as a Slurm job array: N shards, one array task each, then
# a merge job that starts when every shard is done (see docs/sweep.md).
#
#   examples/slurm_sweep.sh [N]        # submit N shards (default 9) and the merge
#
# Environment (all optional): CARDIOMECH (the binary, default target/release/cardiomech),
# OUT (default out/sweep), INIT (default out/init), CONFIG (a TOML file), T_END,
# BETA (default 0.05:0.45:0.05), GS (default 0:0.5:0.05), CPUS (cores per task, 2),
# TIME (time limit per task, 01:00:00).
#
# Each task writes into its own directory $OUT/shard<K>; a task that hits its time limit
# or is preempted loses only its points in flight: resubmitting the array (same command)
# computes only what is missing. The merge writes $OUT/merged and reports missing points.
set -euo pipefail

N=${1:-9}
CARDIOMECH=${CARDIOMECH:-target/release/cardiomech}
OUT=${OUT:-out/sweep}
INIT=${INIT:-out/init}
BETA=${BETA:-0.05:0.45:0.05}
GS=${GS:-0:0.5:0.05}
CPUS=${CPUS:-2}
TIME=${TIME:-01:00:00}

common=(--beta "$BETA" --gs "$GS" --init "$INIT")
[[ -n ${CONFIG:-} ]] && common+=(--config "$CONFIG")
[[ -n ${T_END:-} ]] && common+=(--t-end "$T_END")
mkdir -p "$OUT/logs"

# The shared initial condition first, so the array tasks do not all compute it at once.
init_job=$(sbatch --parsable --job-name=cm-init --cpus-per-task="$CPUS" --time="$TIME" \
    --output="$OUT/logs/init.out" \
    --wrap="$CARDIOMECH init --out $INIT ${CONFIG:+--config $CONFIG}")

# One task per shard; --jobs = the task's cores, one thread per point.
array_job=$(sbatch --parsable --job-name=cm-sweep --array="1-$N" \
    --dependency="afterok:$init_job" --cpus-per-task="$CPUS" --time="$TIME" \
    --output="$OUT/logs/shard_%a.out" \
    --wrap="$CARDIOMECH sweep ${common[*]} --jobs $CPUS \
        --shard \$SLURM_ARRAY_TASK_ID/$N --out $OUT/shard\$SLURM_ARRAY_TASK_ID")

# The merge runs after all tasks ended, even if some failed (it reports what is missing).
dirs=$(for k in $(seq 1 "$N"); do printf '%s ' "$OUT/shard$k"; done)
sbatch --job-name=cm-merge --dependency="afterany:$array_job" --time=00:10:00 \
    --output="$OUT/logs/merge.out" \
    --wrap="$CARDIOMECH sweep merge $dirs --out $OUT/merged"

echo "submitted: init $init_job, array $array_job (1-$N), merge after it"
