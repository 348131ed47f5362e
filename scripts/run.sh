#!/usr/bin/env bash
# The main job. Until the coupled track lands (issues 4 and 7), it runs the standalone
# solvers on their example scenarios and writes everything under out/:
#   out/fdm-lamb/    FDM: a surface impulse on the layered subgrade (histories, ParaView series)
#   out/dem-settle/  DEM: disks and a sleeper clump settling in a box (histories, force chains)
#   out/vtdm/        vehicle-track model: HXD1 wheel-rail forces P1..P4 (HDF5, CSV, PNG)
# Usage: scripts/run.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
out=${1:-out}
mkdir -p "$out"
echo "== building (release)"
cargo build --release -q --workspace --bins
bin=target/release
step() { echo "== $*"; "$@"; }
if [ -f scenarios/fdm/lamb.toml ]; then
  step "$bin/fdm-server" run scenarios/fdm/lamb.toml --out "$out/fdm-lamb"
fi
if [ -f scenarios/dem/settle.toml ]; then
  step "$bin/dem-server" run scenarios/dem/settle.toml --out "$out/dem-settle"
fi
if [ -f scenarios/vtdm/paper-hxd1.toml ]; then
  step "$bin/vtdm" run scenarios/vtdm/paper-hxd1.toml --out "$out/vtdm/loads.h5"
fi
echo "== done: outputs in $out/ (open the .pvd files in ParaView)"
