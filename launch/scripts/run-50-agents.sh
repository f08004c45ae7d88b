#!/usr/bin/env bash
# Starts a distributed run by hand: one world server and one robot-agent per robot, what
# `launch run` does for you. Usage:
#   launch/scripts/run-50-agents.sh [RUN_ID] [SEED] [ROBOTS]     (extra flags: SPEC_ARGS, AGENT_ARGS)
# SPEC_ARGS are `launch run` flags (`--until never --max-ticks 20000`, `--kill 3@100`, ...):
# `launch spec` turns them into the run spec the world reads on its stdin.
# Binaries come from target/release (override with BIN=...). Ctrl-C stops the run in order.
set -euo pipefail
RUN=${1:-byhand$$}
SEED=${2:-1}
ROBOTS=${3:-50}
BIN=${BIN:-$(cd "$(dirname "$0")/../.." && pwd)/target/release}

SPEC=$("$BIN/launch" spec --seed "$SEED" --robots "$ROBOTS" ${SPEC_ARGS:-})
# The world creates every service first; agents wait (up to 10 s) for it and only open them.
"$BIN/world" --run "$RUN" <<<"$SPEC" &
WORLD=$!
AGENTS=()
for id in $(seq 1 "$ROBOTS"); do
  "$BIN/robot-agent" --run "$RUN" --robot "$id" ${AGENT_ARGS:-} &
  AGENTS+=($!)
done
# Ctrl-C reaches every process of the foreground group: the world stops after its tick and
# reports, the agents leave; nothing else to do here.
trap 'wait' INT TERM
status=0
wait "$WORLD" || status=$?
# Agents leave within a second of the world's end (or its death).
wait "${AGENTS[@]}" 2>/dev/null || true
exit "$status"
