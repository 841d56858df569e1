#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Who may produce, with a real havd and real producers: a user in havd's group only through a
# supplementary group (systemd's SupplementaryGroups=, usermod -aG) is let in (SO_PEERGROUPS),
# a stranger is refused with a line naming pid, uid and gid, even when socket_mode lets anyone
# connect. And bad_frames counts frames: a stream whose every frame has all three axes beyond
# the ABI's range adds one per frame, not three.
. "$(dirname "$0")/havd_common.bash"

[ "$(id -u)" = 0 ] || { echo "SKIP: needs root to run producers as another user"; exit 77; }
command -v setpriv >/dev/null || { echo "SKIP: setpriv (util-linux) missing"; exit 77; }
chmod 0755 "$T"
mkdir -m 0755 "$HAV_RUNTIME_DIR"
printf "[daemon]\nsim = off\n[ingest]\nsocket_mode = 0666\n" >"$T/havd.conf"
start_havd --config "$T/havd.conf"
gid=$(id -g)
# uid/gid 65534 with havd's group as a supplementary one
setpriv --reuid=65534 --regid=65534 --groups="$gid" "$FEED" --device grp-1 --seconds 1 \
	>"$T/grp.json" 2>&1 || fail "a member of havd's group (supplementary) was refused: $(cat "$T/grp.json")"
grep -q "uid 65534 attached: device grp-1" "$T/havd.log" || fail "no attach line for grp-1"
# the same user without the group: refused by havd's check (the socket is 0666)
if setpriv --reuid=65534 --regid=65534 --clear-groups "$FEED" --device stranger-1 --seconds 1 \
	>"$T/stranger.txt" 2>&1; then
	fail "a stranger was let in: $(cat "$T/stranger.txt")"
fi
cat "$T/stranger.txt"
grep -q "uid 65534 gid 65534 may not produce" "$T/havd.log" || fail "no refusal line for the stranger"
grep -q "uid 65534 gid 65534 may not produce" "$T/stranger.txt" || fail "the producer was not told why"
# bad_frames: 10000 frames, each with x, y and z beyond HAV_SHM_ABS_MAX but those at a zero of
# the sine (the first); counting samples would give about 30000
"$FEED" --device big-1 --seconds 1 --sine 1e30:80 >"$T/big.json" 2>&1 || fail "big-1: $(cat "$T/big.json")"
frames=$(jget "$(tail -n 1 "$T/big.json")" 'o["frames"]')
sleep 1.2
st=$("$HAV_BIN/havctl" status --json --timeout 5)
echo "$st"
bf=$(jget "$st" 'o["bad_frames"]')
[ "$bf" -le "$frames" ] && [ "$bf" -ge $((frames - 2)) ] || fail "bad_frames $bf for $frames frames"
stop_havd
echo ok
