#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A producer whose frame t_ns goes backwards, or is on the wrong clock (CLOCK_REALTIME, far
# ahead of CLOCK_MONOTONIC), is disconnected with a log line naming the device and t_ns; the
# dose of its frames before the bad one is kept (published, journaled, restored at reattach),
# the bad time is never published as sample_t_ns, and the other streams carry on.
. "$(dirname "$0")/havd_common.bash"

FS=10000
mono_ns() { "$PYTHON" -c 'import time; print(time.monotonic_ns())'; }

start_havd
"$FEED" --device good-t --seconds 4 --sine 10:80 >"$T/good.json" 2>&1 &
good=$!
sleep 0.3
b=$("$FEED" --device back-1 --seconds 10 --fs $FS --garbage time --garbage-after 1.5 2>/dev/null) ||
	fail "back-1: $b"
f=$("$FEED" --device fut-1 --seconds 10 --fs $FS --garbage future --garbage-after 1 2>/dev/null) ||
	fail "fut-1: $f"
echo "$b"; echo "$f"
[ "$(jget "$b" 'o["disconnected"]')" = True ] || fail "back-1 not disconnected"
[ "$(jget "$f" 'o["disconnected"]')" = True ] || fail "fut-1 not disconnected"
grep -q "(back-1) disconnected: frame t_ns is before the previous frame's (time went backwards) at frame $(jget "$b" 'o["frames_before"]')" \
	"$T/havd.log" || fail "no backwards log line"
grep -q "(fut-1) disconnected: frame t_ns is more than 60 s ahead of CLOCK_MONOTONIC" "$T/havd.log" ||
	fail "no future log line"

# The dose of the frames before the bad one: every one of them, in the last sample.
for dev in back-1 fut-1; do
	[ "$dev" = back-1 ] && j=$b || j=$f
	want=$("$PYTHON" -c 'import sys; print(int(sys.argv[1]) / float(sys.argv[2]))' \
		"$(jget "$j" 'o["frames_before"]')" $FS)
	x=$("$HAV_BIN/havctl" echo exposure --device $dev --json --count 1 --timeout 5) ||
		fail "$dev: no exposure"
	echo "$dev: $x"
	close_to "$(jget "$x" 'o["exposure_time_s"]')" "$want" 0.001 ||
		fail "$dev: dose before the bad frame not kept ($want s expected)"
	now=$(mono_ns)
	"$PYTHON" -c 'import sys; t,n=int(sys.argv[1]),int(sys.argv[2]); sys.exit(0 if 0 < t <= n else 1)' \
		"$(jget "$x" 'o["sample_t_ns"]')" "$now" || fail "$dev: sample_t_ns is not a CLOCK_MONOTONIC time"
	eval "dose_$(echo $dev | tr - _)=$want"
done

# The same device again, with a good clock: its dose continues from the journal.
"$FEED" --device back-1 --seconds 1 --fs $FS --sine 10:80 >/dev/null || fail "back-1 could not reattach"
grep -q "back-1: restored today's dose" "$T/havd.log" || fail "back-1: dose not restored at reattach"
x=$("$HAV_BIN/havctl" echo exposure --device back-1 --json --count 1 --timeout 5)
echo "back-1 again: $x"
close_to "$(jget "$x" 'o["exposure_time_s"]')" "$("$PYTHON" -c "print($dose_back_1 + 1.0)")" 0.001 ||
	fail "back-1: dose after reattach is not the earlier dose + 1 s"

wait "$good" || fail "good producer failed: $(cat "$T/good.json")"
x=$("$HAV_BIN/havctl" echo exposure --device good-t --json --count 1 --timeout 5)
close_to "$(jget "$x" 'o["exposure_time_s"]')" 4.0 0.001 || fail "good stream incomplete: $x"
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "$st"
[ "$(jget "$st" 'o["rejected"]')" = 2 ] || fail "rejected count"
kill -0 "$DPID" || fail "havd died"
stop_havd
echo ok
