# SPDX-License-Identifier: MIT
# Sourced by tests/integ/havsim*.sh: havsim, a temp dir, and the JSON/exit-code checks.
set -u
HAV_BIN=${HAV_BIN:-build/bin}
PY=${PYTHON:-/usr/bin/python3}
SIM="$HAV_BIN/havsim"
tmp=$(mktemp -d /tmp/havsim-integ.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
ok() { echo "ok: $*"; }

# check_json DESCRIPTION EXPR: EXPR, a python expression over d (the JSON in $tmp/out.json)
check_json() {
	if "$PY" -c "import json,sys; d=json.load(sys.stdin); assert ($2), d" <"$tmp/out.json" \
		>"$tmp/py.log" 2>&1; then
		ok "$1"
	else
		fail "$1: $(tail -c 400 "$tmp/py.log")"
	fi
}

# expect_rc CODE ARGS...: havsim ARGS exits CODE; exit 2 comes with a one-line reason
expect_rc() {
	local want=$1
	shift
	"$SIM" "$@" >"$tmp/stdout" 2>"$tmp/stderr"
	local rc=$?
	if [ "$rc" -ne "$want" ]; then
		fail "havsim $* -> exit $rc, expected $want ($(head -c 200 "$tmp/stderr"))"
		return
	fi
	if [ "$want" -eq 2 ] && [ "$(wc -l <"$tmp/stderr")" -ne 1 ]; then
		fail "havsim $* -> expected a one-line reason on stderr, got: $(cat "$tmp/stderr")"
		return
	fi
	ok "havsim $* -> $rc"
}

[ -x "$SIM" ] || { echo "FAIL: $SIM not built"; exit 1; }
