#!/usr/bin/env bash
# The Python package's tests: a virtual environment under target/ (made once, reused),
# the build and test requirements from PyPI, the extension built in the dev profile
# (reusing target/debug's compiled dependencies; a release build takes far longer)
# and installed into it, then pytest on python/tests/. Needs python3 (3.8 or later)
# with venv; on Debian, python3-venv is installed when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=target/python-venv
if ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
  echo "gearc python tests: installing python3-venv" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq >/dev/null && $SUDO apt-get install -y -qq python3-venv >/dev/null
fi
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
# shellcheck disable=SC1091
source "$VENV/bin/activate"
python -m pip install --quiet --disable-pip-version-check \
  "maturin>=1.5,<2" pytest numpy pandas pyarrow matplotlib
# The gearc binary the tests compare against (target/debug/gearc).
cargo build --quiet --bin gearc
(cd python && maturin develop --quiet --profile dev >/dev/null)
cargo clippy --quiet -p gearc-python -- -D warnings
GEARC="$PWD/target/debug/gearc" python -m pytest -q python/tests
