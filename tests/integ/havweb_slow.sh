#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb against slow senders (an audit's slowloris): 64 connections from two loopback
# addresses (32 each, the per-address limit) that send a request's headers a byte every 2 s
# fill every connection; libmicrohttpd's idle timeout starts again at every byte, so they held
# it for ever. Now a connection that has sent no whole request within 10 s of its start (or of
# its last answer) is cut: every slow one ends within ~11 s, one line says so, and an ordinary
# request is answered again while the slow senders still try; the same with whole headers
# and a body a byte a second (the deadline is the whole request's); a slow client whose
# headers are whole within the deadline is answered.
PYTHON=/usr/bin/python3
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=webs_
WEB=$HAV_BIN/havweb
[ -x "$WEB" ] || fail "havweb not built"

printf '[http]\n' >"$T/web.conf"
"$WEB" --config "$T/web.conf" --listen 127.0.0.1:0 --duration 60 2>"$T/web.log" &
WPID=$!
port=$(havweb_port "$T/web.log" "$WPID")
echo "havweb on $port"

"$PYTHON" - "$port" <<'PY' || fail "slow senders (log: $(tail -5 "$T/web.log"))"
import socket, sys, threading, time, urllib.request
port = int(sys.argv[1])
def check(cond, what):
    if not cond:
        print("FAIL:", what)
        sys.exit(1)
    print("ok:", what)
def ordinary(timeout):
    try:
        with urllib.request.urlopen("http://127.0.0.1:%d/api/session" % port, timeout=timeout) as r:
            return r.status
    except Exception as e:
        return repr(e)
def flood(head, rest):
    """64 connections (32 from each of two addresses) send head, then rest a byte every 2 s
    until the server ends them; an ordinary request tried a second in; the seconds each
    lasted"""
    socks, ended = [], {}
    for src in ("127.0.0.2", "127.0.0.3"):
        for _ in range(32):
            s = socket.socket()
            s.bind((src, 0))
            s.connect(("127.0.0.1", port))
            s.sendall(head)
            socks.append(s)
    t0 = time.monotonic()
    def slow(i, s):
        for k in range(len(rest)):
            try:
                s.send(rest[k:k + 1])
            except OSError:
                break
            s.settimeout(2.0)
            try:
                if s.recv(1024) == b"":
                    break
            except socket.timeout:
                continue
            except OSError:
                break
        ended[i] = time.monotonic() - t0
    threads = [threading.Thread(target=slow, args=(i, s), daemon=True)
               for i, s in enumerate(socks)]
    for t in threads:
        t.start()
    time.sleep(1.0)
    during = ordinary(2)
    for t in threads:
        t.join(20)
    return during, ended
during, ended = flood(b"", b"GET /api/session HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + b"a" * 200)
print("while the 64 hold every connection, an ordinary request:", during)
check(during != 200, "the slow senders hold every connection (the attack is real here)")
check(len(ended) == 64, "every slow sender's connection ended (%d of 64)" % len(ended))
check(8.5 <= min(ended.values()) and max(ended.values()) <= 13.5,
      "cut 10 s after their start: %.1f..%.1f s" % (min(ended.values()), max(ended.values())))
st = ordinary(5)
check(st == 200, "an ordinary request answered again: %s" % st)
# the same with whole headers and a body sent a byte every 2 s: the deadline is the whole
# request's (a review: the headers alone met it, and the body held the connection)
during, ended = flood(b"POST /logout HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                      b"application/x-www-form-urlencoded\r\nContent-Length: 4000\r\n\r\n",
                      b"a" * 4000)
check(during != 200, "64 slow bodies hold every connection: %s" % during)
check(len(ended) == 64 and 8.5 <= min(ended.values()) and max(ended.values()) <= 13.5,
      "every slow body's connection cut at the deadline (%d of 64, %.1f..%.1f s)"
      % (len(ended), min(ended.values()) if ended else -1, max(ended.values()) if ended else -1))
st = ordinary(5)
check(st == 200, "an ordinary request answered again: %s" % st)
# a slow client whose headers are whole within the deadline is answered, not cut
s = socket.create_connection(("127.0.0.1", port))
for part in (b"GET /api/session HTTP/1.1\r\n", b"Host: 127.0.0.1\r\n", b"\r\n"):
    s.sendall(part)
    time.sleep(3)
s.settimeout(5)
data = s.recv(4096)
check(data.startswith(b"HTTP/1.1 200"), "headers whole after 6 s: answered (%r)" % data[:20])
s.close()
PY
grep -qE "^havweb: closed [0-9]+ connections? that sent no whole request within 10 s" "$T/web.log" ||
	fail "no line about the connections cut: $(cat "$T/web.log")"
kill -TERM "$WPID"
wait "$WPID" || fail "havweb exit $?"
echo "havweb_slow: ok"
