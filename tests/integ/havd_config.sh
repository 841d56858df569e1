#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havd.conf that is no configuration file (found by a review): a directory, a FIFO, a device,
# a link to a FIFO, a NUL byte, a continuation line, a key given twice each exit 2 with one
# line naming the file (a link to a regular file is followed), and so does a refused
# $HAV_TOPIC_PREFIX or $HAV_STATE_DIR
# (a directory was "configuration ok", a FIFO hung); on SIGHUP the same is one logged line and
# the running configuration kept, a FIFO never waited on (it would freeze the main loop).
. "$(dirname "$0")/havd_common.bash"

# expect2 NAME PATTERN FILE: havd --check-config on FILE exits 2 with one line matching PATTERN
expect2() {
	local rc=0 t0 ms
	t0=$(date +%s%N)
	timeout 10 "$HAV_BIN/havd" --config "$3" --check-config >"$T/out" 2>"$T/err" || rc=$?
	ms=$((($(date +%s%N) - t0) / 1000000))
	[ "$rc" -eq 2 ] || fail "$1: exit $rc (expected 2) after $ms ms: $(cat "$T/out" "$T/err")"
	[ "$(wc -l <"$T/err")" -eq 1 ] || fail "$1: not one line: $(cat "$T/err")"
	grep -qF -- "havd: $2" "$T/err" || fail "$1: $(cat "$T/err") (expected havd: $2)"
	echo "$1: $(cat "$T/err")"
}

mkdir "$T/dir.conf"
expect2 "directory" "$T/dir.conf: a directory, not a regular file" "$T/dir.conf"
mkfifo "$T/fifo.conf"
expect2 "FIFO" "$T/fifo.conf: a FIFO, not a regular file" "$T/fifo.conf"
expect2 "device" "/dev/null: a character device, not a regular file" /dev/null
printf '[daemon]\nsim = off\n' >"$T/good.conf"
ln -s "$T/good.conf" "$T/link.conf"
"$HAV_BIN/havd" --config "$T/link.conf" --check-config >/dev/null 2>&1 || fail "a link to a good file"
ln -s "$T/fifo.conf" "$T/flink.conf"
expect2 "a link to a FIFO" "$T/flink.conf: a FIFO, not a regular file" "$T/flink.conf"
printf '[absorber]\nmode = adaptive\0junk\n' >"$T/nul.conf"
expect2 "NUL byte" "$T/nul.conf:2: a NUL byte in the line" "$T/nul.conf"
printf '[daemon]\ndevice_id = abc\n  def\n' >"$T/cont.conf"
expect2 "continuation" "$T/cont.conf:3: a continuation line" "$T/cont.conf"
"$HAV_BIN/havd" --config "$T/good.conf" --check-config >/dev/null || fail "good.conf refused"
# a key given twice: the second would have overridden the first a reader checked
printf '[daemon]\nsim = off\n[absorber]\nmode = adaptive\n[daemon]\nsim = force\n' >"$T/twice.conf"
expect2 "a key given twice" "$T/twice.conf:6: [daemon] sim: given again (first at line 2)" "$T/twice.conf"
# an environment variable havd's key refuses: an error, not the default (the production
# topics, /var/lib/havd's dose)
HAV_TOPIC_PREFIX='bad-prefix' expect2 "a bad \$HAV_TOPIC_PREFIX" '$HAV_TOPIC_PREFIX: topic_prefix: "bad-prefix" is not' "$T/good.conf"
HAV_STATE_DIR="$(printf '/x%.0s' $(seq 300))" expect2 "a bad \$HAV_STATE_DIR" '$HAV_STATE_DIR: state_dir: ' "$T/good.conf"
# ... but one the file or an option overrides is not used: no error (the precedence)
printf '[daemon]\nsim = off\n[dds]\ntopic_prefix = site2_\n' >"$T/prefix.conf"
HAV_TOPIC_PREFIX='bad-prefix' "$HAV_BIN/havd" --config "$T/prefix.conf" --check-config >/dev/null ||
	fail "a bad \$HAV_TOPIC_PREFIX the file overrides refused"
HAV_STATE_DIR="$(printf '/x%.0s' $(seq 300))" "$HAV_BIN/havd" --config "$T/good.conf" --state-dir "$T" \
	--check-config >/dev/null || fail "a bad \$HAV_STATE_DIR --state-dir overrides refused"

# --- SIGHUP: a bad file is one line, the running configuration kept, the main loop not held
printf '[daemon]\nsim = off\nlog_level = info\n' >"$T/havd.conf"
start_havd --config "$T/havd.conf"
# hup N PATTERN: after a SIGHUP, the log holds N lines matching PATTERN within 5 s
hup() {
	kill -HUP "$DPID"
	for _ in $(seq 100); do
		[ "$(grep -cF -- "$2" "$T/havd.log")" -ge "$1" ] && break
		sleep 0.05
	done
	[ "$(grep -cF -- "$2" "$T/havd.log")" -eq "$1" ] || fail "SIGHUP: want $1 x \"$2\""
	kill -0 "$DPID" 2>/dev/null || fail "havd died on SIGHUP"
}
rm "$T/havd.conf"
mkfifo "$T/havd.conf"
hup 1 "SIGHUP: $T/havd.conf: a FIFO, not a regular file (keeping the running configuration)"
rm "$T/havd.conf"
printf '[daemon]\nlog_level = debug\n  sim = force\n' >"$T/havd.conf"
hup 1 "SIGHUP: $T/havd.conf:3: a continuation line"
rm "$T/havd.conf"
mkdir "$T/havd.conf"
hup 1 "SIGHUP: $T/havd.conf: a directory, not a regular file"
rmdir "$T/havd.conf"
# the main loop still answers: a good file reloads
printf '[daemon]\nsim = off\nlog_level = info\n' >"$T/havd.conf"
hup 1 "SIGHUP: reloaded"
[ "$(grep -c "keeping the running configuration" "$T/havd.log")" -eq 3 ] ||
	fail "not one line per bad reload"
stop_havd
echo ok
