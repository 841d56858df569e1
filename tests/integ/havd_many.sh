#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# 8 producers at 10 kHz x 6 channels, paced in real time: no frame dropped anywhere.
. "$(dirname "$0")/havd_common.bash"

start_havd
pids=""
for i in 1 2 3 4 5 6 7 8; do
	"$FEED" --device many-$i --seconds 6 --fs 10000 --sine $((i + 2)):$((40 + 10 * i)) >"$T/f$i.json" 2>&1 &
	pids="$pids $!"
done
sleep 3
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "during: $st"
[ "$(jget "$st" 'o["producers"]')" = 8 ] || fail "not 8 producers"
for p in $pids; do wait "$p" || fail "a producer failed"; done
for i in 1 2 3 4 5 6 7 8; do
	l=$(tail -n 1 "$T/f$i.json"); echo "$l"
	[ "$(jget "$l" 'o["dropped"]')" = 0 ] || fail "many-$i dropped frames"
	x=$("$HAV_BIN/havctl" echo exposure --device many-$i --json --count 1 --timeout 5)
	close_to "$(jget "$x" 'o["exposure_time_s"]')" 6.0 0.001 || fail "many-$i: $x"
done
sleep 1.2
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "after: $st"
[ "$(jget "$st" 'o["drops"]')" = 0 ] || fail "status drops"
stop_havd
echo ok
