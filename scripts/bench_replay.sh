#!/usr/bin/env bash
# Replay speed (BENCHMARKS.md, "Replay"): records the paper's `track` run in co-simulation
# (release build), then replays it through the controller; prints the recorded run's own wall
# time (plant + sensor rendering + controller: the peer in the same run) and the replay's.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin agrinav
bin=target/release/agrinav
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$bin" sim track --no-plots --out "$dir/out" --record "$dir/track.mcap"
ls -l "$dir/track.mcap"
for i in 1 2 3; do
  "$bin" replay "$dir/track.mcap"
done
