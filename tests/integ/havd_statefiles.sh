#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# State files under attack (#12.5, 7, 8) and a state directory that cannot be written: a FIFO or
# a symlink as dose.journal is refused at once (exit 2, one line); a FIFO as a tuner state file
# does not block the start; one flipped byte and an implausible record with a valid CRC cost
# only themselves; an unwritable state dir leaves havd up, degraded, saying so on the status.
. "$(dirname "$0")/havd_common.bash"

status() { "$HAV_BIN/havctl" status --json --timeout 5; }

# --- a FIFO or a symlink in the journal's place: refused at once, never waited on
mkdir -p "$HAV_STATE_DIR" "$HAV_RUNTIME_DIR"
mkfifo "$HAV_STATE_DIR/dose.journal"
t0=$(date +%s%N)
rc=0; timeout 10 "$HAV_BIN/havd" --sim --device-id sf-1 --state-dir "$HAV_STATE_DIR" \
	--runtime-dir "$HAV_RUNTIME_DIR" >"$T/fifo.log" 2>&1 || rc=$?
ms=$((($(date +%s%N) - t0) / 1000000))
cat "$T/fifo.log"
[ "$rc" -eq 2 ] || fail "FIFO journal: exit $rc (expected 2) after $ms ms"
[ "$ms" -lt 3000 ] || fail "FIFO journal: took $ms ms"
grep -q "dose.journal: a FIFO, not a regular file" "$T/fifo.log" || fail "FIFO not named"
[ "$(grep -c . "$T/fifo.log")" -eq 1 ] || fail "FIFO journal: not one line"
rm "$HAV_STATE_DIR/dose.journal"
echo x >"$T/elsewhere"
ln -s "$T/elsewhere" "$HAV_STATE_DIR/dose.journal"
rc=0; timeout 10 "$HAV_BIN/havd" --sim --device-id sf-1 --state-dir "$HAV_STATE_DIR" \
	--runtime-dir "$HAV_RUNTIME_DIR" >"$T/link.log" 2>&1 || rc=$?
cat "$T/link.log"
[ "$rc" -eq 2 ] || fail "symlinked journal: exit $rc"
grep -q "dose.journal: a symbolic link, not a regular file" "$T/link.log" || fail "link not named"
[ "$(cat "$T/elsewhere")" = x ] || fail "the link's target was touched"
rm "$HAV_STATE_DIR/dose.journal"

# --- a FIFO as the tuner state file: havd comes up, says so, runs
mkfifo "$HAV_STATE_DIR/tuner-sf-1.state"
start_havd --sim --device-id sf-1
sleep 2.5
grep -q "tuner-sf-1.state: a FIFO, not a regular file" "$T/havd.log" || fail "tuner FIFO not named"
x=$("$HAV_BIN/havctl" echo exposure --device sf-1 --json --count 1 --timeout 5) || fail "no exposure"
t1=$(jget "$x" 'o["exposure_time_s"]')
stop_havd
echo "tuner FIFO: up, $t1 s counted"
rm -f "$HAV_STATE_DIR/tuner-sf-1.state"

# --- one flipped byte in the first record, an implausible latest record with a valid CRC
start_havd --sim --device-id sf-1
sleep 3
stop_havd
x=$(grep "stopped in" "$T/havd.log" | tail -n 1)
echo "$x" | grep -q "dose journal flushed" || fail "not flushed: $x"
"$PYTHON" - "$HAV_STATE_DIR/dose.journal" <<'PY' || fail "journal not as expected"
import struct, sys, zlib
p = sys.argv[1]
b = bytearray(open(p, "rb").read())
assert len(b) % 232 == 0 and len(b) >= 2 * 232, len(b)
last = bytearray(b[-232:])
assert last[32:37] == b"sf-1\0"
b[40] ^= 0x20  # the first record's device id: its CRC fails
struct.pack_into("<Q", last, 8, struct.unpack_from("<Q", last, 8)[0] + 1)  # seq
struct.pack_into("<Q", last, 144, 1 << 63)  # n_included = 2^63, the issue's
struct.pack_into("<I", last, 228, zlib.crc32(bytes(last[:228])))
open(p, "wb").write(bytes(b + last))
PY
: >"$T/havd.log"
start_havd --sim --device-id sf-1
for _ in $(seq 40); do grep -q "restored today's dose" "$T/havd.log" && break; sleep 0.05; done
grep "dose journal:" "$T/havd.log" | head -n 3
grep -q "skipped 232 bytes of torn or corrupt data in 1 region (232 at 0)" "$T/havd.log" ||
	fail "flipped byte not reported"
grep -q "refused 1 implausible record" "$T/havd.log" || fail "implausible record not reported"
r=$(sed -n "s/.*sf-1: restored today's dose (\([0-9.]*\) s counted).*/\1/p" "$T/havd.log")
echo "restored: $r s"
[ -n "$r" ] || fail "the valid records were not restored"
"$PYTHON" -c 'import sys; sys.exit(0 if 2.0 <= float(sys.argv[1]) <= 60.0 else 1)' "$r" ||
	fail "restored $r s: not the last plausible record"
[ -f "$HAV_STATE_DIR/dose.journal.damaged" ] || fail "damaged file not kept"
st=$(status)
echo "$st"
[ $(($(jget "$st" 'o["state_alerts"]') & 8)) -eq 8 ] || fail "damage not on the status"
stop_havd

# --- a state directory that cannot be written: up, degraded, and written once it can be
: >"$T/havd.log"
echo x >"$T/blocker"
HAV_STATE_DIR=$T/blocker/state
start_havd --sim --device-id sf-2
sleep 2.5
kill -0 "$DPID" || fail "havd died"
st=$(status)
echo "$st"
[ $(($(jget "$st" 'o["state_alerts"]') & 4)) -eq 4 ] || fail "no-journal alert not on the status"
jget "$st" 'o["state_alert"]' | grep -q "in memory only" || fail "alert text: $st"
[ "$(grep -c "dose journal: .*in memory only" "$T/havd.log")" -eq 1 ] || fail "not logged once"
txt=$("$HAV_BIN/havctl" status --timeout 5)
echo "$txt"
[ "$(printf '%s\n' "$txt" | grep -c .)" -eq 1 ] || fail "havctl status: not one line"
echo "$txt" | grep -Eq ", state alerts (4|20): dose kept in memory only" || fail "havctl status text"
x=$("$HAV_BIN/havctl" echo exposure --device sf-2 --json --count 1 --timeout 5) || fail "no exposure"
t1=$(jget "$x" 'o["exposure_time_s"]')
[ "${t1%.*}" -ge 1 ] || fail "the dose does not accumulate: $t1"
rm "$T/blocker"; mkdir "$T/blocker"
for _ in $(seq 80); do [ -s "$HAV_STATE_DIR/dose.journal" ] && break; sleep 0.1; done
[ -s "$HAV_STATE_DIR/dose.journal" ] || fail "journal not written once the dir works"
grep -q "dose journal: .*is written again" "$T/havd.log" || fail "recovery not logged"
sleep 1.2
st=$(status)
[ $(($(jget "$st" 'o["state_alerts"]') & 4)) -eq 0 ] || fail "alert not cleared: $st"
kill -9 "$DPID"; wait "$DPID" 2>/dev/null || true; DPID=""
start_havd --sim --device-id sf-2
for _ in $(seq 40); do grep -q "sf-2: restored today's dose" "$T/havd.log" && break; sleep 0.05; done
r=$(sed -n "s/.*sf-2: restored today's dose (\([0-9.]*\) s counted).*/\1/p" "$T/havd.log")
echo "degraded then written: $t1 s before, $r s restored"
[ -n "$r" ] || fail "the dose kept in memory was not written"
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[2]) >= float(sys.argv[1]) - 1 else 1)' \
	"$t1" "$r" || fail "lost more than 1 s"
stop_havd
echo ok
