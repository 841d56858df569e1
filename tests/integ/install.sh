#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# make install into a temporary DESTDIR; the examples build from the installed files only
# (pkg-config havtune); the example producer streams into havd and the example subscriber
# reads havd's exposure of it, equal to havctl's; the library exports only its public API.
. "$(dirname "$0")/havd_common.bash"

D=$T/dest
make --no-print-directory -s install BUILD="$BUILD" DESTDIR="$D" PREFIX=/usr/local >"$T/install.log" 2>&1 ||
	{ cat "$T/install.log"; fail "make install failed"; }
for f in bin/havd bin/havreplay include/havtune/producer.h include/havtune/shm_abi.h \
	include/havtune/state_abi.h include/havtune/topics.h include/havtune/ids.h \
	include/havtune/havtune.h lib/libhavtune.so.0 lib/libhavtune.so lib/libhavtune.a \
	lib/pkgconfig/havtune.pc share/havtune/havtune.idl lib/systemd/system/havd.service \
	bin/havpki share/man/man1/havpki.1 share/havtune/dds/loopback.xml \
	share/havtune/dds/secure/roles share/havtune/dds/secure/governance.xml \
	share/havtune/dds/secure/permissions.xml share/havtune/dds/secure/participant.xml \
	share/havtune/havd-security.conf.example \
	lib/systemd/system/havacq@.service bin/havacq share/havtune/havacq-alsa.conf.example \
	share/havtune/havacq-iio.conf.example bin/havweb share/man/man8/havweb.8 \
	lib/systemd/system/havweb.service share/havtune/havweb.conf.example \
	share/havtune/web/index.html share/havtune/web/operators.html share/havtune/web/alerts.html \
	share/havtune/web/device.html share/havtune/web/app.js share/havtune/web/app.css \
	share/havtune/web/fleet.js share/havtune/web/operators.js share/havtune/web/alerts.js \
	share/havtune/web/device.js share/havtune/web/favicon.svg share/havtune/web/login.html \
	share/havtune/web/login.js; do
	[ -e "$D/usr/local/$f" ] || fail "not installed: /usr/local/$f"
done
grep -q '^libdir=/usr/local/lib$' "$D/usr/local/lib/pkgconfig/havtune.pc" || fail "havtune.pc libdir"
# havweb's example configuration is one it runs with, on the installed pages
"$D/usr/local/bin/havweb" --config "$D/usr/local/share/havtune/havweb.conf.example" \
	--assets "$D/usr/local/share/havtune/web" --check-config >"$T/webcheck" ||
	fail "havweb --check-config on its example: $(cat "$T/webcheck")"
grep -qx 'http.listen = 127.0.0.1:8470' "$T/webcheck" || fail "havweb's example: $(cat "$T/webcheck")"
# The installed havpki takes its templates and roles from the installed data, not the tree;
# run from the DESTDIR (HAVPKI_TEMPLATES) it makes a site whose viewer grant is the roles'.
grep -qx 'TEMPLATES=${HAVPKI_TEMPLATES:-/usr/local/share/havtune/dds/secure}' "$D/usr/local/bin/havpki" ||
	fail "installed havpki: $(grep -n '^TEMPLATES=' "$D/usr/local/bin/havpki")"
export HAVPKI_TEMPLATES=$D/usr/local/share/havtune/dds/secure
"$D/usr/local/bin/havpki" init "$T/pki" >/dev/null && "$D/usr/local/bin/havpki" add "$T/pki" v \
	--role viewer >/dev/null || fail "the installed havpki cannot make a site"
grep -q "<topic>havtune_exposure</topic>" "$T/pki/v/permissions.xml" || fail "installed havpki: grants"
unset HAVPKI_TEMPLATES

# Only the public API leaves the shared library.
syms=$(nm -D --defined-only "$D/usr/local/lib/libhavtune.so.0" | awk '$2 ~ /[TDBR]/ {sub(/@.*/, "", $3); print $3}')
bad=$(grep -v -E '^(hav_(producer|topic)_[a-z_]+|hav_device_id_(valid|escape)|hav_operator_id_valid|hav_model_valid|hav_topic_prefix_valid|hav_shm_(stream|calib|instrument)_check|hav_shm_mounting_(name|from_name)|havtune_[A-Za-z]+_desc)$' <<<"$syms" || true)
[ -z "$bad" ] || fail "exported beyond the public API: $bad"
for f in hav_producer_attach hav_producer_attach_instr hav_model_valid hav_shm_instrument_check \
	hav_shm_mounting_name hav_shm_mounting_from_name; do
	grep -qx "$f" <<<"$syms" || fail "$f not exported"
done
readelf -d "$D/usr/local/lib/libhavtune.so.0" | grep -q 'SONAME.*libhavtune.so.0' || fail "SONAME"

# The examples, from a copy outside the tree, seeing nothing of the tree: only the DESTDIR.
mkdir -p "$T/ex" && cp examples/producer.c examples/subscriber.c examples/Makefile "$T/ex/"
export PKG_CONFIG_SYSROOT_DIR=$D
export PKG_CONFIG_LIBDIR=$D/usr/local/lib/pkgconfig:$(pkg-config --variable pc_path pkg-config)
cflags=$(pkg-config --cflags --libs havtune) || fail "pkg-config havtune"
echo "pkg-config: $cflags"
case "$cflags" in *"$PWD"*) fail "pkg-config points into the source tree";; esac
# Under `make asan` the library carries the sanitizer runtime: the examples must too.
san=""
readelf -d "$D/usr/local/lib/libhavtune.so.0" | grep -q 'NEEDED.*libasan' && san="-fsanitize=address,undefined"
make -s -C "$T/ex" CFLAGS="-O2 -g -Wall -Wextra $san" >"$T/ex.log" 2>&1 || { cat "$T/ex.log"; fail "the examples do not build"; }
unset PKG_CONFIG_SYSROOT_DIR PKG_CONFIG_LIBDIR
export LD_LIBRARY_PATH=$D/usr/local/lib
ldd "$T/ex/producer" | grep -q "libhavtune.so.0 => $D/usr/local/lib/libhavtune.so.0" ||
	fail "the producer does not use the installed library: $(ldd "$T/ex/producer")"

start_havd
out=$("$T/ex/producer" ex-dev 2) || fail "example producer failed: $out"
echo "$out"
[ "$out" = "producer: ex-dev: 20000 frames, 0 dropped" ] || fail "producer: $out"
sub=$("$T/ex/subscriber" ex-dev 10) || fail "example subscriber got nothing"
echo "subscriber: $sub"
live=$("$HAV_BIN/havctl" echo exposure --device ex-dev --json --count 1 --timeout 5) ||
	fail "havctl got no exposure"
echo "havctl: $live"
set -- $sub
[ "$1" = ex-dev ] || fail "subscriber's device: $1"
close_to "$3" "$(jget "$live" 'o["ahv"]')" 1e-9 || fail "subscriber ahv $3 vs havctl"
close_to "$9" 2.0 1e-9 || fail "exposure_time_s $9, expected the 2.0 s sent"
# 10 m/s^2 peak at 31.5 Hz on z: a_hv = 10/sqrt(2) |Wh(31.5 Hz)|, with the analog Wh of
# ISO 8041-1 from the independent reference tests/support/ref_ahw.py; within 0.5 % (measured
# 0.22 %: the filter settling in 2 s).
want=$(PYTHONPATH=tests/support "$PYTHON" -c 'from ref_ahw import H; print(10 / 2**0.5 * abs(H(31.5)))')
close_to "$3" "$want" 0.005 || fail "ahv $3 is not the weighted sine's $want"
grep -q "(ex-dev) detached after 20000 frames" "$T/havd.log" || fail "havd did not log the detach"
# the example names its sensor through the installed library (hav_producer_attach_instr)
grep -q 'attached: device ex-dev, .*, sensor PCB 356A45 (10.2/10.4/10.1 mV per m/s^2, mounting adaptor)' \
	"$T/havd.log" || fail "havd's attach line names no sensor: $(grep 'device ex-dev' "$T/havd.log")"
stop_havd
make --no-print-directory -s uninstall BUILD="$BUILD" DESTDIR="$D" PREFIX=/usr/local
left=$(find "$D" -type f -o -type l)
[ -z "$left" ] || fail "uninstall left: $left"
echo ok
