#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The portable code builds without x86 headers: dsp/ and libhavtune compiled for arm64.
set -eu
cd "$(dirname "$0")/../.."
# make turns the script's own exit 77 into 2: say SKIP here, where it is still known
command -v "${CROSS:-aarch64-linux-gnu-}gcc" >/dev/null ||
	{ echo "SKIP: no ${CROSS:-aarch64-linux-gnu-}gcc (Debian's gcc-aarch64-linux-gnu)"; exit 77; }
make --no-print-directory cross-check BUILD="${BUILD:-build}"
