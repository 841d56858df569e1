#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# systemd integration: a notify-socket harness sees READY=1, STATUS=, WATCHDOG=1 pings that stop
# while the RT thread is stalled (test hook: test.hooks = true + SIGUSR2), resume after, and
# STOPPING=1. The unit file itself is checked by havd_systemd_unit.sh.
. "$(dirname "$0")/havd_common.bash"

"$HAV_BIN/havd" --config systemd/havd.conf --check-config >/dev/null || fail "example config"

# The harness: a datagram socket like systemd's, each message time-stamped (wall clock, s).
"$PYTHON" - "$T/notify" "$T/notes" 16 <<'PY' &
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(0.1)
end = time.time() + float(sys.argv[3])
with open(sys.argv[2], "w", buffering=1) as f:
    while time.time() < end:
        try:
            data = s.recv(4096)
        except socket.timeout:
            continue
        for line in data.decode().split("\n"):
            if line:
                f.write("%.3f %s\n" % (time.time(), line))
PY
for _ in $(seq 50); do [ -S "$T/notify" ] && break; sleep 0.05; done
printf '[test]\nhooks = true\n' >"$T/hooks.conf"
t0=$(date +%s.%N)
NOTIFY_SOCKET=$T/notify WATCHDOG_USEC=1000000 start_havd --config "$T/hooks.conf"
for _ in $(seq 100); do grep -q "READY=1" "$T/notes" 2>/dev/null && break; sleep 0.05; done
grep -q "READY=1" "$T/notes" || fail "no READY=1"
t_ready=$(awk '/READY=1/ {print $1; exit}' "$T/notes")
echo "READY=1 after $("$PYTHON" -c "print(round($t_ready - $t0, 3))") s"
grep -q "STATUS=source=" "$T/notes" || fail "no STATUS="
sleep 2
n=$(grep -c "WATCHDOG=1" "$T/notes")
echo "watchdog pings in the first 2 s: $n"
[ "$n" -ge 4 ] || fail "too few watchdog pings ($n)"
ts=$(date +%s.%N)
kill -USR2 "$DPID"
sleep 4
quiet=$(awk -v a="$ts" '$2 == "WATCHDOG=1" && $1 > a + 0.6 && $1 < a + 4 {n++} END {print n+0}' "$T/notes")
echo "pings while the RT thread is stalled: $quiet"
[ "$quiet" = 0 ] || fail "watchdog pinged while the RT thread was stalled"
sleep 2.5
after=$(awk -v a="$ts" '$2 == "WATCHDOG=1" && $1 > a + 5 {n++} END {print n+0}' "$T/notes")
echo "pings after the stall: $after"
[ "$after" -ge 2 ] || fail "pings did not resume"
stop_havd
sleep 0.2
grep -q "STOPPING=1" "$T/notes" || fail "no STOPPING=1"
echo ok
