#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havvalve under systemd's protocol: the example config checks; a notify-socket harness sees
# READY=1 only after the valve is in the safe state, WATCHDOG=1 pings, STOPPING=1 at SIGTERM;
# the template unit havvalve@.service restarts every end but a stop and a bad configuration,
# and verifies clean, with an exposure level <= 2.5 (systemd-analyze; that part is skipped
# where it is not installed).
. "$(dirname "$0")/havd_common.bash"
V="$HAV_BIN/havvalve"
"$V" --config systemd/havvalve.conf --check-config >/dev/null || fail "example config"

R=$T/sys
D=$R/sys/bus/iio/devices/iio:device0
mkdir -p "$D"
echo 0 >"$D/out_voltage0_raw"
echo 2.44140625 >"$D/out_voltage_scale"
"$PYTHON" - "$T/notify" "$T/notes" "$D/out_voltage0_raw" 8 <<'PY' &
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(0.1)
end = time.time() + float(sys.argv[4])
with open(sys.argv[2], "w", buffering=1) as f:
    while time.time() < end:
        try:
            data = s.recv(4096)
        except socket.timeout:
            continue
        raw = open(sys.argv[3]).read().strip()  # the output when the message came
        for line in data.decode().split("\n"):
            if line:
                f.write("%.3f %s raw=%s\n" % (time.time(), line, raw))
PY
for _ in $(seq 50); do [ -S "$T/notify" ] && break; sleep 0.05; done
NOTIFY_SOCKET=$T/notify WATCHDOG_USEC=1000000 "$V" --config systemd/havvalve.conf \
	--sysfs-root "$R" --device-id nobody-here 2>"$T/valve.log" &
VPID=$!
for _ in $(seq 100); do grep -q "READY=1" "$T/notes" 2>/dev/null && break; sleep 0.05; done
# 40000 Pa of 45000 on 0..10 V: 8.889 V / 2.44140625 mV = 3641
grep -q "READY=1 raw=3641" "$T/notes" || fail "READY=1 not after the safe state: $(cat "$T/notes")"
sleep 2
n=$(grep -c "WATCHDOG=1" "$T/notes")
[ "$n" -ge 3 ] || fail "$n watchdog pings in 2 s (WATCHDOG_USEC 1 s)"
kill -TERM "$VPID"
rc=0; wait "$VPID" || rc=$?
[ "$rc" = 0 ] || fail "exit $rc"
sleep 0.2
grep -q "STOPPING=1" "$T/notes" || fail "no STOPPING=1"
echo "notify: READY=1 in the safe state, $n watchdog pings in 2 s, STOPPING=1"

# a valve driver not running leaves the regulator at its last value: every end but a stop is
# restarted (a clean exit too), a bad configuration (exit 2) is not
grep -qx "Restart=always" systemd/havvalve@.service || fail "the unit is not Restart=always"
grep -qx "RestartPreventExitStatus=2" systemd/havvalve@.service || fail "the unit restarts exit 2"

command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze is not installed"; exit 77; }
sed "s|/usr/local/bin/havvalve|$V|" systemd/havvalve@.service >"$T/havvalve@rig-1.service"
for m in man/*.[1-8]; do mkdir -p "$T/man/man${m##*.}" && cp "$m" "$T/man/man${m##*.}/"; done
export MANPATH=$T/man
systemd-analyze verify "$T/havvalve@rig-1.service" >"$T/verify" 2>&1 || fail "verify: $(cat "$T/verify")"
[ ! -s "$T/verify" ] || fail "verify warnings: $(cat "$T/verify")"
level=$(systemd-analyze security --offline=true "$T/havvalve@rig-1.service" 2>/dev/null |
	sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p')
echo "security exposure level: $level (threshold 2.5)"
[ -n "$level" ] || fail "systemd-analyze security printed no exposure level"
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= 2.5 else 1)' "$level" || fail "exposure $level > 2.5"
echo ok
