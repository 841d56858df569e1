#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havtop in a real terminal (tmux, vt100, no colours) against a running havd --sim and a fed
# second device: fields and numbers, device switching, resize, reset with confirmation, mode, q.
. "$(dirname "$0")/havd_common.bash"

TOP="$HAV_BIN/havtop"
"$TOP" --help | grep -q -- "--interval" || fail "--help"
rc=0; "$TOP" --bogus 2>"$T/err" || rc=$?
[ "$rc" = 2 ] || fail "bad option exit $rc"
rc=0; "$TOP" --interval 0 2>"$T/err" || rc=$?
[ "$rc" = 2 ] || fail "--interval 0 exit $rc"
grep -q -- "--interval" "$T/err" || fail "message: $(cat "$T/err")"
# an invalid --device or --prefix: exit 2 at once with one line, the value escaped (before,
# a bad prefix was a DDS error, exit 1, and a bad device id was waited for forever)
rc=0; timeout 2 "$TOP" --device $'rig\n\xc3\xa9' </dev/null >"$T/out" 2>"$T/err" || rc=$?
[ "$rc" = 2 ] && [ "$(wc -l < "$T/err")" = 1 ] && [ ! -s "$T/out" ] &&
	grep -qxF 'havtop: --device: "rig\n\xc3\xa9" is not 1..63 chars of [A-Za-z0-9._-]' "$T/err" ||
	fail "bad --device: exit $rc, $(cat -A "$T/err")"
rc=0; timeout 2 "$TOP" --prefix 'a-b' </dev/null >"$T/out" 2>"$T/err" || rc=$?
[ "$rc" = 2 ] && [ "$(wc -l < "$T/err")" = 1 ] &&
	grep -qxF 'havtop: --prefix: "a-b" is not 0..31 chars of [A-Za-z0-9_]' "$T/err" ||
	fail "bad --prefix: exit $rc, $(cat -A "$T/err")"
command -v tmux >/dev/null || fail "tmux is not installed (scripts/deps.sh installs it)"

# A private tmux server: never the user's sessions.
TM=(tmux -L "havtop-$$" -f /dev/null)
FPID=""
top_cleanup() {
	"${TM[@]}" kill-server 2>/dev/null
	[ -n "$FPID" ] && kill "$FPID" 2>/dev/null
	hav_cleanup
}
trap 'top_cleanup || true' EXIT

start_havd --sim --device-id simdrill
"$FEED" --device feed-1 --seconds 60 --sine 20:40 >"$T/feed.log" 2>&1 &
FPID=$!

# session NAME TERM ARGS...: havtop in a detached 120x40 tmux session (not "top" & co.:
# tmux reads those as pane positions)
session() {
	local name=$1 term=$2
	shift 2
	"${TM[@]}" new-session -d -s "$name" -x 120 -y 40 \
		"env CYCLONEDDS_URI='$CYCLONEDDS_URI' HAV_DDS_TAG='$HAV_DDS_TAG' TERM=$term \
		 '$TOP' --interval 0.2 $*; echo \$? >'$T/$name.rc'; sleep 60"
}
S=hvmain
pane() { "${TM[@]}" capture-pane -p -t "$S" "$@"; }
keys() { "${TM[@]}" send-keys -t "$S" "$@"; }
# wait_for REGEX [S]: until the pane matches, or fail showing it.
wait_for() {
	for _ in $(seq $((${2:-10} * 10))); do
		pane | grep -Eq "$1" && return 0
		sleep 0.1
	done
	pane >"$T/pane.txt"
	fail "pane never showed /$1/:
$(cat "$T/pane.txt")"
}
# a8: the A(8) shown in the detail view of the selected device.
a8() { pane | sed -n 's/^ A(8) \([0-9.]*\) m\/s^2.*/\1/p' | head -n 1; }

session hvmain vt100 --no-color
# both devices in the list, whichever came first; select simdrill
wait_for "^.simdrill +[0-9.]+ " 10
wait_for "^.feed-1 +[0-9.]+ " 10
pane | grep -q "^ device feed-1 " && keys Down
wait_for "^ device simdrill +day [0-9-]+ +included [0-9]+ s"
wait_for "^ A\(8\) [0-9]+\.[0-9]{3} m/s\^2"
wait_for "^ f_op [0-9.]+ Hz"
# havd --sim publishes bands once the first Welch segment (~3.3 s) is in
wait_for "top [0-9.e+-]+ in the [0-9.]+ Hz band" 15
sleep 3
p=$(pane)
echo "$p"
a=$(a8)
f=$(sed -n 's/^ f_op \([0-9.]*\) Hz.*/\1/p' <<<"$p")
echo "A(8) $a m/s^2, f_op $f Hz"
"$PYTHON" -c 'import sys; a,f=map(float,sys.argv[1:]); sys.exit(0 if 0.05 < a < 50 and 5 < f < 500 else 1)' "$a" "$f" \
	|| fail "implausible A(8) $a or f_op $f"
grep -Eq "^ points [0-9]+ +time left to EAV [0-9hms]+ +to ELV [0-9hms]+" <<<"$p" || fail "points/time left"
grep -Eq "^ a_hv now [0-9.]+  running [0-9.]+ \(1 s\)  today [0-9.]+ m/s\^2" <<<"$p" || fail "a_hv line"
grep -Eq "mode (adaptive|passive|off|manual|idle|switched_off|tracking|hold|fault)" <<<"$p" || fail "no mode"
grep -Eq "^ \[[#E.|]+\]$" <<<"$p" || fail "no ASCII gauge"
grep -q "EAV 2.5" <<<"$p" || fail "no EAV mark"
grep -q "flags now" <<<"$p" || fail "no flags"
# the weighted band spectrum: a heading naming the largest band, bars of '#', a row of band
# names from 6.3 Hz (every other band at 4 columns a band); the largest band is the one
# havctl sees largest in a spectrum sample of its own
grep -q "(no band spectrum published yet)" <<<"$p" && fail "no band spectrum after 15 s"
grep -Eq "top [0-9.e+-]+ in the [0-9.]+ Hz band" <<<"$p" || fail "no spectrum heading"
grep -Eq "^ +#{2,}( |$)" <<<"$p" || fail "no spectrum bars"
grep -Eq "^ 6\.3 +10 +16 +25 +40 +63 +100 " <<<"$p" || fail "no band names"
top=$(sed -n 's/.*top \([0-9.e+-]*\) in the \([0-9.]*\) Hz band.*/\1 \2/p' <<<"$p")
sx=$("$HAV_BIN/havctl" echo spectrum --device simdrill --json --count 1 --timeout 5) || fail "no spectrum"
echo "havtop: top ${top% *} m/s^2 in the ${top#* } Hz band"
"$PYTHON" - "$sx" "${top% *}" "${top#* }" <<'PY' || fail "havtop's top band is not havctl's: $top"
import json, sys
b = json.loads(sys.argv[1])["bands"]
top = max(b, key=lambda x: x["weighted"])
print("havctl: top %.3g m/s^2 in the %g Hz band" % (top["weighted"], top["fc_hz"]))
# the band is the same; its r.m.s. from two samples moments apart within 25 %
assert abs(float(sys.argv[3]) / top["fc_hz"] - 1) < 0.03, "band"
assert abs(float(sys.argv[2]) / top["weighted"] - 1) < 0.25, "value"
PY
# the ASCII fallback: nothing but printable ASCII on a vt100 without colours
LC_ALL=C grep -q '[^ -~]' <<<"$p" && fail "non-ASCII characters on the vt100 screen"

# Down selects the other device, Up comes back
keys Down
wait_for "^ device feed-1 " 5
keys Up
wait_for "^ device simdrill " 5
# Enter: the detail alone (no list header), Enter again: the list is back
keys Enter
sleep 0.5
pane | grep -q "^ DEVICE " && fail "Enter did not hide the list"
keys Enter
wait_for "^ DEVICE " 5

# resize: redrawn cleanly at the new size, header on top, nothing left over
"${TM[@]}" resize-window -t "$S" -x 80 -y 24
sleep 1
p=$(pane)
echo "$p"
[ "$(wc -l <<<"$p")" -le 24 ] || fail "more than 24 lines after resize"
head -n 1 <<<"$p" | grep -q "^havtop  2 devices" || fail "header after resize: $(head -n 1 <<<"$p")"
awk 'length > 80 { exit 1 }' <<<"$p" || fail "a line is wider than 80 columns"
grep -Eq "^ A\(8\) [0-9.]+ m/s\^2" <<<"$p" || fail "A(8) lost after resize"
"${TM[@]}" resize-window -t "$S" -x 120 -y 40
sleep 0.5

# reset: n cancels, y resets; the A(8) shown drops
before=$(a8)
keys r
wait_for "Reset today's dose of simdrill\? \(y/n\)" 3
keys n
wait_for "reset cancelled" 3
sleep 1
mid=$(a8)
"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[2]) >= float(sys.argv[1]) else 1)' "$before" "$mid" \
	|| fail "A(8) dropped without a reset: $before -> $mid"
keys r
wait_for "Reset today's dose of simdrill\? \(y/n\)" 3
keys y
wait_for "simdrill: dose reset sent \(acknowledged\)" 5
sleep 1
after=$(a8)
echo "A(8) before reset $mid, after $after"
"$PYTHON" -c 'import sys; b,a=map(float,sys.argv[1:]); sys.exit(0 if a < 0.5 * b else 1)' "$mid" "$after" \
	|| fail "A(8) did not drop after the reset: $mid -> $after"

# mode: m then p sets passive; havctl sees it too
keys m
wait_for "Mode of simdrill: o off, p passive, a adaptive, m manual" 3
keys p
wait_for "simdrill: mode passive sent \(acknowledged\)" 5
wait_for "mode passive +confidence" 5
sp=$("$HAV_BIN/havctl" echo setpoint --device simdrill --json --count 1 --timeout 5) || fail "no setpoint"
[ "$(jget "$sp" 'o["mode"]')" = passive ] || fail "havctl sees mode: $sp"

# --device shows that device only
S=hvonly
session hvonly vt100 --no-color --device feed-1
wait_for "^ device feed-1 " 10
pane | grep -q "^havtop  1 device " || fail "--device: $(pane | head -n 1)"
pane | grep -Eq "^.simdrill " && fail "--device feed-1 lists simdrill"
# colours where the terminal has them (A(8) below EAV in green), none with --no-color
S=hvcol
session hvcol xterm-256color --device simdrill
wait_for "^ A\(8\) [0-9.]+ m/s\^2" 10
pane -e | grep -q $'\e\\[[0-9;]*32m' || fail "no green on a colour terminal"
S=hvmain
pane -e | grep -q $'\e\\[[0-9;]*3[0-7]m' && fail "colours despite --no-color"

# the daemon goes away: the numbers are marked stale, a command says nobody listens
kill "$FPID" 2>/dev/null || true
wait "$FPID" 2>/dev/null || true
FPID=""
stop_havd
wait_for "^ device simdrill .*STALE [0-9]+ s" 10
for _ in $(seq 50); do
	keys r
	sleep 0.1
	keys y
	wait_for "no havd is listening for commands|dose reset sent" 3
	pane | grep -q "no havd is listening for commands" && break
	sleep 0.2
done
pane | grep -q "no havd is listening for commands" || fail "a command without havd: $(pane | tail -n 1)"

# q quits with 0
keys q
for _ in $(seq 30); do [ -s "$T/hvmain.rc" ] && break; sleep 0.1; done
[ "$(cat "$T/hvmain.rc" 2>/dev/null)" = 0 ] || fail "havtop exit status: $(cat "$T/hvmain.rc" 2>/dev/null)"
# Ctrl-C (SIGINT) ends it cleanly too
"${TM[@]}" send-keys -t hvonly C-c
for _ in $(seq 30); do [ -s "$T/hvonly.rc" ] && break; sleep 0.1; done
[ "$(cat "$T/hvonly.rc" 2>/dev/null)" = 0 ] || fail "havtop exit status on Ctrl-C: $(cat "$T/hvonly.rc" 2>/dev/null)"
echo ok
