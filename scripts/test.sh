#!/usr/bin/env bash
# The whole agrinav test suite on a fresh Debian machine: installs what it needs (apt packages from
# scripts/apt-packages.txt, Python packages from scripts/requirements.txt into .venv), checks
# formatting and lints, builds everything, then runs the Rust tests and the real-peer Python tests.
#
#   scripts/test.sh            # everything
#   SKIP_INSTALL=1 scripts/test.sh   # reuse what is installed (developer loop)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

log() { printf '\n== %s\n' "$*"; }

if [ "${SKIP_INSTALL:-0}" != 1 ]; then
  log "apt packages"
  mapfile -t apt_pkgs < <(grep -vE '^\s*(#|$)' scripts/apt-packages.txt)
  missing=()
  for p in "${apt_pkgs[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    sudo_cmd=""
    [ "$(id -u)" = 0 ] || sudo_cmd="sudo"
    $sudo_cmd apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
  log "python venv"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/python -m pip install -q --disable-pip-version-check -r scripts/requirements.txt
fi

log "cargo fmt --check"
cargo fmt --all -- --check

log "cargo clippy"
cargo clippy --workspace --all-targets --quiet -- -D warnings

log "cargo build"
cargo build --workspace --all-targets --quiet

log "cargo test"
cargo test --workspace --quiet 2>&1 | tee target/cargo-test.log

log "python real-peer tests"
export AGRINAV_BIN="$root/target/debug/agrinav"
export AGRINAV_ROOT="$root"
.venv/bin/python -m pytest -q tests/python
