#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb's connections per client: at most 32 at once from one client, an IPv4 address or an
# IPv6 /64 (an audit: libmicrohttpd's own limit counts whole addresses, and an IPv6 host holds
# a /64 of them, so one host could take every connection). IPv4 on loopback: 40 connections
# from 127.0.0.2, 32 held and 8 closed at once, a request from 127.0.0.3 answered meanwhile,
# one line in the log. IPv6 in a network namespace of this test's own (lo only, addresses of
# the benchmarking prefix 2001:2::/48 inside it, removed at the end): 40 connections from two
# addresses of one /64, 32 held in all; one from another /64 and one from ::1 answered.
# SKIP (77) after the IPv4 part where a namespace cannot be made.
PYTHON=/usr/bin/python3
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=webc_
WEB=$HAV_BIN/havweb
[ -x "$WEB" ] || fail "havweb not built"
NS=hav-webc-$$
trap 'ip netns del "$NS" 2>/dev/null || true; hav_cleanup' EXIT

# flood ADDR PORT SOURCES... : 40 connections spread over SOURCES send nothing; after 1 s the
# number the server closed and the number it holds, then a request from the last source given
# as OTHER= answered or not; exit 1 unless 32 are held, 8 closed and OTHER answered
flood() {
	"$PYTHON" - "$@" <<'PY'
import socket, sys, time, http.client
addr, port, other, srcs = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:]
fam = socket.AF_INET6 if ":" in addr else socket.AF_INET
socks = []
for i in range(40):
    s = socket.socket(fam)
    s.bind((srcs[i % len(srcs)], 0))
    s.connect((addr, port))
    socks.append(s)
def closed_now():
    n = 0
    for s in socks:
        s.settimeout(0.01)
        try:
            n += s.recv(1) == b""
        except socket.timeout:
            pass
        except OSError:
            n += 1
    return n
# every connection accepted (held or closed) by then: until 8 are closed, at most 5 s (a
# loaded machine), and still 8 half a second later
t0 = time.monotonic()
while closed_now() < 8 and time.monotonic() - t0 < 5:
    time.sleep(0.2)
time.sleep(0.5)
closed = closed_now()
held = len(socks) - closed
class Conn(http.client.HTTPConnection):
    def connect(self):
        self.sock = socket.socket(fam)
        self.sock.settimeout(5)
        self.sock.bind((other, 0))
        self.sock.connect((addr, port))
host = "[%s]" % addr if fam == socket.AF_INET6 else addr
c = Conn(addr, port, timeout=5)
c.request("GET", "/api/session", headers={"Host": "%s:%d" % (host, port)})
st = c.getresponse().status
print("40 connections from %s: %d held, %d closed; a request from %s: %d"
      % (" ".join(srcs), held, closed, other, st))
for s in socks:
    s.close()
sys.exit(0 if held == 32 and closed == 8 and st == 200 else 1)
PY
}

"$WEB" --listen 127.0.0.1:0 --duration 30 2>"$T/web4.log" &
W4=$!
port=$(havweb_port "$T/web4.log" "$W4")
flood 127.0.0.1 "$port" 127.0.0.3 127.0.0.2 || fail "IPv4: $(tail -3 "$T/web4.log")"
grep -q "^havweb: refused a connection from 127.0.0.2: its client (an address) holds 32 already" \
	"$T/web4.log" || fail "IPv4: no line of the refusal: $(cat "$T/web4.log")"
kill -TERM "$W4"
wait "$W4" || fail "havweb exit $?"
echo "ok: IPv4: 32 connections of one address held, the rest refused, another address answered"

[ "$(id -u)" = 0 ] || { echo "SKIP: the IPv6 part needs root for a network namespace"; exit 77; }
command -v ip >/dev/null || { echo "SKIP: no ip(8)"; exit 77; }
ip netns add "$NS" 2>/dev/null || { echo "SKIP: cannot make a network namespace here"; exit 77; }
ip -n "$NS" link set lo up || fail "lo up in $NS"
for a in 2001:2::10 2001:2::11 2001:2:0:1::10; do
	ip -n "$NS" -6 addr add "$a/128" dev lo nodad || fail "address $a in $NS"
done
ip netns exec "$NS" "$WEB" --listen '[::1]:0' --duration 30 2>"$T/web6.log" &
W6=$!
port=$(havweb_port "$T/web6.log" "$W6" http '\[::1\]')
ip netns exec "$NS" bash -c "$(declare -f flood); PYTHON=$PYTHON flood ::1 $port 2001:2:0:1::10 2001:2::10 2001:2::11" ||
	fail "IPv6: $(tail -3 "$T/web6.log")"
grep -q "^havweb: refused a connection from 2001:2::1[01]: its client (an IPv6 /64) holds 32 already" \
	"$T/web6.log" || fail "IPv6: no line of the refusal: $(cat "$T/web6.log")"
ip netns exec "$NS" bash -c "$(declare -f flood); PYTHON=$PYTHON flood ::1 $port ::1 2001:2::10" ||
	fail "IPv6: ::1 not answered: $(tail -3 "$T/web6.log")"
kill -TERM "$W6"
wait "$W6" || fail "havweb exit $?"
ip netns del "$NS"
echo "ok: IPv6: 32 connections of one /64 held over two of its addresses, another /64 and ::1 answered"
echo "havweb_clients: ok"
