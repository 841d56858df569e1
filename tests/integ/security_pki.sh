#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# havpki: bad usage exits 2 with one line; keys are 0600; every role's permissions hold its
# grants with the site's topic prefix and verify against the permissions CA; dds.xml is
# loopback-only or unicast to --peers; list, reissue and revoke change what they must. The
# LoadCredential= drop-in verifies with systemd-analyze, and havd takes its files from a
# credentials directory as systemd makes it (0400 copies, $CREDENTIALS_DIRECTORY) on a site
# with its own topic prefix, commanded by its supervisor.
. "$(dirname "$0")/havd_common.bash"
. "$(dirname "$0")/security_common.bash"
P="$HAV_BIN/havpki"
S=$T/site

"$P" --help | grep -q "havpki add DIR NAME --role ROLE" || fail "--help"
expect_exit 2 "$P"
expect_exit 2 "$P" frob "$S"
for bad in "init" "init $S --site a/b" "init $S --prefix x-y" "init $S --days 0" \
	"add $S x --role viewer"; do
	# shellcheck disable=SC2086 # the arguments of each case
	expect_exit 2 "$P" $bad
	one_line
	echo "ok: havpki $bad: $(cat "$T/err")"
done
"$P" init "$S" --site Plant-7 --prefix site1_ >/dev/null || fail "init"
expect_exit 2 "$P" init "$S"
for bad in "add $S x" "add $S x --role admin" "add $S ca --role viewer" \
	"add $S x --role viewer --days x" "add $S x --role viewer --peers <a>" "reissue $S nobody"; do
	# shellcheck disable=SC2086
	expect_exit 2 "$P" $bad
	one_line
	echo "ok: havpki $bad: $(cat "$T/err")"
done
for nr in gw:havd fleet:fleet eye:viewer boss:supervisor site-web:web; do
	"$P" add "$S" "${nr%%:*}" --role "${nr##*:}" --days 10 >/dev/null || fail "add ${nr%%:*}"
done
"$P" add "$S" far --role havd --peers 198.18.0.2,198.18.0.3 --interface eth7 >/dev/null || fail "add --peers"
expect_exit 2 "$P" add "$S" eye --role viewer

# private keys 0600, in 0700 folders
for k in "$S"/ca/*.key "$S"/*/key.pem; do
	[ "$(stat -c %a "$k")" = 600 ] || fail "$k is mode $(stat -c %a "$k")"
done
[ "$(stat -c %a "$S/ca")" = 700 ] || fail "$S/ca is mode $(stat -c %a "$S/ca")"

# grants: role -> "publish topics | subscribe topics"
"$PYTHON" - "$S" <<'PY' || fail "grants"
import re, sys
S = sys.argv[1]
# the grants issue #14 gives each role, for the topics of this tree (spelled out here, apart
# from dds/secure/roles, so that a change there must be made here too)
state = ["exposure", "spectrum", "setpoint", "status"]
people = ["partial", "operator", "alert"]
want = {
    "gw": (state + ["partial"], ["command"]),
    "fleet": (["operator", "alert"], state + ["command", "partial", "alert"]),
    "eye": ([], state + people),
    "boss": (["command"], state + people),
    "site-web": (["command"], state + people),
}
for name, (pub, sub) in want.items():
    x = re.sub(r"<!--.*?-->", "", open(f"{S}/{name}/permissions.xml").read(), flags=re.S)
    assert re.search(rf"<subject_name>CN={name},O=Plant-7</subject_name>", x), name
    def topics(kind):
        m = re.search(rf"<{kind}>(.*?)</{kind}>", x, re.S)
        return re.findall(r"<topic>(.*?)</topic>", m.group(1)) if m else []
    assert topics("publish") == ["site1_" + t for t in pub], (name, topics("publish"))
    assert topics("subscribe") == ["site1_" + t for t in sub], (name, topics("subscribe"))
    assert "<default>DENY</default>" in x and "deny_rule" not in x, name
print("ok: every role's grants, with the prefix site1_")
PY
for n in gw eye; do
	openssl smime -verify -text -in "$S/$n/permissions.p7s" -CAfile "$S/$n/permissions_ca.pem" \
		-out /dev/null 2>/dev/null || fail "$n: permissions do not verify"
	openssl verify -CAfile "$S/$n/identity_ca.pem" "$S/$n/cert.pem" >/dev/null || fail "$n: cert"
done
subj=$(openssl x509 -in "$S/eye/cert.pem" -noout -subject -nameopt compat)
[ "$subj" = "subject=/CN=eye/O=Plant-7" ] || fail "subject: $subj"
openssl x509 -in "$S/eye/cert.pem" -noout -checkend $((9 * 86400)) >/dev/null || fail "not 10 days"
! openssl x509 -in "$S/eye/cert.pem" -noout -checkend $((11 * 86400)) >/dev/null || fail "over 10 days"

# dds.xml: loopback, or the peers on the interface; well-formed either way
"$PYTHON" - "$S" <<'PY' || fail "dds.xml"
import sys, xml.etree.ElementTree as ET
S = sys.argv[1]
ns = {"c": "https://cdds.io/config"}
for name, peers, iface in (("eye", ["127.0.0.1"], "lo"), ("far", ["198.18.0.2", "198.18.0.3"], "eth7")):
    r = ET.parse(f"{S}/{name}/dds.xml").getroot()
    got = [p.get("Address") for p in r.iterfind(".//c:Peer", ns)]
    assert got == peers, (name, got)
    ni = r.find(".//c:NetworkInterface", ns)
    assert ni.get("name") == iface and ni.get("multicast") == "false", name
    assert r.find(".//c:AllowMulticast", ns).text == "false"
    assert r.find(".//c:Tag", ns).text == "${HAV_DDS_TAG}"
    pk = r.find(".//c:PrivateKey", ns).text
    assert pk == "file:${CREDENTIALS_DIRECTORY:-%s/%s}/key.pem" % (S, name), pk
print("ok: dds.xml loopback and --peers")
PY

# list, reissue, revoke
"$P" list "$S" >"$T/list"
grep -Eq "^eye +viewer +20[0-9-]+T[0-9:]+Z +valid$" "$T/list" || fail "list: $(cat "$T/list")"
s0=$(openssl x509 -in "$S/eye/cert.pem" -noout -serial)
"$P" reissue "$S" eye --days 20 >/dev/null || fail "reissue"
[ "$(openssl x509 -in "$S/eye/cert.pem" -noout -serial)" != "$s0" ] || fail "reissue kept the certificate"
grep -q "<subscribe>" "$S/eye/permissions.xml" && ! grep -q "<publish>" "$S/eye/permissions.xml" ||
	fail "reissue changed the role"
cp "$S/eye/permissions.p7s" "$T/eye-old.p7s"
"$P" revoke "$S" eye >/dev/null || fail "revoke"
[ ! -e "$S/eye" ] || fail "revoke left $S/eye"
grep -Eq "^eye +- +- +revoked$" <("$P" list "$S") || fail "list: no revoked eye"
openssl smime -verify -text -in "$T/eye-old.p7s" -CAfile "$S/ca/permissions_ca.pem" -out /dev/null \
	2>/dev/null && fail "the revoked permissions still verify"
for n in gw boss; do
	cmp -s "$S/ca/permissions_ca.pem" "$S/$n/permissions_ca.pem" || fail "$n: old permissions CA"
	openssl smime -verify -text -in "$S/$n/permissions.p7s" -CAfile "$S/$n/permissions_ca.pem" \
		-out /dev/null 2>/dev/null || fail "$n: permissions not signed again"
done
expect_exit 2 "$P" add "$S" eye --role viewer
grep -q "revoked" "$T/err" || fail "re-adding a revoked name: $(cat "$T/err")"
echo "ok: list, reissue, revoke"

# the LoadCredential= drop-in on the unit
if command -v systemd-analyze >/dev/null; then
	mkdir -p "$T/unit/havd.service.d"
	sed "s|/usr/local/bin/havd|$HAV_BIN/havd|" systemd/havd.service >"$T/unit/havd.service"
	cp systemd/havd-security.conf "$T/unit/havd.service.d/security.conf"
	for m in man/*.[1-8]; do mkdir -p "$T/man/man${m##*.}" && cp "$m" "$T/man/man${m##*.}/"; done
	MANPATH=$T/man systemd-analyze verify "$T/unit/havd.service" >"$T/verify" 2>&1 ||
		fail "verify: $(cat "$T/verify")"
	[ ! -s "$T/verify" ] || fail "verify warnings: $(cat "$T/verify")"
	echo "ok: the unit with the drop-in verifies"
fi

# havd from a credentials directory as systemd makes it; the site's own topic prefix
CRED=$T/credentials
mkdir -m 0700 "$CRED"
for f in dds.xml identity_ca.pem cert.pem key.pem permissions_ca.pem governance.p7s permissions.p7s; do
	install -m 0400 "$S/gw/$f" "$CRED/$f"
done
mv "$S/gw" "$S/gw.away" # nothing is read from the site folder
# started directly (not through a function) so that $! is havd itself
CREDENTIALS_DIRECTORY=$CRED HAV_TOPIC_PREFIX=site1_ CYCLONEDDS_URI="file://$CRED/dds.xml" \
	"$HAV_BIN/havd" --sim --device-id cred-1 --state-dir "$T/st" --runtime-dir "$T/rt" \
	>"$T/havd.log" 2>&1 &
DPID=$!
out=$(HAV_TOPIC_PREFIX=site1_ CYCLONEDDS_URI="file://$S/boss/dds.xml" "$HAV_BIN/havctl" \
	--device cred-1 set mode manual --timeout 8) || fail "boss cannot command: $out"
[ "$out" = "cred-1: mode manual (set-point: manual)" ] || fail "boss: $out"
grep -q "command set mode for cred-1 from CN=boss,O=Plant-7 (authenticated" "$T/havd.log" ||
	fail "not logged"
expect_exit 1 env HAV_TOPIC_PREFIX=havtune_ CYCLONEDDS_URI="file://$S/boss/dds.xml" \
	"$HAV_BIN/havctl" --device cred-1 set mode off --timeout 2
echo "ok: havd from a credentials directory, prefix site1_; another prefix is refused: $(cat "$T/err")"
kill -TERM "$DPID"
wait "$DPID" || fail "havd exited $? on SIGTERM"
DPID=""
echo "security_pki: all ok"
