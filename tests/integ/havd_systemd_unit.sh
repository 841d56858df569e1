#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The systemd units (systemd/*.service): `systemd-analyze verify` is clean (no warning) and the
# offline security exposure level of each is at most 2.5. Skipped (exit 77) where
# systemd-analyze is not installed.
. "$(dirname "$0")/havd_common.bash"
command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze is not installed"; exit 77; }
# The units' Documentation= names man pages: verify resolves them in the tree's own pages.
for m in man/*.[1-8]; do mkdir -p "$T/man/man${m##*.}" && cp "$m" "$T/man/man${m##*.}/"; done
export MANPATH=$T/man
for u in systemd/*.service; do
	name=${u#systemd/}
	# a template unit (NAME@.service) is verified as an instance of it: NAME@test.service
	case $name in *@.service) name=${name%@.service}@test.service ;; esac
	sed "s|/usr/local/bin/|$HAV_BIN/|" "$u" >"$T/$name"
	systemd-analyze verify "$T/$name" >"$T/verify" 2>&1 || fail "$name: verify: $(cat "$T/verify")"
	[ ! -s "$T/verify" ] || fail "$name: verify warnings: $(cat "$T/verify")"
	level=$(systemd-analyze security --offline=true "$T/$name" 2>/dev/null |
		sed -n 's/.*Overall exposure level for .*: \([0-9.]*\).*/\1/p')
	echo "$name: security exposure level $level (threshold 2.5)"
	[ -n "$level" ] || fail "$name: systemd-analyze security printed no exposure level"
	"$PYTHON" -c 'import sys; sys.exit(0 if float(sys.argv[1]) <= 2.5 else 1)' "$level" ||
		fail "$name: exposure $level > 2.5"
done
echo ok
