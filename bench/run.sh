#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `make bench`: runs every bench/bench_*.sh and $BUILD/bench/bench_* program. Each prints its
# figures as ratios against a baseline measured in the same run and exits non-zero when it
# misses its target badly; this script exits non-zero if any did.
set -u
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
export BUILD PYTHON=${PYTHON:-/usr/bin/python3} HAV_BIN="$PWD/$BUILD/bin"
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/dds/loopback.xml}
export HAV_DDS_TAG=${HAV_DDS_TAG:-bench-$$-$(date +%s%N)}
rc=0 missed=""
for b in bench/bench_*.sh "$BUILD"/bench/bench_*; do
	[ -e "$b" ] || continue
	case "$b" in *.d|*.o) continue ;; esac
	echo "== $(basename "$b")"
	if [ "${b%.sh}" != "$b" ]; then bash "$b"; else "$b"; fi || { rc=1; missed="$missed $(basename "$b")"; }
done
[ -z "$missed" ] && echo "bench: all targets met" || echo "bench: targets missed:$missed"
exit $rc
