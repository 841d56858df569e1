#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb's history from a real record store: havfleet (with [store] path) joins fleetfeed's
# partials of two days of alice (a day sealed by `havfleet seal`, then amended by a late
# partial; a live day with a tool named "-A1", as a formula a spreadsheet would run) and one
# of bob. /api/history gives what the database holds (read here with Python's sqlite3, not
# through havweb's code), newest day first, from/to bound it; /api/history.csv has `havfleet
# history --csv`'s header and rows (both with "-A1" led by a quote), and a Content-Disposition
# file name; every bad parameter is 400 with a one-line JSON error naming it; the PDF is the
# assessment report (its text, by pdftotext, holds the store's A(8) of each day; nobody's days 404);
# without a store (none, or no file yet) 503; havweb changes nothing in the file.
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=webh_
WEB=$HAV_BIN/havweb
FLEET=$HAV_BIN/havfleet
FF=$PWD/$BUILD/tests/fleetfeed
[ -x "$WEB" ] && [ -x "$FF" ] || fail "havweb or fleetfeed not built"

DB=$T/records.db
printf '[fleet]\nkeep_days = 30\n[store]\nenabled = true\npath = %s\n' "$DB" >"$T/fleet.conf"
# wait_rows SQL N: until the query's count is N (havfleet writes once a second)
wait_rows() {
	local n=""
	for _ in $(seq 100); do
		n=$("$PYTHON" -c 'import sqlite3,sys; print(sqlite3.connect("file:"+sys.argv[1]+"?mode=ro", uri=True).execute(sys.argv[2]).fetchone()[0])' "$DB" "$1" 2>/dev/null) || n=""
		[ "$n" = "$2" ] && return 0
		sleep 0.1
	done
	fail "store: $1 gave ${n:-nothing}, not $2: $(tail -n 3 "$T/fleet.log")"
}

"$FLEET" --config "$T/fleet.conf" --duration 60 2>"$T/fleet.log" &
FPID=$!
cat >"$T/pub.in" <<'IN'
drill-a alice 2026-12-17 4.0 3600 0 0 0
drill-b alice 2026-12-17 6.0 1800 0 0 0
drill-a alice 2026-12-18 6.0 7200 0 0 0
-A1 alice 2026-12-18 2.0 600 0 0 0
drill-c bob 2026-12-18 5.0 3600 0 0 0
IN
"$FF" pub 60 <"$T/pub.in" 2>"$T/pub.log" &
PUB=$!
wait_rows "SELECT count(*) FROM device_day" 5
wait_rows "SELECT count(*) FROM operator_day" 3
"$FLEET" seal --day 2026-12-17 --config "$T/fleet.conf" >"$T/seal.out" || fail "seal: $(cat "$T/seal.out")"
grep -q "3 rows sealed" "$T/seal.out" || fail "seal: $(cat "$T/seal.out")"
# a late partial of the sealed day: drill-b's amendment 1, and alice's day's
echo "drill-b alice 2026-12-17 6.0 2400 0 0 0" >"$T/late.in"
"$FF" pub 60 <"$T/late.in" 2>>"$T/pub.log" &
wait_rows "SELECT count(*) FROM device_day WHERE amendment = 1" 1
wait_rows "SELECT count(*) FROM operator_day WHERE amendment = 1" 1
kill -TERM "$FPID"
wait "$FPID" || fail "havfleet exit $?"
kill "$PUB" 2>/dev/null || true
"$FLEET" history --operator alice --csv --db "$DB" >"$T/fleet.csv" || fail "havfleet history"
sum0=$(sha256sum <"$DB")

# --- havweb with the store; the config key ---
printf '[store]\npath = %s\n' "$DB" >"$T/web.conf"
"$WEB" --config "$T/web.conf" --check-config | grep -qx "store.path = $DB" || fail "--check-config: store.path"
"$WEB" --check-config | grep -qx "store.path = /var/lib/havfleet/records.db" || fail "the default store.path"
printf '[store]\npath = none\n' >"$T/none.conf"
"$WEB" --config "$T/none.conf" --check-config | grep -qx "store.path = none" || fail "store.path = none"
printf '[store]\npath =\n' >"$T/bad.conf"
out=$("$WEB" --config "$T/bad.conf" --check-config 2>&1) && fail "an empty store path accepted"
echo "$out" | grep -q "bad.conf:2: path: expected a file or none" || fail "empty path: $out"

"$WEB" --config "$T/web.conf" --listen 127.0.0.1:0 --duration 60 2>"$T/web.log" &
WPID=$!
port=$(havweb_port "$T/web.log" "$WPID")
printf '[store]\npath = %s\n' "$T/not-yet.db" >"$T/missing.conf"
"$WEB" --config "$T/missing.conf" --listen 127.0.0.1:0 --duration 60 2>"$T/web2.log" &
port2=$(havweb_port "$T/web2.log" "$!")
"$WEB" --config "$T/none.conf" --listen 127.0.0.1:0 --duration 60 2>"$T/web3.log" &
port3=$(havweb_port "$T/web3.log" "$!")

"$PYTHON" - "$port" "$DB" "$T/fleet.csv" "$port2" "$port3" <<'PY' || fail "the history checks"
import csv, io, json, sqlite3, sys, urllib.error, urllib.request
port, db_path, fleet_csv, port2, port3 = sys.argv[1:6]
BASE = "http://127.0.0.1:%s" % port
def check(c, what):
    if not c:
        sys.exit("FAIL: " + what)
    print("ok:", what)
def get(path, base=BASE, raw=False):
    try:
        r = urllib.request.urlopen(base + path, timeout=30)
        b = r.read()
        return r.status, r.headers, b if raw else b.decode()
    except urllib.error.HTTPError as e:
        return e.code, e.headers, e.read().decode()
def close(a, b):  # the JSON writer's 9 significant digits
    return abs(a - b) <= 1e-8 * abs(b)

db = sqlite3.connect("file:%s?mode=ro" % db_path, uri=True)
def want_days(op, lo="0000", hi="9999"):
    days = []
    for day, a8, pts, st, am, seq in db.execute(
            "SELECT day, a8, points, status, amendment, seal_seq FROM operator_day o WHERE "
            "operator_id = ? AND day BETWEEN ? AND ? AND amendment = (SELECT max(amendment) FROM "
            "operator_day WHERE day = o.day AND operator_id = o.operator_id) ORDER BY day DESC",
            (op, lo, hi)):
        tools = db.execute(
            "SELECT device_id, ahv, trigger_s, a8, points, amendment, seal_seq, "
            "coalesce(tool_model, ''), coalesce(sensor_model, '') FROM device_day d "
            "WHERE day = ? AND operator_id = ? AND amendment = (SELECT max(amendment) FROM "
            "device_day WHERE day = d.day AND operator_id = d.operator_id AND device_id = "
            "d.device_id) ORDER BY device_id", (day, op)).fetchall()
        days.append((day, a8, pts, st, am, seq, tools))
    return days

def same(doc, want):
    check(len(doc["days"]) == len(want), "%d days (%d in the database)" % (len(doc["days"]), len(want)))
    for d, (day, a8, pts, st, am, seq, tools) in zip(doc["days"], want):
        check(d["day"] == day and close(d["a8"], a8) and close(d["points"], pts) and
              d["status"] == st and d["amendment"] == am and d["sealed"] == (seq is not None) and
              d["seal_seq"] == seq,
              "%s: A(8) %.6f points %.1f %s amendment %d %s, as the database" %
              (day, d["a8"], d["points"], st, am, "sealed #%s" % seq if seq else "live"))
        check(d["tools_total"] == len(tools) and len(d["tools"]) == len(tools), day + ": the tools")
        for t, (dev, ahv, trig, ta8, tpts, tam, tseq, tm, sm) in zip(d["tools"], tools):
            check(t["device"] == dev and close(t["ahv"], ahv) and close(t["trigger_time_s"], trig)
                  and close(t["a8"], ta8) and close(t["points"], tpts) and t["amendment"] == tam
                  and t["sealed"] == (tseq is not None) and t["model"] == tm and t["sensor"] == sm
                  and tm != "",
                  "%s %s: a_hv %.3f, %.0f s, A_i(8) %.6f, amendment %d" % (day, dev, ahv, trig, ta8, tam))

st, h, body = get("/api/history?operator=alice")
check(st == 200 and h["Content-Type"] == "application/json" and h["Cache-Control"] == "no-store",
      "/api/history: 200 JSON, not cached")
doc = json.loads(body)
want = want_days("alice")
same(doc, want)
check([d["day"] for d in doc["days"]] == ["2026-12-18", "2026-12-17"], "newest day first")
d17 = doc["days"][1]
check(d17["amendment"] == 1 and not d17["sealed"], "the sealed day's late partial: amendment 1, live")
check([t["sealed"] for t in d17["tools"]] == [True, False],
      "drill-a's row still sealed, drill-b's amendment live")
check([d["status"] for d in doc["days"]] == ["above_eav", "below_eav"],
      "the status against the EAV: 12-18 above (drill-a's A_i(8) 3), 12-17 below")
check(doc["not_shown"] == 0 and doc["max"] == 366 and doc["eav"] == 2.5 and doc["elv"] == 5,
      "not_shown, max, the limits")
st, h, body = get("/api/history?operator=alice&from=2026-12-18&to=2026-12-18")
same(json.loads(body), want_days("alice", "2026-12-18", "2026-12-18"))
st, h, body = get("/api/history?operator=alice&from=&to=2026-12-17")
same(json.loads(body), want_days("alice", "0000", "2026-12-17"))
st, h, body = get("/api/history?operator=bob")
same(json.loads(body), want_days("bob"))
st, h, body = get("/api/history?operator=nobody")
check(st == 200 and json.loads(body)["days"] == [], "an operator with no day: no days")

# --- CSV: havfleet history --csv's header and rows; a formula led by a quote ---
st, h, body = get("/api/history.csv?operator=alice")
check(st == 200 and h["Content-Type"] == "text/csv; charset=utf-8", "/api/history.csv: text/csv")
cd = h["Content-Disposition"]
check(cd == 'attachment; filename="havtune-history-alice_first_last.csv"', "its file name: " + cd)
ref = list(csv.reader(open(fleet_csv)))
got = list(csv.reader(io.StringIO(body)))
check(got[0] == ref[0] and got[0][:3] == ["day", "operator_id", "device_id"] and len(got[0]) == 29,
      "the header is havfleet history --csv's (%d columns)" % len(got[0]))
check(len(got) == len(ref) == 6, "%d rows, as havfleet's" % (len(got) - 1))
check(got == ref, "the rows are havfleet history --csv's, field for field")
check(any(g[2] == "'-A1" for g in got) and sum(f.startswith("'") for g in got for f in g) == 1,
      "the tool -A1 led by a quote (as text), nothing else")
st, h, body = get("/api/history.csv?operator=alice&from=2026-12-18&to=2026-12-18")
check('filename="havtune-history-alice_2026-12-18_2026-12-18.csv"' in h["Content-Disposition"]
      and len(body.strip().split("\n")) == 3, "a range: its name and its 2 rows")

# --- bad parameters: 400, one line of JSON naming the field ---
for q, field in (("", "operator"), ("?operator=", "operator"), ("?operator=a%20b", "operator"),
                 ("?operator=unassigned", "operator"), ("?operator=" + "x" * 48, "operator"),
                 ("?operator=%3Cb%3E", "operator"),
                 ("?operator=alice&from=2026-13-01", "from"), ("?operator=alice&to=yesterday", "to"),
                 ("?operator=alice&from=2026-02-30", "from"),
                 ("?operator=alice&from=2026-12-18&to=2026-12-17", "from")):
    for path in ("/api/history", "/api/history.csv", "/api/history.pdf"):
        st, h, body = get(path + q)
        check(st == 400 and h["Content-Type"] == "application/json" and body.count("\n") == 1 and
              json.loads(body)["error"].startswith(field + ":"),
              "%s%s: 400 %s" % (path, q, body.strip()))
# --- the PDF: havfleet report's assessment of the same days ---
import os, subprocess
st, h, body = get("/api/history.pdf?operator=alice&from=2026-12-01&to=2026-12-31", raw=True)
check(st == 200 and h["Content-Type"] == "application/pdf" and body[:5] == b"%PDF-",
      "/api/history.pdf: a PDF (%s, %d bytes)" % (h["Content-Type"], len(body)))
check('filename="havtune-report-alice_2026-12-01_2026-12-31.pdf"' in h["Content-Disposition"],
      "its file name: " + h["Content-Disposition"])
pdf_path = db_path + ".report.pdf"
open(pdf_path, "wb").write(body)
text = subprocess.run(["pdftotext", "-layout", pdf_path, "-"], check=True, capture_output=True,
                      text=True).stdout
os.unlink(pdf_path)
for day, a8 in db.execute("SELECT day, a8 FROM operator_day o WHERE operator_id = 'alice' AND amendment = "
                          "(SELECT max(amendment) FROM operator_day WHERE day = o.day AND operator_id = "
                          "o.operator_id)"):
    check(day in text and ("A(8) = %.2f" % a8) in text, "the report: %s A(8) %.2f" % (day, a8))
check(text.count("\f") >= 2, "a page a day")
# a HEAD of the report: its arguments checked as a GET's, nothing drawn
def head(path):
    try:
        r = urllib.request.urlopen(urllib.request.Request(BASE + path, method="HEAD"), timeout=30)
        return r.status
    except urllib.error.HTTPError as e:
        return e.code
check(head("/api/history.pdf?operator=../../x") == 400, "HEAD of a report of a bad operator: 400")
check(head("/api/history.pdf?operator=alice&from=2026-13-01") == 400, "HEAD, a bad day: 400")
check(head("/api/history.pdf?operator=alice") == 200, "HEAD of a report: 200")
st, h, body = get("/api/history.pdf?operator=carol")
check(st == 404 and "no day of operator carol" in json.loads(body)["error"], "nobody's days: 404 " + body.strip())
# --- no store ---
st, h, body = get("/api/history?operator=alice", "http://127.0.0.1:%s" % port2)
check(st == 503 and json.loads(body)["error"] == "no record store yet (havfleet has not made it)",
      "no file yet: 503, the store's path not told " + body.strip())
st, h, body = get("/api/history.csv?operator=alice", "http://127.0.0.1:%s" % port3)
check(st == 503 and "none" in json.loads(body)["error"], "[store] path = none: 503 " + body.strip())
# --- reading is open, writing is not ---
req = urllib.request.Request(BASE + "/api/history?operator=alice", data=b"x", method="POST")
try:
    urllib.request.urlopen(req, timeout=5)
    check(False, "POST /api/history")
except urllib.error.HTTPError as e:
    check(e.code == 405, "POST /api/history: 405")
PY
[ "$(sha256sum <"$DB")" = "$sum0" ] || fail "havweb changed the record store"
kill -TERM "$WPID"
wait "$WPID" || fail "havweb exit $?"

# --- the units' permission model (systemd/havfleet.service, havweb.service): havfleet writes
# the store as its own user in the group havrecords (directory 0750, files 0640 by UMask=0027);
# havweb, another user, reads it through that group alone: no write to the directory, so
# SQLite reads the WAL store as read-only media; a user outside the group is refused ---
if [ "$(id -u)" = 0 ] && command -v setpriv >/dev/null; then
	# the model as the units state it (the values below are read from them)
	unit() { sed -n "s/^$2=//p" "systemd/$1.service"; }
	[ "$(unit havfleet Group)" = havrecords ] && [ "$(unit havweb SupplementaryGroups)" = havrecords ] ||
		fail "the units do not share the group havrecords"
	grep -qx 'g havrecords -' systemd/havd-sysusers.conf || fail "no sysusers entry for havrecords"
	unit havweb BindReadOnlyPaths | grep -q '^-/var/lib/private/havfleet:/var/lib/havfleet$' ||
		fail "havweb.service does not see havfleet's state directory: $(unit havweb BindReadOnlyPaths)"
	UMASK=$(unit havfleet UMask) DMODE=$(unit havfleet StateDirectoryMode)
	[ -n "$UMASK" ] && [ -n "$DMODE" ] || fail "havfleet.service: no UMask or StateDirectoryMode"
	G=64710 UF=64711 UW=64712 UX=64713
	P=$T/perm
	mkdir -m "$DMODE" "$P"
	chown "$UF:$G" "$P"
	chmod 0711 "$T"  # the users below pass through the test's directory, nothing more
	printf '[fleet]\nkeep_days = 30\n[store]\nenabled = true\npath = %s\n' "$P/records.db" >"$T/pf.conf"
	chmod 0644 "$T/pf.conf"
	(umask "$UMASK"; exec setpriv --reuid="$UF" --regid="$G" --clear-groups "$FLEET" \
		--config "$T/pf.conf" --duration 60) 2>"$T/pfleet.log" &
	PF=$!
	"$FF" pub 60 <"$T/pub.in" 2>>"$T/pub.log" &
	PUB3=$!
	for _ in $(seq 100); do
		[ -s "$P/records.db-wal" ] && break
		sleep 0.1
	done
	sleep 1.5  # havfleet writes once a second
	mode=$(stat -c '%a %u:%g' "$P/records.db")
	[ "$mode" = "640 $UF:$G" ] || fail "the store as havfleet.service writes it: $mode, expected 640 $UF:$G"
	printf '[store]\npath = %s\n' "$P/records.db" >"$T/pw.conf"
	chmod 0644 "$T/pw.conf"
	for who in in out; do
		if [ $who = in ]; then groups=--groups=$G; u=$UW; else groups=--clear-groups; u=$UX; fi
		setpriv --reuid="$u" --regid="$u" $groups "$WEB" --config "$T/pw.conf" \
			--listen 127.0.0.1:0 --duration 30 2>"$T/pweb-$who.log" &
		pw=$!
		pport=$(havweb_port "$T/pweb-$who.log" "$pw")
		code=$("$PYTHON" - "http://127.0.0.1:$pport/api/history?operator=alice" "$T/ph-$who.json" <<'PY'
import sys, urllib.error, urllib.request
try:
    r = urllib.request.urlopen(sys.argv[1], timeout=10)
    code, body = r.status, r.read()
except urllib.error.HTTPError as e:
    code, body = e.code, e.read()
open(sys.argv[2], "wb").write(body)
print(code)
PY
) || code=000
		kill -TERM "$pw"
		wait "$pw" || fail "havweb as uid $u: exit $?"
		if [ $who = in ]; then
			[ "$code" = 200 ] && grep -q '"day":"2026-12-18"' "$T/ph-$who.json" ||
				fail "havweb in the group havrecords: $code $(cat "$T/ph-$who.json")"
			echo "ok: havweb as another user in the group reads the store (read-only WAL): $(head -c 80 "$T/ph-$who.json")"
		else
			[ "$code" = 503 ] || fail "havweb outside the group: $code $(cat "$T/ph-$who.json")"
			# the store's path to the log, not to the client
			! grep -qF "$P/records.db" "$T/ph-$who.json" && grep -qF "history: $P/records.db" "$T/pweb-$who.log" ||
				fail "the store's path: told the client or not logged: $(cat "$T/ph-$who.json" "$T/pweb-$who.log")"
			echo "ok: havweb outside the group is refused: $code $(cat "$T/ph-$who.json")"
		fi
	done
	kill -TERM "$PF"
	wait "$PF" || fail "havfleet as uid $UF: exit $?"
	kill "$PUB3" 2>/dev/null || true
	chmod 0700 "$T"
else
	echo "the units' permission model: not run (needs root and setpriv)"
fi
echo ok
