#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The pre-flight check of the DDS Security files (common/ddssec.c): a good identity passes;
# an expired or not yet valid certificate, one of another CA, a tampered or expired
# permissions document, one for a wrong subject, an unsigned governance or one of another CA,
# a key others can read or of another identity, a missing file: each stops havd, havctl and
# havtop at start with exit 2 and one line naming the file and what is wrong.
. "$(dirname "$0")/havd_common.bash"
. "$(dirname "$0")/security_common.bash"
make_sites

# variant NAME: a copy of ops's folder, $T/v/NAME, whose dds.xml points at it
variant() {
	V=$T/v/$1
	mkdir -p "$T/v"
	cp -a "$PKI/ops" "$V"
	sed -i "s|$PKI/ops|$V|g" "$V/dds.xml"
}
# refused NAME REGEX: havd --check-config with variant NAME exits 2 with one matching line
refused() {
	expect_exit 2 env CYCLONEDDS_URI="file://$T/v/$1/dds.xml" "$HAV_BIN/havd" --check-config
	one_line
	grep -Eq "^havd: $T/v/$1/$2" "$T/err" || fail "$1: $(cat "$T/err")"
	echo "ok: $1: $(cat "$T/err")"
}
# dated NAME START END: variant NAME with its certificate re-signed for START..END (openssl ca)
dated() {
	variant "$1"
	mkdir -p "$T/ca/new"
	: >"$T/ca/index.txt"
	[ -f "$T/ca/serial" ] || echo 01 >"$T/ca/serial"
	cat >"$T/ca/ca.cnf" <<CNF
[ca]
default_ca = site
[site]
database = $T/ca/index.txt
new_certs_dir = $T/ca/new
serial = $T/ca/serial
default_md = sha256
policy = any
unique_subject = no
[any]
commonName = supplied
organizationName = supplied
CNF
	openssl req -new -key "$V/key.pem" -subj "/CN=ops/O=Acme" -out "$T/ca/req.csr" 2>/dev/null
	openssl ca -batch -config "$T/ca/ca.cnf" -cert "$PKI/ca/identity_ca.pem" \
		-keyfile "$PKI/ca/identity_ca.key" -in "$T/ca/req.csr" -out "$V/cert.pem" \
		-startdate "$2" -enddate "$3" -notext >/dev/null 2>"$T/ca.err" || fail "openssl ca: $(cat "$T/ca.err")"
}
# resign NAME: sign the variant's permissions.xml again with the site's permissions CA
resign() {
	openssl smime -sign -text -in "$T/v/$1/permissions.xml" -out "$T/v/$1/permissions.p7s" \
		-signer "$PKI/ca/permissions_ca.pem" -inkey "$PKI/ca/permissions_ca.key"
}

expect_exit 0 as ops "$HAV_BIN/havd" --check-config
echo "ok: a good identity passes"

dated expired 20200101000000Z 20200201000000Z
refused expired "cert.pem: the identity certificate expired at 2020-02-01T00:00:00Z"
dated future 20990101000000Z 20991231000000Z
refused future "cert.pem: the identity certificate is not valid yet \(not before 2099-01-01T00:00:00Z\)"
variant otherca
cp "$OTHER/ops/cert.pem" "$OTHER/ops/key.pem" "$V/"
refused otherca "cert.pem: not issued by the identity CA $V/identity_ca.pem"
variant tampered
sed -i 's/havtune_command/havtune_commanx/' "$V/permissions.p7s"
refused tampered "permissions.p7s: the permissions signature does not verify against the permissions CA"
variant subject
sed -i 's|<subject_name>CN=ops,O=Acme<|<subject_name>CN=ops, O=Acme<|' "$V/permissions.xml"
resign subject
refused subject "permissions.p7s: no grant for the certificate's subject \"CN=ops,O=Acme\" .*the grant is for \"CN=ops, O=Acme\""
variant lapsed
sed -i 's|<not_after>[^<]*<|<not_after>2020-01-01T00:00:00Z<|' "$V/permissions.xml"
resign lapsed
refused lapsed "permissions.p7s: the grant for \"CN=ops,O=Acme\" expired at 2020-01-01T00:00:00Z"
variant unsigned
cp "$PKI/governance.xml" "$V/governance.p7s"
refused unsigned "governance.p7s: the governance is not an S/MIME signed document"
variant othergov
cp "$OTHER/ops/governance.p7s" "$V/"
refused othergov "governance.p7s: the governance signature does not verify against the permissions CA"
variant readable
chmod 640 "$V/key.pem"
refused readable "key.pem: the private key is readable by others \(mode 0640"
variant wrongkey
cp "$PKI/eye/key.pem" "$V/"
refused wrongkey "key.pem: the private key does not belong to the certificate"
variant missing
rm "$V/permissions_ca.pem"
refused missing "permissions_ca.pem: cannot read the permissions CA"

# A real start stops as early, for every DDS program: no participant, no "havd up".
expect_exit 2 env CYCLONEDDS_URI="file://$T/v/expired/dds.xml" "$HAV_BIN/havd" --sim \
	--state-dir "$T/st" --runtime-dir "$T/rt"
one_line
grep -q "expired at" "$T/err" || fail "havd --sim: $(cat "$T/err")"
for prog in "havctl ls" havtop; do
	# shellcheck disable=SC2086 # the command and its argument
	expect_exit 2 env CYCLONEDDS_URI="file://$T/v/tampered/dds.xml" $HAV_BIN/$prog
	one_line
	grep -q "^${prog%% *}: .*permissions.p7s: the permissions signature does not verify" "$T/err" ||
		fail "$prog: $(cat "$T/err")"
	echo "ok: $prog refuses it: $(cat "$T/err")"
done
echo "security_preflight: all ok"
