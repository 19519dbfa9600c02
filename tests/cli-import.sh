#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench import and replay with a real database: the golden run stored
# and analysed again from its traces; a changed or missing trace refused;
# bad input refused with nothing left behind (no row, no trace file, no
# folder); two imports at once both stored.
#
# Environment: WINGBENCH, WB_GOLDEN; optionally WB_WRAPPER.

. "$(dirname "$0")/cli-common.sh" cli-import

cp "$RUN"/rig.ini "$RUN"/FT90017.cal "$RUN"/rep*.csv .
DB=$tmp/lab.db
IMPORT="--rig rig.ini --wing Wing8235 --veins 0.5,0.8 --mass 1.55 --freq 20 --amplitude 45 --k 1.282"

json_num() { # KEY FILE: the first "KEY": number
	awk -v k="\"$1\":" '$1 == k { gsub(/,/, "", $2); print $2; exit }' "$2"
}

# --- import, then replay gives the same numbers as analyse --------------------
checks=$((checks + 1))
# shellcheck disable=SC2086
id=$(wb --db "$DB" import $IMPORT rep*.csv 2>err) || fail "import failed: $(cat err)"
[ "$id" = 1 ] || fail "first run id is '$id', expected 1"
[ "$(find lab.traces -name '*.wbt' | wc -l)" -eq 10 ] || fail "expected 10 trace files"
wb analyse --rig rig.ini --freq 20 --json rep*.csv >a.json
wb --db "$DB" replay 1 --json >r.json 2>err || fail "replay failed: $(cat err)"
for k in mean_lift_n peak_lift_n min_lift_n ci95_n mean_power_w lift_per_watt; do
	checks=$((checks + 1))
	[ "$(json_num $k a.json)" = "$(json_num $k r.json)" ] ||
		fail "replay $k $(json_num $k r.json) differs from analyse $(json_num $k a.json)"
done
grep -q '"wing": "Wing8235"' r.json || fail "replay JSON lacks the wing"
grep -q '"run": 1' r.json || fail "replay JSON lacks the run id"
checks=$((checks + 1))
wb --db "$DB" replay 1 >table 2>err || fail "replay table failed: $(cat err)"
grep -q '^mean lift' table || fail "replay table lacks the mean lift"
# The "file Hz" column: the rate each trace was recorded at, never nan.
checks=$((checks + 1))
[ "$(awk '$1 ~ /^[0-9]+$/ && $2 == "repetition" { print $7 }' table | sort -u)" = 2000 ] ||
	fail "replay table: file Hz is not 2000: $(grep repetition table)"
checks=$((checks + 1))
! grep -qi nan table || fail "replay table shows nan: $(cat table)"
# One repetition: singular.
# shellcheck disable=SC2086
wb analyse --rig rig.ini --freq 20 rep01.csv >one.txt 2>err || fail "analyse of one repetition: $(cat err)"
checks=$((checks + 1))
grep -q '^run  *1 repetition, [0-9]* whole cycles of ' one.txt || fail "one repetition: $(head -1 one.txt)"

# Other settings, saved beside the default analysis.
checks=$((checks + 1))
wb --db "$DB" replay 1 --order 2 --atten 20 --cutoff-mult 12 --save --json >s.json 2>err ||
	fail "replay --save failed: $(cat err)"
grep -q '"analysis": [0-9]' s.json || fail "replay --save gave no analysis id"
[ "$(json_num peak_lift_n s.json)" != "$(json_num peak_lift_n r.json)" ] ||
	fail "other filter settings gave the same peak"

# --- two writers at once ----------------------------------------------------------
# shellcheck disable=SC2086
wb --db "$DB" import $IMPORT rep01.csv rep02.csv rep03.csv >id2 2>err2 &
p1=$!
# shellcheck disable=SC2086
wb --db "$DB" import $IMPORT rep04.csv rep05.csv rep06.csv >id3 2>err3 &
p2=$!
checks=$((checks + 1))
wait $p1 || fail "concurrent import 1 failed: $(cat err2)"
wait $p2 || fail "concurrent import 2 failed: $(cat err3)"
[ "$(sort -n id2 id3 | tr '\n' ' ')" = "2 3 " ] || fail "concurrent imports gave ids $(cat id2 id3)"
wb --db "$DB" replay 2 >/dev/null 2>&1 || fail "replay of a concurrently imported run"
wb --db "$DB" replay 3 >/dev/null 2>&1 || fail "replay of a concurrently imported run"
# Four at once into a new database, three times: one's recovery never takes
# another's staging folder before its lock is held (it did, about one
# import in twenty).
for round in 1 2 3; do
	rm -rf four.db four.db-* four.traces
	pids=()
	for k in 1 2 3 4; do
		# shellcheck disable=SC2086
		wb --db four.db import $IMPORT "rep0$k.csv" "rep0$((k + 4)).csv" >/dev/null 2>"four$k" &
		pids+=($!)
	done
	checks=$((checks + 1))
	for k in 1 2 3 4; do
		wait "${pids[$((k - 1))]}" || fail "round $round: import $k of four at once: $(cat "four$k")"
	done
done

# --- bad input leaves nothing behind -----------------------------------------------
sed '5s/^\([^,]*\),[^,]*,/\1,abc,/' rep03.csv >bad.csv
# shellcheck disable=SC2086
refused 2 'bad\.csv:5: column 2 \(sg0\): expected a number' --db "$DB" import $IMPORT rep01.csv rep02.csv bad.csv
checks=$((checks + 1))
[ ! -e lab.traces/run-000004 ] || fail "a failed import left lab.traces/run-000004"
# shellcheck disable=SC2086
id=$(wb --db "$DB" import $IMPORT rep01.csv 2>err)
[ "$id" = 4 ] || fail "after a failed import the next run is '$id', expected 4 ($(cat err))"
awk -F, -v OFS=, 'NR > 1 { $10 = 0 } { print }' rep01.csv >flat.csv
# shellcheck disable=SC2086
refused 2 'flat\.csv: .*no whole cycle' --db "$DB" import $IMPORT rep01.csv flat.csv
# A file's rate too far from the rig's: the file named is the one given,
# not the staged trace it was copied to (fuzz-import found it).
awk -F, -v OFS=, 'NR > 1 { $1 = $1 * 2000 } { print }' rep01.csv >slow.csv
# shellcheck disable=SC2086
refused 2 '^wingbench: slow\.csv: recorded at 1 Hz, more than 64 times' --db "$DB" import $IMPORT slow.csv
refused 2 '\-\-wing: expected a layout' --db "$DB" import --rig rig.ini --wing Wing99 --veins 0.5,0.8 \
	--freq 20 --amplitude 45 --k 1.282 rep01.csv
refused 2 '\-\-veins: expected two diameters' --db "$DB" import --rig rig.ini --wing Wing8235 \
	--veins 0.5 --freq 20 --amplitude 45 --k 1.282 rep01.csv
refused 2 'import: --veins, --freq, --amplitude and --k are required' --db "$DB" import --rig rig.ini --wing Wing8235 rep01.csv
# Only the option that is wrong is named.
refused 2 '^wingbench: --freq: expected a frequency above 0 Hz, got 0$' --db "$DB" import --rig rig.ini \
	--wing Wing8235 --veins 0.5,0.8 --freq 0 --amplitude 45 --k 1.28 rep01.csv
refused 2 '^wingbench: import: --amplitude is required' --db "$DB" import --rig rig.ini \
	--wing Wing8235 --veins 0.5,0.8 --freq 20 --k 1.28 rep01.csv
# The same repetition twice, by name or by content, is refused.
cp rep02.csv same.csv
refused 2 'rep01\.csv: repetition 2: the same file given twice' --db "$DB" import $IMPORT rep01.csv rep01.csv
refused 2 'same\.csv: repetition 3: the same samples as rep02\.csv' --db "$DB" import $IMPORT rep01.csv rep02.csv same.csv
refused 2 'measured at .* more than 10 % from the nominal 40 Hz' --db "$DB" import --rig rig.ini \
	--wing Wing8235 --veins 0.5,0.8 --freq 40 --amplitude 45 --k 1.28 rep01.csv
refused 2 '\-\-order: expected a filter order from 1 to 16, got "0"' --db "$DB" replay 1 --order 0
refused 2 '\-\-atten: expected an attenuation above 0 dB, got 0' --db "$DB" replay 1 --atten 0
refused 2 'no repetition' --db "$DB" import $IMPORT

# --- a changed or missing trace is refused ---------------------------------------------
refused 2 'run 99: no such run' --db "$DB" replay 99
refused 2 'RUN: expected a run id' --db "$DB" replay x1
refused 2 'RUN: expected a run id' --db "$DB" replay 1.5
t=lab.traces/run-000001/rep-03.wbt
chmod u+w "$t"
printf '\125' | dd of="$t" bs=1 seek=5000 conv=notrunc 2>/dev/null
# A flipped byte: the trace's own checksums see it first.
refused 2 'rep-03\.wbt: SHA-256 [0-9a-f]+, recorded [0-9a-f]+: the trace was changed' --db "$DB" replay 1
# A whole, valid trace put in its place: only the recorded SHA-256 sees it.
if [ -n "${CSV2TRACE:-}" ]; then
	chmod u+w "$t"
	sed '2000s/,[^,]*$/,0.1/' rep03.csv >edited.csv
	rm -f "$t"
	"$CSV2TRACE" edited.csv "$t" || fail "csv2trace"
	refused 2 'rep-03\.wbt: SHA-256 [0-9a-f]+, recorded [0-9a-f]+: the trace was changed' --db "$DB" replay 1
fi
rm -f lab.traces/run-000002/rep-02.wbt
refused 2 'rep-02\.wbt: No such file' --db "$DB" replay 2
refused 2 'nothere\.db: No such file' --db "$tmp/nothere.db" replay 1

finish
