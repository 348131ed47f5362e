#!/usr/bin/env bash
# The main job: a short coupled track run (DEM sleeper and ballast over an FDM subgrade, in
# lockstep over TCP, loaded by a moving wheel-load pulse), plus the wheel-rail forces of the
# vehicle-track model for the paper's HXD1 locomotive. Installs what it needs, builds, runs,
# and writes everything under OUT (default out/):
#   OUT/coupled/   histories (HDF5 + CSV) of both sides, ParaView series (.pvd), coupled.png
#   OUT/vtdm/      wheel-rail forces P1..P4 (loads.h5, CSV) and the Fig. 9-style PNG
# Usage: scripts/run.sh [COUPLED_SCENARIO.toml] [OUT]
#   default scenario: scenarios/coupled/quick.toml (15,000 coupled steps, a few seconds on two cores)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
scenario=${1:-scenarios/coupled/quick.toml}
out=${2:-out}
[ -f "$scenario" ] || { echo "run.sh: no scenario file $scenario" >&2; exit 2; }
mkdir -p "$out"
echo "== building (release)"
cargo build --release -q -p fdm-server -p dem-server -p vtdm
bin=${CARGO_TARGET_DIR:-target}/release
echo "== vehicle-track model: scenarios/vtdm/paper-hxd1.toml"
"$bin/vtdm" run scenarios/vtdm/paper-hxd1.toml --out "$out/vtdm/loads.h5"
echo "== coupled run: $scenario"
BIN="$bin" scripts/run-coupled.sh "$scenario" "$out/coupled"
echo "== done: outputs in $out/ (open the .pvd files in ParaView; PNG plots beside them)"
