#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Every systemd unit in systemd/: `systemd-analyze verify` is clean (no warning) and the offline
# security exposure level is at most 2.5. A template unit (NAME@.service) is verified as an
# instance of itself (NAME@test.service), which is how systemd loads it. Skipped (exit 77) where
# systemd-analyze is not installed.
. "$(dirname "$0")/havd_common.bash"
command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze is not installed"; exit 77; }
# The units' Documentation= names man pages: verify resolves them in the tree's own pages.
for m in man/*.[1-8]; do mkdir -p "$T/man/man${m##*.}" && cp "$m" "$T/man/man${m##*.}/"; done
export MANPATH=$T/man
n=0
for u in systemd/*.service; do
	name=$(basename "$u")
	case $name in *@.service) name=${name%@.service}@test.service ;; esac
	prog=$(sed -n 's|^ExecStart=/usr/local/bin/\([a-z]*\).*|\1|p' "$u")
	[ -n "$prog" ] && [ -x "$HAV_BIN/$prog" ] || fail "$u: ExecStart names no program built here"
	mkdir -p "$T/u$n"
	sed "s|/usr/local/bin/$prog|$HAV_BIN/$prog|" "$u" >"$T/u$n/$name"
	systemd-analyze verify "$T/u$n/$name" >"$T/verify" 2>&1 || fail "$u: verify: $(cat "$T/verify")"
	[ ! -s "$T/verify" ] || fail "$u: verify warnings: $(cat "$T/verify")"
	level=$(systemd-analyze security --offline=true "$T/u$n/$name" 2>/dev/null |
		sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p')
	echo "$name: security exposure level $level (threshold 2.5)"
	[ -n "$level" ] || fail "$u: systemd-analyze security printed no exposure level"
	"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= 2.5 else 1)' "$level" ||
		fail "$u: exposure $level > 2.5"
	n=$((n + 1))
done
[ "$n" -ge 2 ] || fail "only $n units found in systemd/"
echo ok
