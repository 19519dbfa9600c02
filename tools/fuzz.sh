#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# A fuzzing campaign by hand: each libFuzzer target of the clang build
# (build-clang, -Dfuzz=true, ASan+UBSan: tools/setup.sh test makes it) for
# SECONDS (default 3600), its new inputs merged back into the committed
# corpus (tests/fuzz/corpus-TARGET, -merge=1: only inputs that add
# coverage), one line of figures a target. Findings (crash-*, leak-*,
# timeout-*, oom-*) are left in build-clang/fuzz-findings/.
#
#   tools/fuzz.sh [SECONDS] [TARGET...]     targets: csv atical rig trace repfile import rpc
set -uo pipefail
top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
seconds=${1:-3600}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(csv atical rig trace repfile import rpc)
findings=$top/build-clang/fuzz-findings
mkdir -p "$findings"
export ASAN_OPTIONS=abort_on_error=1:detect_leaks=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
[ -d /dev/shm ] && [ -w /dev/shm ] && export TMPDIR=/dev/shm
for t in "${targets[@]}"; do
	bin=$top/build-clang/tests/fuzz/fuzz-$t-libfuzzer
	corpus=$top/tests/fuzz/corpus-$t
	[ -x "$bin" ] || { echo "fuzz: $bin: not built (tools/setup.sh test builds build-clang)" >&2; exit 1; }
	new=$(mktemp -d "${TMPDIR:-/tmp}/fuzz-$t.XXXXXX")
	(cd "$findings" && "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
		-max_len=65536 -print_final_stats=1 -artifact_prefix="$findings/$t-" \
		"$new" "$corpus" >"$findings/$t.log" 2>&1)
	st=$?
	before=$(ls "$corpus" | wc -l)
	"$bin" -merge=1 "$corpus" "$new" >>"$findings/$t.log" 2>&1
	after=$(ls "$corpus" | wc -l)
	execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$findings/$t.log" | tail -1 | grep -o '[0-9]*$')
	echo "fuzz-$t: ${seconds} s, ${execs:-?} executions, exit $st, corpus $before -> $after," \
		"findings: $(ls "$findings" | grep -c "^$t-")"
	rm -rf "$new"
done
