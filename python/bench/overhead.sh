#!/usr/bin/env bash
# The overhead of the bindings: `cardiomech run` of the default case from the shell
# against `cardiomech.run(...)` from Python, interleaved ROUNDS times (default 3), the
# initial condition cached in out/init beforehand, each run from scratch (--fresh).
# Usage: python/bench/overhead.sh PYTHON [ROUNDS]   (PYTHON: an interpreter with
# cardiomech installed; the CLI: target/release/cardiomech, built by cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/../.."
python=$1
rounds=${2:-3}
cli=target/release/cardiomech
out=$(mktemp -d)
"$cli" run --out "$out/warm" >/dev/null   # computes the cached out/init if missing
lscpu | grep -E "Model name|CPU family|^Model:"
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null; t1=$(date +%s.%N); echo "$t1 - $t0" | bc; }
ratios=()
for k in $(seq "$rounds"); do
  c=$(seconds "$cli" run --fresh --out "$out/cli" 2>/dev/null)
  p=$(seconds "$python" -c "import cardiomech; cardiomech.run(out='$out/py', init='out/init', fresh=True)" 2>/dev/null)
  ratios+=("$(echo "scale=4; $p / $c" | bc)")
  echo "round $k: cli $c s, python $p s, ratio ${ratios[-1]}"
done
echo "median ratio $(printf '%s\n' "${ratios[@]}" | sort -n | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}') of $rounds rounds"
cmp "$out/cli/cmax.csv" "$out/py/cmax.csv" && echo "cmax.csv identical"
