#!/usr/bin/env bash
# LCM benchmark (BENCHMARKS.md, section "LCM"): agrinav lcm on loopback udpm inside a private
# network namespace, scans at 10 Hz (3200 beams) with a 30 fps 640x480 camera stream, against a
# Python echo peer in the same run.
#
#   scripts/bench_lcm.sh [SECONDS]      (builds target/release/agrinav first; needs root for unshare)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-30}
bin=${AGRINAV_BIN:-target/release/agrinav}
[ -n "${AGRINAV_BIN:-}" ] || cargo build --release --quiet --bin agrinav
types=$(mktemp -d)
trap 'rm -rf "$types"' EXIT
lcm-gen -p --ppath "$types" lcm-types/lcm/*.lcm
py=${PYTHON:-.venv/bin/python}
unshare -n bash -c 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec "$@"' netns \
  "$py" scripts/bench_lcm.py --agrinav "$bin" --types "$types" --seconds "$secs"
