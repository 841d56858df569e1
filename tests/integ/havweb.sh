#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb against a real havd (and a rogue writer) on loopback DDS: /api/devices shows the
# A(8) havctl reads from DDS; /api/events delivers an event within 1 s, at most 10 a second
# per device; every response carries the CSP and the other headers; POST is 405, a path out
# of /static 404; a quiet stream keeps alive after 10 s; hostile strings of a sample are
# escaped in the JSON; bad options, a bad config and a non-loopback address exit 2 with one
# line; SIGTERM ends it with 0.
PYTHON=${PYTHON:-/usr/bin/python3}
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=webt_
WEB=$HAV_BIN/havweb
CTL=$HAV_BIN/havctl
FF=$PWD/$BUILD/tests/fleetfeed
[ -x "$WEB" ] || fail "$WEB not built"
[ -x "$FF" ] || fail "$FF not built (make tests)"

# --- usage and config errors: exit 2, one line naming the option or the file, line, key ---
expect2() { # expect2 WHAT PATTERN ARGS...
	local what=$1 pat=$2 rc=0
	shift 2
	"$WEB" "$@" >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = 2 ] || fail "$what: exit $rc, expected 2 ($(cat "$T/err"))"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "$what: not one line: $(cat "$T/err")"
	grep -Eq -- "$pat" "$T/err" || fail "$what: /$pat/ not in: $(cat "$T/err")"
	echo "ok: $what: $(cat "$T/err")"
}
LOOPMSG='is not a loopback address: havweb serves other hosts only with TLS and a user file \(\[http\] tls_cert, tls_key and users\)$'
expect2 "unknown option" "^havweb: --bogus: unknown option" --bogus
expect2 "stray argument" "unexpected argument" extra
expect2 "bad domain" "^havweb: --dds-domain: " --dds-domain 999
expect2 "bad prefix" "^havweb: --prefix: " --prefix 'a b'
expect2 "bad duration" "^havweb: --duration: " --duration -1
expect2 "any address" "^havweb: --listen: \"0\.0\.0\.0:8470\" $LOOPMSG" --listen 0.0.0.0:8470
expect2 "a LAN address" "^havweb: --listen: \"192\.168\.1\.20:80\" $LOOPMSG" --listen 192.168.1.20:80
expect2 "IPv6 any" "^havweb: --listen: \"\[::\]:8470\" $LOOPMSG" --listen '[::]:8470'
expect2 "no port" "^havweb: --listen: \"127\.0\.0\.1\" is not an address and port" --listen 127.0.0.1
expect2 "bad port" "^havweb: --listen: " --listen 127.0.0.1:70000
expect2 "no assets" "^havweb: assets $T/none: no index\.html" --assets "$T/none"
printf '[http]\n# the LAN\nlisten = 10.1.2.3:8470\n' >"$T/bad1.conf"
expect2 "config: LAN address" "^havweb: $T/bad1\.conf:3: listen: \"10\.1\.2\.3:8470\" $LOOPMSG" \
	--config "$T/bad1.conf"
printf '[http]\nport = 8470\n' >"$T/bad2.conf"
expect2 "config: unknown key" "^havweb: $T/bad2\.conf:2: \[http\] port: unknown key" --config "$T/bad2.conf"
printf '[dds]\ndomain = 300\n' >"$T/bad3.conf"
expect2 "config: domain" "^havweb: $T/bad3\.conf:2: domain: " --config "$T/bad3.conf"
printf 'junk\n' >"$T/bad4.conf"
expect2 "config: not INI" "^havweb: $T/bad4\.conf:1: not an INI line" --config "$T/bad4.conf"
expect2 "config: missing" "^havweb: $T/nope\.conf: cannot open" --config "$T/nope.conf"
# the command line over the file; --check-config prints what would run
printf '[http]\nlisten = 127.0.0.1:1234\nserver_names = havweb.site.example, rig-2\n[dds]\ndomain = 7\ntopic_prefix = file_\n' >"$T/good.conf"
out=$("$WEB" --config "$T/good.conf" --listen '[::1]:9' --check-config) || fail "--check-config"
echo "$out"
grep -qx 'http.listen = \[::1\]:9' <<<"$out" || fail "--listen does not override the file"
grep -qx 'dds.domain = 7' <<<"$out" || fail "the file's domain"
grep -qx 'http.server_names = havweb.site.example, rig-2' <<<"$out" || fail "the file's server_names"
printf '[http]\nserver_names = evil.example/x\n' >"$T/bad5.conf"
expect2 "config: server_names" "^havweb: $T/bad5\.conf:2: server_names: expected host names" \
	--config "$T/bad5.conf"
grep -qx 'dds.topic_prefix = file_' <<<"$out" || fail "the file's prefix"
grep -qx "http.assets = $PWD/web" <<<"$out" || fail "the tree's web/ is not the default assets"

# --- a real havd: rig-1's day from a fixed recording, then rig-2 streaming live ---
"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 4 --out "$T/a.wav" >/dev/null
printf '[daemon]\nsim = off\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
"$HAV_BIN/havreplay" --to-daemon --device-id rig-1 --speed 0 "$T/a.wav" >/dev/null 2>"$T/s1.log" ||
	fail "stream rig-1: $(cat "$T/s1.log")"
for _ in $(seq 100); do
	grep -q "(rig-1) detached after" "$T/havd.log" && break
	sleep 0.05
done
grep -q "(rig-1) detached after" "$T/havd.log" || fail "havd did not take rig-1's stream"
"$WEB" --listen 127.0.0.1:0 --duration 50 2>"$T/web.log" &
WPID=$!
port=$(havweb_port "$T/web.log" "$WPID")
echo "havweb on port $port"
# a second havweb on topics nobody publishes: its event stream keeps alive every 10 s
"$WEB" --listen 127.0.0.1:0 --prefix quiet_ --duration 30 2>"$T/quiet.log" &
QPID=$!
qport=$(havweb_port "$T/quiet.log" "$QPID")
"$PYTHON" - "$qport" >"$T/ka.out" 2>&1 <<'PY' &
import http.client, sys, time
c = http.client.HTTPConnection("127.0.0.1", int(sys.argv[1]), timeout=15)
t0 = time.monotonic()
c.request("GET", "/api/events")
r = c.getresponse()
seen = []
while time.monotonic() - t0 < 12:
    line = r.readline()
    if not line:
        break
    seen.append((round(time.monotonic() - t0, 2), line.decode().rstrip("\n")))
    if line.startswith(b": keep-alive"):
        break
print(seen)
first = [t for t, l in seen if l == "retry: 1000"]
ka = [t for t, l in seen if l == ": keep-alive"]
ok = first and first[0] < 1 and ka and 9.5 <= ka[0] <= 11.5 and not any(l.startswith("data:") for _, l in seen)
sys.exit(0 if ok else 1)
PY
KA=$!
# event streams are limited (8 a client, an IPv4 address or an IPv6 /64; 48 in all), so that
# clients with two addresses cannot take every connection: the other requests are answered
"$WEB" --listen 127.0.0.1:0 --prefix streams_ --duration 40 2>"$T/streams.log" &
SPID=$!
sport=$(havweb_port "$T/streams.log" "$SPID")
"$PYTHON" - "$sport" >"$T/streams.out" 2>&1 <<'PY' &
import http.client, json, sys, time
port = int(sys.argv[1])
def stream(src):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=15, source_address=(src, 0))
    c.request("GET", "/api/events")
    r = c.getresponse()
    if r.status == 200:
        r.readline()  # "retry: 1000": the stream is open
    return c, r
def check(ok, what):
    print(("ok: " if ok else "FAIL: ") + what)
    if not ok:
        sys.exit(1)
held = []
for k in range(8):
    c, r = stream("127.0.0.2")
    check(r.status == 200, "stream %d of 127.0.0.2 opens" % (k + 1))
    held.append((c, r))
c, r = stream("127.0.0.2")
body = r.read().decode()
check(r.status == 503 and r.getheader("Retry-After") == "2" and
      json.loads(body)["error"] == "too many event streams open (at most 48, 8 per client)",
      "the 9th of one client: 503, Retry-After 2 (%d %s)" % (r.status, body.strip()))
c.close()
for a in range(3, 8):
    for k in range(8):
        c, r = stream("127.0.0.%d" % a)
        check(r.status == 200, "stream %d of 127.0.0.%d opens" % (k + 1, a))
        held.append((c, r))
c, r = stream("127.0.0.8")
check(r.status == 503, "the 49th stream, of a new client: 503")
c.close()
c = http.client.HTTPConnection("127.0.0.1", port, timeout=5, source_address=("127.0.0.9", 0))
c.request("GET", "/api/devices")
r = c.getresponse()
check(r.status == 200, "with 48 streams open, a request is answered (%d)" % r.status)
r.read()
# one stream closed by its client: its slot is free once havweb sees it gone (it looks each
# second; a failed keep-alive write alone would take 10 to 20 s)
c, r = held.pop()
r.close()
c.close()
t0 = time.monotonic()
while True:
    c, r = stream("127.0.0.8")
    if r.status == 200:
        break
    r.close()
    c.close()
    if time.monotonic() - t0 > 9:
        check(False, "a closed stream's slot comes back within 9 s")
    time.sleep(0.5)
print("48 streams held, 8 a client; the 9th of a client and the 49th refused with 503; "
      "a closed one's slot back after %.1f s" % (time.monotonic() - t0))
PY
STREAMS=$!
live=$("$CTL" echo exposure --device rig-1 --json --count 1 --timeout 5) || fail "havctl: no exposure"
echo "havctl: $live"
a8=$(jget "$live" 'o["a8"]')
day=$(jget "$live" 'o["day"]')
close_to "$a8" 0.1 10 || fail "rig-1's A(8) $a8 is not a number > 0"

"$FF" hostile "$day" 40 2>"$T/hostile.log" &
"$HAV_BIN/havreplay" --to-daemon --device-id rig-2 --speed 1 --loop "$T/a.wav" >/dev/null \
	2>"$T/s2.log" &

"$PYTHON" - "$port" "$a8" <<'PY' || fail "the HTTP checks failed"
import http.client, json, sys, time, urllib.request
port, a8 = int(sys.argv[1]), float(sys.argv[2])
base = "http://127.0.0.1:%d" % port
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
       "object-src 'none'; frame-ancestors 'none'; form-action 'self'; base-uri 'none'")
def req(method, path, body=None, host=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    c.request(method, path, body=body, headers={"Host": host} if host else {})
    r = c.getresponse()
    data = r.read()
    c.close()
    return r, data
def check(cond, what):
    if not cond:
        print("FAIL:", what)
        sys.exit(1)
    print("ok:", what)
def printable(data, what):
    bad = [b for b in data.rstrip(b"\n") if b < 0x20 or b > 0x7e]
    check(not bad, what + ": printable ASCII only (found %r)" % bytes(bad[:8]))

# /api/devices: rig-1 with the A(8) havctl read (within 1 %; rig-1's stream has ended)
doc = None
for _ in range(50):
    doc = json.loads(urllib.request.urlopen(base + "/api/devices", timeout=5).read())
    rows = {d["id"]: d for d in doc["devices"]}
    if "rig-1" in rows and rows["rig-1"]["a8"] is not None:
        break
    time.sleep(0.1)
check("rig-1" in rows, "/api/devices lists rig-1")
got = rows["rig-1"]["a8"]
check(abs(got / a8 - 1) <= 0.01, "rig-1's A(8) %.6g is havctl's %.6g within 1 %%" % (got, a8))
# (rig-1's source is known only if a status listed it while it streamed: not checked)

# /api/events: the first event within 1 s, events of rig-2 at most 10 a second
c = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
t0 = time.monotonic()
c.request("GET", "/api/events")
r = c.getresponse()
check(r.status == 200 and r.getheader("Content-Type") == "text/event-stream",
      "/api/events is an event stream")
check(r.getheader("Content-Security-Policy") == CSP, "/api/events carries the CSP")
first, n_rig2, t_first_rig2 = None, 0, None
while time.monotonic() - t0 < 4:
    line = r.readline()
    if not line:
        break
    if not line.startswith(b"data: "):
        continue
    ev = json.loads(line[6:])
    if first is None:
        first = time.monotonic() - t0
        check(ev["type"] in ("device", "operator", "alert"), "an event has a type: %r" % ev["type"])
    if ev["type"] == "device" and ev["device"]["id"] == "rig-2":
        n_rig2 += 1
        t_first_rig2 = t_first_rig2 or time.monotonic()
c.close()
check(first is not None and first < 1.0, "the first event within 1 s (%.3f s)" % (first or -1))
span = time.monotonic() - (t_first_rig2 or time.monotonic())
check(n_rig2 >= 5, "rig-2's live stream gives events (%d)" % n_rig2)
check(n_rig2 <= 10 * span + 2, "rig-2's events at most 10 a second (%d in %.2f s)" % (n_rig2, span))

# rig-2 streams: a daemon's status lists it, its source is stream (once a second)
src = None
for _ in range(40):
    rows = {d["id"]: d for d in json.loads(req("GET", "/api/devices")[1])["devices"]}
    src = rows.get("rig-2", {}).get("source")
    if src:
        break
    time.sleep(0.1)
check(src == "stream", "rig-2's source is stream (%r)" % src)

# the headers of every response
for path in ("/", "/operators", "/alerts", "/device?id=rig-1", "/static/app.js",
             "/static/app.css", "/api/devices", "/api/operators", "/api/alerts",
             "/api/device?id=rig-1", "/nope", "/static/../Makefile"):
    r, _ = req("GET", path)
    check(r.getheader("Content-Security-Policy") == CSP, path + ": CSP")
    check(r.getheader("X-Content-Type-Options") == "nosniff", path + ": nosniff")
    check(r.getheader("Referrer-Policy") == "no-referrer", path + ": no-referrer")
    if path.startswith("/api/"):
        check(r.getheader("Cache-Control") == "no-store", path + ": no-store")
types = {"/": "text/html; charset=utf-8", "/static/app.js": "text/javascript; charset=utf-8",
         "/static/app.css": "text/css; charset=utf-8", "/static/favicon.svg": "image/svg+xml",
         "/api/devices": "application/json"}
for path, want in types.items():
    r, data = req("GET", path)
    check(r.status == 200 and r.getheader("Content-Type") == want and data,
          "%s: 200 %s" % (path, want))
r, data = req("HEAD", "/")
check(r.status == 200 and not data, "HEAD / is 200 without a body")
# DNS rebinding: a page of another site whose name now resolves to 127.0.0.1 sends that name
for host in ("evil.example", "evil.example:%d" % port, "127.0.0.1.nip.io:%d" % port):
    for method, path in (("GET", "/"), ("GET", "/api/operators"), ("GET", "/api/events"),
                         ("POST", "/api/ack")):
        r, data = req(method, path, body=b"alert_id=x" if method == "POST" else None, host=host)
        check(r.status == 421 and b"Host: not a name of this server" in data,
              "%s %s with Host %s: 421 (%d)" % (method, path, host, r.status))
for host in ("localhost:%d" % port, "[::1]:%d" % port, "127.0.0.1"):
    r, _ = req("GET", "/api/devices", host=host)
    check(r.status == 200, "Host %s: 200" % host)
for path in ("/static/../Makefile", "/static/%2e%2e/Makefile", "/static/index.html",
             "/static/", "/static/app.js/", "/../Makefile", "/nope", "/api/nope"):
    r, _ = req("GET", path)
    check(r.status == 404, "%s is 404 (%d)" % (path, r.status))
for method in ("POST", "PUT", "DELETE", "PATCH"):
    r, _ = req(method, "/api/devices", body=b"x=1")
    check(r.status == 405 and r.getheader("Allow") == "GET, HEAD", method + " is 405 with Allow")
r, _ = req("POST", "/")
check(r.status == 405, "POST / is 405")

# one device: its trend, 404 for an unknown one, 400 without an id
r, data = req("GET", "/api/device?id=rig-1")
d = json.loads(data)
check(r.status == 200 and d["device"]["id"] == "rig-1" and len(d["ahv_trend"]) > 0,
      "/api/device?id=rig-1 has a trend (%d points)" % len(d["ahv_trend"]))
check(all(p[0] <= 0 and p[0] >= -120 for p in d["ahv_trend"]), "trend times within the last 120 s")
r, _ = req("GET", "/api/device?id=nobody")
check(r.status == 404, "an unknown device is 404")
r, _ = req("GET", "/api/device")
check(r.status == 400, "no id is 400")

# a rogue writer's strings (escape sequences, a newline, a bell, UTF-8): escaped in the JSON
HOSTILE = r"ev\x1b[2Jil\n\x07\xc3\xa9"
for _ in range(50):
    raw = {p: req("GET", p)[1] for p in ("/api/devices", "/api/operators", "/api/alerts")}
    docs = {p: json.loads(v) for p, v in raw.items()}
    if (any(d["id"] == HOSTILE for d in docs["/api/devices"]["devices"]) and
            docs["/api/operators"]["operators"] and docs["/api/alerts"]["alerts"]):
        break
    time.sleep(0.1)
for p, v in raw.items():
    printable(v, p)
check(any(d["id"] == HOSTILE for d in docs["/api/devices"]["devices"]),
      "the hostile device id is its escape")
dev = [d for d in docs["/api/devices"]["devices"] if d["id"] == HOSTILE][0]
check(dev["day"] == r"20\x1b[2J\nFORGED", "the hostile day is its escape (%r)" % dev["day"])
ops = [o for o in docs["/api/operators"]["operators"] if o["id"] == HOSTILE]
check(ops and ops[0]["status"] == r"\x1b[31mbad" and ops[0]["tools"][0]["device"] ==
      r"to\x1b]0;pwned\x07ol", "the hostile operator, status and tool are escaped")
al = [a for a in docs["/api/alerts"]["alerts"] if a["message"] == r"line one\nFORGED ROW\x1b[H"]
check(al and al[0]["id"] == "eav/" + HOSTILE + "/" + al[0]["day"], "the hostile alert is escaped")
r, data = req("GET", "/api/device?id=" + urllib.parse.quote(HOSTILE, safe=""))
check(r.status == 200 and json.loads(data)["device"]["id"] == HOSTILE,
      "/api/device finds the hostile device by its escape")
printable(data, "/api/device of the hostile device")
PY

wait "$KA" || fail "the quiet stream's keep-alive: $(cat "$T/ka.out")"
wait "$STREAMS" || fail "the event streams' limits: $(cat "$T/streams.out")"
echo "ok: event streams: $(tail -1 "$T/streams.out")"
kill -TERM "$SPID"
wait "$SPID" || fail "the streams' havweb did not exit 0"
echo "ok: a quiet event stream opens at once and keeps alive after 10 s: $(cat "$T/ka.out")"
kill -TERM "$QPID"
wait "$QPID" || fail "the quiet havweb did not exit 0"

# SIGTERM: exit 0 within 2 s, with its event streams open
"$PYTHON" -c 'import urllib.request,sys,time; r=urllib.request.urlopen(sys.argv[1]); time.sleep(30)' \
	"http://127.0.0.1:$port/api/events" 2>/dev/null &
SSE=$!
sleep 0.3
t0=$(date +%s%N)
kill -TERM "$WPID"
rc=0
wait "$WPID" || rc=$?
ms=$((($(date +%s%N) - t0) / 1000000))
[ "$rc" = 0 ] || fail "havweb exited $rc on SIGTERM: $(tail -5 "$T/web.log")"
[ "$ms" -le 2000 ] || fail "havweb took $ms ms to stop"
grep -q "^havweb: stopped$" "$T/web.log" || fail "no stop line: $(cat "$T/web.log")"
kill "$SSE" 2>/dev/null || true
echo "havweb stopped in $ms ms"
grep -v '^havweb: serving \|^havweb: stopped$' "$T/web.log" && fail "havweb logged more than expected"
stop_havd
echo ok
