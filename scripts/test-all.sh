#!/usr/bin/env bash
# Every test of the project, in the order that fails fastest. Expects the package installed
# with its test extra (pip install ".[test]"), as the README says. Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "Rust format"
cargo fmt --all -- --check
step "Rust lints (clippy -D warnings, core and bindings)"
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy -p stewart-rt --all-targets --features ethercat -- -D warnings
step "Rust core without std (no_std path)"
cargo build -p stewart-core --no-default-features
step "Rust tests (unit, property, doc)"
cargo test -p stewart-core -p stewart-rt
cargo test -p stewart-rt --features ethercat
step "Real-time loop runner runs (0.5 s at 1 kHz; timings are printed, never asserted)"
cargo run -q --release -p stewart-rt -- --rate 1000 --seconds 0.5
cargo run -q --release -p stewart-rt -- --scenario crates/stewart-rt/tests/short.toml
step "Python lint and format"
ruff check python tests benches
ruff format --check python tests benches
step "Python types (mypy strict) and stubs against the built module (stubtest)"
mypy
python -m mypy.stubtest stewart._core
step "Python tests (API, properties, bad input, MuJoCo cross-check, docs examples, CLI)"
python -m pytest tests -p no:cacheprovider
