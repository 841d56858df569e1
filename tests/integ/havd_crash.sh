#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A producer that dies without detaching is detected; the simulation takes over again; a
# producer sees havd restart (its writes fail with EPIPE).
. "$(dirname "$0")/havd_common.bash"

start_havd
rc=0; "$FEED" --device crashy --seconds 10 --crash-after 1 >/dev/null 2>&1 || rc=$?
[ "$rc" = 3 ] || fail "havfeed exit $rc"
sleep 0.3
grep -q "(crashy) lost without detaching" "$T/havd.log" || fail "crash not detected"
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "$st"
[ "$(jget "$st" 'o["producers"]')" = 0 ] || fail "producer still counted"
case "$(jget "$st" 'o["source"]')" in sim:*) ;; *) fail "simulation did not take over" ;; esac
x=$("$HAV_BIN/havctl" echo exposure --device crashy --json --count 1 --timeout 5)
"$PYTHON" -c 'import json,sys; o=json.loads(sys.argv[1]); sys.exit(0 if 0.8 < o["exposure_time_s"] < 1.5 else 1)' "$x" || fail "crashy dose: $x"
# havd goes away under a live producer
"$FEED" --device orphan --seconds 10 >"$T/orphan.json" 2>"$T/orphan.err" &
f=$!
sleep 0.5
stop_havd
rc=0; wait "$f" || rc=$?
[ "$rc" = 1 ] && grep -q "Broken pipe" "$T/orphan.err" || fail "producer did not see havd go ($rc: $(cat "$T/orphan.err"))"
echo ok
