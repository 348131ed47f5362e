#!/usr/bin/env bash
# scripts/bench-dem.sh: the DEM peer benchmark of bench/README.md, run side by side with
# LAMMPS on the same machine at the same time, so that the speed is an honest ratio.
# Installs Debian's lammps here only (never in CI). Prints particle-steps per second of both
# codes at 1 and 2 threads/ranks for the 10k bed (20,000 steps) and the 50k bed (5,000 steps),
# and the ratios. The beds are the repository's bench/beds/*.xyr.gz; LAMMPS's data files are
# made from them by scripts/bench-beds.py.
# Usage: scripts/bench-dem.sh [10k|50k|all] [STEPS]   (STEPS overrides both beds' step counts)
set -euo pipefail
cd "$(dirname "$0")/.."
which="${1:-all}"
steps_arg="${2:-}"
case "$which" in 10k|50k|all) ;; *) echo "bed '$which' unknown (known: 10k, 50k, all)" >&2; exit 2 ;; esac
if [ -n "$steps_arg" ] && ! [[ "$steps_arg" =~ ^[1-9][0-9]*$ ]]; then
  echo "STEPS '$steps_arg' is not a positive whole number" >&2; exit 2
fi
if ! command -v lmp >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends lammps openmpi-bin >/dev/null
fi
cargo build --release -q -p dem-server
bin="${CARGO_TARGET_DIR:-target}/release/dem-server"
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
cp bench/lammps/in.bench2d "$scratch/"
lammps_rate() { # bed nsteps ranks -> particle-steps/s from LAMMPS's loop time
  local bed=$1 steps=$2 np=$3 log
  if [ "$np" = 1 ]; then
    log=$(cd "$scratch" && lmp -in in.bench2d -var bed "$bed" -var nsteps "$steps" -log none 2>&1)
  else
    log=$(cd "$scratch" && mpirun --allow-run-as-root --oversubscribe -np "$np" lmp -in in.bench2d -var bed "$bed" -var nsteps "$steps" -log none 2>&1)
  fi
  echo "$log" | grep -E "^ +$steps " | tail -1 | awk '{print "  LAMMPS thermo at end: step",$1,"KE",$4}' >&2
  echo "$log" | awk '/^Loop time of/ {print $12 * $9 / $4}'
}
for n in 10k 50k; do
  [ "$which" = all ] || [ "$which" = "$n" ] || continue
  steps=20000; [ "$n" = 50k ] && steps=5000
  [ -n "$steps_arg" ] && steps=$steps_arg
  python3 scripts/bench-beds.py "bench/beds/bed$n.xyr.gz" "$scratch/bed$n.data"
  echo "== bed$n, $steps steps"
  l1=$(lammps_rate "bed$n" "$steps" 1)
  ours=$("$bin" bench --bed "bench/beds/bed$n.xyr.gz" --steps "$steps" --threads 1,2 2>/dev/null)
  echo "$ours"
  # the same with LAMMPS's skin of 1 mm (ours defaults to 0.1 mm), for reference
  "$bin" bench --bed "bench/beds/bed$n.xyr.gz" --steps "$steps" --threads 1 --skin 1e-3 2>/dev/null
  l2=$(lammps_rate "bed$n" "$steps" 2)
  o1=$(echo "$ours" | awk '/threads=1 / {for(i=1;i<=NF;i++) if ($i ~ /^particle-steps/) {split($i,a,"="); print a[2]+0}}')
  o2=$(echo "$ours" | awk '/threads=2 / {for(i=1;i<=NF;i++) if ($i ~ /^particle-steps/) {split($i,a,"="); print a[2]+0}}')
  awk -v l1="$l1" -v l2="$l2" -v o1="$o1" -v o2="$o2" -v n="$n" 'BEGIN {
    printf "bed%s  LAMMPS 1 rank %.2f M/s, 2 ranks %.2f M/s | dem 1 thread %.2f M/s, 2 threads %.2f M/s\n", n, l1/1e6, l2/1e6, o1, o2;
    printf "bed%s  ratio dem/LAMMPS: 1 core %.2f, 2 cores %.2f; dem scaling 1->2: %.2f (LAMMPS %.2f)\n", n, o1*1e6/l1, o2*1e6/l2, o2/o1, l2/l1 }'
done
