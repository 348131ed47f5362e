#!/usr/bin/env bash
# The whole test suite: formatting, lints, and every test in release mode (physics tests
# are numerical and slow in debug). Long verification runs live in scripts/verify.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/deps.sh
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --release -- -D warnings
echo "== cargo test --release"
cargo test --workspace --release
echo "== all tests passed"
