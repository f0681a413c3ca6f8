#!/usr/bin/env bash
# Measures whether `draco node viz` keeps up with the stack's 1 kHz streams: records 60 s of
# `balance` in process, then replays the log with lcm-logplayer at 1 kHz (the log's clock ran at
# the in-process real-time factor, so the player speed is scaled to it) into a viz node on UDP
# inside a private network namespace. The viz prints messages per channel, messages lost (seq
# gaps) and its CPU share. Needs root (unshare -n) and a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
draco=${CARGO_TARGET_DIR:-target}/release/draco
dir=$(mktemp -d)
summary=$("$draco" sim --scenario balance --duration 60 --in-process --log "$dir/b60.lcmlog" --json)
rtf=$(echo "$summary" | python3 -c 'import json,sys; print(json.load(sys.stdin)["rtf"])')
speed=$(python3 -c "print(1.0 / $rtf)")
echo "recorded at RTF $rtf; replaying at speed $speed (1 kHz)"
unshare -n -p -f --kill-child sh -c "ip link set lo up && ip link set lo multicast on && \
  ip route add 224.0.0.0/4 dev lo && \
  ($draco node viz --save $dir/play.rrd > /dev/null & VP=\$!; sleep 2; \
   lcm-logplayer -s $speed $dir/b60.lcmlog > /dev/null 2>&1; sleep 1; kill -TERM \$VP; wait \$VP)"
rm -rf "$dir"
