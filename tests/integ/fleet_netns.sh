#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The fleet across hosts: three network namespaces of this test's own (two gateways with havd
# and producers, one host with havfleet) on a bridge in a fourth, addresses from 198.18.0.0/15
# inside them only, Cyclone on unicast peers only (dds/site.xml, the site template). alice
# uses a tool on gateway A, then one on gateway B, while bob works on A. Faults during the
# run: gateway B's link down for 10 s while it measures, kill -9 of havfleet and of havd A,
# restarts. Asserts: each person's A(8) and points equal the offline computation from the same
# recordings (1e-6), nothing counted twice, each threshold alert raised once. Needs root and
# ip(8) with netns; SKIP (77), not pass, where namespaces cannot be made. Removes everything.
set -u
ROOT=$PWD
BUILD=${BUILD:-build}
BIN=$ROOT/$BUILD/bin
PYTHON=${PYTHON:-/usr/bin/python3}
T=$(mktemp -d /tmp/hav-netns.XXXXXX)
ID=$$
SW=hav-sw-$ID A=hav-gwa-$ID B=hav-gwb-$ID F=hav-flt-$ID
PIDS=""

cleanup() {
	for p in $PIDS; do kill -9 "$p" 2>/dev/null; done
	wait 2>/dev/null
	for n in "$A" "$B" "$F" "$SW"; do ip netns del "$n" 2>/dev/null; done
	rm -rf "$T"
}
trap cleanup EXIT
fail() {
	echo "FAIL: $*"
	for f in "$T"/*.log; do echo "--- $f"; tail -n 15 "$f"; done
	exit 1
}
skip() { echo "SKIP: $*"; exit 77; }

[ "$(id -u)" = 0 ] || skip "network namespaces need root"
command -v ip >/dev/null || skip "no ip(8)"
ip netns add "$SW" 2>/dev/null || skip "cannot make a network namespace here"
for n in "$A" "$B" "$F"; do ip netns add "$n" || fail "netns $n"; done
# the bridge and every veth are made inside the namespaces: nothing in the machine's own
ip -n "$SW" link add br0 type bridge || skip "no bridge support"
ip -n "$SW" link set br0 up
k=1
for n in "$A" "$B" "$F"; do
	ip -n "$SW" link add "v$k" type veth peer name eth0 netns "$n" || skip "no veth support"
	ip -n "$SW" link set "v$k" master br0 up
	ip -n "$n" addr add "198.18.0.$k/24" dev eth0
	ip -n "$n" link set eth0 up
	ip -n "$n" link set lo up
	k=$((k + 1))
done
# reachable: a TCP connect to a closed port is refused by the other host (no ping needed)
reach=""
for _ in $(seq 20); do
	reach=$(ip netns exec "$A" timeout 2 bash -c 'exec 3<>/dev/tcp/198.18.0.3/9' 2>&1 || true)
	case $reach in *refused*) break ;; esac
	sleep 0.2
done
case $reach in *refused*) ;; *) fail "gateway A cannot reach the fleet host: $reach" ;; esac

# Cyclone: the site template with this network's peers; the interface by HAV_DDS_IFACE
sed -e '/<Peer Address="192.0.2.11"/s/192.0.2.11/198.18.0.1/' \
    -e '/<Peer Address="192.0.2.12"/s/192.0.2.12/198.18.0.2/' \
    -e '/<Peer Address="192.0.2.20"/s/192.0.2.20/198.18.0.3/' dds/site.xml >"$T/site.xml"
grep -c '198.18.0.' "$T/site.xml" | grep -qx 3 || fail "site.xml: peers not where the template says"
export HAV_DDS_IFACE=eth0 HAV_TOPIC_PREFIX=nsf_
MODE=plain
# uri NAME: the DDS configuration of identity NAME (gwa, gwb, flt, eye) in this pass
uri() { if [ "$MODE" = plain ]; then echo "file://$T/site.xml"; else echo "file://$T/pki/$1/dds.xml"; fi; }


# recordings: 1 kHz CSVs of a 40 Hz vibration (the offline report is the reference)
"$PYTHON" - "$T" <<'PY'
import math, sys
d = sys.argv[1]
def rec(name, amp, secs):
    with open(f"{d}/{name}.csv", "w") as f:
        f.write("t,x,y,z\n")
        for i in range(int(secs * 1000)):
            t = i / 1000.0
            s = math.sin(2 * math.pi * 40 * t)
            f.write("%.3f,%.4f,%.4f,%.4f\n" % (t, amp * s, 0.5 * amp * s, 0.3 * amp * s))
rec("a1", 150.0, 40)   # alice on gateway A
rec("b1", 175.0, 30)   # alice on gateway B
rec("a2", 20.0, 30)   # bob on gateway A
PY
for r in a1 b1 a2; do
	"$BIN/havreplay" --json "$T/$r.csv" >"$T/$r.json" || fail "offline $r"
done

gw() { # gw NS NAME: havd of a gateway
	mkdir -p "$T/$2/state" "$T/$2/run"
	printf '[daemon]\nsim = off\ndevice_id = %s\n[operators]\ntrigger = always\n' "$2" >"$T/$2.conf"
	ip netns exec "$1" env HAV_RUNTIME_DIR="$T/$2/run" HAV_STATE_DIR="$T/$2/state" \
		CYCLONEDDS_URI="$(uri "$2")" "$BIN/havd" --config "$T/$2.conf" --state-dir "$T/$2/state" \
		--runtime-dir "$T/$2/run" >>"$T/havd-$2.log" 2>&1 &
	PIDS="$PIDS $!"
	eval "PID_$2=$!"
	for _ in $(seq 100); do
		[ -S "$T/$2/run/producer.sock" ] && return 0
		sleep 0.05
	done
	fail "havd $2 did not start"
}
fleet() {
	ip netns exec "$F" env CYCLONEDDS_URI="$(uri flt)" "$BIN/havfleet" >>"$T/havfleet.log" 2>&1 &
	FPID=$!
	PIDS="$PIDS $FPID"
}
stream() { # stream NS GW FILE DEVICE OPERATOR
	ip netns exec "$1" env HAV_RUNTIME_DIR="$T/$2/run" "$BIN/havreplay" --to-daemon \
		--device-id "$4" --operator "$5" --speed 0 "$3" >/dev/null 2>>"$T/stream.log" ||
		fail "stream $4 on $2"
}
ctl() { ip netns exec "$F" env CYCLONEDDS_URI="$(uri eye)" "$BIN/havctl" "$@"; }


want=$("$PYTHON" - "$T" <<'PY'
import json, math, sys
d = sys.argv[1]
o = {r: json.load(open(f"{d}/{r}.json")) for r in ("a1", "b1", "a2")}
a8 = {r: o[r]["ahv"] * math.sqrt(o[r]["exposure_time_s"] / 28800) for r in o}
pts = {r: 100 * (a8[r] / 2.5) ** 2 for r in o}
alice = math.sqrt(a8["a1"] ** 2 + a8["b1"] ** 2)
print(alice, pts["a1"] + pts["b1"], a8["a2"], pts["a2"])
PY
)
read -r w_alice w_alice_p w_bob w_bob_p <<<"$want"
echo "offline: alice A(8) $w_alice points $w_alice_p; bob A(8) $w_bob points $w_bob_p"

site() { # one pass of the scenario on $MODE's DDS configuration
export HAV_DDS_TAG="netns-$ID-$MODE-$(date +%s%N)"
rm -rf "$T/gwa" "$T/gwb"
rm -f "$T"/*.log
echo "== $MODE"
gw "$A" gwa
gw "$B" gwb
fleet
stream "$A" gwa "$T/a1.csv" rig-a1 alice &
S1=$!
stream "$A" gwa "$T/a2.csv" rig-a2 bob &
S2=$!
wait "$S1" || fail "alice on A"
wait "$S2" || fail "bob on A"
# gateway B cut off for 10 s while alice measures there; havfleet killed meanwhile
ip -n "$B" link set eth0 down
t_down=$(date +%s)
stream "$B" gwb "$T/b1.csv" rig-b1 alice
kill -9 "$FPID"
sleep 1
fleet
while [ $(($(date +%s) - t_down)) -lt 10 ]; do sleep 0.5; done
ip -n "$B" link set eth0 up
# havd A killed and restarted: its partials come back from sessions.state, published again
sleep 1.5
kill -9 "$PID_gwa"
wait "$PID_gwa" 2>/dev/null
gw "$A" gwa

ok=0
for _ in $(seq 60); do
	ctl operators --json --timeout 1 >"$T/ops.json" 2>>"$T/ctl.log"
	if "$PYTHON" - "$T/ops.json" "$w_alice" "$w_alice_p" "$w_bob" "$w_bob_p" <<'PY'
import json, sys
ops = {}
for l in open(sys.argv[1]):
    o = json.loads(l)
    ops[o["operator_id"]] = o
wa, wap, wb, wbp = map(float, sys.argv[2:6])
def close(a, b): return abs(a - b) <= 1e-6 * abs(b)
ok = ("alice" in ops and "bob" in ops and close(ops["alice"]["a8"], wa) and
      close(ops["alice"]["points"], wap) and close(ops["bob"]["a8"], wb) and
      close(ops["bob"]["points"], wbp) and
      sorted(t["device_id"] for t in ops["alice"]["tools"]) == ["rig-a1", "rig-b1"])
sys.exit(0 if ok else 1)
PY
	then
		ok=1
		break
	fi
	sleep 0.5
done
[ "$ok" = 1 ] || fail "people's days not the offline values: $(cat "$T/ops.json")"
echo "converged: $(cat "$T/ops.json")"
# every stream has ended: no partial is active, so no time to a limit is counted down
ctl echo partial --json --timeout 2 >"$T/partials.json" 2>>"$T/ctl.log"
"$PYTHON" - "$T/partials.json" "$T/ops.json" <<'PY' || fail "partials: $(cat "$T/partials.json")"
import json, sys
ps = [json.loads(l) for l in open(sys.argv[1])]
keys = sorted((p["device_id"], p["operator_id"]) for p in ps)
assert keys == [("rig-a1", "alice"), ("rig-a2", "bob"), ("rig-b1", "alice")], keys
assert not [p for p in ps if p["active"]], "a partial still active after its stream ended"
for l in open(sys.argv[2]):
    o = json.loads(l)
    assert o["time_to_elv_s"] is None, o
PY
# each threshold alert once: one instance per kind for alice, none for bob; havfleet's logs
# (the first instance and the restarted one) raise each at most once between them
ctl echo alert --json --timeout 2 >"$T/alerts.json" 2>>"$T/ctl.log"
"$PYTHON" - "$T/alerts.json" "$w_alice" <<'PY' || fail "alerts: $(cat "$T/alerts.json")"
import json, sys
al = [json.loads(l) for l in open(sys.argv[1])]
a8 = float(sys.argv[2])
kinds = sorted(a["kind"] for a in al if a["operator_id"] == "alice")
want = sorted(k for k, th in (("approaching_eav", 2.0), ("eav", 2.5), ("elv", 5.0)) if a8 >= th)
assert want, "the recordings must take alice over a threshold"
assert kinds == want, (kinds, want)
assert not [a for a in al if a["operator_id"] == "bob"], "bob has an alert"
PY
for k in approaching_eav eav; do
	n=$(grep -c "alert $k/alice/[0-9-]* raised" "$T/havfleet.log" || true)
	[ "$n" -le 1 ] || fail "$k of alice raised $n times"
done
if [ "$MODE" = secure ]; then
	# a participant on the plain template (no credentials) sees none of it
	ip netns exec "$F" env CYCLONEDDS_URI="file://$T/site.xml" "$BIN/havctl" operators --json \
		--timeout 3 >"$T/intruder.json" 2>>"$T/ctl.log"
	[ ! -s "$T/intruder.json" ] || fail "a participant without credentials read: $(cat "$T/intruder.json")"
	fi
# the pass ends: everything it started goes
for p in $PIDS; do kill -9 "$p" 2>/dev/null; done
wait 2>/dev/null
PIDS=""
}

MODE=plain
site
# secured: identities from havpki for this network (the site's peers, the namespaces' eth0),
# the grants of dds/secure/roles: havd (gateways), fleet (havfleet), viewer (havctl reads)
"$BIN/havpki" init "$T/pki" --site NetNS --prefix nsf_ >/dev/null || fail "havpki init"
for nr in gwa:havd gwb:havd flt:fleet eye:viewer; do
	"$BIN/havpki" add "$T/pki" "${nr%%:*}" --role "${nr##*:}" --interface eth0 \
		--peers 198.18.0.1,198.18.0.2,198.18.0.3 >/dev/null || fail "havpki add ${nr%%:*}"
done
MODE=secure
site
echo "ok"
