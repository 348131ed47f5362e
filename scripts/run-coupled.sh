#!/usr/bin/env bash
# scripts/run-coupled.sh SCENARIO [OUT] [--resume]: one coupled run (issue 4). Starts `fdm-server serve`
# on an ephemeral loopback port, then `dem-server connect` to it with the same run token
# (DFCP_TOKEN, kept off the command line), waits for both, stops the other side if one fails,
# and exits non-zero with the failing side's message. Then plots the run (coupled.png).
set -uo pipefail
cd "$(dirname "$0")/.."
[ -f scripts/deps.sh ] && source scripts/deps.sh
# --resume (anywhere): both servers continue from the newest checkpoint both completed in
# OUT/checkpoints (an error names the folder when there is none); histories go on in OUT.
resume=()
pos=()
for a in "$@"; do
  case "$a" in
    --resume) resume=(--resume) ;;
    *) pos+=("$a") ;;
  esac
done
set -- "${pos[@]}"
scenario=${1:?usage: scripts/run-coupled.sh SCENARIO [OUT] [--resume]}
out=${2:-}
[ -f "$scenario" ] || { echo "run-coupled: no scenario file $scenario" >&2; exit 2; }
bin=${BIN:-${CARGO_TARGET_DIR:-target}/release}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q -p fdm-server -p dem-server || exit 3
fi
outargs=()
[ -n "$out" ] && outargs=(--out "$out") && mkdir -p "$out"
DFCP_TOKEN=$(head -c 16 /dev/urandom | od -An -tx1 | tr -d ' \n')
export DFCP_TOKEN
logdir=$(mktemp -d)
trap 'rm -rf "$logdir"' EXIT
"$bin/fdm-server" serve "$scenario" --listen 127.0.0.1:0 "${outargs[@]}" "${resume[@]}" \
  >"$logdir/fdm.out" 2> >(tee "$logdir/fdm.err" >&2) &
fdm_pid=$!
# wait for the port: the server lists only after its geostatic stage (minutes for the paper's
# 52,000-zone block), so wait as long as it is alive, up to LISTEN_TIMEOUT seconds (default 1 h)
addr=""
limit=$(( ${LISTEN_TIMEOUT:-3600} * 10 ))
for i in $(seq 1 "$limit"); do
  addr=$(sed -n 's/^LISTENING //p' "$logdir/fdm.out" | head -n1)
  [ -n "$addr" ] && break
  if ! kill -0 "$fdm_pid" 2>/dev/null; then break; fi
  (( i % 300 == 0 )) && echo "run-coupled: waiting for fdm-server (geostatic stage), $(( i / 10 )) s" >&2
  sleep 0.1
done
if [ -z "$addr" ] && kill -0 "$fdm_pid" 2>/dev/null; then
  kill "$fdm_pid" 2>/dev/null
  echo "run-coupled: fdm-server did not listen within ${LISTEN_TIMEOUT:-3600} s (LISTEN_TIMEOUT)" >&2
  exit 6
fi
if [ -z "$addr" ]; then
  wait "$fdm_pid"; rc=$?
  echo "run-coupled: fdm-server failed before listening (exit $rc): $(tail -n1 "$logdir/fdm.err")" >&2
  exit $(( rc == 0 ? 1 : rc ))
fi
"$bin/dem-server" connect "$scenario" --server "$addr" "${outargs[@]}" "${resume[@]}" \
  2> >(tee "$logdir/dem.err" >&2) &
dem_pid=$!
# wait for the first to end; if it failed, stop the other; report every side that failed
msg() { # side rc errfile
  if [ "$2" -gt 128 ]; then echo "run-coupled: $1 was killed by signal $(( $2 - 128 ))" >&2
  else echo "run-coupled: $1 failed (exit $2): $(grep -m1 error "$3" || tail -n1 "$3")" >&2; fi
}
frc=""; drc=""
while [ -z "$frc" ] && [ -z "$drc" ]; do
  kill -0 "$fdm_pid" 2>/dev/null || { wait "$fdm_pid"; frc=$?; }
  kill -0 "$dem_pid" 2>/dev/null || { wait "$dem_pid"; drc=$?; }
  [ -z "$frc" ] && [ -z "$drc" ] && sleep 0.2
done
# the other side notices a dead peer at once (closed socket) and closes its outputs; give it
# up to 10 s before stopping it
stop_later() { # pid
  for _ in $(seq 1 50); do kill -0 "$1" 2>/dev/null || return 0; sleep 0.2; done
  kill "$1" 2>/dev/null
}
if [ -z "$frc" ]; then
  [ "$drc" -ne 0 ] && stop_later "$fdm_pid"
  wait "$fdm_pid"; frc=$?
fi
if [ -z "$drc" ]; then
  [ "$frc" -ne 0 ] && stop_later "$dem_pid"
  wait "$dem_pid"; drc=$?
fi
if [ "$frc" -ne 0 ] || [ "$drc" -ne 0 ]; then
  [ "$drc" -ne 0 ] && msg dem-server "$drc" "$logdir/dem.err"
  [ "$frc" -ne 0 ] && msg fdm-server "$frc" "$logdir/fdm.err"
  # the DEM side is reported first: when it dies the FDM side can only fail after it
  [ "$drc" -ne 0 ] && exit "$drc"
  exit "$frc"
fi
# the output folder as the FDM server settled it (--out, else coupling.output_dir): its
# second line on stdout, `OUTPUT <dir>`
plotdir=${out:-$(sed -n 's/^OUTPUT //p' "$logdir/fdm.out" | head -n1)}
"$bin/fdm-server" plot-coupled "$plotdir" || exit 3
echo "run-coupled: done; outputs in $plotdir"
