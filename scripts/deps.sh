#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Idempotent dependency step shared by `make run`, `make check`, `make bench` and `make deb`:
# installs the missing Debian packages when run as root, otherwise says what to install.
# DDS Security: libssl-dev (the pre-flight check, common/ddssec.c), openssl (havpki) and
# libddsc0debian, whose folder holds the Cyclone security plugins (libdds_security_*.so).
# havweb: libmicrohttpd-dev (with GnuTLS: https) and libsodium-dev (its user file's argon2id
# hashes, session tokens); its browser test (tests/integ/havweb_browser.sh) drives Debian's
# chromium through chromium-driver and python3-selenium.
# havfleet's record store: libsqlite3-dev (common/records.c); sqlite3, the CLI the tests and an
# auditor use on the file; poppler-utils (pdftotext, pdftoppm) reads havfleet's PDF reports
# back in tests/test_report.c; fonts-dejavu-core is the font the reports and plots are drawn in.
# zlib1g-dev: the CRC-32 of the persisted records and state blobs (dsp/crc32.c).
# iproute2: ip(8), for the tests that make network namespaces of their own (fleet_netns.sh,
# havweb_clients.sh).
set -eu
pkgs="build-essential pkg-config libfftw3-dev cyclonedds-dev cyclonedds-tools libsndfile1-dev
libinih-dev libsystemd-dev libasound2-dev libcriterion-dev libncurses-dev libcairo2-dev libmicrohttpd-dev
libsodium-dev python3-scipy python3-numpy tmux systemd procps groff-base gcc-aarch64-linux-gnu
libc6-dev-arm64-cross dpkg-dev debhelper lintian libssl-dev openssl libddsc0debian clang
libclang-rt-14-dev chromium chromium-driver python3-selenium libsqlite3-dev sqlite3
poppler-utils fonts-dejavu-core zlib1g-dev iproute2"
missing=""
for p in $pkgs; do
	dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
	echo "deps: missing Debian packages:$missing" >&2
	echo "deps: run as root: apt-get update && apt-get install -y$missing" >&2
	exit 1
fi
echo "deps: installing$missing"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends $missing
