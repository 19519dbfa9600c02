#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench analyse as a technician runs it: the golden run as a table, as
# JSON and with --trace-out; and every kind of bad input (options, rig
# file, calibration file, CSV repetitions) refused with exit status 2, a
# message naming the file, line and field on stderr, nothing on stdout and
# no half-written --trace-out file.
#
# Environment: WINGBENCH, WB_GOLDEN; optionally WB_WRAPPER (e.g. valgrind).

. "$(dirname "$0")/cli-common.sh" cli-analyse

cp "$RUN"/rig.ini "$RUN"/FT90017.cal "$RUN"/rep0[1-3].csv .

REPS="rep01.csv rep02.csv rep03.csv"

# --- a good run -----------------------------------------------------------
checks=$((checks + 1))
# shellcheck disable=SC2086
if ! wb analyse --rig rig.ini --freq 20 $REPS >table 2>err; then
	fail "analyse of the golden repetitions failed: $(cat err)"
elif ! grep -q '^mean lift .* N .*95 %' table || ! grep -q 'rep03.csv' table; then
	fail "table lacks the mean lift or the repetitions: $(cat table)"
fi
checks=$((checks + 1))
# shellcheck disable=SC2086
if ! wb analyse --rig rig.ini --freq 20 --json --trace-out lift.csv $REPS >json 2>err; then
	fail "analyse --json failed: $(cat err)"
else
	for key in mean_lift_n peak_lift_n min_lift_n rep_mean_lift_n rep_sd_n ci95_n mean_power_w \
		energy_per_cycle_j lift_per_watt power_loading_g_per_w cycles samples_per_cycle freq_hz; do
		grep -q "\"$key\":" json || fail "JSON lacks $key"
	done
	[ "$(head -1 lift.csv)" = phase,t_s,lift_n ] || fail "trace-out header is not phase,t_s,lift_n"
	cycles=$(awk -F': *' '/"cycles":/ { gsub(/,/, "", $2); print $2; exit }' json)
	m=$(awk -F': *' '/"samples_per_cycle":/ { gsub(/,/, "", $2); print $2; exit }' json)
	lines=$(($(wc -l <lift.csv) - 1))
	[ "$lines" -eq $((cycles * m)) ] || fail "trace-out has $lines values, expected $cycles x $m"
	# Its time base: phase i / M cycles, t_s i / (M f) seconds at 20 Hz.
	awk -F, -v m="$m" 'NR > 1 { i = NR - 2; if ($1 + 0 != i / m || ($2 - i / (m * 20)) ^ 2 > 1e-24) bad++ }
		END { exit bad > 0 }' lift.csv || fail "trace-out: phase or t_s is not i/M, i/(M f)"
	# "-" is standard output, the trace alone.
	# shellcheck disable=SC2086
	wb analyse --rig rig.ini --freq 20 --trace-out - $REPS >stdout.csv 2>err || fail "--trace-out -: $(cat err)"
	cmp -s stdout.csv lift.csv || fail "--trace-out - is not the trace file's text"
	[ ! -e ./- ] || fail "--trace-out - made a file named -"
fi
# The filter options change the peak, never the mean.
# shellcheck disable=SC2086
m1=$(wb analyse --rig rig.ini --freq 20 --json $REPS | awk '/"mean_lift_n":/ { print $2; exit }')
# shellcheck disable=SC2086
m2=$(wb analyse --rig rig.ini --freq 20 --json --order 2 --atten 20 --cutoff-hz 300 $REPS |
	awk '/"mean_lift_n":/ { print $2; exit }')
checks=$((checks + 1))
[ -n "$m1" ] && [ "$m1" = "$m2" ] || fail "mean lift changed with the filter: $m1 vs $m2"

# --- options ----------------------------------------------------------------
refused 2 'rig is required' analyse --freq 20 rep01.csv
refused 2 'freq is required' analyse --rig rig.ini rep01.csv
refused 2 '\-\-freq: expected a number' analyse --rig rig.ini --freq 20Hz rep01.csv
refused 2 'no repetition' analyse --rig rig.ini --freq 20
refused 2 '\-\-cutoff-hz: give the cut-off as a multiple of the flapping frequency or in Hz, not both' analyse --rig rig.ini --freq 20 --cutoff-mult 8 --cutoff-hz 100 rep01.csv
refused 2 '\-\-order: expected a filter order from 1 to 16, got "17"' analyse --rig rig.ini --freq 20 --order 17 rep01.csv
# Zero is a value, never "not given": refused like any other out of range;
# a number that is no order gets the range too.
refused 2 '\-\-order: expected a filter order from 1 to 16, got "0"' analyse --rig rig.ini --freq 20 --order 0 rep01.csv
refused 2 '\-\-order: expected a filter order from 1 to 16, got "-1"' analyse --rig rig.ini --freq 20 --order -1 rep01.csv
refused 2 '\-\-order: expected a filter order from 1 to 16, got "4.5"' analyse --rig rig.ini --freq 20 --order 4.5 rep01.csv
refused 2 '\-\-atten: expected an attenuation above 0 dB, got 0' analyse --rig rig.ini --freq 20 --atten 0 rep01.csv
refused 2 '\-\-cutoff-mult: expected a multiple of the flapping frequency above 0, got 0' analyse --rig rig.ini --freq 20 --cutoff-mult 0 rep01.csv
refused 2 '\-\-cutoff-hz: expected a frequency above 0 Hz, got 0' analyse --rig rig.ini --freq 20 --cutoff-hz 0 rep01.csv
refused 2 '\-\-freq: expected a frequency above 0 Hz, got 0' analyse --rig rig.ini --freq 0 rep01.csv
# --db belongs before the subcommand: said so.
refused 2 '^wingbench: --db goes before the subcommand: wingbench --db PATH analyse' analyse --db x.db --rig rig.ini --freq 20 rep01.csv
refused 2 'half the ensemble rate' analyse --rig rig.ini --freq 20 --cutoff-hz 1500 rep01.csv
refused 2 'quarter of the sample rate' analyse --rig rig.ini --freq 900 rep01.csv
refused 2 'unknown option' analyse --rig rig.ini --freq 20 --frob rep01.csv
rm -f lift2.csv
refused 2 'half the ensemble rate' analyse --rig rig.ini --freq 20 --cutoff-hz 1500 --trace-out lift2.csv rep01.csv
checks=$((checks + 1))
[ ! -e lift2.csv ] || fail "a failed analysis left a --trace-out file"

# --- the rig file ---------------------------------------------------------------
sed 's/^tare_s = 0.5/tare_s = -1/' rig.ini >bad-range.ini
refused 2 '^wingbench: bad-range\.ini:[0-9]+: run\.tare_s: ' analyse --rig bad-range.ini --freq 20 rep01.csv
printf '[run]\ntare_seconds = 1\n' >bad-key.ini
refused 2 'bad-key\.ini:2: run\.tare_seconds' analyse --rig bad-key.ini --freq 20 rep01.csv
sed 's/^calibration = .*/calibration = nowhere.cal/' rig.ini >no-cal.ini
refused 2 '^wingbench: no-cal\.ini:[0-9]+: sensor\.calibration: .*nowhere\.cal: No such file' analyse --rig no-cal.ini --freq 20 rep01.csv
grep -v '^calibration' rig.ini >none.ini
refused 2 'names no calibration' analyse --rig none.ini --freq 20 rep01.csv
refused 2 'missing\.ini: No such file' analyse --rig missing.ini --freq 20 rep01.csv

# --- the calibration file --------------------------------------------------------
badcal() { # NAME: a rig file pointing at NAME
	sed "s/^calibration = .*/calibration = $1/" rig.ini >"$1.ini"
}
head -c 900 FT90017.cal >cut.cal
badcal cut.cal
refused 2 'cut\.cal:[0-9]+: .*XML' analyse --rig cut.cal.ini --freq 20 rep01.csv
sed '/Axis Name="Fz"/s/ 0\.34828 / /' FT90017.cal >five.cal
badcal five.cal
refused 2 'five\.cal:7: Axis Fz: 5 values, expected 6' analyse --rig five.cal.ini --freq 20 rep01.csv
grep -v BasicTransform FT90017.cal >nobt.cal
badcal nobt.cal
refused 2 'nobt\.cal:[0-9]+: .*BasicTransform' analyse --rig nobt.cal.ini --freq 20 rep01.csv
sed 's/ForceUnits="N"/ForceUnits="stone"/' FT90017.cal >units.cal
badcal units.cal
refused 2 'units\.cal:[0-9]+: .*stone' analyse --rig units.cal.ini --freq 20 rep01.csv
sed '/Axis Name="Fx"/s/102\.93815/1O2.93815/' FT90017.cal >nonnum.cal
badcal nonnum.cal
refused 2 'nonnum\.cal:5: Axis Fx' analyse --rig nonnum.cal.ini --freq 20 rep01.csv

# --- the repetitions ----------------------------------------------------------------
sed '5s/^\([^,]*\),\([^,]*\),[^,]*,/\1,\2,abc,/' rep01.csv >nonnum.csv
refused 2 '^wingbench: nonnum\.csv:5: column 3 \(sg1\): expected a number, got "abc"' \
	analyse --rig rig.ini --freq 20 rep02.csv nonnum.csv
sed '7s/$/,1/' rep01.csv >ragged.csv
refused 2 'ragged\.csv:7: row has 11 fields, header has 10' analyse --rig rig.ini --freq 20 ragged.csv
sed '1s/sg1/sgX/' rep01.csv >header.csv
refused 2 'header\.csv:1: column 3 \(sgX\): expected column "sg1"' analyse --rig rig.ini --freq 20 header.csv
sed '100d' rep01.csv >gap.csv
refused 2 'gap\.csv:100: column 1 \(t_s\): time step' analyse --rig rig.ini --freq 20 gap.csv
sed '9s/,[^,]*$/,nan/' rep01.csv >nan.csv
refused 2 'nan\.csv:9: column 10 \(trigger\): expected a finite number' analyse --rig rig.ini --freq 20 nan.csv
awk -F, -v OFS=, 'NR > 1 { $10 = 0 } { print }' rep01.csv >flat.csv
refused 2 'flat\.csv: repetition 1: 0 crank trigger edges.*no whole cycle' analyse --rig rig.ini --freq 20 flat.csv
head -c 0 rep01.csv >empty.csv
refused 2 'empty\.csv: empty file' analyse --rig rig.ini --freq 20 empty.csv
head -1 rep01.csv >header-only.csv
refused 2 'header-only\.csv: no data rows' analyse --rig rig.ini --freq 20 header-only.csv
head -300 rep01.csv >short.csv
refused 2 'short\.csv: .*shorter than its tare window' analyse --rig rig.ini --freq 20 short.csv
refused 2 'gone\.csv: No such file' analyse --rig rig.ini --freq 20 rep01.csv gone.csv
tail -n +2 rep01.csv >nohead.csv
refused 2 '^wingbench: nohead\.csv:1: no header line: the first line holds numbers' analyse --rig rig.ini --freq 20 nohead.csv
refused 2 '^wingbench: FT90017\.cal:1: an XML file \(an ATI calibration\?\), not a repetition' analyse --rig rig.ini --freq 20 rep01.csv FT90017.cal

# --- the analysis's checks, on runs of the simulated rig ------------------------------
# reps_of FILE.json: the repetitions' mean lifts, one a line.
reps_of() {
	awk '/"rep_mean_lift_n": \[/ { on = 1; next } on && /\]/ { exit } on { x = $1; sub(/,$/, "", x); print x }' "$1"
}

# Another rate: a file recorded at another rate analyses, repetition by
# repetition, as it does at its own rate (DESIGN.md steps 1 and 5: the
# tare from the file's own samples, the channels held at their ends for
# the resampler). A start-up transient in the tare window shifted the
# bias by up to 0.3 % of the lift here.
for c in 1 2 3; do
	choose rate 1000 1500 2500 3000 4410 5000 8000 10000
	draw freq 8 25
	sim "rate$c" "$freq" rate="$rate" reps=3 seed="$c$SEED" >/dev/null || fail "simrun at $rate Hz"
	sed -i "s/^rate_hz = .*/rate_hz = $rate/" "rate$c/rig.ini"
	wb analyse --rig "rate$c/rig.ini" --freq "$freq" --json "rate$c"/rep*.csv >own.json 2>err ||
		fail "analyse at its own rate $rate Hz: $(cat err)"
	wb analyse --rig rig.ini --freq "$freq" --json "rate$c"/rep*.csv >conv.json 2>err ||
		fail "analyse of $rate Hz at 2000 Hz: $(cat err)"
	checks=$((checks + 1))
	paste <(reps_of own.json) <(reps_of conv.json) | awk -v r="$rate" -v f="$freq" '
		{ n++; d = ($2 - $1) / $1; if (d < 0) d = -d; if (d > 5e-4) { print "rep " n ": " $2 " at 2000 Hz, " $1 " at " r " Hz"; bad++ } }
		END { exit bad > 0 || n != 3 }' || fail "a $rate Hz file at $freq Hz analysed at 2000 Hz strays from its own rate's analysis"
done

# A wrong nominal frequency: refused, naming the repetition and both
# frequencies; a few percent off is analysed as before; the tolerance is a
# rig key and an option.
sim f20 20 reps=2 >/dev/null || fail "simrun at 20 Hz"
refused 2 '^wingbench: f20/rep01\.csv: repetition 1: measured at 2[0-9.]* Hz, more than 10 % from the nominal 40 Hz' \
	analyse --rig rig.ini --freq 40 f20/rep*.csv
refused 2 'repetition 1: measured at .* more than 10 % from the nominal 15 Hz' \
	analyse --rig rig.ini --freq 15 f20/rep*.csv
checks=$((checks + 1))
wb analyse --rig rig.ini --freq 21 f20/rep*.csv >/dev/null 2>err || fail "5 % off refused: $(cat err)"
refused 2 'more than 4 % from the nominal 21 Hz' analyse --rig rig.ini --freq 21 --freq-tolerance 4 f20/rep*.csv
checks=$((checks + 1))
wb analyse --rig rig.ini --freq 15 --freq-tolerance 40 f20/rep*.csv >/dev/null 2>err ||
	fail "--freq-tolerance 40: $(cat err)"
sed 's/^\[run\]$/[run]\nfreq_tolerance_pct = 3/' rig.ini >tol.ini
refused 2 'more than 3 % from the nominal 21 Hz' analyse --rig tol.ini --freq 21 f20/rep*.csv
for bad in 0 -1 51 x 1e999; do
	refused 2 '^wingbench: --freq-tolerance: .*above 0 and at most 50' \
		analyse --rig rig.ini --freq 20 --freq-tolerance "$bad" f20/rep*.csv
done

# A noisy trigger: 0.9 V rms on the 5 V pulses. Refused for its cycles
# without the rig's means of rejecting noise; with hysteresis and a minimum
# pulse width it analyses to the clean trigger's result.
sim noisy 20 reps=2 trigger_noise=0.9 >/dev/null || fail "simrun with trigger noise"
refused 2 'repetition 1: cycle [0-9]+ lasts .* beyond \+-25 % of the median .*spurious or missed crank trigger edges' \
	analyse --rig rig.ini --freq 20 noisy/rep*.csv
sed 's/^threshold_v = .*/threshold_v = 2.5\nhysteresis_v = 2\nmin_pulse_s = 0.002/' rig.ini >schmitt.ini
wb analyse --rig schmitt.ini --freq 20 --json noisy/rep*.csv >noisy.json 2>err || fail "noisy trigger with hysteresis: $(cat err)"
wb analyse --rig rig.ini --freq 20 --json f20/rep*.csv >clean.json 2>err || fail "clean trigger: $(cat err)"
checks=$((checks + 1))
paste <(reps_of noisy.json) <(reps_of clean.json) | awk '
	{ n++; d = ($2 - $1) / $2; if (d < 0) d = -d; if (d > 0.005) bad++ } END { exit bad > 0 || n != 2 }' ||
	fail "the noisy trigger with hysteresis and a minimum pulse strays from the clean one: $(reps_of noisy.json | tr '\n' ' ') vs $(reps_of clean.json | tr '\n' ' ')"
sed 's/^threshold_v = .*/threshold_v = 2.5\nmin_pulse_s = -1/' rig.ini >badpulse.ini
refused 2 'badpulse\.ini:[0-9]+: trigger\.min_pulse_s: ' analyse --rig badpulse.ini --freq 20 f20/rep01.csv

# The same repetition twice, or two files of the same samples: refused.
cp f20/rep01.csv same.csv
refused 2 'f20/rep01\.csv.*twice' analyse --rig rig.ini --freq 20 f20/rep01.csv f20/rep02.csv f20/rep01.csv
refused 2 'same\.csv: repetition 2: the same samples as f20/rep01\.csv' analyse --rig rig.ini --freq 20 f20/rep01.csv same.csv
# --- trace files ---------------------------------------------------------------------
# The daemon's own trace files give the same numbers as the CSVs they hold;
# damaged or cut-short ones are refused, a cut-short one used on request.
if [ -n "${CSV2TRACE:-}" ]; then
	for r in rep01 rep02 rep03; do
		"$CSV2TRACE" $r.csv $r.wbt || fail "csv2trace $r.csv"
	done
	# shellcheck disable=SC2086
	a=$(wb analyse --rig rig.ini --freq 20 --json $REPS | grep -v '"file"')
	b=$(wb analyse --rig rig.ini --freq 20 --json rep01.wbt rep02.wbt rep03.wbt | grep -v '"file"')
	checks=$((checks + 1))
	[ -n "$a" ] && [ "$a" = "$b" ] || fail "trace files do not give the CSVs' results"
	head -c 400000 rep02.wbt >cut.wbt
	refused 2 'cut\.wbt: truncated after block [0-9]+ of an unclosed trace.*allow-truncated' \
		analyse --rig rig.ini --freq 20 rep01.wbt cut.wbt
	checks=$((checks + 1))
	wb analyse --rig rig.ini --freq 20 --allow-truncated rep01.wbt cut.wbt >out 2>err ||
		fail "--allow-truncated refused a cut-short trace: $(cat err)"
	cp rep02.wbt flip.wbt
	chmod u+w flip.wbt
	printf '\125' | dd of=flip.wbt bs=1 seek=300000 conv=notrunc 2>/dev/null
	refused 2 'flip\.wbt: .*block [0-9]+ at byte [0-9]+: checksum mismatch' \
		analyse --rig rig.ini --freq 20 --allow-truncated rep01.wbt flip.wbt
	head -c 100 rep01.wbt >header.wbt
	refused 2 'header\.wbt: ' analyse --rig rig.ini --freq 20 header.wbt
fi

finish
