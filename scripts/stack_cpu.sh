#!/bin/bash
# The CPU the real-time HIL stack takes (README, "Benchmarks"): runs 15 s of
# `draco sim --scenario balance --via-ethercat --realtime` in a private network namespace (as
# root) and, over WINDOW s of the balance (from START s after the launch), sums the user and
# system time of every thread of every draco process from /proc/PID/task/*/stat. Prints each
# process's share of one CPU and the total.
# Usage: scripts/stack_cpu.sh [DRACO_BINARY] [START] [WINDOW]
set -euo pipefail
draco=${1:-draco}
start=${2:-9}
window=${3:-5}
exe=$(command -v "$draco")

# "PROCESS TICKS" per draco process: utime + stime (fields 14 and 15) over its threads
sample() {
    for dir in /proc/[0-9]*; do
        [ "$(readlink "$dir/exe" 2>/dev/null)" = "$exe" ] || continue
        name=$(tr '\0' ' ' < "$dir/cmdline" | awk '{print $2 "_" $3}')
        cat "$dir"/task/*/stat 2>/dev/null | sed 's/.*) //' |
            awk -v n="${name}_${dir#/proc/}" '{t += $12 + $13} END {print n, t}'
    done
}

unshare -n sh -c "ip link set lo up; ip route add 224.0.0.0/4 dev lo; \
    '$exe' sim --scenario balance --via-ethercat --realtime --duration 15 --json" \
    > "${STACK_CPU_SUMMARY:-/dev/null}" 2>&1 &
run=$!
sleep "$start"
t0=$(date +%s.%N)
before=$(sample)
sleep "$window"
t1=$(date +%s.%N)
after=$(sample)
# between the two samples' starts (each takes as long to read)
window=$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')
wait "$run" || true
hz=$(getconf CLK_TCK)
join <(sort <<< "$before") <(sort <<< "$after") |
    awk -v hz="$hz" -v w="$window" '{c = ($3 - $2) / hz / w * 100; s += c;
        printf "%-40s %6.1f %%\n", $1, c} END {printf "total %.1f %% of one CPU\n", s}'
