#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A full disk (#12.6): the state directory on a small tmpfs in a private mount namespace, filled
# while havd runs. havd keeps running and says so on the status; every torn append is undone
# (the journal stays a whole number of records); once there is room the dose accumulated
# meanwhile is written, and a kill -9 then restores it with nothing skipped.
if [ -z "${HAV_ENOSPC_NS:-}" ]; then
	[ "$(id -u)" = 0 ] || { echo "SKIP: needs root (a tmpfs in a private mount namespace)"; exit 77; }
	unshare -m --propagation private true 2>/dev/null ||
		{ echo "SKIP: unshare -m is not permitted here"; exit 77; }
	HAV_ENOSPC_NS=1 exec unshare -m --propagation private bash "$0" "$@"
fi
. "$(dirname "$0")/havd_common.bash"

mkdir "$T/full"
mount -t tmpfs -o size=256k,mode=0750 havd-enospc "$T/full" ||
	{ echo "SKIP: cannot mount a tmpfs"; exit 77; }
trap 'umount -l "$T/full" 2>/dev/null || true; hav_cleanup' EXIT
HAV_STATE_DIR=$T/full/state
printf '[dose]\nflush_interval_s = 0.05\n' >"$T/havd.conf"

status() { "$HAV_BIN/havctl" status --json --timeout 5; }
alerts() { jget "$(status)" 'o["state_alerts"]'; }
exposure_s() {
	jget "$("$HAV_BIN/havctl" echo exposure --device full-1 --json --count 1 --timeout 5)" \
		'o["exposure_time_s"]'
}
whole() { # the journal is a whole number of 232-byte records
	local n
	n=$(stat -c %s "$HAV_STATE_DIR/dose.journal")
	[ $((n % 232)) -eq 0 ] || fail "journal of $n bytes: a torn record stayed"
}
fill() { dd if=/dev/zero of="$T/full/filler" bs=4096 2>/dev/null || true; }

start_havd --config "$T/havd.conf" --sim --device-id full-1
sleep 1.5
whole
fill
echo "disk full: $(df -k --output=avail "$T/full" | tail -n 1) KiB free"
for _ in $(seq 100); do [ $(($(alerts) & 2)) -eq 2 ] && break; sleep 0.1; done
st=$(status)
echo "$st"
[ $(($(jget "$st" 'o["state_alerts"]') & 2)) -eq 2 ] || fail "disk full not on the status"
jget "$st" 'o["state_alert"]' | grep -q "append failed and undone" || fail "alert text: $st"
grep -q "dose journal: append failed and undone.*No space left on device" "$T/havd.log" ||
	fail "disk full not logged"
for _ in $(seq 20); do whole; sleep 0.1; done
kill -0 "$DPID" || fail "havd died on a full disk"
t_full=$(exposure_s)
sleep 2
[ "$(grep -c "dose journal: append failed" "$T/havd.log")" -eq 1 ] || fail "logged more than once"
rm "$T/full/filler"
for _ in $(seq 50); do [ $(($(alerts) & 2)) -eq 0 ] && break; sleep 0.1; done
[ $(($(alerts) & 2)) -eq 0 ] || fail "alert not cleared after the disk emptied"
grep -q "dose journal: .*appends work again" "$T/havd.log" || fail "recovery not logged"
sleep 0.5
t_after=$(exposure_s)
whole
kill -9 "$DPID"; wait "$DPID" 2>/dev/null || true; DPID=""
: >"$T/havd.log"
start_havd --config "$T/havd.conf" --sim --device-id full-1
for _ in $(seq 40); do grep -q "full-1: restored today's dose" "$T/havd.log" && break; sleep 0.05; done
r=$(sed -n "s/.*full-1: restored today's dose (\([0-9.]*\) s counted).*/\1/p" "$T/havd.log")
echo "counted: $t_full s when full, $t_after s after; restored $r s"
[ -n "$r" ] || fail "nothing restored"
"$PYTHON" -c 'import sys; f,a,r=map(float,sys.argv[1:4]); sys.exit(0 if r >= a - 1 and r > f else 1)' \
	"$t_full" "$t_after" "$r" || fail "dose lost across the full disk"
grep -q "torn or corrupt" "$T/havd.log" && fail "the journal had torn records"

# full again at a stop: havd still exits 0 and says the last dose was not written
fill
for _ in $(seq 100); do [ $(($(alerts) & 2)) -eq 2 ] && break; sleep 0.1; done
[ $(($(alerts) & 2)) -eq 2 ] || fail "second fill not seen"
stop_havd
grep "stopped in" "$T/havd.log" | tail -n 1 | grep -q "dose journal NOT written" ||
	fail "the stop line claims a flush"
rm "$T/full/filler"
whole
echo ok
