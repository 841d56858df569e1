#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Connections that never send their hello (#12.1) lock no producer out and do not slow havd:
# good producers attach beside 70 silent ones (more than the 64 that may wait), each silent one
# is refused on its own after 1 s, the one beyond 64 at once, and SIGTERM is prompt with
# silent connections still open.
. "$(dirname "$0")/havd_common.bash"

# silent N HOLD_S: open N connections to the producer socket, say "ready", keep them HOLD_S s
silent() {
	"$PYTHON" - "$HAV_RUNTIME_DIR/producer.sock" "$1" "$2" <<'PY'
import socket, sys, time
path, n, hold = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
conns = []
for _ in range(n):
    s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    s.setblocking(False)  # a full backlog is havd's problem to show, not a hang here
    try:
        s.connect(path)
        conns.append(s)
    except BlockingIOError:
        s.close()
print("ready %d" % len(conns), flush=True)
time.sleep(hold)
PY
}

start_havd
silent 70 8 >"$T/silent.out" &
s1=$!
for _ in $(seq 100); do grep -q ready "$T/silent.out" && break; sleep 0.05; done
t0=$(date +%s%N)
pids=""
for i in 1 2 3 4; do
	"$FEED" --device good-$i --seconds 2 --sine $((i + 4)):$((50 + 10 * i)) >"$T/g$i.json" 2>&1 &
	pids="$pids $!"
done
for p in $pids; do wait "$p" || fail "a good producer failed beside silent connections: $(cat "$T"/g*.json)"; done
ms=$((($(date +%s%N) - t0) / 1000000))
echo "4 producers of 2 s each beside 70 silent connections: done in $ms ms"
# paced in real time: 2 s of stream, attach and detach add tens of ms, not a second per silent one
[ "$ms" -le 3000 ] || fail "the good producers took $ms ms"
for i in 1 2 3 4; do
	l=$(tail -n 1 "$T/g$i.json")
	[ "$(jget "$l" 'o["dropped"]')" = 0 ] || fail "good-$i dropped frames: $l"
	x=$("$HAV_BIN/havctl" echo exposure --device good-$i --json --count 1 --timeout 5)
	close_to "$(jget "$x" 'o["exposure_time_s"]')" 2.0 0.001 || fail "good-$i incomplete: $x"
done
# every one was taken off the backlog at once (a blocking attach let only the backlog's 16 in)
grep -q "ready 70" "$T/silent.out" || fail "not 70 silent connections: $(cat "$T/silent.out")"
# the 70 are refused by now: 6 at once (beyond 64 waiting), 64 after their 1 s
grep -q "connections already wait for their hello" "$T/havd.log" || fail "no line about the oldest refused"
grep -q "no hello within 1 s" "$T/havd.log" || fail "no line about a silent connection timed out"
# the log is rate-limited: at most 10 lines a second about refusals, the rest summed up
n=$(grep -c "producer refused" "$T/havd.log" || true)
[ "$n" -le 30 ] || fail "$n refusal lines: not rate-limited"
sleep 1.2
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "$st"
[ "$(jget "$st" 'o["rejected"]')" -ge 70 ] || fail "rejected: not every silent connection was refused"
[ "$(jget "$st" 'o["producers"]')" = 0 ] || fail "a silent connection counts as a producer"
# SIGTERM with 40 silent connections waiting: prompt (stop_havd allows 2 s)
silent 40 5 >"$T/silent2.out" &
s2=$!
for _ in $(seq 100); do grep -q ready "$T/silent2.out" && break; sleep 0.05; done
grep -q ready "$T/silent2.out" || fail "the second silent batch was not made"
stop_havd
kill "$s1" "$s2" 2>/dev/null || true
wait "$s1" "$s2" 2>/dev/null || true
echo ok
