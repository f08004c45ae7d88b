#!/usr/bin/env bash
# Measures a run across simulated hosts on one machine: the world in a network namespace of
# its own, and HOSTS host bridges, each in its own namespace joined to the world's by a veth
# pair and with a private /dev/shm, so that the hosts share nothing with the world but the
# network (as the tests in tests/tests/solo/hosts.rs build them). Needs root and iproute2. Usage:
#   launch/scripts/bench-hosts.sh [HOSTS] [ROBOTS] [TICKS] [SEED]     (defaults: 2 50 5000 1)
# Extra `launch run` flags in RUN_ARGS. Robots are dealt to hosts in equal blocks. Prints the
# run's summary (ticks/s, and the latency report with each host's network share) and the
# in-process digest for comparison. Binaries come from target/release (override with BIN=...).
# The links are mutual TLS with keys made for the run (`launch hosts-keys`); PLAIN_TCP=1 runs
# them over plain TCP instead, to measure what TLS costs. Whatever happens, the namespaces,
# the processes in them and the keys are removed at the end.
set -euo pipefail
HOSTS=${1:-2}
ROBOTS=${2:-50}
TICKS=${3:-5000}
SEED=${4:-1}
BIN=${BIN:-$(cd "$(dirname "$0")/../.." && pwd)/target/release}
RUN=benchhosts$$
WORK=$(mktemp -d)
WORLD_NS=${RUN}w
PORT=7447

if (( HOSTS < 1 || HOSTS > 200 || ROBOTS < HOSTS )); then
  echo "bench-hosts: need 1 to 200 hosts and at least one robot per host" >&2
  exit 2
fi

namespaces() {
  echo "$WORLD_NS"
  for ((i = 0; i < HOSTS; i++)); do echo "${RUN}h$i"; done
}

clean_up() {
  for ns in $(namespaces); do
    if ip netns pids "$ns" >/dev/null 2>&1; then
      ip netns pids "$ns" | xargs -r kill -9 2>/dev/null || true
      ip netns del "$ns" 2>/dev/null || true
    fi
  done
  rm -rf "$WORK"
}
trap clean_up EXIT

for ns in $(namespaces); do
  ip netns add "$ns"
  ip -n "$ns" link set lo up
done
# One /30 per host: host i is 10.214.(i / 64).(i % 64 * 4 + 2), the world the pair's other end (+1).
address() { echo "10.214.$(($1 / 64)).$(($1 % 64 * 4 + $2))"; }
if [[ ${PLAIN_TCP:-0} == 1 ]]; then
  scheme=tcp
  world_link=(--hosts-plain-tcp)
  host_link() { echo --hosts-plain-tcp; }
else
  scheme=tls
  world_link=(--hosts-keys "$WORK/keys/world")
  host_link() { echo --hosts-keys "$WORK/keys/hosts/h$1"; }
fi
echo "world = \"$scheme/0.0.0.0:$PORT\"" >"$WORK/hosts.toml"
per=$((ROBOTS / HOSTS))
for ((i = 0; i < HOSTS; i++)); do
  ns=${RUN}h$i
  ip -n "$WORLD_NS" link add "v$i" type veth peer name eth0 netns "$ns"
  ip -n "$WORLD_NS" addr add "$(address "$i" 1)/30" dev "v$i"
  ip -n "$ns" addr add "$(address "$i" 2)/30" dev eth0
  ip -n "$WORLD_NS" link set "v$i" up
  ip -n "$ns" link set eth0 up
  first=$((i * per + 1))
  last=$(((i + 1) * per))
  ((i == HOSTS - 1)) && last=$ROBOTS
  printf '[[host]]\nname = "h%d"\nendpoint = "%s/%s:%d"\nrobots = "%d-%d"\n' \
    "$i" "$scheme" "$(address "$i" 2)" "$PORT" "$first" "$last" >>"$WORK/hosts.toml"
done
if [[ $scheme == tls ]]; then
  "$BIN/launch" hosts-keys --hosts "$WORK/hosts.toml" --out "$WORK/keys" >/dev/null
fi

for ((i = 0; i < HOSTS; i++)); do
  ip netns exec "${RUN}h$i" unshare -m sh -c \
    'mkdir -p /tmp/iceoryx2 && mount -t tmpfs tmpfs /dev/shm &&
     mount -t tmpfs tmpfs /tmp/iceoryx2 && exec "$0" "$@"' \
    "$BIN/launch" host --name "h$i" --listen "$scheme/$(address "$i" 2):$PORT" \
    --world "$scheme/$(address "$i" 1):$PORT" --join-timeout 60 $(host_link "$i") \
    >"$WORK/h$i.log" 2>&1 &
done

flags=(--robots "$ROBOTS" --seed "$SEED" --max-ticks "$TICKS" --until never)
status=0
ip netns exec "$WORLD_NS" "$BIN/launch" run "${flags[@]}" --run-id "$RUN" \
  --hosts "$WORK/hosts.toml" "${world_link[@]}" --json "$WORK/hosts.json" ${RUN_ARGS:-} || status=$?
wait || true
if ((status != 0)); then
  for ((i = 0; i < HOSTS; i++)); do echo "--- host h$i:"; cat "$WORK/h$i.log"; done >&2
  exit "$status"
fi
"$BIN/launch" run "${flags[@]}" --transport inproc --quiet --no-latency \
  --json "$WORK/inproc.json" ${RUN_ARGS:-} >/dev/null
digest() { sed -n 's/.*"digest": *"\([0-9a-f]*\)".*/\1/p' "$1" | head -1; }
echo "digest across hosts: $(digest "$WORK/hosts.json")"
echo "digest in process:   $(digest "$WORK/inproc.json")"
[[ $(digest "$WORK/hosts.json") == $(digest "$WORK/inproc.json") ]]
