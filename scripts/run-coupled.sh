#!/usr/bin/env bash
# scripts/run-coupled.sh SCENARIO [OUT]: one coupled run (issue 4). Starts `fdm-server serve`
# on an ephemeral loopback port, then `dem-server connect` to it with the same run token
# (DFCP_TOKEN, kept off the command line), waits for both, stops the other side if one fails,
# and exits non-zero with the failing side's message. Then plots the run (coupled.png).
set -uo pipefail
cd "$(dirname "$0")/.."
[ -f scripts/deps.sh ] && source scripts/deps.sh
scenario=${1:?usage: scripts/run-coupled.sh SCENARIO [OUT]}
out=${2:-}
[ -f "$scenario" ] || { echo "run-coupled: no scenario file $scenario" >&2; exit 2; }
bin=${BIN:-target/release}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p fdm-server -p dem-server || exit 3
fi
outargs=()
[ -n "$out" ] && outargs=(--out "$out") && mkdir -p "$out"
DFCP_TOKEN=$(head -c 16 /dev/urandom | od -An -tx1 | tr -d ' \n')
export DFCP_TOKEN
logdir=$(mktemp -d)
trap 'rm -rf "$logdir"' EXIT
"$bin/fdm-server" serve "$scenario" --listen 127.0.0.1:0 "${outargs[@]}" \
  >"$logdir/fdm.out" 2> >(tee "$logdir/fdm.err" >&2) &
fdm_pid=$!
# wait for the port
addr=""
for _ in $(seq 1 600); do
  addr=$(sed -n 's/^LISTENING //p' "$logdir/fdm.out" | head -n1)
  [ -n "$addr" ] && break
  if ! kill -0 "$fdm_pid" 2>/dev/null; then break; fi
  sleep 0.1
done
if [ -z "$addr" ]; then
  wait "$fdm_pid"; rc=$?
  echo "run-coupled: fdm-server failed before listening (exit $rc): $(tail -n1 "$logdir/fdm.err")" >&2
  exit $(( rc == 0 ? 1 : rc ))
fi
"$bin/dem-server" connect "$scenario" --server "$addr" "${outargs[@]}" \
  2> >(tee "$logdir/dem.err" >&2) &
dem_pid=$!
# wait for the first to end; stop the other if it failed
status=0
while :; do
  if ! kill -0 "$fdm_pid" 2>/dev/null; then
    wait "$fdm_pid"; frc=$?
    if [ $frc -ne 0 ]; then
      kill "$dem_pid" 2>/dev/null; wait "$dem_pid" 2>/dev/null
      echo "run-coupled: fdm-server failed (exit $frc): $(grep -m1 error "$logdir/fdm.err" || tail -n1 "$logdir/fdm.err")" >&2
      exit $frc
    fi
    wait "$dem_pid"; drc=$?
    if [ $drc -ne 0 ]; then
      echo "run-coupled: dem-server failed (exit $drc): $(grep -m1 error "$logdir/dem.err" || tail -n1 "$logdir/dem.err")" >&2
      exit $drc
    fi
    break
  fi
  if ! kill -0 "$dem_pid" 2>/dev/null; then
    wait "$dem_pid"; drc=$?
    if [ $drc -ne 0 ]; then
      kill "$fdm_pid" 2>/dev/null; wait "$fdm_pid" 2>/dev/null
      echo "run-coupled: dem-server failed (exit $drc): $(grep -m1 error "$logdir/dem.err" || tail -n1 "$logdir/dem.err")" >&2
      exit $drc
    fi
    wait "$fdm_pid"; frc=$?
    if [ $frc -ne 0 ]; then
      echo "run-coupled: fdm-server failed (exit $frc): $(grep -m1 error "$logdir/fdm.err" || tail -n1 "$logdir/fdm.err")" >&2
      exit $frc
    fi
    break
  fi
  sleep 0.2
done
plotdir=${out:-$(sed -n 's/^output_dir *= *"\(.*\)".*/\1/p' "$scenario" | head -n1)}
"$bin/fdm-server" plot-coupled "$plotdir" || exit 3
echo "run-coupled: done; outputs in $plotdir"
