#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havfleet's record store over loopback DDS: two instances fed the same partials (one killed
# with -9 and restarted) write the same rows, the person's day by ISO 5349-1 eq. 3, unassigned
# time to nobody; `havfleet seal` gives both the same signed chain and `verify --key` passes;
# a late partial becomes an amendment; an adversary's edits (a value, a deleted row, swapped
# seal numbers, bytes of the file, a record signed by another site's key) are each named by
# verify; history prints JSON lines and CSV; bad input exits 2 with one line. Then a loop of
# kill -9 of a havfleet that writes and seals while partials of many days flow: integrity,
# no duplicate row, rows never fewer, the chain good, every time.
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=rec_
FF=$PWD/$BUILD/tests/fleetfeed
FLEET=$HAV_BIN/havfleet
command -v openssl >/dev/null || fail "openssl missing (scripts/deps.sh)"

expect() { # expect RC WHAT PATTERN ARGS...: exit RC, one line on stderr holding PATTERN
	local want=$1 what=$2 pat=$3 rc=0
	shift 3
	"$FLEET" "$@" >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = "$want" ] || fail "$what: exit $rc, expected $want ($(cat "$T/err"))"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "$what: not one line: $(cat "$T/err")"
	grep -q -- "$pat" "$T/err" || fail "$what: \"$pat\" not in: $(cat "$T/err")"
}
conf() { # conf NAME DB [KEY]
	printf '[fleet]\nkeep_days = 1\n[store]\nenabled = true\npath = %s\n' "$2" >"$T/$1.conf"
	[ -z "${3:-}" ] || printf 'signing_key = %s\n' "$3" >>"$T/$1.conf"
}
verify_linked() { # verify_linked WHAT DIR STORE: every export of DIR, oldest first, then STORE
	# verifies with the site's key, and each file's chain starts where the one before ends
	local what=$1 prev=0000000000000000000000000000000000000000000000000000000000000000 f start
	for f in $(ls "$2"/records-before-*.db | sort) "$3"; do
		"$FLEET" verify --db "$f" --key "$T/site.pub" >"$T/vr.out" 2>"$T/err" ||
			fail "$what: verify $f: $(cat "$T/err")"
		start=$(sed -n 's/.*starts after \(checkpoint \|the origin \)\([0-9a-f]*\);.*/\2/p' "$T/vr.out")
		[ "$start" = "$prev" ] || fail "$what: $f starts at $start, the file before ends at $prev"
		prev=$(sed -n 's/.*last seal \([0-9a-f]*\)$/\1/p' "$T/vr.out")
		echo "$what: $(basename "$f"): $(tr '\n' ' ' <"$T/vr.out")"
	done
}
fleet_until() { # fleet_until WHAT CONF LOG PATTERN < FEED: a havfleet on CONF (its log LOG)
	# fed FEED's lines by fleetfeed, until LOG holds PATTERN (20 s at most); both stopped
	local what=$1 conf=$2 log=$3 pat=$4 fp pp
	"$FLEET" --config "$conf" --duration 30 2>"$log" &
	fp=$!
	"$FF" pub 30 <&0 2>"$log.pub" &
	pp=$!
	for _ in $(seq 200); do
		grep -q -- "$pat" "$log" && break
		sleep 0.1
	done
	kill -TERM "$fp"
	wait "$fp" || fail "$what: havfleet exit $?"
	kill "$pp" 2>/dev/null || true
	wait "$pp" 2>/dev/null || true
}
openssl genpkey -algorithm ed25519 -out "$T/site.pem" 2>/dev/null
openssl pkey -in "$T/site.pem" -pubout -out "$T/site.pub"
openssl genpkey -algorithm ed25519 -out "$T/other.pem" 2>/dev/null
openssl pkey -in "$T/other.pem" -pubout -out "$T/other.pub"
conf a "$T/a.db" "$T/site.pem"
conf b "$T/b.db" "$T/site.pem"

# --- bad input: one line, exit 2 ---
expect 2 "verify: no file" "nope.db: no such file" verify --db "$T/nope.db"
printf 'not a database, not at all %.0s' $(seq 200) >"$T/junk.db"
expect 2 "verify: not a store" "junk.db: not a havfleet store" verify --db "$T/junk.db"
: >"$T/zero.db"
expect 2 "verify: an empty file" "zero.db: not a havfleet store (an empty file" verify --db "$T/zero.db"
"$PYTHON" -c 'import sqlite3,sys; d=sqlite3.connect(sys.argv[1]); d.executescript("CREATE TABLE schema (version, migrated); INSERT INTO schema VALUES (4, 0); CREATE TABLE device_day (x); CREATE TABLE operator_day (y); CREATE TABLE checkpoint (z); CREATE TABLE closed_day (w); PRAGMA user_version = 4")' "$T/cols.db"
for c in verify "history --operator op-1" "report --operator op-1 --day 2026-12-17 --out $T/cols.pdf"; do
	# shellcheck disable=SC2086 # the words are the command's
	expect 2 "$c: other columns" "cols.db: not a havfleet store (device_day: no such column" $c --db "$T/cols.db"
done
mkfifo "$T/fifo.db"
expect 2 "verify: a FIFO" "fifo.db: a FIFO, not a regular file" verify --db "$T/fifo.db"
expect 2 "bad option" "bogus" verify --bogus
expect 2 "seal: bad day" "2026-13-01" seal --day 2026-13-01 --db "$T/a.db"
expect 2 "history: bad operator" "--operator" history --operator 'a b' --db "$T/a.db"
expect 2 "history: bad device" "--device" history --device 'x/y' --db "$T/a.db"
expect 2 "history: both" "exactly one" history --device d --operator o --db "$T/a.db"
expect 2 "history: bad --from" "--from" history --device d --from 2026-1-1 --db "$T/a.db"
printf '[store]\nenabled = maybe\n' >"$T/bad.conf"
expect 2 "bad enabled" "bad.conf:2: enabled" --config "$T/bad.conf"
printf '[store]\npath = relative.db\n' >"$T/bad.conf"
expect 2 "relative path" "bad.conf:2: path" --config "$T/bad.conf"
ln -s "$T/a-target.db" "$T/link.db"
conf l "$T/link.db"
expect 2 "a link as the store" "link.db: a symbolic link" --config "$T/l.conf" --duration 1
printf '[store]\nenabled = true\npath = %s\nsigning_key = %s\n' "$T/k.db" "$T/site.pub" >"$T/k.conf"
expect 2 "a public key to sign with" "site.pub: not a PEM private" --config "$T/k.conf" --duration 1
# an empty file where the store is (a store truncated): made a store, with an ALERT line
: >"$T/trunc.db"
conf t "$T/trunc.db"
"$FLEET" --config "$T/t.conf" --duration 1 2>"$T/ft.log" || fail "a truncated store: $(cat "$T/ft.log")"
grep -qF "ALERT record store $T/trunc.db: the file was there but empty, made a new store" "$T/ft.log" ||
	fail "a truncated store made anew without an ALERT: $(cat "$T/ft.log")"

# --- two instances, one killed and restarted; the same rows ---
"$FLEET" --config "$T/a.conf" --duration 30 2>"$T/fa.log" &
FA=$!
"$FLEET" --config "$T/b.conf" --duration 30 2>"$T/fb.log" &
FB=$!
sleep 1
{
	echo "drill-a op-1 2026-12-17 4.0 3600 0 0 1"
	echo "sleep 0.3"
	echo "drill-a op-1 2026-12-17 4.0 7200 0 0 0"
	echo "drill-a op-2 2026-12-17 3.0 1200 0 0 1"
	echo "drill-b unassigned 2026-12-17 5.0 600 0 0 0"
	for m in 10 20 30 40 50 60; do
		echo "sleep 0.2"
		echo "drill-b op-1 2026-12-17 6.0 $((m * 60)) 0 0 1"
	done
} | "$FF" pub 30 2>"$T/pub.log" &
PUB=$!
sleep 1
kill -9 "$FA"
wait "$FA" 2>/dev/null || true
"$FLEET" --config "$T/a.conf" --duration 30 2>>"$T/fa.log" &
FA=$!
sleep 4
kill -TERM "$FA" "$FB"
wait "$FA" || fail "havfleet A exit $?"
wait "$FB" || fail "havfleet B exit $?"
grep -q "record store $T/a.db (schema 4), seals signed" "$T/fa.log" || fail "A: $(cat "$T/fa.log")"

rows() { # rows DB: every row but the rowid, one per line
	"$PYTHON" - "$1" <<'PY'
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
for t, k in (("device_day", "day, operator_id, device_id, amendment"), ("operator_day", "day, operator_id, amendment")):
    cols = [r[1] for r in db.execute(f"PRAGMA table_info({t})") if r[1] != "id"]
    for r in db.execute(f"SELECT {', '.join(cols)} FROM {t} ORDER BY {k}"):
        print(t, [x.hex() if isinstance(x, bytes) else x for x in r])
PY
}
rows "$T/a.db" >"$T/a.rows"
rows "$T/b.db" >"$T/b.rows"
cmp -s "$T/a.rows" "$T/b.rows" || fail "A and B differ: $(diff "$T/a.rows" "$T/b.rows")"
"$PYTHON" - "$T/a.db" <<'PY' || fail "the rows of A"
import math, sqlite3, sys
db = sqlite3.connect(sys.argv[1])
T0 = 28800.0
def a8(ahv, t): return ahv * math.sqrt(t / T0)
dev = db.execute("SELECT operator_id, device_id, amendment, a8, trigger_s, daemon_id, trigger FROM device_day ORDER BY 1, 2").fetchall()
assert [(o, d, a) for o, d, a, *_ in dev] == [("op-1", "drill-a", 0), ("op-1", "drill-b", 0), ("op-2", "drill-a", 0), ("unassigned", "drill-b", 0)], dev
assert all(r[5] == "fleetfeed" and r[6] == "always" for r in dev), dev
ops = dict((o, (v, p, s, n)) for o, v, p, s, n in db.execute("SELECT operator_id, a8, points, status, tools FROM operator_day"))
assert set(ops) == {"op-1", "op-2"}, ops
want = math.sqrt(a8(4, 7200) ** 2 + a8(6, 3600) ** 2)
assert abs(ops["op-1"][0] - want) <= 1e-12 * want and ops["op-1"][2:] == ("above_eav", 2), ops
assert abs(ops["op-1"][1] - 100 * (want / 2.5) ** 2) <= 1e-9 * ops["op-1"][1], ops
assert abs(ops["op-2"][0] - a8(3, 1200)) <= 1e-12 and ops["op-2"][2:] == ("below_eav", 1), ops
assert db.execute("SELECT count(*) FROM device_day WHERE seal_seq IS NOT NULL").fetchone()[0] == 0
# the instrument chain and the modes each partial brought (fleetfeed: all its trigger time
# tracked), in encoding 2: the rows' seals will cover them
import struct
for (enc, tm, sm, sx, sy, sz, mnt, ms, t, ex) in db.execute(
        "SELECT encoding, tool_model, sensor_model, sensitivity_x, sensitivity_y, sensitivity_z,"
        " mounting, mode_s, trigger_s, excluded_s FROM device_day"):
    assert (enc, tm, sm, mnt) == (2, "RH 572E", "356A02", "adaptor"), (enc, tm, sm, mnt)
    assert (sx, sy, sz) == (1.04, 1.021, 0.987), (sx, sy, sz)
    modes = struct.unpack(">%dd" % (len(ms) // 8), ms)
    assert len(modes) == 9 and modes[6] == t + ex and sum(modes) == modes[6], modes
print("rows:", len(dev), "device rows,", len(ops), "people's days; op-1 A(8)", round(want, 6))
PY

# --- seal both: the same chain, signed; verified ---
"$FLEET" seal --day 2026-12-17 --config "$T/a.conf" >"$T/seal.out" || fail "seal A"
grep -q "6 rows sealed (day 2026-12-17), signed" "$T/seal.out" || fail "seal: $(cat "$T/seal.out")"
"$FLEET" seal --day 2026-12-17 --config "$T/b.conf" >/dev/null || fail "seal B"
rows "$T/a.db" >"$T/a.rows"
rows "$T/b.db" >"$T/b.rows"
cmp -s "$T/a.rows" "$T/b.rows" || fail "A and B sealed differently: $(diff "$T/a.rows" "$T/b.rows")"
sum0=$(sha256sum <"$T/a.db")
"$FLEET" verify --db "$T/a.db" --key "$T/site.pub" >"$T/v.out" || fail "verify A: $(cat "$T/err")"
[ "$(sha256sum <"$T/a.db")" = "$sum0" ] || fail "verify changed the file"
grep -q "6 rows of 1 days verified (chain and signatures)" "$T/v.out" || fail "verify: $(cat "$T/v.out")"
expect 1 "another site's key" "(seal 1): its signature is not by the site's key" verify \
	--db "$T/a.db" --key "$T/other.pub"
expect 2 "a private key to verify with" "site.pem: not a PEM public" verify --db "$T/a.db" \
	--key "$T/site.pem"

# --- a late partial: an amendment, sealed at the next seal ---
kill "$PUB" 2>/dev/null || true
wait "$PUB" 2>/dev/null || true
"$FLEET" --config "$T/a.conf" --duration 20 2>>"$T/fa.log" &
FA=$!
echo "drill-a op-2 2026-12-17 3.0 1500 0 0 0" | "$FF" pub 20 2>>"$T/pub.log" &
PUB2=$!
for _ in $(seq 100); do
	n=$("$PYTHON" -c 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("SELECT count(*) FROM device_day WHERE amendment = 1").fetchone()[0])' "$T/a.db")
	[ "$n" = 1 ] && break
	sleep 0.1
done
[ "$n" = 1 ] || fail "no amendment row: $(tail -n 3 "$T/fa.log")"
"$FLEET" seal --day 2026-12-17 --config "$T/a.conf" >"$T/seal.out" || fail "seal the amendment"
grep -q "2 rows sealed" "$T/seal.out" || fail "amendment seal: $(cat "$T/seal.out")"
kill -TERM "$FA"
wait "$FA" || fail "havfleet A exit $?"
kill "$PUB2" 2>/dev/null || true
wait 2>/dev/null || true
"$FLEET" verify --db "$T/a.db" --key "$T/site.pub" >"$T/v.out" || fail "verify after the amendment"
grep -q "8 rows of 1 days verified" "$T/v.out" || fail "verify: $(cat "$T/v.out")"
"$PYTHON" - "$T/a.db" <<'PY' || fail "the amendment"
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
r = db.execute("SELECT amendment, trigger_s FROM device_day WHERE operator_id = 'op-2' ORDER BY amendment").fetchall()
assert r == [(0, 1200.0), (1, 1500.0)], r
PY

# the auditor's own check of docs/records.md (Python's standard library only), and OpenSSL's
sed -n '/^```python$/,/^```$/p' docs/records.md | sed '1d;$d' >"$T/verify-chain.py"
[ -s "$T/verify-chain.py" ] || fail "no verifier in docs/records.md"
out=$("$PYTHON" "$T/verify-chain.py" "$T/a.db") || fail "docs/records.md's verifier: $out"
[ "$out" = "8 rows verified" ] || fail "docs/records.md's verifier: $out"
"$PYTHON" - "$T/a.db" "$T/seal.bin" "$T/sig.bin" <<'PY'
import sqlite3, sys
s, g = sqlite3.connect(sys.argv[1]).execute("SELECT seal, sig FROM device_day WHERE seal_seq = 1").fetchone()
open(sys.argv[2], "wb").write(s); open(sys.argv[3], "wb").write(g)
PY
openssl pkeyutl -verify -pubin -inkey "$T/site.pub" -rawin -in "$T/seal.bin" -sigfile "$T/sig.bin" \
	>/dev/null || fail "openssl does not verify seal 1's signature"
! openssl pkeyutl -verify -pubin -inkey "$T/other.pub" -rawin -in "$T/seal.bin" \
	-sigfile "$T/sig.bin" >/dev/null 2>&1 || fail "openssl verified seal 1 with another key"

# a newer schema: refused by every command, one line naming the file
cp "$T/a.db" "$T/new.db"
"$PYTHON" -c 'import sqlite3,sys; d=sqlite3.connect(sys.argv[1]); d.execute("PRAGMA user_version = 9"); d.commit()' "$T/new.db"
expect 2 "verify: a newer schema" "new.db: schema version 9 is newer than this havfleet's 4" verify --db "$T/new.db"
expect 2 "seal: a newer schema" "new.db: schema version 9 is newer" seal --db "$T/new.db"
conf n "$T/new.db"
expect 2 "havfleet: a newer schema" "new.db: schema version 9 is newer" --config "$T/n.conf" --duration 1

# --- history ---
"$FLEET" history --operator op-2 --db "$T/a.db" >"$T/h.json" || fail "history --json"
"$FLEET" history --operator op-2 --csv --db "$T/a.db" >"$T/h.csv" || fail "history --csv"
"$FLEET" history --device drill-b --from 2026-12-18 --db "$T/a.db" >"$T/h2.json" || fail "history --from"
"$PYTHON" - "$T/h.json" "$T/h.csv" "$T/h2.json" <<'PY' || fail "history output"
import csv, json, sys
js = [json.loads(l) for l in open(sys.argv[1])]
rows = list(csv.reader(open(sys.argv[2])))
assert [j["amendment"] for j in js] == [0, 1] and js[1]["trigger_s"] == 1500, js
assert rows[0] == list(js[0].keys()), (rows[0], list(js[0]))
assert len(rows) == 3 and [float(r[rows[0].index("trigger_s")]) for r in rows[1:]] == [1200, 1500]
assert js[0]["seal_seq"] is not None and len(js[0]["seal"]) == 64, js[0]
assert open(sys.argv[3]).read() == "", "--from 2026-12-18 printed rows of 2026-12-17"
print("history:", len(js), "rows, fields:", len(rows[0]))
PY

# --- the report of a person's day: its text (pdftotext) is the store's values ---
command -v pdftotext >/dev/null || fail "pdftotext missing (poppler-utils: scripts/deps.sh)"
"$FLEET" report --operator op-2 --day 2026-12-17 --out "$T/r.pdf" --db "$T/a.db" \
	--key "$T/site.pub" >"$T/r.out" || fail "report: $(cat "$T/r.out")"
grep -q "r.pdf: operator op-2, 2026-12-17" "$T/r.out" || fail "report: $(cat "$T/r.out")"
pdftotext -layout "$T/r.pdf" "$T/r.txt"
"$PYTHON" - "$T/a.db" "$T/r.txt" <<'PY' || fail "the report's text"
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
text = open(sys.argv[2]).read()
def has(s):
    assert s in text, f"the report lacks {s!r}"
a8, pts, am, seq, seal = db.execute("SELECT a8, points, amendment, seal_seq, hex(seal) FROM operator_day "
    "WHERE operator_id = 'op-2' AND day = '2026-12-17' ORDER BY amendment DESC LIMIT 1").fetchone()
has(f"A(8) = {a8:.2f} m/s²"); has(f"{pts:.0f} points"); has(f"seal {seq} signed")
has(seal.lower()); has(f"person's day (amendment {am})")
def hms(t): return f"{int(t) // 3600}:{int(t) // 60 % 60:02d}:{int(t) % 60:02d}"
for dev, ahv, x, y, z, t, ai8, daemon, tm, sm, sx, sy, sz, mnt, ex in db.execute("SELECT device_id, ahv, "
        "ahw_x, ahw_y, ahw_z, trigger_s, a8, daemon_id, tool_model, sensor_model, sensitivity_x, "
        "sensitivity_y, sensitivity_z, mounting, excluded_s FROM device_day AS a WHERE operator_id = 'op-2' AND "
        "day = '2026-12-17' AND amendment = "
        "(SELECT max(amendment) FROM device_day AS b WHERE b.device_id = a.device_id AND b.day = a.day "
        "AND b.operator_id = a.operator_id)"):
    for v in (ahv, x, y, z, ai8):
        has(f"{v:.2f}")
    has(dev); has(daemon); has(hms(t))
    # the tool's model, the sensor chain, the modes (all tracked)
    has(tm); has(sm); has(f"{sx:.3f} / {sy:.3f} / {sz:.3f}"); has(mnt)
    has(f"{dev}: tracking {hms(t + ex)} (100 %)")
has("late rows arrived after this day was sealed")
has("the store's chain holds (seals 1..8), every signature by the site's key")
print("report: A(8)", round(a8, 3), "seal", seq, "- every value found in the PDF's text")
PY
pdftoppm -r 50 -png -f 1 -l 1 "$T/r.pdf" "$T/r" && [ -s "$T/r-1.png" ] || fail "pdftoppm did not render the report"
expect 2 "report: an extension" "expected .pdf or .svg" report --operator op-2 --day 2026-12-17 \
	--out "$T/r.png" --db "$T/a.db"
expect 2 "report: nobody's day" "no day of operator op-9" report --operator op-9 --day 2026-12-17 \
	--out "$T/r9.pdf" --db "$T/a.db"
[ ! -e "$T/r9.pdf" ] || fail "report: a file left for a day that is not on record"
expect 2 "report: no day" "--day DAY is required" report --operator op-2 --out "$T/x.pdf" --db "$T/a.db"
expect 2 "report: to before day" "is before --day" report --operator op-2 --day 2026-12-17 \
	--to 2026-12-01 --out "$T/x.pdf" --db "$T/a.db"

# --- retention: the oldest sealed days into an export; both files verify and link up ---
"$PYTHON" -c 'import sqlite3,sys; sqlite3.connect(sys.argv[1]).execute(f"VACUUM INTO {sys.argv[2]!r}")' \
	"$T/a.db" "$T/p.db"
expect 2 "prune: keep everything" "retention_days is 0" prune --db "$T/p.db"
expect 2 "prune: a bad day" "--before" prune --before 2026-1-1 --db "$T/p.db"
expect 2 "prune: a day to come" "--before: 2999-01-01 is after today" prune --before 2999-01-01 --db "$T/p.db"
expect 2 "prune: a signed store without the key" "pruning needs the site's signing key" \
	prune --before 2026-12-18 --export "$T/nokey.db" --db "$T/p.db"
[ ! -e "$T/nokey.db" ] || fail "prune without the key made an export"
expect 2 "prune: a URI" "not a URI" prune --before 2026-12-18 --export "file:$T/u.db" \
	--db "$T/p.db" --config "$T/a.conf"
"$FLEET" prune --before 2026-12-18 --export "$T/exp.db" --db "$T/p.db" --config "$T/a.conf" \
	>"$T/pr.out" || fail "prune: $(cat "$T/pr.out")"
grep -q "seals 1..8 (8 rows, days before 2026-12-18) moved to $T/exp.db" "$T/pr.out" ||
	fail "prune: $(cat "$T/pr.out")"
"$FLEET" verify --db "$T/exp.db" --key "$T/site.pub" >"$T/ve.out" || fail "verify the export"
"$FLEET" verify --db "$T/p.db" --key "$T/site.pub" >"$T/vp.out" || fail "verify the pruned store"
grep -q "8 rows of 1 days verified" "$T/ve.out" || fail "export: $(cat "$T/ve.out")"
grep -q "0 rows of 0 days verified" "$T/vp.out" || fail "pruned: $(cat "$T/vp.out")"
last=$(sed -n 's/.*last seal \([0-9a-f]*\)$/\1/p' "$T/ve.out")
start=$(sed -n 's/.*starts after checkpoint \([0-9a-f]*\);.*/\1/p' "$T/vp.out")
[ -n "$last" ] && [ "$last" = "$start" ] || fail "the export's last seal ($last) is not the store's start ($start)"
out=$("$PYTHON" "$T/verify-chain.py" "$T/exp.db") && [ "$out" = "8 rows verified" ] ||
	fail "docs/records.md's verifier on the export: $out"
out=$("$PYTHON" "$T/verify-chain.py" "$T/p.db") && [ "$out" = "0 rows verified (after seal 8)" ] ||
	fail "docs/records.md's verifier on the pruned store: $out"
echo "retention: $(cat "$T/pr.out")"

# --- an adversary's edits, each named ---
tamper() { # tamper WHAT PATTERN SQL
	cp "$T/a.db" "$T/t.db"
	"$PYTHON" -c 'import sqlite3,sys; d=sqlite3.connect(sys.argv[1]); d.executescript(sys.argv[2]); d.commit()' "$T/t.db" "$3"
	expect 1 "$1" "$2" verify --db "$T/t.db" --key "$T/site.pub"
	echo "detected: $1: $(cat "$T/err")"
	if [ "$1" != "a record of another site" ]; then
		! "$PYTHON" "$T/verify-chain.py" "$T/t.db" >/dev/null 2>&1 ||
			fail "$1: docs/records.md's verifier saw nothing"
	fi
}
tamper "a value changed" "device_day day 2026-12-17 operator op-1 device drill-b amendment 0 (seal 2): its seal does not match" \
	"UPDATE device_day SET a8 = a8 - 0.01 WHERE operator_id = 'op-1' AND device_id = 'drill-b'"
tamper "a row deleted" "(seal 3): seal number out of order: a sealed record before it is missing" \
	"DELETE FROM device_day WHERE operator_id = 'op-1' AND device_id = 'drill-b'"
tamper "seal numbers swapped" "operator op-2 device drill-a amendment 0 (seal 2): its seal does not match" \
	"UPDATE device_day SET seal_seq = -1 WHERE seal_seq = 2; UPDATE device_day SET seal_seq = 2 WHERE seal_seq = 3; UPDATE device_day SET seal_seq = 3 WHERE seal_seq = -1"
tamper "an amendment renumbered" "operator op-2 device drill-a amendment 5 (seal 7): its seal does not match" \
	"UPDATE device_day SET amendment = 5 WHERE amendment = 1"
# a record re-sealed by an adversary with another key: the chain recomputed for it would need
# every later seal changed too; here the record is replaced whole from another site's store
conf o "$T/o.db" "$T/other.pem"
cp "$T/a.db" "$T/o.db"
"$PYTHON" -c 'import sqlite3,sys; d=sqlite3.connect(sys.argv[1]); d.execute("UPDATE device_day SET seal_seq=NULL, seal=NULL, sig=NULL"); d.execute("UPDATE operator_day SET seal_seq=NULL, seal=NULL, sig=NULL"); d.commit()' "$T/o.db"
"$FLEET" seal --day 2026-12-17 --config "$T/o.conf" >/dev/null || fail "seal with the other key"
"$FLEET" verify --db "$T/o.db" --key "$T/other.pub" >/dev/null || fail "the other store under its key"
tamper "a record of another site" "amendment 0 (seal 1): its signature is not by the site's key" \
	"ATTACH '$T/o.db' AS o; UPDATE device_day SET sig = (SELECT sig FROM o.device_day WHERE seal_seq = 1) WHERE seal_seq = 1"
# bytes of the file: refused or reported, one line, never a crash
size=$(stat -c %s "$T/a.db")
for off in $(seq 0 1024 $((size - 1))) 20 40 60; do
	cp "$T/a.db" "$T/t.db"
	rm -f "$T/t.db-wal" "$T/t.db-shm"
	printf '\xa5\x5a\xa5\x5a\xa5\x5a\xa5\x5a' | dd of="$T/t.db" bs=1 seek=$((off + 12)) conv=notrunc status=none
	rc=0
	"$FLEET" verify --db "$T/t.db" --key "$T/site.pub" >"$T/out" 2>"$T/err" || rc=$?
	case $rc in
	0) grep -q "8 rows" "$T/out" || fail "byte edit at $off: verified $(cat "$T/out")" ;;
	1 | 2) [ "$(wc -l <"$T/err")" = 1 ] || fail "byte edit at $off: not one line: $(cat "$T/err")" ;;
	*) fail "byte edit at $off: exit $rc (a crash?): $(cat "$T/err")" ;;
	esac
	echo "bytes at $((off + 12)): exit $rc $(cat "$T/err")"
done

# a byte of a record's own value: named, not only "corrupt"
cp "$T/a.db" "$T/t.db"
"$PYTHON" - "$T/t.db" <<'PY'
import sys
b = bytearray(open(sys.argv[1], "rb").read())
i = b.index(b"fleetfeed")
b[i + 8] = ord("X")
open(sys.argv[1], "wb").write(b)
PY
expect 1 "a byte of a record" "device_day day 2026-12-17 operator .* amendment [01] (seal [0-9]*): its seal does not match" verify --db "$T/t.db"
echo "detected: a byte of a record: $(cat "$T/err")"

# --- a full disk: a small tmpfs in a mount namespace of its own; logged, nothing damaged ---
if [ "$(id -u)" = 0 ] && unshare -m true 2>/dev/null; then
	mkdir -p "$T/small"
	conf s "$T/small/s.db"
	{
		for i in $(seq 1 400); do echo "tool-$i op-$((i % 7)) 2026-12-20 3.0 $i 0 0 1"; done
	} >"$T/many.txt"
	FLEET=$FLEET FF=$FF T=$T PYTHON=$PYTHON unshare -m bash -c '
		set -eu
		mount --make-rprivate / 2>/dev/null || true
		mount -t tmpfs -o size=1m tmpfs "$T/small"
		"$FLEET" --config "$T/s.conf" --duration 25 2>"$T/fs.log" &
		F=$!
		sleep 1
		dd if=/dev/zero of="$T/small/filler" bs=4k 2>/dev/null || true
		"$FF" pub 25 <"$T/many.txt" 2>/dev/null &
		P=$!
		for _ in $(seq 100); do grep -q "ALERT record store not written" "$T/fs.log" && break; sleep 0.1; done
		rm -f "$T/small/filler"
		for _ in $(seq 100); do grep -q "record store written again" "$T/fs.log" && break; sleep 0.1; done
		sleep 0.5
		kill -TERM "$F"
		wait "$F"
		kill "$P" 2>/dev/null || true
		wait 2>/dev/null || true
		"$PYTHON" - "$T/small/s.db" <<PY
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
n = db.execute("SELECT count(*) FROM device_day").fetchone()[0]
assert n == 400, ("device rows after the disk had room again", n)
print("full disk: 400 device rows once it had room")
PY
		umount "$T/small"
	' || fail "full disk: $(tail -n 5 "$T/fs.log" 2>/dev/null)"
	grep -q "ALERT record store not written: .*disk or database full" "$T/fs.log" ||
		fail "no alert on a full disk: $(cat "$T/fs.log")"
	grep -q "record store written again" "$T/fs.log" || fail "not written again: $(cat "$T/fs.log")"
	grep "ALERT\|written again" "$T/fs.log"
else
	echo "full disk: not run (needs root and unshare -m); test_records covers a full database"
fi

# --- kill -9 while writing and sealing: nothing lost, nothing damaged ---
conf k "$T/k.db" "$T/site.pem"
{
	for d in 01 02 03 04 05 06 07 08 09 10 11 12; do
		for m in 1 2 3 4 5; do
			echo "drill-a op-1 2026-11-$d 4.0 $((m * 600)) 0 0 1"
			echo "drill-b op-2 2026-11-$d 3.0 $((m * 300)) 0 0 1"
			echo "drill-c unassigned 2026-11-$d 2.0 $((m * 60)) 0 0 0"
			echo "sleep 0.12"
		done
	done
} | "$FF" pub 30 2>"$T/pubk.log" &
PUBK=$!
prev=0
for i in 1 2 3 4 5 6; do
	"$FLEET" --config "$T/k.conf" --duration 30 2>>"$T/fk.log" &
	FK=$!
	sleep "0.$((3 + i))"
	kill -9 "$FK"
	wait "$FK" 2>/dev/null || true
	out=$("$PYTHON" - "$T/k.db" <<'PY'
import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
n = db.execute("SELECT count(*) FROM device_day").fetchone()[0]
k = db.execute("SELECT count(*) FROM (SELECT DISTINCT day, operator_id, device_id, amendment FROM device_day)").fetchone()[0]
assert n == k, ("duplicate rows", n, k)
am = db.execute("SELECT count(*) FROM device_day WHERE amendment > 0").fetchone()[0]
assert am == 0, ("a restart made amendments of sealed days", am)
o = db.execute("SELECT count(*) FROM operator_day").fetchone()[0]
s = db.execute("SELECT count(*) FROM device_day WHERE seal_seq IS NOT NULL").fetchone()[0]
print(n + o, n, s)
PY
) || fail "kill $i: invariants broken"
	set -- $out
	[ "$1" -ge "$prev" ] || fail "kill $i: rows went from $prev to $1"
	prev=$1
	"$FLEET" verify --db "$T/k.db" --key "$T/site.pub" >"$T/v.out" 2>"$T/err" ||
		fail "kill $i: verify: $(cat "$T/err")"
	echo "kill -9 $i: $1 rows ($2 device rows, $3 sealed); $(cat "$T/v.out")"
done
[ "$prev" -gt 0 ] || fail "the writer wrote nothing"
kill "$PUBK" 2>/dev/null || true
wait 2>/dev/null || true

# --- retention over a backlog (20 days arrive at once): moved a week at a wake-up at most,
# not all in one run of the join's thread; every file verifies and links ---
mkdir -p "$T/kexports"
conf kr "$T/kr.db" "$T/site.pem"
printf 'retention_days = 1\nexport_dir = %s\n' "$T/kexports" >>"$T/kr.conf"
for d in $(seq -w 1 20); do
	echo "drill-a op-1 2026-09-$d 4.0 600 0 0 1"
	echo "drill-b op-2 2026-09-$d 3.0 300 0 0 1"
done | fleet_until "havfleet on the backlog" "$T/kr.conf" "$T/fkr.log" "days before 2026-09-19) moved to"
grep "moved to" "$T/fkr.log" || fail "no retention of the backlog: $(grep 'record store' "$T/fkr.log")"
steps=$(grep -c "moved to" "$T/fkr.log")
grep -q "days before 2026-09-08) moved to" "$T/fkr.log" &&
	grep -q "days before 2026-09-19) moved to" "$T/fkr.log" && [ "$steps" -ge 3 ] ||
	fail "the backlog was not moved a week at a time ($steps exports)"
verify_linked backlog "$T/kexports" "$T/kr.db"
echo "retention of a backlog: $steps exports, a week each at most, all verified and linked"

# --- retention while havfleet runs: days sealed at the rollover, the oldest moved out ---
mkdir -p "$T/exports"
conf r "$T/r.db" "$T/site.pem"
printf 'retention_days = 2\nexport_dir = %s\n' "$T/exports" >>"$T/r.conf"
{
	for d in 01 02 03 04 05 06; do
		echo "drill-a op-1 2026-10-$d 4.0 1800 0 0 1"
		echo "drill-b op-2 2026-10-$d 3.0 900 0 0 1"
		echo "sleep 1.3"
	done
	echo "sleep 30"
} | fleet_until "havfleet with retention" "$T/r.conf" "$T/fr.log" "days before 2026-10-04) moved to"
grep -q "days before 2026-10-04) moved to $T/exports/records-before-2026-10-04-at-" "$T/fr.log" ||
	fail "no retention at the rollover: $(grep 'record store' "$T/fr.log")"
# every file verifies with the site's key, and each export ends where the next file starts
verify_linked retention "$T/exports" "$T/r.db"
# the days before 2026-10-04 are in the exports only; the rest in the store
"$PYTHON" - "$T/r.db" "$T"/exports/records-before-*.db <<'PY' || fail "retention: rows"
import sqlite3, sys
days = lambda f: sorted({d for (d,) in sqlite3.connect(f).execute("SELECT day FROM device_day")})
live, *exports = sys.argv[1:]
old = sorted({d for e in exports for d in days(e)})
assert old and max(old) < "2026-10-04", old
assert min(days(live)) >= "2026-10-04", days(live)
print("retention: exports hold", old, "- the store", days(live))
PY
# a late partial of a pruned day (a host back after the prune): not stored, one ALERT line;
# the store and the exports as they were
"$PYTHON" -c 'import sqlite3,sys; sqlite3.connect(sys.argv[1]).execute(f"VACUUM INTO {sys.argv[2]!r}")' \
	"$T/r.db" "$T/r-before.db"
rows "$T/r-before.db" >"$T/r-before.rows"
echo "drill-a op-1 2026-10-02 4.5 2400 0 0 1" | fleet_until "havfleet with a late partial" \
	"$T/r.conf" "$T/fl.log" "ALERT record store: 1 partial of closed days not stored"
grep -q "ALERT record store: 1 partial of closed days not stored (1 so far, the last 2026-10-02/op-1/drill-a): a prune moved those days' rows to an export" "$T/fl.log" ||
	fail "a late partial of a pruned day: $(grep 'record store' "$T/fl.log")"
rows "$T/r.db" >"$T/r-after.rows"
cmp -s "$T/r-before.rows" "$T/r-after.rows" || fail "a late partial of a pruned day changed the store"
verify_linked "after a late partial" "$T/exports" "$T/r.db"
echo "retention: $(grep -o 'ALERT record store: 1 partial of closed days.*' "$T/fl.log")"
# --- the seal's horizon is not past today: a partial dated tomorrow (allowed: a tool in a zone
# ahead; or forged) does not seal yesterday; the day before yesterday is sealed (keep_days 1) ---
conf h "$T/h.db" "$T/site.pem"
d2=$(date -d '-2 days' +%F) d1=$(date -d '-1 day' +%F) d0=$(date +%F) dt=$(date -d '+1 day' +%F)
{
	echo "drill-h op-1 $d2 4.0 600 0 0 0"
	echo "drill-h op-1 $d1 4.0 600 0 0 0"
	echo "drill-h op-1 $d0 4.0 600 0 0 1"
	echo "sleep 0.5"
	echo "drill-f op-2 $dt 4.0 600 0 0 1"
	echo "sleep 30"
} | "$FF" pub 30 2>"$T/fh.pub" &
pp=$!
# long enough for flushes (every second) after the partial of tomorrow: what it would seal
"$FLEET" --config "$T/h.conf" --duration 6 2>"$T/fh.log" || fail "havfleet with a partial of tomorrow: exit $?"
kill "$pp" 2>/dev/null || true
wait "$pp" 2>/dev/null || true
[ "$(date +%F)" = "$d0" ] || { echo "SKIP: the horizon check: midnight passed during it"; d0=; }
[ -z "$d0" ] || "$PYTHON" - "$T/h.db" "$d2" "$d1" "$d0" "$dt" <<'PY' || fail "a partial of tomorrow moved the seal: $(grep 'record store' "$T/fh.log")"
import sqlite3, sys
db, d2, d1, d0, dt = sys.argv[1:]
rows = dict(((d, o), s) for d, o, s in sqlite3.connect(db).execute(
    "SELECT day, device_id, seal_seq FROM device_day"))
assert set(rows) == {(d2, "drill-h"), (d1, "drill-h"), (d0, "drill-h"), (dt, "drill-f")}, rows
assert rows[(d2, "drill-h")] is not None, ("the day before yesterday not sealed", rows)
assert all(rows[k] is None for k in rows if k[0] != d2), ("sealed past the horizon", rows)
print("horizon: the day before yesterday sealed, yesterday, today and tomorrow not:", rows)
PY
[ -z "$d0" ] || { grep -q "record store: 2 rows of the days before $d1 sealed" "$T/fh.log" &&
	! grep -q "days before $d0 sealed" "$T/fh.log"; } ||
	fail "the seal's lines: $(grep 'record store' "$T/fh.log")"
echo "records: ok"
