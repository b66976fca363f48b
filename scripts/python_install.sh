#!/usr/bin/env bash
# Installs the Python package `gearc` from this checkout into the active virtual
# environment (or, with none active, into .venv here, made once): maturin and the
# runtime requirements from PyPI, then the extension built and installed.
# `--release` builds it optimised (slower to build, faster runs); the default is the
# dev profile, which reuses a `cargo build`'s compiled dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
PROFILE=dev
[ "${1:-}" = "--release" ] && PROFILE=release
if [ -z "${VIRTUAL_ENV:-}" ]; then
  [ -x .venv/bin/python ] || python3 -m venv .venv
  # shellcheck disable=SC1091
  source .venv/bin/activate
  echo "gearc: installing into $(pwd)/.venv (activate it with: source .venv/bin/activate)" >&2
fi
python -m pip install --quiet --disable-pip-version-check "maturin>=1.5,<2" numpy pandas pyarrow
(cd python && maturin develop --quiet --profile "$PROFILE")
python -c 'import gearc; print("gearc", gearc.SCHEMA, "installed in", gearc.__file__)'
