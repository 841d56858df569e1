#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havctl against a real havd --sim over loopback DDS: ls shows source, mode, A(8) and age;
# commands are acknowledged and their effect shows in the next sample (or exit 1); no daemon
# and unknown devices exit 1; bad usage exits 2; invalid device ids and topic prefixes exit 2
# at once with one line showing them escaped.
. "$(dirname "$0")/havd_common.bash"
C="$HAV_BIN/havctl"
start_havd --sim --device-id rig-9
sleep 2
ls_out=$("$C" ls) || fail "ls failed"
echo "$ls_out"
echo "$ls_out" | grep -Eq '^rig-9 +sim:twin +[a-z_]+ +[0-9.]+ +[0-9.]+s$' || fail "ls row: $ls_out"
j=$("$C" ls --json)
[ "$(jget "$j" 'o["source"]')" = sim:twin ] || fail "ls --json source: $j"
close_to "$(jget "$j" 'o["age_s"] + 1')" 1.2 0.2 || fail "ls age not fresh: $j"

out=$("$C" --device rig-9 set mode manual) || fail "set mode manual: $out"
[ "$out" = "rig-9: mode manual (set-point: manual)" ] || fail "set mode output: $out"
out=$("$C" --device rig-9 set pressure 300) || fail "set pressure: $out"
[ "$out" = "rig-9: manual pressure 300 Pa" ] || fail "set pressure output: $out"
sp=$("$C" --device rig-9 echo setpoint --json --count 1)
[ "$(jget "$sp" 'o["mode"]')" = manual ] && close_to "$(jget "$sp" 'o["pressure_pa"]')" 300 0.01 ||
	fail "the set-point does not show it: $sp"
set +e
"$C" --device rig-9 set pressure 9000000 --timeout 2 > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -q "held at .* not 9000000 Pa" "$T/err" || fail "over the limit: exit $rc $(cat "$T/err")"
out=$("$C" set mode adaptive) || fail "set mode adaptive: $out"
echo "$out" | grep -Eq '^rig-9: mode adaptive \(set-point: (idle|switched_off|tracking|hold)\)$' || fail "adaptive: $out"
sleep 1
out=$("$C" reset-exposure) || fail "reset: $out"
echo "$out" | grep -Eq '^rig-9: dose reset \(exposure time [0-9.]+ s -> 0\.[0-9] s\)$' || fail "reset output: $out"

# invalid device ids (issue 12, defect 3): refused at once with exit 2 and one stderr line
# that shows the id escaped, before any DDS traffic (the old havctl sent them and waited 5 s);
# given before or after the command, for every command
x64=$(printf 'x%.0s' $(seq 64)); x100=$(printf 'y%.0s' $(seq 100))
# bad_id ID ESCAPED ARGS...: havctl ARGS with ID in place of @ exits 2 within 500 ms with the
# one line naming ESCAPED
bad_id() {
	local id=$1 esc=$2 a args=() t0 ms rc=0
	shift 2
	for a in "$@"; do [ "$a" = @ ] && args+=("$id") || args+=("$a"); done
	t0=$(date +%s%N)
	"$C" "${args[@]}" > "$T/out" 2> "$T/err" || rc=$?
	ms=$((($(date +%s%N) - t0) / 1000000))
	[ "$rc" = 2 ] || fail "device id '$esc' ($*): exit $rc, $(cat -A "$T/err")"
	[ "$ms" -lt 500 ] || fail "device id '$esc' ($*): took $ms ms"
	[ ! -s "$T/out" ] || fail "device id '$esc' ($*): stdout: $(cat -A "$T/out")"
	[ "$(wc -l < "$T/err")" = 1 ] || fail "device id '$esc' ($*): not one line: $(cat -A "$T/err")"
	! LC_ALL=C grep -q '[^ -~]' "$T/err" || fail "device id '$esc' ($*): raw bytes: $(cat -A "$T/err")"
	grep -qxF "havctl: --device: \"$esc\" is not 1..63 chars of [A-Za-z0-9._-] (or *)" "$T/err" ||
		fail "device id '$esc' ($*): $(cat -A "$T/err")"
	echo "refused in $ms ms: $(cat "$T/err")"
}
bad_id "" "" --device @ reset-exposure
bad_id "$x64" "$x64" --device @ set pressure 300
bad_id "$x100" "$x100" echo exposure --device @ --count 1
bad_id $'\xc3\xa9' '\xc3\xa9' --device @ set mode manual
bad_id '%s%n' '%s%n' reset-exposure --device @
bad_id 'rig-9 ' 'rig-9 ' --device @ ls
bad_id $'rig-9\nhavd: forged line' 'rig-9\nhavd: forged line' --device @ reset-exposure
bad_id $'\e[31mred' '\x1b[31mred' status --device @
# a bad --prefix: exit 2 and one line (it was a DDS "Bad Parameter", exit 1)
rc=0; "$C" --prefix $'a-b\n' ls > /dev/null 2> "$T/err" || rc=$?
[ "$rc" = 2 ] && [ "$(wc -l < "$T/err")" = 1 ] &&
	grep -qxF 'havctl: --prefix: "a-b\n" is not 0..31 chars of [A-Za-z0-9_]' "$T/err" ||
	fail "bad --prefix: exit $rc, $(cat -A "$T/err")"
# "*" is every device, as without --device
out=$("$C" --device '*' ls --timeout 1) || fail "--device '*' ls"
echo "$out" | grep -q '^rig-9 ' || fail "--device '*' ls: $out"

set +e
"$C" --device nope reset-exposure --timeout 2 > /dev/null 2> "$T/err"; rc1=$?
"$C" set mode sideways > /dev/null 2>&1; rc2=$?
"$C" frobnicate > /dev/null 2>&1; rc3=$?
"$C" echo nothing > /dev/null 2>&1; rc4=$?
set -e
[ "$rc1" = 1 ] && grep -q "nope: the command was acknowledged but its effect did not show" "$T/err" ||
	fail "unknown device: exit $rc1 $(cat "$T/err")"
[ "$rc2$rc3$rc4" = 222 ] || fail "bad usage exits $rc2 $rc3 $rc4 (expected 2 2 2)"
# havd's command-line errors name the option given
set +e
"$HAV_BIN/havd" --dds-domain 999 > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 2 ] && grep -qx "havd: --dds-domain: 999 is out of range (expected 0 to 232)" "$T/err" ||
	fail "havd --dds-domain 999: exit $rc, $(cat "$T/err")"
stop_havd
set +e
"$C" reset-exposure --timeout 1 > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 1 ] && grep -q "no havd found within 1 s" "$T/err" || fail "no daemon: exit $rc $(cat "$T/err")"
# HAV_CONFIG: a havd on domain 7 with its own topic prefix is found by clients given the same
# file, and not by clients without it
printf '[dds]\ndomain = 7\ntopic_prefix = rig_\n' > "$T/cfg.conf"
HAV_CONFIG="$T/cfg.conf" start_havd --sim --device-id cfg-1
sleep 1.5
HAV_CONFIG="$T/cfg.conf" "$C" ls | grep -q '^cfg-1 ' || fail "HAV_CONFIG: havctl does not see the daemon"
"$C" ls --timeout 1 | grep -q '^cfg-1 ' && fail "without HAV_CONFIG havctl should not see domain 7"
printf '[dds]\ndomain = 999\n' > "$T/bad.conf"
set +e
HAV_CONFIG="$T/bad.conf" "$C" ls > /dev/null 2> "$T/err"; rc=$?
set -e
[ "$rc" = 2 ] && grep -q "bad.conf:2: domain: 999 is out of range" "$T/err" || fail "bad HAV_CONFIG: $rc $(cat "$T/err")"
stop_havd
echo ok
