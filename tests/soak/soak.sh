#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The soak (`make soak`, not in make check): havd for SOAK_SECONDS (3600) under
#   - SOAK_PRODUCERS (16) producers at SOAK_FS (10000) Hz, each streaming runs of 3..30 s, a
#     quarter of them crashing (_exit) part way, coming back after 0..3 s;
#   - hostile connections to producer.sock: garbage hellos, connect-and-close, and (SOAK_SILENT,
#     1) connections that stay silent for 0.5..3 s;
#   - command floods: set mode / set pressure for the real devices, and (SOAK_BOGUS, 1)
#     reset-exposure and set mode for bogus ids (never a reset of a real device, which would
#     zero its dose);
#   - kill -9 of havd every SOAK_KILL_MIN..SOAK_KILL_MAX s (120..240; 0 = never), restarted at once;
#   - (SOAK_DISKFULL, 1; root only) a state directory on an 8 MiB tmpfs of a mount namespace of
#     its own, filled to ENOSPC for 20 s every SOAK_FILL_MIN..SOAK_FILL_MAX s (150..300),
#     then emptied.
# At the end every producer stops, havd stops (SIGTERM, exit 0), starts again, and each device
# streams 2 s more and is read while it stays attached. Asserts:
#   - every device's counted exposure time equals what it streamed, less at most 1 s for each
#     crash it lived through (its own, or a kill -9 of havd while it streamed) and 1 s more,
#     never more than it streamed (+0.1 s); its a_hv within 3 % of the sine's;
#   - havd's file descriptors never more than with no client + 2 per producer + 32, its RSS
#     never more than 16 MiB above its value 20 s into the same run (the producers attached);
#   - no start of havd reports a torn or corrupt journal or state file.
# Prints one summary line per device and the figures; exit 0 pass, 1 fail, 77 skip.
set -u
if [ "${SOAK_DISKFULL:-1}" = 1 ] && [ -z "${SOAK_IN_NS:-}" ] && [ "$(id -u)" = 0 ] &&
	command -v unshare > /dev/null; then
	exec unshare -m --propagation private env SOAK_IN_NS=1 bash "$0" "$@"
fi
export HAV_DDS_TAG="soak-$$-$(date +%s%N)"
. "$(dirname "$0")/../integ/havd_common.bash"
set +e
# the tmpfs first, then what havd_common.bash cleans
trap 'touch "$T/stop" 2>/dev/null; hav_cleanup_soak' EXIT
hav_cleanup_soak() {
	[ -n "$DPID" ] && kill -9 "$DPID" 2>/dev/null
	jobs -p | xargs -r kill -9 2>/dev/null
	wait 2>/dev/null
	mountpoint -q "$T/state" && umount "$T/state"
	hav_cleanup
}
SECONDS_TOTAL=${SOAK_SECONDS:-3600}
NPROD=${SOAK_PRODUCERS:-16}
FS=${SOAK_FS:-10000}
KMIN=${SOAK_KILL_MIN:-120} KMAX=${SOAK_KILL_MAX:-240}
SILENT=${SOAK_SILENT:-1}
BOGUS=${SOAK_BOGUS:-1}
FMIN=${SOAK_FILL_MIN:-150} FMAX=${SOAK_FILL_MAX:-300}
DISKFULL=0
[ -n "${SOAK_IN_NS:-}" ] && DISKFULL=1
[ -x "$FEED" ] || { echo "SKIP: $FEED not built (make all)"; exit 77; }
C="$HAV_BIN/havctl"
mkdir -p "$T/state" "$T/run" "$T/feeds" "$T/marks"
if [ "$DISKFULL" = 1 ]; then
	mount -t tmpfs -o size=8m,mode=0755 soak-state "$T/state" || { echo "FAIL: tmpfs"; exit 1; }
fi
echo "soak: ${SECONDS_TOTAL} s, $NPROD producers at $FS Hz, kill -9 every ${KMIN}..${KMAX} s," \
	"silent connections $SILENT, disk full $DISKFULL"
t_end=$(($(date +%s) + SECONDS_TOTAL))
STOP=$T/stop
rnd() { echo $(($1 + RANDOM % ($2 - $1 + 1))); }

# --- havd, watched: fds and RSS sampled every 2 s; the log of each start checked ---
starts=0 kills=0 fd_max=0 rss_over=0 fd_fail=""
fd_idle=""
havd_up() {
	start_havd
	starts=$((starts + 1))
	t_start=$(date +%s)
	rss0=""
}
sample() {
	local fds rss prod
	[ -n "$DPID" ] && [ -d "/proc/$DPID" ] || return 0
	fds=$(ls "/proc/$DPID/fd" 2>/dev/null | wc -l)
	rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$DPID/status" 2>/dev/null)
	[ -n "$rss" ] || return 0
	# the baseline once the producers are back (20 s into the run): attaching them is not growth
	[ -n "$rss0" ] || [ $(($(date +%s) - t_start)) -lt 20 ] || rss0=$rss
	[ "$fds" -gt "$fd_max" ] && fd_max=$fds
	if [ "$fds" -gt $((fd_idle + 2 * NPROD + 32)) ]; then
		fd_fail="$fd_fail $fds"
	fi
	if [ -n "$rss0" ] && [ $((rss - rss0)) -gt 16384 ]; then
		rss_over=$((rss - rss0))
	fi
	[ -z "$rss0" ] || echo "$(date +%s) $DPID $fds $rss $rss0" >> "$T/samples"
}

havd_up
sleep 1
fd_idle=$(ls "/proc/$DPID/fd" | wc -l)
echo "havd: $fd_idle fds with no client"

# --- producers: one loop each; every run logs a line "streamed SECONDS" or "crash SECONDS" ---
producer() {
	local i=$1 dev=soak-$1 amp=$((2 + $1 % 5)) f=$((40 + 10 * ($1 % 12))) n=0
	while [ ! -e "$STOP" ]; do
		n=$((n + 1))
		local secs crash=-1 out=$T/feeds/$dev.$n
		secs=$(rnd 3 30)
		[ $((RANDOM % 4)) = 0 ] && crash=$(rnd 1 $((secs - 1)))
		if [ "$crash" -ge 0 ]; then
			"$FEED" --device "$dev" --fs "$FS" --seconds "$secs" --sine "$amp:$f" \
				--crash-after "$crash" > "$out.json" 2> "$out.err"
		else
			"$FEED" --device "$dev" --fs "$FS" --seconds "$secs" --sine "$amp:$f" \
				> "$out.json" 2> "$out.err"
		fi
		echo "$(date +%s.%N) $n $crash" >> "$T/feeds/$dev.runs"
		sleep "0.$(rnd 0 9)$(rnd 0 9)"
		[ $((RANDOM % 3)) = 0 ] && sleep "$(rnd 0 3)"
	done
}
load=()
for i in $(seq 1 "$NPROD"); do producer "$i" & load+=($!); done

# --- hostile connections ---
hostile() {
	SOCK=$HAV_RUNTIME_DIR/producer.sock STOP=$STOP SILENT=$SILENT "$PYTHON" - <<'EOF'
import os, random, socket, time
sock, stop, silent = os.environ["SOCK"], os.environ["STOP"], os.environ["SILENT"] == "1"
n = {"garbage": 0, "close": 0, "silent": 0, "refused": 0}
while not os.path.exists(stop):
    kind = random.choice(["garbage", "close"] + (["silent"] if silent else []))
    try:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        s.settimeout(3)
        s.connect(sock)
        if kind == "garbage":
            s.send(os.urandom(random.choice([1, 16, 64, 4096])))
            try:
                s.recv(512)
            except OSError:
                pass
        elif kind == "silent":
            time.sleep(random.uniform(0.5, 3))
        s.close()
        n[kind] += 1
    except OSError:
        n["refused"] += 1
        time.sleep(0.2)
    time.sleep(random.uniform(0, 0.3))
print("hostile:", " ".join("%s %d" % kv for kv in n.items()))
EOF
}
hostile > "$T/hostile.out" 2>&1 &
load+=($!)

# --- command floods (never a reset of a real device) ---
flood() {
	local k=0 modes=(off passive adaptive manual)
	while [ ! -e "$STOP" ]; do
		k=$((k + 1))
		case $((RANDOM % (BOGUS == 1 ? 4 : 2))) in
		0) "$C" --device "soak-$(rnd 1 "$NPROD")" set mode "${modes[RANDOM % 4]}" --timeout 2 ;;
		1) "$C" --device "soak-$(rnd 1 "$NPROD")" set pressure "$(rnd 0 45000)" --timeout 2 ;;
		2) "$C" --device "bogus-$RANDOM$RANDOM" reset-exposure --timeout 1 ;;
		3) "$C" --device "bogus-$RANDOM" set mode adaptive --timeout 1 ;;
		esac > /dev/null 2>&1
	done
	echo "flood: $k commands"
}
flood > "$T/flood1.out" 2>&1 &
load+=($!)
flood > "$T/flood2.out" 2>&1 &
load+=($!)

# --- the disk that fills and empties ---
fills=0
diskfull() {
	local n=0
	while [ ! -e "$STOP" ]; do
		local w
		w=$(rnd "$FMIN" "$FMAX")
		while [ "$w" -gt 0 ] && [ ! -e "$STOP" ]; do sleep 1; w=$((w - 1)); done
		[ -e "$STOP" ] && break
		dd if=/dev/zero of="$HAV_STATE_DIR/fill" bs=64k 2> /dev/null
		n=$((n + 1))
		echo "$(date +%s) full" >> "$T/marks/disk"
		sleep 20
		rm -f "$HAV_STATE_DIR/fill"
		echo "$(date +%s) empty" >> "$T/marks/disk"
	done
	echo "disk: filled $n times"
}
if [ "$DISKFULL" = 1 ]; then
	diskfull > "$T/disk.out" 2>&1 &
	load+=($!)
fi

# --- the main loop: samples, and kill -9 of havd ---
next_kill=0
[ "$KMIN" -gt 0 ] && next_kill=$(($(date +%s) + $(rnd "$KMIN" "$KMAX")))
while [ "$(date +%s)" -lt "$t_end" ]; do
	sleep 2
	if [ -n "$DPID" ] && ! kill -0 "$DPID" 2>/dev/null; then
		fail "havd died by itself (start $starts)"
	fi
	sample
	if [ "$next_kill" -gt 0 ] && [ "$(date +%s)" -ge "$next_kill" ]; then
		kill -9 "$DPID"; wait "$DPID" 2>/dev/null; DPID=""
		kills=$((kills + 1))
		echo "$(date +%s.%N)" >> "$T/marks/kills"
		echo "kill -9 #$kills at $(($(date +%s) - t_end + SECONDS_TOTAL)) s"
		havd_up
		next_kill=$(($(date +%s) + $(rnd "$KMIN" "$KMAX")))
	fi
done

# --- the end: stop everything, restart havd cleanly, read every device ---
touch "$STOP"
echo "stopping the load"
# the load only (havd is a job too)
for j in "${load[@]}"; do wait "$j"; done
rm -f "$HAV_STATE_DIR/fill"
cat "$T/hostile.out" "$T/flood1.out" "$T/flood2.out" "$T/disk.out" 2>/dev/null
sample
stop_havd
havd_up
fin=()
for i in $(seq 1 "$NPROD"); do
	"$FEED" --device "soak-$i" --fs "$FS" --seconds 2 --sine "$((2 + i % 5)):$((40 + 10 * (i % 12)))" \
		--hold 4 > "$T/feeds/final.$i.json" 2> "$T/feeds/final.$i.err" &
	fin+=($!)
done
sleep 4.5
for i in $(seq 1 "$NPROD"); do
	"$C" echo exposure --device "soak-$i" --json --count 1 --timeout 5 > "$T/final.$i" 2>&1 &
	fin+=($!)
done
for j in "${fin[@]}"; do wait "$j"; done
stop_havd

# --- the figures ---
fail_n=0
if grep -E -i 'torn|corrupt' "$T/havd.log" > "$T/torn.all"; then
	echo "FAIL: havd reported a torn or corrupt state file:"; head -n 5 "$T/torn.all"
	fail_n=$((fail_n + 1))
fi
printf '%-8s %6s %6s %7s %9s %9s %8s %8s\n' device runs crash lived streamed counted ahv want
for i in $(seq 1 "$NPROD"); do
	dev=soak-$i
	x=$(tail -n 1 "$T/final.$i")
	want=$("$FEED" --expect --sine "$((2 + i % 5)):$((40 + 10 * (i % 12)))")
	res=$(FS=$FS DEV=$dev FEEDS=$T/feeds KILLS=$T/marks/kills X="$x" WANT="$want" "$PYTHON" - <<'EOF'
import json, os
fs, dev, feeds = float(os.environ["FS"]), os.environ["DEV"], os.environ["FEEDS"]
kf = os.environ["KILLS"]
kills = [float(l) for l in open(kf)] if os.path.exists(kf) else []
streamed, crashes, lived, runs = 0.0, 0, set(), 0

def run(base):
    """(seconds streamed, crashed, duration) of one run of havfeed, from its output."""
    err = open(base + ".err").read() if os.path.exists(base + ".err") else ""
    lines = [l for l in open(base + ".json") if l.startswith("{")] \
        if os.path.exists(base + ".json") else []
    if "crashing on purpose" in err:
        return None, True, None
    if not lines:
        return 0.0, False, 0.0  # never attached (havd was restarting): nothing streamed
    o = json.loads(lines[-1])
    return o["written"] / fs, False, o["seconds"]

runs_f = f"{feeds}/{dev}.runs"
for l in open(runs_f) if os.path.exists(runs_f) else []:
    t_end, n, crash_after = float(l.split()[0]), l.split()[1], int(l.split()[2])
    runs += 1
    sec, crashed, dur = run(f"{feeds}/{dev}.{n}")
    if crashed:
        # it wrote in real time up to its crash
        streamed += crash_after
        crashes += 1
        dur = crash_after
    else:
        streamed += sec
    # a kill -9 of havd while it streamed, or within 1 s after (the dose not yet flushed)
    lived |= {k for k in kills if t_end - dur - 1 <= k <= t_end + 1}
sec, _, _ = run(f"{feeds}/final.{dev[5:]}")
streamed += sec
x = json.loads(os.environ["X"]) if os.environ["X"].startswith("{") else None
counted = x["exposure_time_s"] if x else float("nan")
ahv = x["ahv"] if x else float("nan")
want = float(os.environ["WANT"])
lived = len(lived)
ok = x is not None and streamed - counted <= crashes + lived + 1.0 and counted <= streamed + 0.1 \
    and abs(ahv / want - 1) <= 0.03
print("%d %d %d %.1f %.1f %.4f %.4f %s" % (runs, crashes, lived, streamed, counted, ahv, want,
                                           "ok" if ok else "FAIL"))
EOF
)
	printf '%-8s %6s %6s %7s %9s %9s %8s %8s %s\n' "$dev" $res
	case $res in *FAIL) fail_n=$((fail_n + 1)) ;; esac
done
echo "havd: $starts starts, $kills kill -9, fds: $fd_idle idle, $fd_max at most" \
	"(bound $((fd_idle + 2 * NPROD + 32))), RSS $(awk '{print $5; exit}' "$T/samples") kB, its growth" \
	"within a run at most $(awk 'BEGIN{m=0} {d=$4-$5; if(d>m) m=d} END{print m}' "$T/samples") kB" \
	"(bound 16384)"
[ -z "$fd_fail" ] || { echo "FAIL: fds over the bound:$fd_fail"; fail_n=$((fail_n + 1)); }
[ "$rss_over" -eq 0 ] || { echo "FAIL: RSS grew $rss_over kB in one run"; fail_n=$((fail_n + 1)); }
[ -s "$T/samples" ] || { echo "FAIL: no RSS sample 20 s into a run"; fail_n=$((fail_n + 1)); }
[ "$fail_n" -eq 0 ] || { echo "soak: FAILED ($fail_n)"; exit 1; }
echo "soak: ok"
