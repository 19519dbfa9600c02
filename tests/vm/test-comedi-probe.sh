#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# test-comedi-probe.sh [BUILD_DIR]: builds comedi-probe, runs it in the VM
# against the kernel's comedi_test board (±1 V, 100 ms period: a 10 Hz
# "crank") and checks what it measured, here on the host:
#
#   normal   2 s at 2000 Hz, 8 channels, stop after a count: every scan
#            arrives, no more; the rate is the one asked for; 10 Hz within
#            0.1 %; sawtooth and square at ±1 V within 1 %; channels 2-7 at
#            0 V; no overrun.
#   none     1 s the same way, but stop_src TRIG_NONE and comedi_cancel.
#   split    1 s with every read capped at 101 bytes, so reads end inside
#            scans and inside samples: the carried-over tail must lose
#            nothing.
#   stall    a one-page buffer and 250 ms sleeps between reads: the overrun
#            must be reported (read() fails with EPIPE), after the buffer's
#            contents were delivered.
#   rounded  3200 Hz (312.5 us), which comedi_test rounds to 313 us
#            (3194.888 Hz): refused, naming both rates.
#
# BUILD_DIR (default: a temporary folder) gets vm/comedi-probe and the
# console log. The kernel cache is WINGBENCH_VM_CACHE, else BUILD_DIR/vm/cache,
# else ~/.cache/wingbench-vm. Exits 0 all passed, 1 any failed, 77 skipped
# (see vm.sh for when).

set -u

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

if [ $# -ge 1 ] && [ -n "$1" ]; then
	mkdir -p "$1/vm" || exit 1
	out=$(cd "$1/vm" && pwd)
	cache=${WINGBENCH_VM_CACHE:-$out/cache}
else
	out=$(mktemp -d "${TMPDIR:-/tmp}/comedi-vm.XXXXXX") || exit 1
	trap 'rm -rf "$out"' EXIT
	cache=${WINGBENCH_VM_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/wingbench-vm}
fi

case $cache in
/*) ;;
*) cache=$PWD/$cache ;;
esac
# Nothing below is meant to write outside $out; being there makes sure.
cd "$out" || exit 1

# ---------------------------------------------------------------------------
# The probe, built much as the project's code is (C11, its warnings).

cc=${CC:-cc}
if pkg-config --exists comedilib 2>/dev/null; then
	comedi_flags=$(pkg-config --cflags --libs comedilib)
else
	comedi_flags=-lcomedi
fi
# shellcheck disable=SC2086
if ! "$cc" -std=c11 -D_GNU_SOURCE -O2 -g -Wall -Wextra -Wshadow -Wvla \
	-Wmissing-prototypes -Wstrict-prototypes -Wdouble-promotion \
	-o "$out/comedi-probe" "$here/comedi-probe.c" $comedi_flags -lm; then
	echo "FAIL: comedi-probe does not build"
	exit 1
fi

# ---------------------------------------------------------------------------
# The guest's part: each case's output, stdout and stderr, is written out
# with the case's name before every line, then its exit status, so the
# host can pick the lines apart whatever the console interleaves.

cat >"$out/guest.sh" <<'EOF'
run() {
	name=$1
	shift
	comedi-probe "$@" >/tmp/out 2>&1
	rc=$?
	sed "s/^/$name: /" /tmp/out
	echo "$name: EXIT $rc"
}
comedi_config /dev/comedi0 comedi_test 1000000,100000 || exit 10
run normal --rate 2000 --seconds 2 --channels 8
run none --rate 2000 --seconds 1 --channels 8 --stop none
run split --rate 2000 --seconds 1 --channels 8 --read-bytes 101
run stall --rate 2000 --seconds 2 --channels 8 --stall 250
run rounded --rate 3200 --seconds 1 --channels 8
EOF

"$here/vm.sh" --cache "$cache" --timeout 60 --bin "$out/comedi-probe" \
	--script "$out/guest.sh" | tee "$out/console.log"
vm_rc=${PIPESTATUS[0]}
if [ "$vm_rc" -eq 77 ]; then
	echo "SKIP: the VM cannot run here (see above)"
	exit 77
fi

# ---------------------------------------------------------------------------
# Checks.

passed=0
failed=0
pass() { echo "PASS: $*"; passed=$((passed + 1)); }
fail() { echo "FAIL: $*"; failed=$((failed + 1)); }

# line CASE WORD: the case's first line starting with WORD (RESULT, ...).
line() { sed -n "s/^$1: $2 //p" "$out/console.log" | head -n 1; }

# field LINE KEY: the value of KEY=value in LINE.
field() { tr ' ' '\n' <<<"$1" | sed -n "s/^$2=//p" | head -n 1; }

# num_check WHAT VALUE EXPR: EXPR (awk, with v = VALUE) holds.
num_check() {
	local what=$1 v=$2 expr=$3
	if [ -n "$v" ] && awk -v v="$v" "BEGIN { exit !($expr) }"; then
		pass "$what ($v)"
	else
		fail "$what (got '${v:-nothing}')"
	fi
}

exit_check() {	# CASE WANT
	local got
	got=$(sed -n "s/^$1: EXIT //p" "$out/console.log" | head -n 1)
	if [ "$got" = "$2" ]; then
		pass "$1: comedi-probe exit status $2"
	else
		fail "$1: comedi-probe exit status ${got:-missing}, wanted $2"
	fi
}

if [ "$vm_rc" -eq 0 ]; then
	pass "guest ran the script to its end"
else
	fail "guest run failed (vm.sh status $vm_rc)"
fi

# A sawtooth sampled N times a period misses its ends by up to one step,
# 2 A / N (0.01 V at 200 samples per 100 ms): the samples' extremes are
# allowed that step on their inner side, and the amplitude is judged from
# max - min + step, which does not depend on where the samples fall.
amp=1.0
crank=10
lsb=$(awk 'BEGIN { printf "%.9f", 20 / 65535 }')

# absmax A B: the larger magnitude of two numbers; nothing if either is
# missing.
absmax() {
	[ -n "$1" ] && [ -n "$2" ] || return 0
	awk -v a="$1" -v b="$2" 'BEGIN {
		a = a < 0 ? -a : a; b = b < 0 ? -b : b
		printf "%.6f", (a > b ? a : b)
	}'
}

# stream_checks CASE SCANS: the checks every streaming case shares.
stream_checks() {
	local c=$1 scans=$2 r step min max i
	r=$(line "$c" RESULT)
	if [ -z "$r" ]; then
		fail "$c: no RESULT line"
		return
	fi
	num_check "$c: scans received = $scans exactly" "$(field "$r" scans)" "v == $scans"
	num_check "$c: command rate exactly 2000 Hz" "$(field "$r" rate_hz)" "v == 2000"
	num_check "$c: command period exactly 500000 ns" "$(field "$r" period_ns)" "v == 500000"
	num_check "$c: guest clock sees 2000 Hz within 5 %" "$(field "$r" wall_rate_hz)" \
		"v >= 1900 && v <= 2100"
	num_check "$c: crank frequency 10 Hz within 0.1 %" "$(field "$r" freq_hz)" \
		"v >= $crank * 0.999 && v <= $crank * 1.001"
	num_check "$c: no overrun" "$(field "$r" overrun)" "v == 0"
	num_check "$c: no partial scan left over" "$(field "$r" leftover_bytes)" "v == 0"

	step=$(awk -v a=$amp -v f=$crank -v r=2000 'BEGIN { printf "%.6f", 2 * a * f / r }')
	min=$(field "$r" ch0_min)
	max=$(field "$r" ch0_max)
	num_check "$c: sawtooth minimum -1 V within 1 % (+ one step $step V)" "$min" \
		"v >= -$amp * 1.01 && v <= -$amp + $step + $amp * 0.01"
	num_check "$c: sawtooth maximum +1 V within 1 % (- one step $step V)" "$max" \
		"v <= $amp * 1.01 && v >= $amp - $step - $amp * 0.01"
	num_check "$c: sawtooth amplitude 1 V within 1 %" \
		"$(awk -v a="$min" -v b="$max" -v s="$step" 'BEGIN { if (a != "" && b != "") printf "%.6f", (b - a + s) / 2 }')" \
		"v >= $amp * 0.99 && v <= $amp * 1.01"
	num_check "$c: square wave low -1 V within 1 %" "$(field "$r" ch1_min)" \
		"v >= -$amp * 1.01 && v <= -$amp * 0.99"
	num_check "$c: square wave high +1 V within 1 %" "$(field "$r" ch1_max)" \
		"v >= $amp * 0.99 && v <= $amp * 1.01"
	for i in 2 3 4 5 6 7; do
		num_check "$c: channel $i flat at 0 V within 1 LSB" \
			"$(absmax "$(field "$r" "ch${i}_min")" "$(field "$r" "ch${i}_max")")" \
			"v <= $lsb"
	done
}

exit_check normal 0
stream_checks normal 4000

exit_check none 0
stream_checks none 2000

exit_check split 0
stream_checks split 2000

exit_check stall 0
r=$(line stall RESULT)
if [ -n "$r" ]; then
	num_check "stall: overrun reported" "$(field "$r" overrun)" "v == 1"
	buf_samples=$(( $(field "$r" buffer) / 2 ))
	num_check "stall: the full buffer ($buf_samples samples) was delivered before EPIPE" \
		"$(field "$r" samples_before_overrun)" "v >= $buf_samples && v < 32000"
	if grep -q '^stall: comedi-probe: buffer overrun (read: EPIPE)' "$out/console.log"; then
		pass "stall: overrun message names EPIPE"
	else
		fail "stall: no overrun message naming EPIPE"
	fi
else
	fail "stall: no RESULT line"
fi

exit_check rounded 3
r=$(line rounded REFUSED)
if [ -n "$r" ]; then
	num_check "rounded: refusal names the rate asked for" "$(field "$r" rate_hz)" "v == 3200"
	num_check "rounded: refusal names the driver's rate" "$(field "$r" driver_rate_hz)" \
		"v == 3194.888"
	num_check "rounded: driver's period is 313000 ns" "$(field "$r" driver_period_ns)" "v == 313000"
	if grep -q '^rounded: comedi-probe: .*3194\.888 Hz.*3200 Hz' "$out/console.log"; then
		pass "rounded: message names both rates"
	else
		fail "rounded: message does not name both rates"
	fi
else
	fail "rounded: no REFUSED line"
fi
if line rounded RESULT | grep -q .; then
	fail "rounded: acquired anyway"
else
	pass "rounded: nothing acquired"
fi

echo "comedi-vm: $passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
