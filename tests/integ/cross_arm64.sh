#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The portable code builds without x86 headers: dsp/ and libhavtune compiled for arm64.
set -eu
cd "$(dirname "$0")/../.."
make --no-print-directory cross-check BUILD="${BUILD:-build}"
