#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# What @appendable promises (idl/havtune.idl): a later version of the IDL that appends a field at
# the end of Exposure still interoperates with this one, both ways, over loopback DDS:
#   new writer -> havctl (built from this IDL): every known field arrives unchanged;
#   old writer (this IDL) -> new reader: the known fields unchanged, the appended one 0;
# and, as controls, the new type carries its own appended field between new peers.
# The peers are tests/integ/idl_pub.c compiled with lib/topics.c (topic name, QoS) against the C
# idlc makes from each IDL; a writer publishes once and stays, and every reader joins after
# the write (the QoS is transient-local).
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=${HAV_TOPIC_PREFIX:-idlt_}
pids=()
idl_cleanup() {
	for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done
	hav_cleanup
}
trap 'idl_cleanup || true' EXIT

# The next version of the IDL: this one with `double extra;` appended to Exposure, nothing else.
mkdir -p "$T/new/havtune" "$T/cur/havtune"
awk '/struct Exposure/ {e=1} e && /^ *};/ {print "    double extra;           // appended by idl_appendable.sh"; e=0} {print}' \
	idl/havtune.idl >"$T/new/havtune.idl"
d=$(diff idl/havtune.idl "$T/new/havtune.idl" | grep '^[<>]' || true)
[ "$(wc -l <<<"$d")" = 1 ] && grep -q '^> *double extra;' <<<"$d" ||
	fail "the copy of the IDL should differ by the appended field only: $d"
# ... and it is the last member of Exposure
awk '/struct Exposure/ {e=1} e && /};/ {print prev; exit} e {prev=$0}' "$T/new/havtune.idl" |
	grep -q 'double extra;' || fail "extra is not the last member of Exposure"

idlc -o "$T/new/havtune" "$T/new/havtune.idl" || fail "idlc (new IDL)"
idlc -o "$T/cur/havtune" idl/havtune.idl || fail "idlc (this IDL)"
peer() { # peer OUT GEN_DIR CFLAGS...
	local out=$1 gen=$2
	shift 2
	cc -std=c11 -Wall -Wextra -Werror -D_GNU_SOURCE "$@" -Iinclude -I"$gen" tests/integ/idl_pub.c \
		lib/topics.c lib/ids.c "$gen/havtune/havtune.c" $(pkg-config --cflags --libs CycloneDDS) \
		-o "$out" || fail "cc $out"
}
peer "$T/pub_new" "$T/new" -DHAV_IDL_EXTRA
peer "$T/pub_cur" "$T/cur"

# start_pub PEER DEVICE: a writer that has written its one sample and stays 30 s
start_pub() {
	"$1" pub "$2" 30 2>"$T/$2.log" &
	pids+=($!)
	for _ in $(seq 100); do grep -q "written $2" "$T/$2.log" && return 0; sleep 0.05; done
	fail "$1 did not write: $(cat "$T/$2.log")"
}
# same JSON-A JSON-B: the fields of Exposure in this IDL are equal in both (flags as names in
# havctl's output, as a number in the peer's)
same() {
	"$PYTHON" - "$1" "$2" <<'PY' || fail "samples differ:
$1
$2"
import json, sys
a, b = json.loads(sys.argv[1]), json.loads(sys.argv[2])
names = ["nonfinite", "overload", "clipping", "underload", "dc_shift", "settling"]
def norm(o):
    o = dict(o)
    for k in ("flags", "flags_seen"):
        if isinstance(o[k], list):
            o[k] = sum(1 << names.index(n) for n in o[k])
    o.pop("extra", None)
    return o
fields = ["device_id", "ahw", "ahv", "run_ahv", "span_ahv", "a8", "points", "time_to_eav_s",
          "time_to_elv_s", "exposure_time_s", "excluded_s", "flags", "flags_seen",
          "span_index", "sample_t_ns", "day"]
na, nb = norm(a), norm(b)
bad = [k for k in fields if na.get(k) != nb.get(k)]
assert not bad, "fields differ: %s" % bad
PY
}
# the sample every peer writes (idl_pub.c fill), as the current type's JSON
want() {
	printf '{"device_id":"%s","ahw":{"x":1.5,"y":2.25,"z":3.125},"ahv":4.0625,"run_ahv":0.75,' "$1"
	printf '"span_ahv":0.625,"a8":1.0078125,"points":32.5,"time_to_eav_s":1234.5,'
	printf '"time_to_elv_s":4938.25,"exposure_time_s":3600.5,"excluded_s":12.25,"flags":5,'
	printf '"flags_seen":39,"span_index":123456789,"sample_t_ns":987654321012,"day":"2031-02-03"}\n'
}

# 1. new writer -> havctl built from this IDL (the README's subscriber)
start_pub "$T/pub_new" dev-new
sleep 0.5
got=$("$HAV_BIN/havctl" echo exposure --json --count 1 --timeout 10) ||
	fail "havctl got nothing from the writer of the appended type: $(cat "$T/dev-new.log")"
echo "new -> havctl: $got"
same "$got" "$(want dev-new)"
# 2. this IDL's writer -> a reader of the appended type: old fields kept, the new one 0
start_pub "$T/pub_cur" dev-cur
sleep 0.5
got=$("$T/pub_new" sub dev-cur 10) || fail "the appended type's reader got nothing from this IDL's writer"
echo "cur -> new: $got"
same "$got" "$(want dev-cur)"
[ "$(jget "$got" 'o["extra"]')" = 0 ] || fail "extra of an old sample is not 0: $got"
# 3. controls: the appended field travels between two new peers, and old peers read old samples
got=$("$T/pub_new" sub dev-new 10) || fail "new -> new: nothing"
echo "new -> new: $got"
same "$got" "$(want dev-new)"
[ "$(jget "$got" 'o["extra"]')" = 42.5 ] || fail "extra lost between new peers: $got"
got=$("$T/pub_cur" sub dev-cur 10) || fail "cur -> cur: nothing"
same "$got" "$(want dev-cur)"
got=$("$HAV_BIN/havctl" echo exposure --device dev-cur --json --count 1 --timeout 10) || fail "cur -> havctl"
same "$got" "$(want dev-cur)"
echo ok
