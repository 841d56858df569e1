#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A producer that breaks the protocol is disconnected with a log line; the others carry on.
. "$(dirname "$0")/havd_common.bash"

start_havd
"$FEED" --device good-1 --seconds 4 --sine 10:80 >"$T/good.json" 2>&1 &
good=$!
sleep 0.3
g1=$("$FEED" --device bad-index --seconds 4 --garbage index 2>/dev/null) || fail "bad-index: $g1"
g2=$("$FEED" --device bad-seq --seconds 4 --garbage seq 2>/dev/null) || fail "bad-seq: $g2"
echo "$g1"; echo "$g2"
wait "$good" || fail "good producer failed: $(cat "$T/good.json")"
cat "$T/good.json"
[ "$(jget "$(tail -n 1 "$T/good.json")" 'o["dropped"]')" = 0 ] || fail "good producer dropped frames"
grep -q "(bad-index) disconnected: write index out of bounds" "$T/havd.log" || fail "no index log line"
grep -q "(bad-seq) disconnected: frame sequence number is not its index" "$T/havd.log" || fail "no seq log line"
x=$("$HAV_BIN/havctl" echo exposure --device good-1 --json --count 1 --timeout 5)
close_to "$(jget "$x" 'o["exposure_time_s"]')" 4.0 0.001 || fail "good stream incomplete: $x"
close_to "$(jget "$x" 'o["ahv"]')" "$("$FEED" --expect --sine 10:80)" 0.01 || fail "good stream value"
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "$st"
[ "$(jget "$st" 'o["rejected"]')" = 2 ] || fail "rejected count"
kill -0 "$DPID" || fail "havd died"
stop_havd
echo ok
