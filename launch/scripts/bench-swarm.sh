#!/usr/bin/env bash
# bench-swarm.sh BEFORE AFTER TICKS THREADS COUNT...: the in-process chain run of each robot
# count (arena grown at constant density) by two builds of `launch`, interleaved, each under
# `/usr/bin/time`: wall and CPU time, peak memory, the digest, and the load average before
# each run. The table of docs/performance.md ("Large swarms in process") is made with it.
set -euo pipefail
before=$1 after=$2 ticks=$3 threads=$4
shift 4
printf '| robots | build | ticks/s | wall s | user s | sys s | CPU us/robot-tick | peak RSS MiB | load | digest |\n'
printf '|---:|---|---:|---:|---:|---:|---:|---:|---|---|\n'
for n in "$@"; do
  for build in before after; do
    bin=${!build}
    load=$(cut -d' ' -f1-3 /proc/loadavg)
    out=$(/usr/bin/time -f 'TIME %e %U %S %M' "$bin" run --robots "$n" --density constant \
      --max-ticks "$ticks" --until never --transport inproc --world-threads "$threads" \
      --seed 1 --quiet 2>&1)
    read -r _ wall user sys rss <<<"$(grep '^TIME' <<<"$out")"
    digest=$(awk '/digest/ {print substr($2, 1, 12)}' <<<"$out")
    tps=$(grep -o '([0-9.]* ticks/s)' <<<"$out" | tr -d '(' | cut -d' ' -f1)
    cpu_us=$(awk -v u="$user" -v s="$sys" -v n="$n" -v t="$ticks" 'BEGIN {printf "%.2f", (u + s) * 1e6 / (n * t)}')
    printf '| %s | %s | %s | %s | %s | %s | %s | %.0f | %s | %s |\n' "$n" "$build" "$tps" "$wall" \
      "$user" "$sys" "$cpu_us" "$(awk -v k="$rss" 'BEGIN {print k / 1024}')" "$load" "$digest"
  done
done
