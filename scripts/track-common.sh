# Sourced by scripts/run-track.sh and scripts/run-ensemble.sh (not run by itself): the
# default output folder of a track scenario, and the binaries. No TOML is read here: `track
# info` reads the scenario's keys.
#   track_default_out SCENARIO   prints out/<the scenario's name> (after track_binaries)
#   track_binaries               sets and exports BIN: $BIN if set, else builds track,
#                                fdm-server and dem-server into the cargo target folder

track_default_out() {
  local name
  name=$("$BIN/track" info "$1" name 2>/dev/null)
  echo "out/${name:-track}"
}

track_binaries() {
  if [ -z "${BIN:-}" ]; then
    cargo build --release -q -p track -p fdm-server -p dem-server || return 3
    BIN=${CARGO_TARGET_DIR:-target}/release
  fi
  export BIN
}
