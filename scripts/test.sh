#!/usr/bin/env bash
# The whole test suite: setup (idempotent), formatting, lints, every test, the Python
# package's tests, and the end-to-end cluster sweep on a real Slurm (scripts/slurm-e2e.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
cargo test --quiet
# The Python package in a virtual environment made under target/ (docs/python.md).
bash scripts/test_python.sh
# Cluster sweeps on a real Slurm, set up on this machine (installed from Debian's packages
# when possible, else skipped with the reason; docs/cluster.md), bounded to 10 minutes.
# It runs the gearc `cargo test` just built (a `cargo build` here rebuilt the library).
GEARC=target/debug/gearc timeout --kill-after=30 600 bash scripts/slurm-e2e.sh
