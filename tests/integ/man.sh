#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The manual pages: every man/*.[1-8] renders without a warning (groff, and man when it is
# installed), every program has a page, and every long option a program's --help prints (and
# each havsim command's --help) is in that program's page, so a page that drifts fails.
set -eu
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
HAV_BIN=${HAV_BIN:-$PWD/$BUILD/bin}
T=$(mktemp -d /tmp/havman.XXXXXX)
trap 'rm -rf "$T"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
ok() { echo "ok: $*"; }
command -v groff >/dev/null || { echo "FAIL: groff is not installed (scripts/deps.sh: groff-base)"; exit 1; }

pages=(man/*.[1-8])
[ -e "${pages[0]}" ] || { echo "FAIL: no man/*.[1-8]"; exit 1; }

# 1. Every page renders without a warning: groff in troff and in nroff mode, then man-db
#    (which runs preconv and its own width) when it is there.
for p in "${pages[@]}"; do
	groff -ww -z -man "$p" >"$T/w" 2>&1 || true
	groff -ww -z -man -Tutf8 "$p" >>"$T/w" 2>&1 || true
	if command -v man >/dev/null; then
		MANWIDTH=80 MANPAGER=cat PAGER=cat man --warnings -l "$p" >/dev/null 2>>"$T/w" || \
			echo "man -l $p failed" >>"$T/w"
	fi
	if [ -s "$T/w" ]; then
		fail "$p renders with warnings:"
		sed 's/^/    /' "$T/w"
	else
		ok "$p renders without a warning"
	fi
done

# page PROG: the page of a program, whatever its section (empty when none)
page() { ls man/"$1".[1-8] 2>/dev/null | head -n 1; }
# text PAGE: the rendered page as plain text, no hyphenation and long lines, so that an
# option is never split across lines
text() { groff -man -Tascii -P-cbou -rHY=0 -rLL=250n "$1" 2>/dev/null; }
# options: the long options in a --help text on stdin
options() { grep -oE -- '--[a-zA-Z0-9][a-zA-Z0-9-]*' | sort -u; }

# check PROG HELP-FILE WHAT: every long option of HELP-FILE is in PROG's page
check() {
	local prog=$1 help=$2 what=$3 p missing="" o
	p=$(page "$prog")
	[ -n "$p" ] || return 0
	text "$p" >"$T/$prog.txt"
	for o in $(options <"$help"); do
		grep -qE -- "(^|[^a-zA-Z0-9-])$o([^a-zA-Z0-9-]|\$)" "$T/$prog.txt" || missing="$missing $o"
	done
	if [ -n "$missing" ]; then
		fail "$p lacks options of \`$what\`:$missing"
	else
		ok "$p has every option of \`$what\` ($(options <"$help" | wc -l))"
	fi
}

# 2. Every program has a page; 3. its page names every option its --help prints.
for prog in havd havreplay havsim havctl havtop havpki havvalve havfleet havacq havweb; do
	[ -x "$HAV_BIN/$prog" ] || { fail "$HAV_BIN/$prog is not built"; continue; }
	p=$(page "$prog")
	[ -n "$p" ] || { fail "$prog has no page man/$prog.[1-8]"; continue; }
	ok "$prog: $p"
	rc=0
	"$HAV_BIN/$prog" --help >"$T/help" 2>&1 || rc=$?
	[ "$rc" -eq 0 ] || fail "$prog --help exits $rc"
	[ -n "$(options <"$T/help")" ] || fail "$prog --help names no long option"
	check "$prog" "$T/help" "$prog --help"
done

# havsim: each command of its usage ("havsim sweep ...", "havsim run ...") has its own --help
# and a subsection of the page ("   havsim sweep" in the rendered text).
cmds=$("$HAV_BIN/havsim" --help | sed -n 's/^\(usage:\)\{0,1\} *havsim \([a-z][a-z-]*\) .*/\2/p' | sort -u)
[ -n "$cmds" ] || fail "havsim --help lists no command"
for c in $cmds; do
	rc=0
	"$HAV_BIN/havsim" "$c" --help >"$T/help" 2>&1 || rc=$?
	[ "$rc" -eq 0 ] || { fail "havsim $c --help exits $rc"; continue; }
	[ -n "$(page havsim)" ] || continue
	check havsim "$T/help" "havsim $c --help"
	grep -qE "^   (havsim )?$c( |\$)" "$T/havsim.txt" || fail "$(page havsim) has no subsection for the command $c"
done

[ "$fails" -eq 0 ] || { echo "man: $fails failed"; exit 1; }
echo "man: all ok"
