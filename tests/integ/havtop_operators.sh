#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havtop's operators view in a real terminal (tmux, vt100, no colours) against a real havd and
# havfleet: a person streamed with havreplay --operator shows the A(8) havctl operators shows,
# with the tool; partials pushing the person over the EAV bring an alert line, an
# acknowledgement takes it away; o toggles the views; hostile strings from a rogue writer are
# drawn escaped, a flood of alerts takes bounded rows; havfleet gone is said; q quits with 0.
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=tops_
TOP=$HAV_BIN/havtop
CTL=$HAV_BIN/havctl
FF=$PWD/$BUILD/tests/fleetfeed

"$TOP" --help | grep -q -- "--operators" || fail "--help does not name --operators"
command -v tmux >/dev/null || fail "tmux is not installed (scripts/deps.sh installs it)"
[ -x "$FF" ] || fail "$FF not built (make tests)"

TM=(tmux -L "havtopops-$$" -f /dev/null)
top_cleanup() {
	"${TM[@]}" kill-server 2>/dev/null
	hav_cleanup
}
trap 'top_cleanup || true' EXIT

"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 8 --out "$T/a.wav" >/dev/null
printf '[daemon]\nsim = off\n[operators]\ntrigger = always\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
printf '[dds]\ntopic_prefix = tops_\n' >"$T/fleet.conf"
"$HAV_BIN/havfleet" --config "$T/fleet.conf" --duration 120 2>"$T/fleet.log" &
FLEET=$!

S=hvops
"${TM[@]}" new-session -d -s "$S" -x 120 -y 40 \
	"env CYCLONEDDS_URI='$CYCLONEDDS_URI' HAV_DDS_TAG='$HAV_DDS_TAG' \
	 HAV_TOPIC_PREFIX=tops_ TERM=vt100 '$TOP' --interval 0.2 --no-color --operators; \
	 echo \$? >'$T/$S.rc'; sleep 60"
pane() { "${TM[@]}" capture-pane -p -t "$S" "$@"; }
keys() { "${TM[@]}" send-keys -t "$S" "$@"; }
wait_for() { # wait_for REGEX [S]: until the pane matches, or fail showing it
	for _ in $(seq $((${2:-10} * 10))); do
		pane | grep -Eq -- "$1" && return 0
		sleep 0.1
	done
	fail "pane never showed /$1/:
$(pane)"
}
# ops_a8 NAME MIN T: the person's A(8) as havctl operators --json shows it, to the 3 decimals
# havtop draws, once it is above MIN (m/s^2) and their tools' trigger time adds up to T s (the
# final partials: one published mid-stream shows an A(8) the view then moves on from)
ops_a8() {
	local line
	for _ in $(seq 40); do
		line=$("$CTL" operators --json --timeout 1 | grep "\"operator_id\": *\"$1\"") || true
		if [ -n "$line" ] && "$PYTHON" -c 'import json,sys
o = json.loads(sys.argv[1])
t = sum(x["trigger_time_s"] for x in o["tools"])
sys.exit(0 if o["a8"] > float(sys.argv[2]) and t >= float(sys.argv[3]) - 1e-6 else 1)' \
			"$line" "$2" "$3"; then
			echo "$line"
			return 0
		fi
		sleep 0.25
	done
	fail "havctl operators never showed $1 above $2 over $3 s: $("$CTL" operators --timeout 1)"
}

# --operators: the view from the start, empty until havfleet publishes
wait_for "^havtop  operators  0 people  day --"
wait_for "^ OPERATOR +A\(8\) +POINTS +STATUS +TO EAV +TO ELV"
wait_for "no operator's exposure yet"

# alice on rig-3 (8 s of the steady drill): her row, the A(8) havctl shows, the tool
"$HAV_BIN/havreplay" --to-daemon --device-id rig-3 --operator alice --speed 0 "$T/a.wav" \
	>/dev/null 2>"$T/stream.log" || fail "stream: $(cat "$T/stream.log")"
line=$(ops_a8 alice 0 8)  # trigger always: the whole recording
echo "havctl: $line"
day=$(jget "$line" 'o["day"]')
want=$(jget "$line" '"%.3f" % o["a8"]')
pts=$(jget "$line" '"%.0f" % o["points"]')
row="^>alice +${want//./\\.} +$pts +below_eav +never +never +\[[#.|]+\] rig-3 ${want//./\\.}$"
wait_for "$row" 10
wait_for "^havtop  operators  1 person  day $day "
p=$(pane)
echo "$p"
grep -q "! ALERT" <<<"$p" && fail "an alert below the EAV"

# partials of a second tool (8 m/s^2 for 2 h: A_i(8) 4 m/s^2) push alice over the EAV:
# her row follows havctl, the EAV reached, and an alert line for her under it
echo "drill-x alice $day 8.0 7200 0 0 1" | "$FF" pub 60 2>"$T/pub.log" &
line=$(ops_a8 alice 2.5 7208)
echo "havctl: $line"
want=$(jget "$line" '"%.3f" % o["a8"]')
pts=$(jget "$line" '"%.0f" % o["points"]')
wait_for "^>alice +${want//./\\.} +$pts +above_eav +reached +[0-9hms]+ +\[[#E.|L]+\] " 10
wait_for "^   ! ALERT eav \((warning|critical)\) .*\[eav/alice/$day\]$" 10
p=$(pane)
echo "$p"
grep -Eq "^>alice .*\[[#E]+[.|L]*\] (rig-3 [0-9.]+, drill-x 4\.000|drill-x 4\.000, rig-3 [0-9.]+)$" <<<"$p" ||
	fail "alice's bar or tools: $(grep '^>alice' <<<"$p")"
# the alert line sits under her row
grep -A3 "^>alice " <<<"$p" | grep -q "! ALERT eav " || fail "the alert is not under alice's row"

# acknowledged: no longer active, its line goes (the approaching one stays raised)
"$CTL" ack "eav/alice/$day" >"$T/ack.out" 2>&1 || fail "ack: $(cat "$T/ack.out")"
for _ in $(seq 50); do
	pane | grep -q "ALERT eav " || break
	sleep 0.1
done
pane | grep -q "ALERT eav " && fail "an acknowledged alert still shown: $(pane)"
pane | grep -q "^>alice " || fail "alice's row lost after the ack"

# narrower: the rows cut at the right edge, nothing wrapped onto the alert lines below
for w in 80 60; do
	"${TM[@]}" resize-window -t "$S" -x $w -y 24
	sleep 1
	p=$(pane)
	echo "$p"
	awk -v w=$w 'length > w { exit 1 }' <<<"$p" || fail "a line is wider than $w columns"
	grep -Eq "^>alice +${want//./\\.} +$pts +above_eav +reached +[0-9hms]+" <<<"$p" ||
		fail "alice's row at $w columns"
	grep -q "^   ! ALERT approaching_eav " <<<"$p" || fail "the alert line at $w columns"
	[ "$(grep -c . <<<"$p")" = 4 ] || fail "stray rows at $w columns"
done
"${TM[@]}" resize-window -t "$S" -x 120 -y 40
sleep 0.5

# o: the devices view (rig-3 listed), o again: the operators view
keys o
wait_for "^ DEVICE +A\(8\)" 5
wait_for "^.rig-3 +[0-9.]+ " 5
pane | grep -q "^ OPERATOR " && fail "o left the operators heading"
keys o
wait_for "^ OPERATOR +A\(8\)" 5
wait_for "^>alice " 5

# a rogue writer's strings (an escape sequence, a newline, a bell, UTF-8) come out escaped:
# the screen is not cleared, no row forged, nothing but printable ASCII drawn
"$FF" hostile "$day" 60 2>"$T/hostile.log" &
HOSTILE=$!
wait_for '^ ev\\x1b\[2Jil\\n\\x0 +1\.061 ' 10
wait_for '^   ! ALERT eav \(warning\) line one\\nFORGED ROW\\x1b\[H  \[eav/ev\\x1b\[2Jil\\n\\x07\\xc3\\xa9/' 5
# the rogue writer's flood comes after its row: every one of its alerts in before the look
wait_for '^   ! \.\.\. 6 more active alerts$' 10
p=$(pane)
echo "$p"
head -n 1 <<<"$p" | grep -q "^havtop  operators  2 people  day $day " || fail "header: $(head -n 1 <<<"$p")"
grep -q '^FORGED ROW' <<<"$p" && fail "a newline from DDS forged a row"
grep -Fq 'to\x1b]0;pwned\x07ol 1.061' <<<"$p" || fail "the hostile tool id not escaped"
grep -Fq ' \x1b[31mb ' <<<"$p" || fail "the hostile status not escaped"
LC_ALL=C grep -q '[^ -~]' <<<"$p" && fail "non-ASCII characters on the vt100 screen"
# ten active alerts of one person take five rows: four, then how many more
[ "$(grep -c '^   ! ALERT flood (warning) flood [0-9]' <<<"$p")" = 3 ] || fail "flood lines"
grep -q '^   ! \.\.\. 6 more active alerts$' <<<"$p" || fail "no '6 more active alerts'"
# the most exposed first: alice above the rogue row
[ "$(grep -n '^>alice ' <<<"$p" | cut -d: -f1)" -lt "$(grep -n '^ ev' <<<"$p" | cut -d: -f1)" ] ||
	fail "rows not sorted by A(8)"
# the devices view escapes too: the rogue device's row, its day in the detail
keys o
wait_for '^ ev\\x1b\[2Jil\\n\\x0 +1\.000 ' 5
keys Down
wait_for '^ device ev\\x1b\[2Jil\\n\\x07\\xc3\\xa9 +day 20\\x1b\[2J\\nFORGED ' 5
p=$(pane)
echo "$p"
grep -q '^FORGED' <<<"$p" && fail "a newline in a device's day forged a row"
LC_ALL=C grep -q '[^ -~]' <<<"$p" && fail "non-ASCII characters in the devices view"
keys o
wait_for "^ OPERATOR +A\(8\)" 5
# Down selects the next person
keys Down
wait_for '^>ev\\x1b' 5

# havfleet gone (and the rogue writer, which publishes operator too): the header says that
# nobody publishes people's days, the last values stay
grep -q "NO HAVFLEET" <<<"$p" && fail "NO HAVFLEET while havfleet runs"
kill "$FLEET" "$HOSTILE"
wait "$FLEET" "$HOSTILE" 2>/dev/null || true
wait_for "^havtop  operators  2 people  day $day  NO HAVFLEET " 10
pane | grep -q "^ alice .*above_eav" || fail "alice's row lost with havfleet: $(pane)"

keys q
for _ in $(seq 30); do [ -s "$T/$S.rc" ] && break; sleep 0.1; done
[ "$(cat "$T/$S.rc" 2>/dev/null)" = 0 ] || fail "havtop exit status: $(cat "$T/$S.rc" 2>/dev/null)"
stop_havd
echo ok
