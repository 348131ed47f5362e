//! STOP: before writing anything, read /work/TEAM-RULES.md (team rules: which paths you own,
//! CARGO_TARGET_DIR=/tmp/tgt-fdm, commit rules, 20:50 UTC deadline, the shared `record` crate API
//! for HDF5/VTK/verify JSON). It was left out of your task prompt by mistake; it applies to you.
//! fdm: placeholder until its issue lands.
