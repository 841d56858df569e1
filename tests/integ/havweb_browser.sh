#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havweb in a real browser (Debian's chromium, headless, through chromedriver and
# python3-selenium; tests/integ/havweb_browser.py) against a real havd and havfleet on loopback
# DDS: the fleet page shows the A(8) havctl reads, a live update reaches the cell within 1 s
# without a re-render, the page recovers by itself after havweb is killed and restarted;
# the operators, alerts and device pages show what the domain holds; a rogue writer's HTML
# markup is shown as text and runs nothing; a viewer logged in has no Acknowledge button and
# a forged fetch of /api/ack from the page is 403; a supervisor acknowledges alice's EAV
# alert with the button (keyboard), the page says havfleet confirmed it and the row shows
# "acknowledged by sup"; with havfleet gone an acknowledgement ends in the page's timeout
# message; 50 devices at 10 Hz (fleetfeed devices) update their rows in place; the history page
# shows alice's days (one sealed by havfleet seal) with the record store's A(8); no CSP
# violation or script error; screenshots of every page into $BUILD/screenshots/. The browser
# reaches no network but 127.0.0.1.
PYTHON=/usr/bin/python3 # Debian's, with python3-selenium
. "$(dirname "$0")/havd_common.bash"
export HAV_TOPIC_PREFIX=webb_
WEB=$HAV_BIN/havweb
CTL=$HAV_BIN/havctl
FF=$PWD/$BUILD/tests/fleetfeed
for p in chromium chromedriver; do
	command -v "$p" >/dev/null || fail "$p is not installed (scripts/deps.sh installs chromium chromium-driver)"
done
"$PYTHON" -c 'import selenium' 2>/dev/null || fail "python3-selenium is not installed (scripts/deps.sh)"
[ -x "$WEB" ] && [ -x "$FF" ] || fail "havweb or fleetfeed not built"

browser_cleanup() {
	local f
	for f in "$T/web.pid" "$T/stream.pid" "$T/feed.pid"; do
		[ -s "$f" ] && kill -9 "$(cat "$f")" 2>/dev/null
	done
	hav_cleanup
}
trap 'browser_cleanup || true' EXIT

"$HAV_BIN/havsim" run --scenario steady --seed 4 --duration 4 --out "$T/a.wav" >/dev/null
printf '[daemon]\nsim = off\n[operators]\ntrigger = always\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
printf '[store]\nenabled = true\npath = %s\n' "$T/records.db" >"$T/fleet.conf"
"$HAV_BIN/havfleet" --config "$T/fleet.conf" --duration 150 2>"$T/fleet.log" &
echo $! >"$T/fleet.pid"
# alice's day: rig-1 (a fixed recording, ended), then drill-x's partials over the EAV
"$HAV_BIN/havreplay" --to-daemon --device-id rig-1 --operator alice --speed 0 "$T/a.wav" \
	>/dev/null 2>"$T/s1.log" || fail "stream rig-1: $(cat "$T/s1.log")"
for _ in $(seq 100); do
	grep -q "(rig-1) detached after" "$T/havd.log" && break
	sleep 0.05
done
grep -q "(rig-1) detached after" "$T/havd.log" || fail "havd did not take rig-1's stream"
live=$("$CTL" echo exposure --device rig-1 --json --count 1 --timeout 5) || fail "havctl: no exposure"
echo "havctl: $live"
a8=$(jget "$live" 'o["a8"]')
day=$(jget "$live" 'o["day"]')
# (from a file, not a pipe: a pipeline's job is its first process, which hav_cleanup would
# kill instead of fleetfeed)
yday=$("$PYTHON" -c 'import datetime,sys; print(datetime.date.fromisoformat(sys.argv[1]) - datetime.timedelta(days=1))' "$day")
{
	echo "drill-x alice $day 8.0 7200 0 0 1"
	echo "drill-y alice $yday 4.0 3600 0 0 0"
	echo "drill-z bob $day 8.0 7200 0 0 1"
} >"$T/pub.in"
"$FF" pub 100 <"$T/pub.in" 2>"$T/pub.log" &

# yesterday in the record store, sealed; today live
for _ in $(seq 100); do
	n=$("$PYTHON" -c 'import sqlite3,sys; print(sqlite3.connect("file:"+sys.argv[1]+"?mode=ro", uri=True).execute("SELECT count(*) FROM operator_day WHERE day = ?", (sys.argv[2],)).fetchone()[0])' "$T/records.db" "$yday" 2>/dev/null) || n=0
	[ "$n" = 1 ] && break
	sleep 0.1
done
[ "$n" = 1 ] || fail "yesterday's day not in the store: $(tail -n 3 "$T/fleet.log")"
"$HAV_BIN/havfleet" seal --day "$yday" --config "$T/fleet.conf" >"$T/seal.out" || fail "seal: $(cat "$T/seal.out")"

# a rogue writer's device and alert whose strings are HTML markup with script in it
"$FF" html 100 2>"$T/html.log" &

# a supervisor and a viewer (havweb passwd), the user file in havweb's config
printf 'sup-pass\n' | "$WEB" passwd --users "$T/web.users" sup supervisor >/dev/null
printf 'vic-pass\n' | "$WEB" passwd --users "$T/web.users" vic viewer >/dev/null
printf '[http]\nusers = %s\n[store]\npath = %s\n' "$T/web.users" "$T/records.db" >"$T/web.conf"
"$WEB" --config "$T/web.conf" --listen 127.0.0.1:0 --duration 100 2>"$T/web.log" &
echo $! >"$T/web.pid"
port=$(havweb_port "$T/web.log" "$(cat "$T/web.pid")")
echo "havweb on port $port"

mkdir -p "$T/shots" "$T/tmp"
rc=0
TMPDIR=$T/tmp "$PYTHON" tests/integ/havweb_browser.py --port "$port" --a8 "$a8" --tmp "$T" \
	--havweb "$WEB" --havreplay "$HAV_BIN/havreplay" --recording "$T/a.wav" \
	--config "$T/web.conf" --sup sup:sup-pass --viewer vic:vic-pass --fleetfeed "$FF" \
	--db "$T/records.db" --fleet-pid "$(cat "$T/fleet.pid")" || rc=$?
mkdir -p "$BUILD/screenshots"
cp "$T"/shots/*.png "$BUILD/screenshots/" 2>/dev/null || true
ls "$BUILD"/screenshots/*.png 2>/dev/null | sed 's/^/screenshot: /'
[ "$rc" = 0 ] || fail "the browser checks failed (havweb log: $(tail -5 "$T/web.log"))"
echo ok
