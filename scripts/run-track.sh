#!/usr/bin/env bash
# scripts/run-track.sh SCENARIO [OUT] [--resume]: the paper's coupled track end to end (issue 7).
#   1. builds the binaries (track, fdm-server, dem-server);
#   2. `track build SCENARIO --out OUT`: OUT/coupled.toml, OUT/track-meta.json, OUT/bed.json;
#   3. `scripts/run-coupled.sh OUT/coupled.toml OUT`: the FDM server and the DEM client over TCP;
#   4. `track figures OUT` (PNG figures 17-27), `track check OUT` (OUT/track.json) and
#      `track supports OUT` (OUT/supports.csv: each support's share of the wheel load).
# OUT defaults to out/<scenario name>. --resume continues the coupled run from the newest
# checkpoint in OUT/checkpoints (the build is kept). --set KEY=VALUE overrides a key of the
# scenario for this run (`track build --set`, e.g. --set track.load.ramp=0.601).
set -uo pipefail
cd "$(dirname "$0")/.."
[ -f scripts/deps.sh ] && source scripts/deps.sh
usage="usage: scripts/run-track.sh SCENARIO [OUT] [--resume] [--set KEY=VALUE ...]"
scenario=""; out=""; resume=(); sets=()
while [ $# -gt 0 ]; do
  a=$1; shift
  case "$a" in
    --resume) resume=(--resume) ;;
    --set) [ $# -gt 0 ] || { echo "run-track: --set needs KEY=VALUE ($usage)" >&2; exit 2; }
           sets+=(--set "$1"); shift ;;
    --set=*) sets+=(--set "${a#--set=}") ;;
    -*) echo "run-track: unknown option $a ($usage)" >&2; exit 2 ;;
    *) if [ -z "$scenario" ]; then scenario=$a; elif [ -z "$out" ]; then out=$a; else
         echo "run-track: too many arguments ($usage)" >&2; exit 2; fi ;;
  esac
done
[ -n "$scenario" ] || { echo "$usage" >&2; exit 2; }
[ -f "$scenario" ] || { echo "run-track: no scenario file $scenario" >&2; exit 2; }
source scripts/track-common.sh
track_binaries || exit 3
[ -n "$out" ] || out=$(track_default_out "$scenario")
bin=$BIN
start=$(date +%s)
if [ ${#resume[@]} -eq 0 ] || [ ! -f "$out/coupled.toml" ]; then
  "$bin/track" build "$scenario" --out "$out" "${sets[@]}" || exit $?
fi
rm -f "$out/fdm_history.csv" "$out/dem_history.csv"
scripts/run-coupled.sh "$out/coupled.toml" "$out" "${resume[@]}"
rc=$?
if [ $rc -ne 0 ]; then
  # both sides finished when both CSV twins exist (written at the end); then only the closing
  # plot of run-coupled.sh failed (fdm-server plot-coupled wants a probe "surface")
  if [ -f "$out/fdm_history.csv" ] && [ -f "$out/dem_history.csv" ]; then
    echo "run-track: run-coupled.sh exited $rc after both sides finished (its plot); continuing" >&2
  else
    exit $rc
  fi
fi
echo "run-track: coupled run done in $(( $(date +%s) - start )) s"
# figures writes what it can and fails naming a missing input; the cases are checked anyway
"$bin/track" figures "$out"
frc=$?
"$bin/track" check "$out"
rc=$?
# which supports carry the wheels (hanging sleepers): OUT/supports.csv, information only
"$bin/track" supports "$out" > "$out/supports.txt" || echo "run-track: track supports failed (see above)" >&2
if [ "$frc" -ne 0 ] && [ "$rc" -eq 0 ]; then rc=$frc; fi
echo "run-track: outputs in $out (figures fig*.png, recordings.h5/.csv, track.json); $(( $(date +%s) - start )) s"
exit $rc
