#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The Debian packages: `make deb` into this test's own folder (lintian: no errors), the tree
# left clean; havtune, libhavtune0 and libhavtune-dev installed with apt-get; every program's
# --help, havd --check-config on the conffile, systemd-analyze verify on the installed unit,
# the system user, the example producer built against libhavtune-dev (pkg-config) streaming
# into the installed havd; then purged, and nothing of havtune left on the machine.
# Root only; exit 77 (skip) when not root, without apt/dpkg, or when havtune is already there.
skip() { echo "SKIP: $*" >&2; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "not root: installing packages needs root"
for c in apt-get dpkg dpkg-query dpkg-deb; do
	command -v "$c" >/dev/null || skip "$c not available: not a Debian system"
done
PKGS="havtune libhavtune0 libhavtune-dev havtune-dbgsym libhavtune0-dbgsym"
installed() { dpkg-query -W -f='${Package} ${db:Status-Status}\n' "$@" 2>/dev/null | awk '$2 != "not-installed" {print $1}'; }
[ -z "$(installed $PKGS)" ] || skip "havtune packages already installed ($(installed $PKGS | xargs)): not touching them"
[ ! -e /var/lib/havd ] || skip "/var/lib/havd exists: the purge would remove it"

. "$(dirname "$0")/havd_common.bash"
# Build and install like from a clean shell, not with an outer make's variables and jobserver
# (`make asan` passes sanitizer OPTIMIZATION and LDFLAGS down): dpkg-buildflags sets the flags.
unset MAKEFLAGS MAKELEVEL MFLAGS CFLAGS CPPFLAGS LDFLAGS OPTIMIZATION
export DEBIAN_FRONTEND=noninteractive
APT="apt-get -q -y -o DPkg::Lock::Timeout=120"
MA=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -print-multiarch)
t_start=$(date +%s)
lap() { echo "[$(($(date +%s) - t_start)) s] $*"; }

OURS="havtune libhavtune0 libhavtune-dev"
EXTRA=""          # packages apt-get pulled in for ours: purged with them
MASKED=""
USER_MADE=""      # the havd user and group did not exist: removed after the purge
GROUP_MADE=""     # nor the group havrecords (havfleet's store, havweb's reading of it)
deb_cleanup() {
	set +e
	[ -n "$DPID" ] && kill -9 "$DPID" 2>/dev/null
	local left
	left=$(installed $OURS $EXTRA | xargs)
	if [ -n "$left" ]; then
		echo "cleanup: purging $left"
		$APT purge $left >/dev/null 2>&1 || dpkg --purge --force-depends $left >/dev/null 2>&1
	fi
	if [ -n "$USER_MADE" ]; then
		getent passwd havd >/dev/null && userdel havd
		getent group havd >/dev/null && groupdel havd
	fi
	[ -z "$GROUP_MADE" ] || ! getent group havrecords >/dev/null || groupdel havrecords
	[ -z "$MASKED" ] || systemctl unmask --runtime havd.service >/dev/null 2>&1
	hav_cleanup
}
trap deb_cleanup EXIT
trap 'exit 1' TERM INT HUP

# --- build: make deb, from a copy of the tree, into $T/b/deb ---
dirty() { git status --porcelain --ignored 2>/dev/null | grep -v -E '^!! build/$|^.. build/' || true; }
before=$(dirty)
lap "make deb"
DEB_BUILD_OPTIONS="nocheck noddebs" timeout 240 make --no-print-directory deb BUILD="$T/b" \
	DEB_JOBS=-j2 >"$T/deb.log" 2>&1 || { tail -n 40 "$T/deb.log"; fail "make deb failed"; }
after=$(dirty)
[ "$before" = "$after" ] || fail "make deb left droppings in the tree: $(diff <(echo "$before") <(echo "$after"))"
echo "lintian (no errors; its warnings):"
sed -n '/^lintian /,$p' "$T/deb.log" | grep -E '^[EWI]: ' || echo "  none"
grep -q '^E: ' "$T/deb.log" && fail "lintian errors"
V=$(dpkg-parsechangelog -S Version)
A=$(dpkg-architecture -qDEB_HOST_ARCH)
DEBS=""
for p in $OURS; do
	f=$T/b/deb/${p}_${V}_${A}.deb
	[ -f "$f" ] || fail "not built: $f ($(ls "$T/b/deb"))"
	DEBS="$DEBS $f"
done
lap "built:$(cd "$T/b/deb" && ls *.deb | xargs -n1 printf ' %s')"

# What the packages hold; none of their files may be on the machine yet (dpkg would take
# them over and the purge delete them).
for f in $DEBS; do dpkg-deb --fsys-tarfile "$f" | tar -t; done | sed 's|^\./|/|; s|/$||' |
	grep -v '^$' | sort -u >"$T/paths"
while read -r p; do
	if [ -d "$p" ]; then echo "$p"; elif [ -e "$p" ] || [ -L "$p" ]; then
		skip "$p is already on the machine: not touching it"; fi
done <"$T/paths" >"$T/dirs-before"
[ ! -e /etc/havd ] || echo /etc/havd >>"$T/dirs-before"
getent passwd havd >/dev/null || getent group havd >/dev/null || USER_MADE=yes
getent group havrecords >/dev/null || GROUP_MADE=yes

# --- install ---
# A running systemd would start havd on Cyclone's default (network) settings: mask it for
# the test's duration (the postinst's start then fails, which it tolerates).
if [ -d /run/systemd/system ]; then
	systemctl mask --runtime havd.service >/dev/null && MASKED=yes
fi
EXTRA=$($APT -s install --no-install-recommends $DEBS 2>/dev/null | awk '/^Inst / {print $2}' |
	grep -v -x -F "$(printf '%s\n' $OURS)" | xargs) || true
[ -z "$EXTRA" ] || echo "apt-get also installs (purged with ours): $EXTRA"
lap "apt-get install$(for f in $DEBS; do printf ' ./%s' "${f##*/}"; done)"
$APT install --no-install-recommends $DEBS >"$T/install.log" 2>&1 ||
	{ cat "$T/install.log"; fail "apt-get install failed"; }
for p in $OURS; do
	[ "$(dpkg-query -W -f='${db:Status-Abbrev}' "$p")" = "ii " ] || fail "$p not installed"
done

# havtune: the programs, the unit, the system user, the conffile, the scenarios.
for prog in havd havreplay havsim havctl havtop havvalve havacq havfleet havweb; do
	[ -x /usr/bin/$prog ] || fail "/usr/bin/$prog missing"
	/usr/bin/$prog --help >/dev/null || fail "$prog --help failed"
done
/usr/bin/havreplay --help | head -n 1
dpkg-query -W -f='${Conffiles}\n' havtune | grep -q '^ /etc/havd/havd.conf ' || fail "/etc/havd/havd.conf is no conffile"
cmp /etc/havd/havd.conf systemd/havd.conf || fail "the conffile is not the example config"
/usr/bin/havd --config /etc/havd/havd.conf --check-config || fail "havd --check-config on the conffile"
ls /usr/share/havtune/scenarios/steady.ini >/dev/null || fail "scenarios not installed"
/usr/bin/havvalve --config /usr/share/havtune/havvalve.conf.example --check-config >/dev/null ||
	fail "havvalve --check-config on its example"
grep -a -q /usr/share/havtune /usr/bin/havd || fail "havd does not look for scenarios in /usr/share/havtune"
# havweb: its conffile, the pages where the installed program looks for them, its unit not
# enabled (a site chooses where the dashboard runs)
dpkg-query -W -f='${Conffiles}\n' havtune | grep -q '^ /etc/havtune/havweb.conf ' || fail "/etc/havtune/havweb.conf is no conffile"
/usr/bin/havweb --config /etc/havtune/havweb.conf --check-config >"$T/webcheck" ||
	fail "havweb --check-config on the conffile: $(cat "$T/webcheck")"
grep -qx 'http.assets = /usr/share/havtune/web' "$T/webcheck" || fail "havweb's pages: $(cat "$T/webcheck")"
ls /usr/share/havtune/web/index.html /usr/share/havtune/web/app.js >/dev/null || fail "havweb's pages not installed"
for m in man/*.[1-8]; do
	[ -f "$m" ] || continue
	n=${m#man/}
	[ -f "/usr/share/man/man${n##*.}/$n.gz" ] || fail "man page $n not installed"
done
[ ! -f docs/daemon.md ] || [ -f /usr/share/doc/havtune/daemon.md ] || fail "docs/daemon.md (the unit's Documentation=) not installed"
UNIT=$(pkg-config --variable=systemdsystemunitdir systemd 2>/dev/null || echo /lib/systemd/system)/havd.service
[ -f "$UNIT" ] || fail "no unit at $UNIT"
grep -q '^ExecStart=/usr/bin/havd ' "$UNIT" || fail "ExecStart: $(grep ExecStart= "$UNIT")"
! grep -n /usr/local "$UNIT" || fail "the installed unit names /usr/local"
grep -q '^ExecStart=/usr/bin/havvalve ' "${UNIT%/*}/havvalve@.service" || fail "havvalve@.service not installed"
grep -q '^ExecStart=/usr/bin/havweb ' "${UNIT%/*}/havweb.service" || fail "havweb.service not installed"
[ ! -e /etc/systemd/system/multi-user.target.wants/havweb.service ] || fail "havweb.service enabled by the postinst"
if command -v systemd-analyze >/dev/null; then
	for u in "$UNIT" "${UNIT%/*}/havweb.service"; do
		systemd-analyze verify "$u" >"$T/verify" 2>&1 || fail "verify: $(cat "$T/verify")"
		[ ! -s "$T/verify" ] || fail "verify warnings: $(cat "$T/verify")"
		echo "systemd-analyze verify $u: clean"
	done
fi
# havacq's template unit, verified as an instance (how systemd loads it), and its examples
AUNIT=${UNIT%/*}/havacq@.service
[ -f "$AUNIT" ] || fail "no unit at $AUNIT"
grep -q '^ExecStart=/usr/bin/havacq ' "$AUNIT" || fail "ExecStart: $(grep ExecStart= "$AUNIT")"
ls /usr/share/havtune/havacq-alsa.conf.example /usr/share/havtune/havacq-iio.conf.example \
	>/dev/null || fail "havacq's example configurations not installed"
if command -v systemd-analyze >/dev/null; then
	systemd-analyze verify havacq@deb.service >"$T/verify" 2>&1 || fail "verify havacq@: $(cat "$T/verify")"
	[ ! -s "$T/verify" ] || fail "verify havacq@ warnings: $(cat "$T/verify")"
	echo "systemd-analyze verify havacq@deb.service: clean"
fi
[ -L /etc/systemd/system/multi-user.target.wants/havd.service ] || fail "havd.service not enabled by the postinst"
getent passwd havd | grep -q ':/var/lib/havd:' || fail "no system user havd (sysusers): $(getent passwd havd)"
getent group havd >/dev/null || fail "no group havd"
getent group havrecords >/dev/null || fail "no group havrecords (sysusers: havfleet.service's, havweb.service's)"
echo "user: $(getent passwd havd)"

# libhavtune0: the library in the multiarch folder, with a symbols file.
L=/usr/lib/$MA
readelf -d $L/libhavtune.so.0 | grep -q 'SONAME.*\[libhavtune.so.0\]' || fail "SONAME of $L/libhavtune.so.0"
grep -q '^ hav_producer_attach@HAVTUNE_0 ' "$(dpkg-query --control-path libhavtune0 symbols)" ||
	fail "libhavtune0 has no symbols file"

# libhavtune-dev: the example producer and subscriber built from its examples with
# pkg-config havtune only, against the installed library.
[ -L $L/libhavtune.so ] && [ -f $L/libhavtune.a ] && [ -f /usr/share/havtune/havtune.idl ] ||
	fail "libhavtune-dev files missing"
cp -r /usr/share/doc/libhavtune-dev/examples "$T/ex"
cflags=$(env -u PKG_CONFIG_PATH -u PKG_CONFIG_LIBDIR pkg-config --cflags --libs havtune) || fail "pkg-config havtune"
echo "pkg-config havtune: $cflags"
case "$cflags" in *"$PWD"*|*/usr/local*) fail "pkg-config points outside the package";; esac
env -u PKG_CONFIG_PATH -u PKG_CONFIG_LIBDIR make -s -C "$T/ex" >"$T/ex.log" 2>&1 ||
	{ cat "$T/ex.log"; fail "the examples do not build against libhavtune-dev"; }
# (with merged /usr, the loader may name it under /lib)
so=$(ldd "$T/ex/producer" | awk '$1 == "libhavtune.so.0" {print $3}')
[ -n "$so" ] && [ "$(readlink -f "$so")" = "$(readlink -f $L/libhavtune.so.0)" ] ||
	fail "the producer does not use the packaged library: $(ldd "$T/ex/producer")"
lap "examples built"
HAV_BIN=/usr/bin
start_havd --config /etc/havd/havd.conf
out=$("$T/ex/producer" ex-dev 2) || fail "example producer failed: $out"
echo "$out"
[ "$out" = "producer: ex-dev: 20000 frames, 0 dropped" ] || fail "producer: $out"
sub=$("$T/ex/subscriber" ex-dev 10) || fail "example subscriber got nothing"
echo "subscriber: $sub"
[ "${sub%% *}" = ex-dev ] || fail "subscriber's device: $sub"
stop_havd

# --- purge: nothing of havtune stays ---
# havd's state directory (made by systemd's StateDirectory= when the service runs).
install -d -o havd -g havd -m 0750 /var/lib/havd && touch /var/lib/havd/journal
lap "apt-get purge $OURS $EXTRA"
$APT purge $OURS $EXTRA >"$T/purge.log" 2>&1 || { cat "$T/purge.log"; fail "apt-get purge failed"; }
[ -z "$(installed $OURS $EXTRA)" ] || fail "still known to dpkg: $(dpkg -l $OURS $EXTRA | tail -n +6)"
left=""
while read -r p; do
	if [ -e "$p" ] || [ -L "$p" ]; then grep -q -x -F "$p" "$T/dirs-before" || left="$left $p"; fi
done < <(cat "$T/paths"; printf '%s\n' /etc/havd /var/lib/havd \
	/etc/systemd/system/multi-user.target.wants/havd.service \
	/var/lib/systemd/deb-systemd-helper-enabled/havd.service.dsh-also \
	/var/lib/systemd/deb-systemd-helper-enabled/multi-user.target.wants/havd.service)
[ -z "$left" ] || fail "left after the purge:$left"
# Debian keeps system users on purge (files they owned may remain); so does this package.
getent passwd havd >/dev/null || fail "the purge removed the system user havd"
if [ -n "$USER_MADE" ]; then
	userdel havd
	! getent group havd >/dev/null || groupdel havd
	! getent passwd havd >/dev/null && ! getent group havd >/dev/null || fail "user havd not removed"
	USER_MADE=""
	echo "the system user havd (kept by the purge) removed by this test"
fi
if [ -n "$GROUP_MADE" ]; then
	getent group havrecords >/dev/null || fail "the purge removed the group havrecords"
	groupdel havrecords
	GROUP_MADE=""
fi
lap "purged; nothing left"
echo ok
