#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A burst of producers on a slow host: 24 connect at once while each pipeline takes 150 ms
# longer to build ([test] build_delay_ms), 3.6 s for all, more than a producer waits for its
# answer (2 s). Every one is answered at once and built afterwards: all 24 attach, none is
# told "no answer from havd", and each stream's frames written before its pipeline existed
# are in its dose (exposure_time 1.5 s, 0 drops).
. "$(dirname "$0")/havd_common.bash"

N=24
printf "[daemon]\nsim = off\n[ingest]\nmax_producers = 32\n[test]\nbuild_delay_ms = 150\n" >"$T/havd.conf"
start_havd --config "$T/havd.conf"
pids=""
for i in $(seq $N); do
	"$FEED" --device burst-$i --seconds 1.5 --sine 10:$((40 + i)) >"$T/b$i.json" 2>&1 &
	pids="$pids $!"
done
failed=0
for p in $pids; do wait "$p" || failed=$((failed + 1)); done
[ "$failed" = 0 ] || fail "$failed of $N producers failed: $(grep -h -v dropped "$T"/b*.json | sort | uniq -c)"
n=$(grep -c "attached: device burst-" "$T/havd.log")
[ "$n" = "$N" ] || fail "$n of $N attached"
for i in $(seq $N); do
	l=$(tail -n 1 "$T/b$i.json")
	[ "$(jget "$l" 'o["dropped"]')" = 0 ] || fail "burst-$i dropped frames: $l"
done
for i in 1 $N; do
	x=$("$HAV_BIN/havctl" echo exposure --device burst-$i --json --count 1 --timeout 5)
	close_to "$(jget "$x" 'o["exposure_time_s"]')" 1.5 0.001 || fail "burst-$i incomplete: $x"
done
stop_havd
echo ok
