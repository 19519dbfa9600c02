#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# Runs a libFuzzer target for a while on its seed corpus, as .ci/run does
# (about 30 s a target): new inputs go to a scratch folder, so a CI run
# never writes into the source tree; a developer grows the committed
# corpus by hand with -merge=1 (tools/fuzz.sh). A crash, a leak, a
# sanitizer report, a timeout or running out of memory fails the test;
# the final line gives the executions.
#
#   run-libfuzzer.sh TARGET-libfuzzer CORPUS SECONDS
set -u
# Absolute: meson passes the target relative to the build folder, and
# the fuzzer runs in its scratch folder.
target=$(readlink -f -- "$1") corpus=$(readlink -f -- "$2") seconds=${3:-30}
work=$(mktemp -d "${TMPDIR:-/tmp}/libfuzzer.XXXXXX") || exit 1
trap 'rm -rf "$work"' EXIT
mkdir "$work/new"
# The import target writes a scratch database: on a tmpfs, its syncs cost
# nothing.
[ -d /dev/shm ] && [ -w /dev/shm ] && export TMPDIR=/dev/shm
cd "$work" || exit 1
# A finding exits 1: libFuzzer's own 77 is meson's "skipped", which would
# hide it.
"$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
	-error_exitcode=1 -timeout_exitcode=1 \
	-print_final_stats=1 -artifact_prefix="$work/" new "$corpus" 2>log
st=$?
grep -E '^stat::number_of_executed_units|^stat::peak_rss_mb|^#[0-9]+.*DONE' log | tr '\n' ' '
echo
if [ "$st" -ne 0 ]; then
	tail -60 log
	for a in "$work"/crash-* "$work"/leak-* "$work"/timeout-* "$work"/oom-*; do
		[ -f "$a" ] && { echo "artifact $a:"; od -c "$a" | head -20; }
	done
fi
exit "$st"
