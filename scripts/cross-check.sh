#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Compiles the portable code (dsp/, the contract library lib/ and its generated DDS types) for
# arm64 with Debian's cross compiler, warnings as errors: havd and the acquisition run on ARM
# boards on a drill rig, so nothing there may depend on x86 headers. Objects go to
# $BUILD/cross/; each is checked to be AArch64 code. Exit 77 when the cross compiler is missing.
set -eu
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
CROSS=${CROSS:-aarch64-linux-gnu-}
command -v "${CROSS}gcc" >/dev/null || { echo "cross-check: no ${CROSS}gcc (gcc-aarch64-linux-gnu)"; exit 77; }
out=$BUILD/cross
mkdir -p "$out/obj" "$out/include/dds"
# Cyclone's headers are architecture-independent but for dds/features.h (its build's feature
# flags), which Debian keeps under the host's multiarch folder: the same flags hold for the
# arm64 build of the same version. Host headers come after the cross compiler's own.
cp "$(find /usr/include -path '*-linux-gnu*/dds/features.h' | head -n 1)" "$out/include/dds/"
WARN="-std=c11 -Wall -Wextra -Wconversion -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Werror"
n=0
for src in dsp/*.c lib/*.c "$BUILD/gen/havtune/havtune.c"; do
	obj=$out/obj/$(echo "$src" | tr / _).o
	extra=""
	case "$src" in lib/*) extra="-fPIC -fvisibility=hidden";; "$BUILD"/gen/*) extra="-fPIC";; esac
	# shellcheck disable=SC2086
	"${CROSS}gcc" -D_GNU_SOURCE -DDDS_NDEBUG -O2 $WARN $extra -Idsp -Iinclude -I"$BUILD/gen" \
		-idirafter "$out/include" -idirafter /usr/include -c "$src" -o "$obj"
	readelf -h "$obj" | grep -q 'Machine:.*AArch64' || { echo "cross-check: $obj is not AArch64"; exit 1; }
	n=$((n + 1))
done
echo "cross-check: $n files of dsp/ and lib/ compiled for arm64 (${CROSS}gcc $("${CROSS}gcc" -dumpversion))"
