#!/usr/bin/env bash
# scripts/run-ensemble.sh SCENARIO N [OUT]: N realisations of one track, then their ensemble.
#
# A coupled run over a granular bed follows it chaotically: a millimetre more of the wheels'
# entry ramp leaves the forces on the rail unchanged once the wheels are on it, yet moves
# single-sensor peaks by a few per cent (docs/validation.md, "The rail beyond the bed on the
# subgrade, and ensembles"). Realisation k (k = 0 .. N-1) is the scenario with
# track.load.ramp = ramp + k mm (`scripts/run-track.sh ... --set track.load.ramp=...`), in
# OUT-r<k>; realisations after the first reuse the first one's packed bed (OUT-r0/bed.json).
# Then `track ensemble` judges each case's mean over them: OUT-ensemble.json and the table
# on the terminal (also OUT-ensemble.txt). OUT defaults to out/<scenario name>.
set -uo pipefail
cd "$(dirname "$0")/.."
usage="usage: scripts/run-ensemble.sh SCENARIO N [OUT]"
[ $# -ge 2 ] && [ $# -le 3 ] || { echo "$usage" >&2; exit 2; }
scenario=$1; n=$2; out=${3:-}
[ -f "$scenario" ] || { echo "run-ensemble: no scenario file $scenario" >&2; exit 2; }
case "$n" in
  ''|*[!0-9]*) echo "run-ensemble: N = $n: must be a whole number from 1 to 20" >&2; exit 2 ;;
esac
if [ "$n" -lt 1 ] || [ "$n" -gt 20 ]; then
  echo "run-ensemble: N = $n: must be a whole number from 1 to 20" >&2; exit 2
fi
source scripts/track-common.sh
track_binaries || exit 3
# the ramp of [track.load], as the file states it
ramp=$("$BIN/track" info "$scenario" track.load.ramp 2>/dev/null)
[ -n "$ramp" ] || { echo "run-ensemble: $scenario has no track.load.ramp to vary" >&2; exit 2; }
[ -n "$out" ] || out=$(track_default_out "$scenario")
bin=$BIN
runs=()
for k in $(seq 0 $((n - 1))); do
  r=$(awk -v a="$ramp" -v k="$k" 'BEGIN { printf "%.6g", a + 0.001 * k }')
  dir=$out-r$k
  mkdir -p "$dir"
  if [ "$k" -gt 0 ] && [ -f "$out-r0/bed.json" ] && [ ! -f "$dir/bed.json" ]; then
    cp "$out-r0/bed.json" "$dir/bed.json"
  fi
  echo "run-ensemble: realisation $((k + 1)) of $n: track.load.ramp = $r -> $dir"
  scripts/run-track.sh "$scenario" "$dir" --set "track.load.ramp=$r"
  rc=$?
  # exit 1: some cases outside their tolerance, the run itself is whole
  if [ $rc -gt 1 ] || [ ! -f "$dir/track.json" ]; then
    echo "run-ensemble: realisation $k failed (exit $rc); see above" >&2
    exit $rc
  fi
  runs+=("$dir")
done
"$bin/track" ensemble "${runs[@]}" --json "$out-ensemble.json" | tee "$out-ensemble.txt"
exit "${PIPESTATUS[0]}"
