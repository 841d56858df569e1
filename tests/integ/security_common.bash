# SPDX-License-Identifier: MIT
# Sourced by tests/integ/security_*.sh after havd_common.bash: a site made by havpki in
# $T/pki (site Acme: havd1 havd, ops supervisor, eye viewer, fl fleet, web web) and a second
# site $T/other (its own CAs: ops supervisor); `as NAME CMD...` runs CMD with NAME's dds.xml.
PKI=$T/pki
OTHER=$T/other
command -v openssl >/dev/null || { echo "SKIP: openssl is not installed"; exit 77; }
[ -x "$HAV_BIN/havpki" ] || fail "$HAV_BIN/havpki is not built"
make_sites() {
	"$HAV_BIN/havpki" init "$PKI" --site Acme >/dev/null || fail "havpki init"
	for nr in havd1:havd ops:supervisor eye:viewer fl:fleet web:web; do
		"$HAV_BIN/havpki" add "$PKI" "${nr%%:*}" --role "${nr##*:}" >/dev/null ||
			fail "havpki add ${nr%%:*}"
	done
	"$HAV_BIN/havpki" init "$OTHER" --site Acme >/dev/null || fail "havpki init other"
	"$HAV_BIN/havpki" add "$OTHER" ops --role supervisor >/dev/null || fail "havpki add other"
}
# as NAME CMD...: NAME is a folder of $PKI, or other/NAME one of $OTHER, or "plain"
as() {
	local who=$1 uri
	shift
	case $who in
	plain) uri=file://$PWD/dds/loopback.xml ;;
	other/*) uri=file://$OTHER/${who#other/}/dds.xml ;;
	*) uri=file://$PKI/$who/dds.xml ;;
	esac
	CYCLONEDDS_URI=$uri "$@"
}
# expect_exit CODE CMD...: run CMD, its stderr into $T/err; fail unless it exits CODE
expect_exit() {
	local want=$1 rc=0
	shift
	"$@" >"$T/out" 2>"$T/err" || rc=$?
	[ "$rc" = "$want" ] || fail "$* exited $rc, not $want: $(cat "$T/err")"
}
# one_line: $T/err is exactly one line of the program's own; Cyclone's own warnings (a line
# stamped "SECONDS.MICROS [DOMAIN] THREAD: ...", e.g. a remote participant not allowed, which
# the timing of discovery may or may not produce) are left out
one_line() {
	local own
	own=$(grep -v '^[0-9]\{9,\}\.[0-9]* \[[0-9]*\] ' "$T/err" || true)
	[ -n "$own" ] && [ "$(printf '%s\n' "$own" | wc -l)" = 1 ] || fail "not one line: $(cat "$T/err")"
}
