#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb's users and actions (issue #17) against a real havd and havfleet on loopback DDS:
# `havweb passwd` writes the user file (0600, a line replaced in place); a group-writable user
# file, a symlink, a bad line, another host without TLS exit 2 with one line; anonymous and
# viewer POST /api/ack are 403, a supervisor without the CSRF token 403, with it 200 once
# havfleet confirms (its state and ack_by in the answer), and havfleet's alert (read from
# DDS with havctl) turns acknowledged by that user; a wrong password is 401 after a delay
# and logged without the password; a bad alert id or device is 400 naming the field; over
# https (a test CA, 127.0.0.2) the same works, the cookie is Secure, Strict-Transport-Security
# is sent, only TLS 1.3 and 1.2's AEAD suites are offered, an idle session expires (403) and a
# busy one ends at its lifetime; a TLS key others may read exits 2.
PYTHON=/usr/bin/python3
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=weba_
WEB=$HAV_BIN/havweb
CTL=$HAV_BIN/havctl
FF=$PWD/$BUILD/tests/fleetfeed
[ -x "$WEB" ] && [ -x "$FF" ] || fail "havweb or fleetfeed not built"
command -v openssl >/dev/null || fail "openssl is not installed (scripts/deps.sh)"

expect2() { # expect2 WHAT PATTERN ARGS...
	local what=$1 pat=$2 rc=0
	shift 2
	"$WEB" "$@" </dev/null >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = 2 ] || fail "$what: exit $rc, expected 2 ($(cat "$T/err"))"
	[ "$(wc -l <"$T/err")" = 1 ] || fail "$what: not one line: $(cat "$T/err")"
	grep -Eq -- "$pat" "$T/err" || fail "$what: /$pat/ not in: $(cat "$T/err")"
	echo "ok: $what: $(cat "$T/err")"
}

# --- havweb passwd: the user file ---
U=$T/web.users
printf 'wrong-sup\n' | "$WEB" passwd --users "$U" sup supervisor >/dev/null || fail "passwd sup"
printf 'vic-pass\n' | "$WEB" passwd --users "$U" vic viewer >/dev/null || fail "passwd vic"
out=$(printf 'sup-pass\n' | "$WEB" passwd --users "$U" sup supervisor) || fail "passwd sup again"
[ "$out" = "$U: replaced sup (supervisor)" ] || fail "passwd: $out"
[ "$(stat -c %a "$U")" = 600 ] || fail "the user file is $(stat -c %a "$U"), not 600"
[ "$(wc -l <"$U")" = 2 ] || fail "the user file: $(cat "$U")"
grep -Eq '^sup supervisor \$argon2id\$' "$U" && grep -Eq '^vic viewer \$argon2id\$' "$U" ||
	fail "the user file's lines: $(cat "$U")"
grep -q 'pass' "$U" && fail "a password in the user file"
[ -e "$U.tmp" ] && fail "passwd left $U.tmp"
echo "ok: havweb passwd adds and replaces, mode 600, argon2id"
expect2 "passwd: bad role" "^havweb: passwd: ROLE: \"admin\" is neither viewer nor supervisor" \
	passwd --users "$T/x.users" bob admin
printf '\n' >"$T/empty.in"
rc=0
"$WEB" passwd --users "$T/x.users" bob viewer <"$T/empty.in" 2>"$T/err" || rc=$?
[ "$rc" = 2 ] && grep -q "password: expected" "$T/err" || fail "passwd: empty password: $rc"
[ -e "$T/x.users" ] && fail "a refused passwd wrote the file"

# --- the user file refused like a state file; another host only with TLS and users ---
cp "$U" "$T/gw.users"
chmod 0620 "$T/gw.users"
printf '[http]\nusers = %s\n' "$T/gw.users" >"$T/gw.conf"
expect2 "group-writable users" "^havweb: users $T/gw\.users: writable by its group \(mode 0620\)" \
	--config "$T/gw.conf" --check-config
ln -s "$U" "$T/link.users"
printf '[http]\nusers = %s\n' "$T/link.users" >"$T/ln.conf"
expect2 "symlinked users" "^havweb: users $T/link\.users: a symbolic link, not a regular file" \
	--config "$T/ln.conf" --check-config
mkfifo "$T/fifo.users"
printf '[http]\nusers = %s\n' "$T/fifo.users" >"$T/ff.conf"
expect2 "a FIFO as users" "^havweb: users $T/fifo\.users: a FIFO" --config "$T/ff.conf" --check-config
{ cat "$U"; echo "eve owner \$argon2id\$x"; } >"$T/bad.users"
chmod 0600 "$T/bad.users"
printf '[http]\nusers = %s\n' "$T/bad.users" >"$T/bad.conf"
expect2 "bad role line" "^havweb: users $T/bad\.users:3: role: \"owner\" is neither" \
	--config "$T/bad.conf" --check-config
printf 'ann viewer nothash\n' >"$T/bad2.users"
chmod 0600 "$T/bad2.users"
printf '[http]\nusers = %s\n' "$T/bad2.users" >"$T/bad2.conf"
expect2 "bad hash line" "^havweb: users $T/bad2\.users:1: hash: not an argon2id" \
	--config "$T/bad2.conf" --check-config
printf '[http]\nusers = %s\nlisten = 10.1.2.3:8470\n' "$U" >"$T/nt.conf"
expect2 "another host without TLS" "^havweb: $T/nt\.conf:3: listen: \"10\.1\.2\.3:8470\" is not a loopback address: havweb serves other hosts only with TLS and a user file" \
	--config "$T/nt.conf"
printf '[http]\nusers = %s\n' "$U" >"$T/u.conf"
expect2 "--listen another host without TLS" "^havweb: --listen: \"0\.0\.0\.0:8470\" is not a loopback" \
	--config "$T/u.conf" --listen 0.0.0.0:8470

# --- test certificates: a CA and a server certificate for 127.0.0.2 ---
openssl req -x509 -newkey ed25519 -nodes -keyout "$T/ca.key" -out "$T/ca.pem" -days 2 \
	-subj "/CN=havweb test CA" -addext basicConstraints=critical,CA:TRUE \
	-addext keyUsage=critical,keyCertSign 2>"$T/ssl.log" || fail "openssl CA: $(cat "$T/ssl.log")"
openssl req -newkey ed25519 -nodes -keyout "$T/srv.key" -out "$T/srv.csr" \
	-subj "/CN=127.0.0.2" 2>>"$T/ssl.log" || fail "openssl csr"
printf 'subjectAltName=IP:127.0.0.2\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n' \
	>"$T/srv.ext"
openssl x509 -req -in "$T/srv.csr" -CA "$T/ca.pem" -CAkey "$T/ca.key" -CAcreateserial \
	-out "$T/srv.pem" -days 2 -extfile "$T/srv.ext" 2>>"$T/ssl.log" || fail "openssl sign"
printf '[http]\nusers = %s\ntls_cert = %s\ntls_key = /nonexistent.key\n' "$U" "$T/srv.pem" \
	>"$T/nokey.conf"
expect2 "a missing TLS key" "^havweb: tls_key /nonexistent\.key: No such file" --config "$T/nokey.conf"
cp "$T/srv.key" "$T/open.key" && chmod 0640 "$T/open.key"
printf '[http]\nusers = %s\ntls_cert = %s\ntls_key = %s\n' "$U" "$T/srv.pem" "$T/open.key" \
	>"$T/openkey.conf"
expect2 "a TLS key its group may read" \
	"^havweb: tls_key $T/open\.key: the private key is open to others \(mode 0640; chmod 600" \
	--config "$T/openkey.conf"

# --- havd, havfleet and alice's day over the EAV: an EAV alert ---
"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 4 --out "$T/a.wav" >/dev/null
printf '[daemon]\nsim = off\n[operators]\ntrigger = always\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
"$HAV_BIN/havfleet" --duration 100 2>"$T/fleet.log" &
day=$(date -u +%F)
"$HAV_BIN/havreplay" --to-daemon --device-id rig-1 --operator alice --speed 0 "$T/a.wav" \
	>/dev/null 2>"$T/s1.log" || fail "stream rig-1: $(cat "$T/s1.log")"
live=$("$CTL" echo exposure --device rig-1 --json --count 1 --timeout 5) || fail "havctl: no exposure"
day=$(jget "$live" 'o["day"]')
echo "drill-x alice $day 8.0 7200 0 0 1" >"$T/pub.in"
"$FF" pub 100 <"$T/pub.in" 2>"$T/pub.log" &
alert=""
for _ in $(seq 40); do
	"$CTL" echo alert --json --timeout 1 >"$T/alerts.json" 2>/dev/null || true
	alert=$("$PYTHON" -c '
import json, sys
for l in open(sys.argv[1]):
    o = json.loads(l)
    if o["operator_id"] == "alice" and o["kind"].endswith("eav") and o["state"] == "raised":
        print(o["alert_id"]); break' "$T/alerts.json")
	[ -n "$alert" ] && break
done
[ -n "$alert" ] || fail "no raised EAV alert of alice: $(cat "$T/alerts.json") $(tail -5 "$T/fleet.log")"
echo "alice's EAV alert: $alert"

printf 'tim-pass\n' | "$WEB" passwd --users "$U" tim viewer >/dev/null || fail "passwd tim"
printf '[http]\nusers = %s\nmax_sessions = 16\n' "$U" >"$T/web.conf"
"$WEB" --config "$T/web.conf" --listen 127.0.0.1:0 --duration 80 2>"$T/web.log" &
port=$(havweb_port "$T/web.log" "" http 127.0.0.1)
# https on 127.0.0.2 (loopback, but the TLS path), sessions idle out after 3 s and end 9 s
# after their login however busy
printf '[http]\nusers = %s\ntls_cert = %s\ntls_key = %s\nsession_minutes = 0.05\nsession_max_hours = 0.0025\nlisten = 127.0.0.2:0\n' \
	"$U" "$T/srv.pem" "$T/srv.key" >"$T/tls.conf"
"$WEB" --config "$T/tls.conf" --duration 80 2>"$T/tls.log" &
tport=$(havweb_port "$T/tls.log" "" https 127.0.0.2)
echo "havweb on http $port, https $tport"
# the cipher suites: TLS 1.2 with AEAD and ECDHE only (no CBC with SHA-1 MACs), TLS 1.3; no 1.1
tls_try() { echo | timeout 10 openssl s_client -connect "127.0.0.2:$tport" -CAfile "$T/ca.pem" "$@" 2>&1; }
for c in ECDHE-ECDSA-AES128-SHA ECDHE-ECDSA-AES256-SHA ECDHE-ECDSA-AES128-SHA256; do
	tls_try -tls1_2 -cipher "$c" | grep -q "Cipher is (NONE)" || fail "TLS 1.2 $c accepted"
done
tls_try -tls1_3 -groups ffdhe2048 | grep -q "Cipher is (NONE)" || fail "TLS 1.3 with a finite-field DH group accepted"
tls_try -tls1_3 -groups X25519 | grep -q "Server Temp Key: X25519" || fail "TLS 1.3 over X25519 refused"
tls_try -tls1_2 -cipher ECDHE-ECDSA-AES128-GCM-SHA256 | grep -q "Cipher is ECDHE-ECDSA-AES128-GCM-SHA256" ||
	fail "TLS 1.2 with AES-128-GCM refused: $(tls_try -tls1_2 -cipher ECDHE-ECDSA-AES128-GCM-SHA256 | tail -3)"
tls_try -tls1_3 | grep -q "New, TLSv1.3, Cipher is TLS_AES_256_GCM_SHA384" || fail "TLS 1.3 not AES-256-GCM first"
# an RSA certificate: ECDHE-RSA served, a SHA-1 signature refused
openssl req -x509 -newkey rsa:2048 -nodes -keyout "$T/rsa.key" -out "$T/rsa.pem" -days 2 \
	-subj "/CN=127.0.0.3" 2>>"$T/ssl.log" || fail "openssl rsa"
printf '[http]\ntls_cert = %s\ntls_key = %s\nlisten = 127.0.0.3:0\n' "$T/rsa.pem" "$T/rsa.key" >"$T/rsa.conf"
"$WEB" --config "$T/rsa.conf" --duration 20 2>"$T/rsa.log" &
RSA=$!
rport=$(havweb_port "$T/rsa.log" "$RSA" https 127.0.0.3)
rsa_try() { echo | timeout 10 openssl s_client -connect "127.0.0.3:$rport" "$@" 2>&1; }
rsa_try -tls1_2 -cipher ECDHE-RSA-AES128-GCM-SHA256 | grep -q "Cipher is ECDHE-RSA-AES128-GCM-SHA256" ||
	fail "TLS 1.2 ECDHE-RSA refused with an RSA certificate"
rsa_try -tls1_2 -sigalgs RSA+SHA1 -cipher 'ECDHE-RSA-AES128-GCM-SHA256:@SECLEVEL=0' |
	grep -q "Cipher is (NONE)" || fail "a SHA-1 signature accepted"
# TLS 1.1 and 1.0 (with an RSA certificate, which they can use, unlike Ed25519; and OpenSSL's
# own default level lowered, which refuses them too: so that only havweb can refuse)
for v in -tls1_1 -tls1; do
	rsa_try "$v" -cipher 'DEFAULT:@SECLEVEL=0' | grep -q "Cipher is (NONE)" || fail "TLS $v accepted"
done
kill -TERM "$RSA"
wait "$RSA" || fail "havweb (RSA) exit $?"
echo "ok: TLS 1.3 and 1.2 with ECDHE and AEAD only (CBC suites, FFDHE groups, SHA-1 signatures and TLS 1.1 refused)"

"$PYTHON" - "$port" "$tport" "$T/ca.pem" "$alert" "$CTL" <<'PY' || fail "the HTTP checks failed (log: $(tail -5 "$T/web.log"))"
import http.cookiejar, json, ssl, subprocess, sys, time, urllib.error, urllib.parse, urllib.request
port, tport, ca, alert, ctl = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
def check(cond, what):
    if not cond:
        print("FAIL:", what)
        sys.exit(1)
    print("ok:", what)
class Client:
    def __init__(self, base, ctx=None):
        self.base, self.jar = base, http.cookiejar.CookieJar()
        hs = [urllib.request.HTTPCookieProcessor(self.jar)]
        if ctx:
            hs.append(urllib.request.HTTPSHandler(context=ctx))
        self.op = urllib.request.build_opener(*hs)
    def req(self, method, path, form=None, headers=None):
        data = urllib.parse.urlencode(form).encode() if form is not None else None
        if method == "POST" and data is None:
            data = b""
        r = urllib.request.Request(self.base + path, data=data, method=method,
                                   headers=headers or {})
        try:
            with self.op.open(r, timeout=10) as resp:
                body = resp.read()
                if resp.headers.get_content_type() != "application/json":
                    return resp.status, resp.headers, body
                return resp.status, resp.headers, json.loads(body)
        except urllib.error.HTTPError as e:
            body = e.read()
            try:
                return e.code, e.headers, json.loads(body)
            except ValueError:
                return e.code, e.headers, body
    def login(self, user, pw):
        return self.req("POST", "/login", {"user": user, "password": pw})
def alert_state():
    out = subprocess.run([ctl, "echo", "alert", "--json", "--timeout", "1"], capture_output=True,
                         text=True).stdout
    for l in out.splitlines():
        o = json.loads(l)
        if o["alert_id"] == alert:
            return o
    return None

base = "http://127.0.0.1:%d" % port
anon = Client(base)
st, _, d = anon.req("GET", "/api/session")
check(st == 200 and d["user"] is None and d["role"] == "anonymous" and d["logins"],
      "anonymous /api/session: %r" % d)
st, _, d = anon.req("POST", "/api/ack", {"alert_id": alert})
check(st == 403, "anonymous POST /api/ack is 403 (%d %r)" % (st, d))
st, h, _ = anon.req("GET", "/api/ack")
check(st == 405 and h["Allow"] == "POST", "GET /api/ack is 405, Allow: POST")
st, _, body = anon.req("GET", "/login")
check(st == 200 and b'action="/login"' in body and b"<script>" not in body,
      "the login page: a form, no inline script")

# a wrong password: 401 after the delay, logged without the password
t0 = time.monotonic()
st, _, d = anon.login("sup", "guess-Xq7")
dt = time.monotonic() - t0
check(st == 401 and dt >= 0.9, "a wrong password is 401 after %.2f s" % dt)
check(not anon.jar, "no cookie after a failed login")
st, _, _ = anon.login("nobody", "guess-Xq7")
check(st == 401, "an unknown user is 401")

# guesses in parallel against one name wait for one another: after a failure the name waits
# 1, 2, 4 ... s before its password is checked again (429), an unknown name the same; the
# right password is refused within the wait and taken after it
import concurrent.futures
t0 = time.monotonic()
with concurrent.futures.ThreadPoolExecutor(12) as ex:
    codes = list(ex.map(lambda i: Client(base).login("tim", "guess-%d" % i)[0], range(12)))
# one checked (a straggler arriving after the first failure's 1-s wait may be the second)
check(1 <= codes.count(401) <= 2 and set(codes) <= {401, 429},
      "12 guesses of tim at once: %d checked, the others 429 (%.1f s)" % (codes.count(401),
                                                                         time.monotonic() - t0))
time.sleep(1.2)
st, _, _ = Client(base).login("tim", "guess-again")  # the second failure: 2 s, 1 s of it slept
check(st == 401, "a guess after the wait is checked: %d" % st)
st, _, d = Client(base).login("tim", "tim-pass")
check(st == 429 and "too many failed logins of this name: try again in" in d["error"],
      "the right password within the wait: 429 (%r)" % d)
with concurrent.futures.ThreadPoolExecutor(6) as ex:
    codes = list(ex.map(lambda i: Client(base).login("nobody-%d" % (i % 2), "g%d" % i)[0], range(6)))
check(codes.count(429) >= 2 and codes.count(401) <= 4, "an unknown name waits the same: %r" % codes)
# names no user can have are no logins and not counted: 300 of 48 characters (one more than
# a name may have: each took an entry it never gave back, and 256 of them blocked every
# login) and an empty one
for i in range(300):
    st, _, d = Client(base).login("n%047d" % i, "x")
    if st != 400:
        break
check(st == 400 and "not a user name" in d["error"], "a 48-character name: 400 (%d %r)" % (st, d))
st, _, d = Client(base).login("", "x")
check(st == 400, "an empty name: 400 (%d)" % st)
time.sleep(1.5)
st, _, d = Client(base).login("tim", "tim-pass")
check(st == 200 and d["user"] == "tim", "the right password after the wait (%d %r)" % (st, d))

# a login forged from another site's page (its Origin) is refused, the right one is not
st, _, d = anon.req("POST", "/login", {"user": "vic", "password": "vic-pass"},
                    {"Origin": "http://evil.example"})
check(st == 403 and not anon.jar, "a login from another origin is 403 (%d %r)" % (st, d))
st, _, d = anon.req("POST", "/login", {"user": "vic", "password": "vic-pass"},
                    {"Origin": "http://127.0.0.1:%d" % (port + 1)})
check(st == 403, "nor from another port of this host")
viewer = Client(base)
st, h, d = viewer.req("POST", "/login", {"user": "vic", "password": "vic-pass"},
                      {"Origin": base})
check(st == 200 and d["role"] == "viewer", "vic logs in as a viewer")
st, _, d = viewer.req("POST", "/api/ack", {"alert_id": alert}, {"X-CSRF-Token": d["csrf"]})
check(st == 403 and "viewer" in d["error"], "a viewer's POST /api/ack with CSRF is 403 (%r)" % d)

sup = Client(base)
st, h, d = sup.login("sup", "sup-pass")
check(st == 200 and d["user"] == "sup" and d["role"] == "supervisor", "sup logs in: %r" % d)
ck = h["Set-Cookie"]
check("HttpOnly" in ck and "SameSite=Strict" in ck and "Path=/" in ck and "Secure" not in ck,
      "the cookie is HttpOnly, SameSite=Strict, Path=/ (not Secure over http): %s" % ck)
check(len(ck.split(";")[0].split("=")[1]) == 64, "the token is 256 bits in hex")
st, _, s = sup.req("GET", "/api/session")
check(st == 200 and s["user"] == "sup" and s["role"] == "supervisor" and s["csrf"] == d["csrf"],
      "/api/session names sup and gives the CSRF token")
csrf = s["csrf"]
st, _, d = sup.req("POST", "/api/ack", {"alert_id": alert})
check(st == 403 and "CSRF" in d["error"], "a supervisor without the CSRF token is 403")
bad = csrf[:-1] + ("0" if csrf[-1] != "0" else "1")
st, _, _ = sup.req("POST", "/api/ack", {"alert_id": alert}, {"X-CSRF-Token": bad})
check(st == 403, "a wrong CSRF token is 403")
check(alert_state()["state"] == "raised", "the alert is still raised")
st, _, d = sup.req("POST", "/api/ack", {"alert_id": "a b"}, {"X-CSRF-Token": csrf})
check(st == 400 and d["error"].startswith("alert_id:"), "a bad alert id is 400 naming alert_id")
st, _, d = sup.req("POST", "/api/reset", {"device": "rig 1"}, {"X-CSRF-Token": csrf})
check(st == 400 and d["error"].startswith("device:"), "a bad device is 400 naming device")
st, _, d = sup.req("POST", "/api/assign", {"device": "rig-1", "operator": "a\nb"},
                   {"X-CSRF-Token": csrf})
check(st == 400 and d["error"].startswith("operator:"), "a bad operator is 400 naming operator")
st, _, d = sup.req("POST", "/api/mode", {"device": "rig-1", "mode": "fast"},
                   {"X-CSRF-Token": csrf})
check(st == 400 and d["error"].startswith("mode:"), "a bad mode is 400 naming mode")
# the token as a form field works too
st, _, d = sup.req("POST", "/api/ack", {"alert_id": alert, "csrf": csrf})
check(st == 200 and d["sender"] == "sup" and d["state"] == "acknowledged" and
      d["ack_by"] == "sup", "a supervisor with the CSRF token acks, havfleet confirms: 200 %r" % d)
a = None
for _ in range(20):
    a = alert_state()
    if a and a["state"] == "acknowledged":
        break
check(a and a["state"] == "acknowledged" and a["ack_by"] == "sup",
      "havfleet's alert is acknowledged by sup (%r)" % ((a["state"], a["ack_by"]) if a else None,))
st, _, d = sup.req("GET", "/api/alerts")
got = [x for x in d["alerts"] if x["id"] == alert]
check(got and got[0]["ack_by"] == "sup", "/api/alerts shows ack_by sup")
# logout: needs the token, then the session is gone
st, _, _ = sup.req("POST", "/logout")
check(st == 403, "logout without the CSRF token is 403")
st, _, _ = sup.req("POST", "/logout", headers={"X-CSRF-Token": csrf})
check(st == 200, "logout")
st, _, d = sup.req("POST", "/api/ack", {"alert_id": alert}, {"X-CSRF-Token": csrf})
check(st == 403, "after logout the old cookie and token are 403")

# the session table ([http] max_sessions = 16 here): a viewer who logs in again and again
# ends only their own sessions once it is full, never a supervisor's
sup2 = Client(base)
st, _, _ = sup2.login("sup", "sup-pass")
check(st == 200, "sup logs in again")
vics = []
t0 = time.monotonic()
for i in range(20):
    v = Client(base)
    st, _, _ = v.login("vic", "vic-pass")
    if st != 200:
        break
    vics.append(v)
check(len(vics) == 20, "20 logins of vic (%d), %.1f s" % (len(vics), time.monotonic() - t0))
st, _, d = sup2.req("GET", "/api/session")
check(d["user"] == "sup", "the supervisor's session outlives a viewer's 20 logins (%r)" % d["user"])
st, _, d = vics[-1].req("GET", "/api/session")
check(d["user"] == "vic", "the newest of vic's sessions holds")
st, _, d = vics[0].req("GET", "/api/session")
check(d["user"] is None, "the oldest of vic's sessions ended to make room")

# a form over 4 KiB: a declared one is 413 before its body is read; one streamed without a
# size is cut off at 4 KiB (the connection closed), not read to its end
import socket
st, _, d = anon.req("POST", "/login", {"user": "vic", "password": "x" * 5000})
check(st == 413 and "too large" in d["error"], "a 5 kB form is 413 (%d)" % st)
sk = socket.create_connection(("127.0.0.1", port), timeout=5)
sk.sendall(b"POST /login HTTP/1.1\r\nHost: 127.0.0.1\r\nTransfer-Encoding: chunked\r\n"
           b"Content-Type: application/x-www-form-urlencoded\r\n\r\n")
t0, closed = time.monotonic(), False
try:
    for _ in range(2000):  # 16 MB if it were all read
        sk.sendall(b"2000\r\n" + b"a" * 0x2000 + b"\r\n")
except (BrokenPipeError, ConnectionResetError):
    closed = True
if not closed:
    try:
        closed = sk.recv(1) == b""
    except (ConnectionResetError, socket.timeout):
        closed = True
sk.close()
check(closed and time.monotonic() - t0 < 5,
      "a streamed form past 4 KiB: the connection closed after %.2f s" % (time.monotonic() - t0))

# https on 127.0.0.2 with the test CA
ctx = ssl.create_default_context(cafile=ca)
tb = "https://127.0.0.2:%d" % tport
t = Client(tb, ctx)
st, h, d = t.req("GET", "/api/session")
check(st == 200 and d["role"] == "anonymous", "https: /api/session")
check(h["Strict-Transport-Security"] == "max-age=31536000", "https: Strict-Transport-Security")
st, h, d = anon.req("GET", "/api/session")
check("Strict-Transport-Security" not in h, "http: no Strict-Transport-Security")
st, h, d = t.login("sup", "sup-pass")
check(st == 200 and "Secure" in h["Set-Cookie"], "https: login, the cookie is Secure")
csrf = d["csrf"]
st, _, d = t.req("POST", "/api/reset", {"device": "rig-1"}, {"X-CSRF-Token": csrf})
check(st == 200 and d["action"] == "reset", "https: a reset sent by sup: %d %r" % (st, d))
time.sleep(3.5)
st, _, d = t.req("POST", "/api/ack", {"alert_id": alert}, {"X-CSRF-Token": csrf})
check(st in (401, 403), "https: an idle session expired after 3 s: %d" % st)
st, _, d = t.req("GET", "/api/session")
check(d["user"] is None, "https: the expired session is anonymous")
# a busy session still ends session_max_hours (9 s) after its login
st, _, d = t.login("sup", "sup-pass")
t0 = time.monotonic()
st, _, d = t.req("GET", "/api/session")
check(d["user"] == "sup" and 8 <= d["ends_in_s"] <= 9, "https: a new session ends in %r s" % d.get("ends_in_s"))
last_in = None
while time.monotonic() - t0 < 12:
    time.sleep(0.5)
    st, _, d = t.req("GET", "/api/session")
    if d["user"] is None:
        break
    last_in = time.monotonic() - t0
# (its login came before t0: nothing is in after 9 s; a request every ~0.5 s is in after 8)
check(d["user"] is None and last_in is not None and 8 <= last_in <= 9,
      "https: a session used every 0.5 s (idle 3 s) ended at its lifetime: last in at %s s"
      % last_in)
try:
    urllib.request.urlopen("https://127.0.0.2:%d/" % tport, timeout=5)
    check(False, "https without the CA accepted")
except urllib.error.URLError as e:
    check("CERTIFICATE_VERIFY_FAILED" in str(e), "https without the test CA fails verification")
PY
# --- [http] read = logged_in (the default on another host than loopback): an anonymous client
# reads nothing; a page goes to the login, the API is 401, a stream ends with its session ---
printf '[http]\nread = logged_in\n' >"$T/ro-nousers.conf"
expect2 "read = logged_in without users" "^havweb: \[http\] read = logged_in: no one could read without a user file" \
	--config "$T/ro-nousers.conf"
printf '[http]\nusers = %s\ntls_cert = %s\ntls_key = %s\nlisten = 10.1.2.3:8470\n' "$U" "$T/srv.pem" \
	"$T/srv.key" >"$T/remote.conf"
"$WEB" --config "$T/remote.conf" --check >"$T/remote.out" 2>&1 || fail "--check: $(cat "$T/remote.out")"
grep -qx "http.read = logged_in" "$T/remote.out" || fail "another host is not read = logged_in: $(cat "$T/remote.out")"
"$WEB" --config "$T/tls.conf" --check | grep -qx "http.read = anyone" || fail "loopback is not read = anyone"
printf '[http]\nusers = %s\nread = logged_in\nsession_minutes = 0.05\n' "$U" >"$T/ro.conf"
"$WEB" --config "$T/ro.conf" --listen 127.0.0.1:0 --duration 60 2>"$T/ro.log" &
rport=$(havweb_port "$T/ro.log" "" http 127.0.0.1)
grep -q "read by logged-in users only" "$T/ro.log" || fail "the serving line: $(cat "$T/ro.log")"
"$PYTHON" - "$rport" <<'PY' || fail "read = logged_in (log: $(tail -5 "$T/ro.log"))"
import http.client, http.cookiejar, json, sys, time, urllib.error, urllib.parse, urllib.request
port = int(sys.argv[1])
base = "http://127.0.0.1:%d" % port
def check(cond, what):
    if not cond:
        print("FAIL:", what)
        sys.exit(1)
    print("ok:", what)
def get(path, cookie=None, method="GET"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request(method, path, headers={"Cookie": cookie} if cookie else {})
    r = c.getresponse()
    return r.status, r.getheader("Location"), r.read()
for path in ("/api/devices", "/api/operators", "/api/alerts", "/api/device?id=rig-1",
             "/api/history?operator=alice", "/api/history.csv?operator=alice",
             "/api/history.pdf?operator=alice", "/api/events"):
    st, _, body = get(path)
    check(st == 401 and json.loads(body)["error"] == "log in to read ([http] read = logged_in)",
          "anonymous %s: 401 (%d %r)" % (path, st, body[:60]))
st, _, _ = get("/api/events", method="HEAD")
check(st == 401, "anonymous HEAD /api/events: 401")
for path in ("/", "/operators", "/alerts", "/device?id=rig-1", "/history"):
    st, loc, _ = get(path)
    check(st == 303 and loc == "/login", "anonymous %s: 303 to /login (%d %r)" % (path, st, loc))
for path in ("/login", "/static/app.js", "/static/login.js", "/static/app.css"):
    st, _, _ = get(path)
    check(st == 200, "anonymous %s: 200 (the login needs it)" % path)
st, _, body = get("/api/session")
d = json.loads(body)
check(st == 200 and d["user"] is None and d["read"] == "logged_in", "/api/session: %r" % d)
# tim (a viewer) logs in: he reads
c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
c.request("POST", "/login", urllib.parse.urlencode({"user": "tim", "password": "tim-pass"}),
          {"Content-Type": "application/x-www-form-urlencoded"})
r = c.getresponse()
r.read()
check(r.status == 200, "tim logs in (%d)" % r.status)
cookie = r.getheader("Set-Cookie").split(";")[0]
st, _, body = get("/api/devices", cookie)
check(st == 200 and "devices" in json.loads(body), "tim reads /api/devices")
st, _, _ = get("/", cookie)
check(st == 200, "tim gets the fleet page")
# his event stream lives in his session: it ends when the session idles out (3 s)
sc = http.client.HTTPConnection("127.0.0.1", port, timeout=20)
sc.request("GET", "/api/events", headers={"Cookie": cookie})
sr = sc.getresponse()
check(sr.status == 200 and sr.readline().startswith(b"retry:"), "tim's event stream opens")
t0 = time.monotonic()
while sr.readline():
    if time.monotonic() - t0 > 15:
        break
dt = time.monotonic() - t0
# (idle from the stream's own request; havweb looks each second)
check(2.9 <= dt <= 4.5, "the stream ended with the session, idle 3 s, after %.1f s" % dt)
st, _, _ = get("/api/devices", cookie)
check(st == 401, "the ended session reads nothing: %d" % st)
PY

grep -q "login refused for \"sup\" from 127.0.0.1" "$T/web.log" || fail "no line of the failed login"
grep -q "guess-Xq7" "$T/web.log" "$T/tls.log" && fail "a password in the log"
grep -q "login sup (supervisor) from 127.0.0.1" "$T/web.log" || fail "no line of the login"
grep -q "ack $alert by sup from 127.0.0.1: acknowledged by havfleet" "$T/web.log" || fail "no line of the ack: $(cat "$T/web.log")"
grep -q "reset rig-1 by sup from 127.0.0.[0-9]*: sent" "$T/tls.log" || fail "no line of the reset: $(cat "$T/tls.log")"
grep -q "command reset-exposure for rig-1 from participant [0-9a-f]* (no identity), sender \"sup\"" \
	"$T/havd.log" || fail "havd does not log the sender: $(grep command "$T/havd.log")"
echo ok
