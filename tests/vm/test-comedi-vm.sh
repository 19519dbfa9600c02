#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# test-comedi-vm.sh BUILD_DIR WINGBENCHD WINGBENCH WB_VM_CHECK: the project's
# Comedi source and wingbenchd against the kernel's comedi_test driver, in
# the VM of vm.sh (issue 11). The board is attached as 1000000,100000: a
# +-1 V sawtooth on channel 0 and a +-1 V square wave on channel 1 with a
# period of 100 ms (a 10 Hz crank), channels 2-7 at 0 V. The rig is
# tests/vm/comedi-test.ini (and .cal); the guest prints what it measured
# and the host checks it:
#
#   refused   wingbenchd will not start on a rate the driver rounds (3200 Hz
#             becomes 3194.888 Hz: both named, at the rig file's line), on a
#             device that is not there or has no board attached, or on
#             differential inputs the board does not have (aref's default).
#   drive     the analog-output drive: 0 V when made, at start and at stop;
#             a setting read back within an LSB; clamped to 0 .. max_v.
#   source    the source itself, without the daemon: 1 s at 2000 Hz gives
#             2000 frames exactly, contiguous, 10 Hz within 0.1 %; 1.5 s
#             oversampled 4 times (8000 Hz decimated by libsoxr) the same.
#   run       a real run through wingbenchd: two repetitions of 0.5 s tare,
#             1 s settle, 1 s measurement (wingbench start --wait --json),
#             undriven. Each trace has 5000 frames exactly at exactly
#             2000 Hz, taking 2.5 s of the guest's clock within 5 % (and
#             a block of 0.1 s, as frames come in blocks); the
#             crank at 10 Hz within 0.1 %; the sawtooth +-1 V within 1 %,
#             every step of it one step (no sample lost or doubled); the
#             silent channels within an LSB of 0 V, the gauge not wired at
#             0 V exactly. The run is done, with results, in the database
#             with source comedi.
#   overrun   the subdevice's buffer limited to one page (wb-vm-check
#             maxbuf, the test-only knob), wingbenchd stopped (SIGSTOP)
#             for 0.5 s in the middle of a repetition: the run fails with
#             the overrun as its reason, and the trace holds every frame
#             before it (as many as the reason says, the sawtooth unbroken).
#
# The console log is BUILD_DIR/vm/comedi-vm.log; the kernel cache
# WINGBENCH_VM_CACHE, else BUILD_DIR/vm/cache. Exits 0 all passed, 1 any
# failed, 77 skipped (vm.sh: no kernel package to be had, no QEMU).

set -u

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [ $# -ne 4 ]; then
	echo "usage: $0 BUILD_DIR WINGBENCHD WINGBENCH WB_VM_CHECK" >&2
	exit 2
fi
mkdir -p "$1/vm" || exit 1
out=$(cd "$1/vm" && pwd)
cache=${WINGBENCH_VM_CACHE:-$out/cache}
case $cache in
/*) ;;
*) cache=$PWD/$cache ;;
esac
progs=()
for b in "$2" "$3" "$4"; do
	[ -f "$b" ] && [ -x "$b" ] || { echo "FAIL: $b is not a program"; exit 1; }
	progs+=("$(cd "$(dirname "$b")" && pwd)/$(basename "$b")")
done
command -v python3 >/dev/null || { echo "FAIL: the host checks need python3"; exit 1; }
log=$out/comedi-vm.log
cd "$out" || exit 1

# ---------------------------------------------------------------------------
# The guest's part. Every line a case prints, stdout and stderr, goes out
# with the case's name before it, then "NAME: EXIT <status>".

cat >"$out/comedi-vm-guest.sh" <<'EOF'
run() {
	name=$1
	shift
	"$@" >/tmp/out 2>&1
	rc=$?
	sed "s/^/$name: /" /tmp/out
	echo "$name: EXIT $rc"
}
up() { cut -d' ' -f1 /proc/uptime; }
# until the daemon answers on socket $1
wait_daemon() {
	i=0
	until wingbench --socket "$1" status >/dev/null 2>&1 || [ $i -ge 100 ]; do
		sleep 0.05
		i=$((i + 1))
	done
}
etc=/etc/wingbench
rig=$etc/comedi-test.ini
start="--wing Wing8235 --veins 0.5,0.8 --freq 10 --amplitude 45 --k 1.282"

comedi_config /dev/comedi0 comedi_test 1000000,100000 || exit 10
mkdir -p /var/lib/refused /var/lib/wb

# Rigs wingbenchd must refuse (a time limit, should one start after all).
sed 's/^rate_hz = 2000/rate_hz = 3200/' $rig >$etc/rounded.ini
sed 's|^device = .*|device = /dev/comedi9|' $rig >$etc/nodevice.ini
sed 's|^device = .*|device = /dev/comedi1|' $rig >$etc/unattached.ini
sed '/^aref = /d' $rig >$etc/diff.ini
for r in rounded nodevice unattached diff; do
	run "refused-$r" timeout 10 wingbenchd --rig $etc/$r.ini --state-dir /var/lib/refused \
		--socket /run/refused.sock
done

# The drive, on the board's analog output.
sed '/^drive = none/d' $rig >$etc/drive.ini
printf 'drive = comedi\ndrive_subdevice = 1\ndrive_channel = 0\nmax_v = 5\n' >>$etc/drive.ini
run drive wb-vm-check drive $etc/drive.ini 2.5 20 -3 1.25

# The source itself, plain and oversampled.
run source-plain wb-vm-check source $rig 1
awk '{ print } /^rate_hz/ { print "oversample = 4" }' $rig >$etc/over.ini
run source-over wb-vm-check source $etc/over.ini 1.5

# A run through the daemon.
wingbenchd --rig $rig --state-dir /var/lib/wb --socket /run/wb.sock >/tmp/daemon1.log 2>&1 &
dpid=$!
wait_daemon /run/wb.sock
t0=$(up)
run run wingbench --socket /run/wb.sock start $start --reps 2 --wait --json
echo "run: UPTIME $t0 $(up)"
run runs1 wingbench --db /var/lib/wb/wingbench.db runs --format json
for f in /var/lib/wb/wingbench.traces/run-000001/rep-*.wbt; do
	run trace1 wb-vm-check trace "$f" 0
done
kill $dpid
wait $dpid
echo "daemon1: EXIT $?"
ls -l /run/wb.sock 2>&1 | sed 's/^/daemon1: LEFT /'
rm -f /run/wb.sock

# An overrun: a buffer of one page (128 ms of scans) and the daemon
# stopped for 0.5 s in the settle time of its repetition.
run maxbuf wb-vm-check maxbuf /dev/comedi0 0 4096
wingbenchd --rig $rig --state-dir /var/lib/wb --socket /run/wb.sock >/tmp/daemon2.log 2>&1 &
dpid=$!
wait_daemon /run/wb.sock
wingbench --socket /run/wb.sock start $start --reps 1 --settle 1 --measure 1 --wait --json \
	>/tmp/overrun 2>&1 &
cpid=$!
sleep 1
kill -STOP $dpid
sleep 0.5
kill -CONT $dpid
wait $cpid
rc=$?
sed 's/^/overrun: /' /tmp/overrun
echo "overrun: EXIT $rc"
run runs2 wingbench --db /var/lib/wb/wingbench.db runs --format json
for f in /var/lib/wb/wingbench.traces/run-000002/rep-*.wbt; do
	run trace2 wb-vm-check trace "$f" 0
done
kill $dpid
wait $dpid
echo "daemon2: EXIT $?"
sed 's/^/daemon1: /' /tmp/daemon1.log
sed 's/^/daemon2: /' /tmp/daemon2.log
EOF

start_s=$(date +%s.%N)
"$here/vm.sh" --cache "$cache" --timeout 60 \
	--bin "${progs[0]}:/usr/bin/wingbenchd" --bin "${progs[1]}:/usr/bin/wingbench" \
	--bin "${progs[2]}:/usr/bin/wb-vm-check" \
	--file "$here/comedi-test.ini:/etc/wingbench/comedi-test.ini" \
	--file "$here/comedi-test.cal:/etc/wingbench/comedi-test.cal" \
	--script "$out/comedi-vm-guest.sh" | tee "$log"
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

# lines CASE: what the case printed, its prefix taken off.
lines() { sed -n "s/^$1: //p" "$log"; }
# line CASE WORD [N]: the case's Nth (default first) line starting WORD.
line() { lines "$1" | sed -n "s/^$2 //p" | sed -n "${3:-1}p"; }
# field LINE KEY: the value of KEY=value in LINE.
field() { tr ' ' '\n' <<<"$1" | sed -n "s/^$2=//p" | head -n 1; }

# num WHAT VALUE EXPR: EXPR (awk, v = VALUE) holds.
num() {
	local what=$1 v=$2 expr=$3
	if [ -n "$v" ] && awk -v v="$v" "BEGIN { exit !($expr) }"; then
		pass "$what ($v)"
	else
		fail "$what (got '${v:-nothing}')"
	fi
}
# has CASE REGEX WHAT: one of the case's lines matches.
has() {
	if lines "$1" | grep -Eq -- "$2"; then
		pass "$1: $3"
	else
		fail "$1: $3 (no line matches /$2/)"
	fi
}
exit_is() { # CASE EXPR
	num "$1: exit status" "$(lines "$1" | sed -n 's/^EXIT //p' | tail -n 1)" "$2"
}
# json CASE PY: PY (python, j = the case's JSON output) holds; prints what
# it evaluates to on failure.
json() {
	local c=$1 expr=$2 what=$3
	# the document is the output from its first line that opens one
	if lines "$c" | python3 -c "
import json, sys
text = sys.stdin.read()
starts = [i for i, l in enumerate(text.split(chr(10))) if l in ('{', '[')]
j = json.JSONDecoder().raw_decode(chr(10).join(text.split(chr(10))[starts[0]:]))[0]
sys.exit(0 if ($expr) else 1)" 2>/dev/null; then
		pass "$c: $what"
	else
		fail "$c: $what"
	fi
}

if [ "$vm_rc" -eq 0 ]; then
	pass "guest ran the script to its end"
else
	fail "guest run failed (vm.sh status $vm_rc)"
fi

amp=1.0
lsb=$(awk 'BEGIN { printf "%.9f", 20 / 65535 }')

# refused
for r in rounded nodevice unattached diff; do
	exit_is "refused-$r" "v != 0 && v != 124"
	if lines "refused-$r" | grep -q '^wingbenchd: ready'; then
		fail "refused-$r: the daemon started"
	fi
done
has refused-rounded 'rounded\.ini:[0-9]+: daq\.rate_hz: /dev/comedi0 \(comedi_test\) would sample at 3194\.888 Hz \(a scan period of 313000 ns\), not at the 3200 Hz asked for \(312500 ns\)' \
	"names the driver's rate and the rate asked for, at the rig file's line"
has refused-nodevice 'nodevice\.ini:[0-9]+: daq\.device: cannot open /dev/comedi9: No such file or directory' \
	"a device that is not there, named at its line"
has refused-unattached 'unattached\.ini:[0-9]+: daq\.device: cannot open /dev/comedi1: .*no board is attached to it' \
	"a device with no board attached"
has refused-diff 'diff\.ini: daq\.aref: subdevice 0 of /dev/comedi0 \(comedi_test\) has no diff inputs \(it offers ground\)' \
	"aref's default, diff, on a board without it"

# drive
exit_is drive "v == 0"
d=$(line drive DRIVE)
num "drive: the source has a drive" "$(field "$d" has_drive)" "v == 1"
step5=$(awk 'BEGIN { printf "%.9f", 10 / 65535 }')
num "drive: 0 V once made" "$(field "$d" made)" "v >= -$step5 && v <= $step5"
num "drive: 2.5 V read back within an LSB" "$(field "$d" read0)" "v >= 2.5 - $step5 && v <= 2.5 + $step5"
num "drive: 20 V clamped to max_v 5 V" "$(field "$d" read1)" "v >= 5 - $step5 && v <= 5"
num "drive: -3 V clamped to 0 V" "$(field "$d" read2)" "v >= -$step5 && v <= $step5"
num "drive: 1.25 V read back" "$(field "$d" read3)" "v >= 1.25 - $step5 && v <= 1.25 + $step5"
num "drive: 0 V at start" "$(field "$d" after_start)" "v >= -$step5 && v <= $step5"
num "drive: 0 V at stop" "$(field "$d" after_stop)" "v >= -$step5 && v <= $step5"

# source_checks CASE FRAMES: the source run directly
source_checks() {
	local c=$1 frames=$2 s
	exit_is "$c" "v == 0"
	s=$(line "$c" SOURCE)
	num "$c: rate exactly 2000 Hz" "$(field "$s" rate_hz)" "v == 2000"
	num "$c: $frames frames exactly" "$(field "$s" frames)" "v == $frames"
	num "$c: indices contiguous" "$(field "$s" bad_index)" "v == 0"
	num "$c: no error" "$(field "$s" error)" "v == 0"
	num "$c: crank 10 Hz within 0.1 %" "$(field "$s" freq_hz)" "v >= 9.99 && v <= 10.01"
	num "$c: square wave low -1 V within 1 %" "$(field "$s" square_lo)" "v >= -1.01 && v <= -0.99"
	num "$c: square wave high +1 V within 1 %" "$(field "$s" square_hi)" "v >= 0.99 && v <= 1.01"
	num "$c: no drive (drive = none)" "$(field "$s" has_drive)" "v == 0"
	num "$c: rails of the +-10 V range" "$(field "$s" rail_hi_v)" "v == 10"
}
source_checks source-plain 2000
num "source-plain: 1 s of frames in 1 s of the guest's clock within 5 % (and a block)" \
	"$(field "$(line source-plain SOURCE)" wall_s)" "v >= 0.95 && v <= 1.1 * 1.05"
source_checks source-over 3000
num "source-plain: the sawtooth unbroken" "$(field "$(line source-plain SOURCE)" saw_gaps)" "v == 0"
num "source-over: oversampled 4 times" "$(field "$(line source-over SOURCE)" oversample)" "v == 4"

# the run through the daemon
exit_is run "v == 0"
json run 'j["state"] == "done" and isinstance(j["results"], dict)' "run done, with results"
json run 'j["results"]["cycles"] >= 9 and j["results"]["samples_per_cycle"] == 200' \
	"whole cycles of 200 samples analysed"
json run 'len(j["results"]["repetitions"]) == 2 and all(abs(r["freq_hz"] / 10 - 1) <= 0.001 for r in j["results"]["repetitions"])' \
	"the analysis measured the crank at 10 Hz within 0.1 % in both repetitions"
json run 'all(r["saturated_samples"] == 0 for r in j["results"]["repetitions"])' \
	"no saturated samples"
json runs1 '[(r["id"], r["state"], r["source"], r["reps_recorded"]) for r in j] == [(1, "done", "comedi", 2)]' \
	"the database has run 1 done, source comedi, 2 repetitions"
ntr=$(lines trace1 | grep -c '^TRACE ')
num "run: two repetitions' traces" "$ntr" "v == 2"
step=$(awk -v a=$amp 'BEGIN { printf "%.6f", 2 * a * 10 / 2000 }')
for i in $(seq 1 "$ntr"); do
	t=$(line trace1 TRACE "$i")
	c="run rep $i"
	num "$c: 5000 frames exactly (0.5 + 1 + 1 s at 2000 Hz)" "$(field "$t" frames)" "v == 5000"
	num "$c: rate exactly 2000 Hz" "$(field "$t" rate_hz)" "v == 2000"
	num "$c: trace closed whole" "$(field "$t" truncated)" "v == 0"
	# Frames come in blocks of 100 ms (lib/source.h): the last is seen up
	# to a block late.
	num "$c: 2.5 s of the guest's clock within 5 % (and a block of 0.1 s)" \
		"$(field "$t" elapsed_s)" "v >= 2.375 && v <= 2.6 * 1.05"
	num "$c: crank 10 Hz within 0.1 %" "$(field "$t" freq_hz)" "v >= 9.99 && v <= 10.01"
	num "$c: sawtooth minimum -1 V within 1 % (+ one step)" "$(field "$t" sg0_min)" \
		"v >= -$amp * 1.01 && v <= -$amp + $step + $amp * 0.01"
	num "$c: sawtooth maximum +1 V within 1 % (- one step)" "$(field "$t" sg0_max)" \
		"v <= $amp * 1.01 && v >= $amp - $step - $amp * 0.01"
	num "$c: sawtooth amplitude (max - min + step) / 2 = 1 V within 1 %" \
		"$(awk -v a="$(field "$t" sg0_min)" -v b="$(field "$t" sg0_max)" -v s="$step" \
			'BEGIN { if (a != "" && b != "") printf "%.6f", (b - a + s) / 2 }')" \
		"v >= $amp * 0.99 && v <= $amp * 1.01"
	num "$c: sawtooth step 2 A f / fs = $step V within 1 %" "$(field "$t" saw_step)" \
		"v >= $step * 0.99 && v <= $step * 1.01"
	num "$c: every step of the sawtooth one step (no sample lost)" "$(field "$t" saw_gaps)" "v == 0"
	num "$c: 24 or 25 wraps of the sawtooth" "$(field "$t" saw_wraps)" "v >= 24 && v <= 25"
	num "$c: square wave -1 V within 1 %" "$(field "$t" square_lo)" "v >= -1.01 && v <= -0.99"
	num "$c: square wave +1 V within 1 %" "$(field "$t" square_hi)" "v >= 0.99 && v <= 1.01"
	num "$c: silent channels within 1 LSB of 0 V" "$(field "$t" flat_max)" "v <= $lsb"
	num "$c: the gauge not wired at 0 V" "$(field "$t" none_max)" "v == 0"
done
# the overrun
exit_is overrun "v == 1"
json overrun 'j["state"] == "failed" and "overrun" in j["reason"]' "the run failed with the overrun as its reason"
has overrun '"reason": "repetition 1: an overrun: frames were lost after frame [0-9]+' \
	"the repetition named"
json runs2 '[(r["id"], r["state"], r["source"], "overrun" in (r["state_reason"] or "")) for r in j if r["id"] == 2] == [(2, "failed", "comedi", True)]' \
	"the database has run 2 failed by the overrun, source comedi"
lost=$(lines overrun | sed -n 's/.*frames were lost after frame \([0-9]*\).*/\1/p' | head -n 1)
t=$(line trace2 TRACE)
num "overrun: the trace holds every frame before it ($lost)" "$(field "$t" frames)" "v == ${lost:-0} && v > 0"
# How much came before the stall depends on how soon the guest started
# the run (a loaded host slows it): more than the page, less than whole.
num "overrun: the frames before the stall and the page of scans after it" \
	"$(field "$t" frames)" "v > 256 && v < 5000"
num "overrun: the sawtooth unbroken up to it" "$(field "$t" saw_gaps)" "v == 0"
num "overrun: the trace closed whole" "$(field "$t" truncated)" "v == 0"
has maxbuf 'MAXBUF .* max=4096' "the buffer limit lowered to a page"

for d in daemon1 daemon2; do
	num "$d: wingbenchd ended cleanly on SIGTERM" "$(lines $d | sed -n 's/^EXIT //p' | head -n 1)" "v == 0"
done
end_s=$(date +%s.%N)
echo "comedi-vm: wall time $(awk -v a="$start_s" -v b="$end_s" 'BEGIN { printf "%.1f", b - a }') s"
echo "comedi-vm: $passed passed, $failed failed"
[ "$failed" -eq 0 ] && [ "$passed" -gt 0 ]
