#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A secured domain with the real DDS Security plugins on loopback (identities from havpki):
# havd, havctl, havtop and havweb work; havd logs each command with its sender's authenticated
# subject; a viewer and a fleet identity cannot command (havctl exits 1 with one line, havd
# unchanged); a participant without credentials and one of another CA receive no sample and
# cannot command; re-issue (viewer -> supervisor) and revoke (new permissions CA) work.
. "$(dirname "$0")/havd_common.bash"
. "$(dirname "$0")/security_common.bash"
C="$HAV_BIN/havctl"
make_sites
DEV=rig-sec
as havd1 start_havd --sim --device-id "$DEV"
grep -q "havd up" "$T/havd.log" || sleep 1

# mode_is MODE: what an authorised reader sees in the set-point
mode_is() {
	local sp
	sp=$(as ops "$C" --device "$DEV" echo setpoint --json --count 1 --timeout 5) || fail "no set-point"
	[ "$(jget "$sp" 'o["mode"]')" = "$1" ] || fail "mode is $(jget "$sp" 'o["mode"]'), not $1"
}
commands() { grep -c "command .* for " "$T/havd.log" || true; }

# a supervisor reads and commands; havd names it
out=$(as ops "$C" ls) || fail "ops: ls"
grep -Eq "^$DEV +sim:twin " <<<"$out" || fail "ops: ls: $out"
out=$(as ops "$C" --device "$DEV" set mode manual) || fail "ops: set mode: $out"
[ "$out" = "$DEV: mode manual (set-point: manual)" ] || fail "ops: $out"
grep -q "command set mode for $DEV from CN=ops,O=Acme (authenticated, participant [0-9a-f]\{32\})" \
	"$T/havd.log" || fail "havd did not log the sender"
grep "command set mode" "$T/havd.log" | tail -n 1
mode_is manual
n0=$(commands)

# a viewer reads, cannot command; neither can the fleet (it reads commands, sends none)
as eye "$C" --device "$DEV" echo exposure --json --count 1 --timeout 5 >/dev/null || fail "eye: echo"
for who in eye fl; do
	expect_exit 1 as "$who" "$C" --device "$DEV" set mode off --timeout 3
	one_line
	grep -q "^havctl: CN=$who,O=Acme may not send commands" "$T/err" || fail "$who: $(cat "$T/err")"
	echo "ok: $who: $(cat "$T/err")"
done
# the web identity commands (on behalf of its own supervisor users)
as web "$C" --device "$DEV" set mode manual >/dev/null || fail "web: set mode"

# havweb on the secured domain as the web identity: its API shows the device and the A(8)
# havd publishes (an authorised reader's value, 2 %: the dose grows meanwhile); havweb
# without credentials starts but sees nothing
# started directly (not through the function `as`), so that $! is havweb itself and the
# cleanup's kill reaches it when a check fails
CYCLONEDDS_URI=file://$PKI/web/dds.xml "$HAV_BIN/havweb" --listen 127.0.0.1:0 --duration 40 \
	2>"$T/web.log" &
WP=$!
CYCLONEDDS_URI=file://$PWD/dds/loopback.xml "$HAV_BIN/havweb" --listen 127.0.0.1:0 --duration 40 \
	2>"$T/web-plain.log" &
WQ=$!
wport=$(havweb_port "$T/web.log" "$WP")
qport=$(havweb_port "$T/web-plain.log" "$WQ")
# havd's A(8) read before and after havweb's: the dose grows meanwhile (under ASan 2 % a
# second), so havweb's value lies between the two (1 % for a span's delivery)
a8_of() { jget "$(as ops "$C" --device "$DEV" echo exposure --json --count 1 --timeout 5)" 'o["a8"]'; }
before=$(a8_of) || fail "ops: echo"
got=$("$PYTHON" - "$wport" "$qport" "$DEV" <<'PY') || fail "havweb on the secured domain: $got $(cat "$T/web.log")"
import json, sys, time, urllib.request
port, qport, dev = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
get = lambda p: json.load(urllib.request.urlopen("http://127.0.0.1:%d/api/devices" % p, timeout=5))
rows = lambda d: d if isinstance(d, list) else d.get("devices", [])
for _ in range(100):
    mine = [r for r in rows(get(port)) if r.get("id") == dev and r.get("a8") is not None]
    if mine:
        break
    time.sleep(0.1)
else:
    sys.exit("havweb (web identity) never showed %s" % dev)
if rows(get(qport)):
    sys.exit("havweb without credentials saw devices: %s" % rows(get(qport)))
print(mine[0]["a8"])
PY
after=$(a8_of) || fail "ops: echo"
"$PYTHON" -c 'import sys; b, g, a = map(float, sys.argv[1:]); sys.exit(not (0.99 * b <= g <= 1.01 * a))' \
	"$before" "$got" "$after" || fail "havweb's A(8) $got is not havd's (between $before and $after)"
echo "ok: havweb as the web identity shows $DEV, A(8) $got (havctl $before before, $after after); without credentials none"
kill "$WP" "$WQ" 2>/dev/null || true
wait "$WP" "$WQ" 2>/dev/null || true

# no credentials, or another site's CA: no sample, no command
for who in plain other/ops; do
	expect_exit 1 as "$who" "$C" --device "$DEV" echo exposure --count 1 --timeout 3
	grep -q "0 of 1 samples" "$T/err" || fail "$who: $(cat "$T/err")"
	expect_exit 1 as "$who" "$C" --device "$DEV" set mode off --timeout 3
	grep -q "no havd found" "$T/err" || fail "$who: $(cat "$T/err")"
	echo "ok: $who: no sample, no havd to command"
done
mode_is manual
[ "$(commands)" = $((n0 + 1)) ] || fail "havd applied a command it should not have seen"

# havtop as a viewer: it shows the device and says it may not reset
command -v tmux >/dev/null || fail "tmux is not installed (scripts/deps.sh installs it)"
TM=(tmux -L "havsec-$$" -f /dev/null)
# the server may be gone already: its failure must not end the trap (set -e) before cleanup
trap '"${TM[@]}" kill-server 2>/dev/null || true; hav_cleanup' EXIT
"${TM[@]}" new-session -d -s sec -x 120 -y 40 \
	"env CYCLONEDDS_URI='file://$PKI/eye/dds.xml' HAV_DDS_TAG='$HAV_DDS_TAG' TERM=vt100 \
	 '$HAV_BIN/havtop' --interval 0.2 --no-color; sleep 60"
wait_pane() {
	for _ in $(seq 60); do
		"${TM[@]}" capture-pane -p -t sec | grep -Eq "$1" && return 0
		sleep 0.1
	done
	fail "havtop never showed /$1/: $("${TM[@]}" capture-pane -p -t sec)"
}
wait_pane "^.$DEV +[0-9.]+ "
"${TM[@]}" send-keys -t sec r
wait_pane "Reset today's dose of $DEV\? \(y/n\)"
"${TM[@]}" send-keys -t sec y
wait_pane "this identity may not send commands"
echo "ok: havtop as a viewer shows $DEV and may not reset"
"${TM[@]}" kill-server

# re-issue: eye becomes a supervisor
"$HAV_BIN/havpki" reissue "$PKI" eye --role supervisor >/dev/null || fail "reissue"
as eye "$C" --device "$DEV" set mode passive >/dev/null || fail "the re-issued eye cannot command"
grep -q "command set mode for $DEV from CN=eye,O=Acme (authenticated" "$T/havd.log" || fail "eye's command not logged"
echo "ok: re-issued eye (supervisor) commands"

# revoke: eye's own copy (on its host) no longer works once havd has the new files
cp -a "$PKI/eye" "$T/eye-host"
sed -i "s|$PKI/eye|$T/eye-host|g" "$T/eye-host/dds.xml"
"$HAV_BIN/havpki" revoke "$PKI" eye >/dev/null || fail "revoke"
stop_havd
as havd1 start_havd --sim --device-id "$DEV"
as ops "$C" --device "$DEV" set mode manual >/dev/null || fail "ops after the revocation"
expect_exit 1 env CYCLONEDDS_URI="file://$T/eye-host/dds.xml" "$C" --device "$DEV" echo exposure --count 1 --timeout 3
expect_exit 1 env CYCLONEDDS_URI="file://$T/eye-host/dds.xml" "$C" --device "$DEV" set mode off --timeout 3
mode_is manual
echo "ok: revoked eye gets nothing and cannot command; ops still can"
stop_havd
echo "security_domain: all ok"
