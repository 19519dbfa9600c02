#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench runs, compare and export on a database made with wingbench
# import from the golden run, imported several times as different wings,
# vein pairs and nominal frequencies (whole or subsets of its repetitions):
# the listing and its filters; both comparisons, cell by cell, against
# wingbench analyse of the same files (values, ci95, run ids, the newest
# run winning), in the three formats; an export that analyses to the very
# numbers of the original CSVs and holds their values; a changed trace and
# an existing file refused with nothing left behind; bad options (exit 2);
# a missing database (exit 1); the database never written by the three.
#
# Environment: WINGBENCH, WB_GOLDEN; optionally WB_WRAPPER (e.g. valgrind).

. "$(dirname "$0")/cli-common.sh" cli-store
DB=$tmp/wb.db

# Top-level number KEY of a JSON document on stdin, as printed.
json_key() {
	awk -v k="\"$1\":" '$1 == k { v = $2; sub(/,$/, "", v); print v; exit }'
}

# equal A B: A and B are the same double (strings in any notation).
equal() {
	awk -v a="$1" -v b="$2" 'BEGIN { exit !(a != "" && b != "" && a + 0 == b + 0) }'
}

# The reference: wingbench analyse of the same files at the same nominal
# frequency. Sets mean, ci95, lpw (as analyse --json prints them).
reference() { # FREQ FILE...
	local f=$1
	shift
	wb analyse --rig "$RUN/rig.ini" --freq "$f" --json "$@" >ref.json 2>err ||
		fail "analyse --freq $f $*: $(cat err)"
	mean=$(json_key mean_lift_n <ref.json)
	ci95=$(json_key ci95_n <ref.json)
	lpw=$(json_key lift_per_watt <ref.json)
	lpwci=$(json_key lift_per_watt_ci95 <ref.json)
}

# import WING VEINS FREQ REP...: prints the new run's id.
import() {
	local wing=$1 veins=$2 freq=$3
	shift 3
	wb --db "$DB" import --rig "$RUN/rig.ini" --wing "$wing" --veins "$veins" --freq "$freq" \
		--amplitude 45 --k 1.28 "$@" 2>err
}

# --- a missing database -----------------------------------------------------------
refused 2 "^wingbench: $tmp/missing\\.db: No such file" --db "$tmp/missing.db" runs
refused 2 "^wingbench: $tmp/missing\\.db: No such file" --db "$tmp/missing.db" compare --by layout
refused 2 "^wingbench: $tmp/missing\\.db: No such file" --db "$tmp/missing.db" export 1 --csv x
check "a read-only command created the missing database" [ ! -e missing.db ]
check "a failed export made its folder" [ ! -e x ]

# --- the database ---------------------------------------------------------------------
# Newest last; F is newer than A at the same wing, veins and frequency.
R=$RUN
A=$(import Wing8235 0.5,0.8 20 --operator "Ann Lee, lab 2" "$R"/rep*.csv) || fail "import A: $(cat err)"
B=$(import Wing6535 0.5,0.8 20 "$R"/rep0[1-5].csv) || fail "import B: $(cat err)"
C=$(import Wing8235 0.8,1.0 20 "$R"/rep0[6-9].csv "$R"/rep10.csv) || fail "import C: $(cat err)"
# The 15 Hz runs are recorded on the simulated rig at 15 Hz: the golden
# run's 20 Hz files would be refused at 15 Hz (more than 10 % off).
sim s15 15 reps=3 seed=15 >/dev/null || fail "simrun at 15 Hz"
sim e15 15 reps=1 seed=51 >/dev/null || fail "simrun at 15 Hz"
D=$(import Wing8235 0.5,0.8 15 s15/rep0[1-3].csv) || fail "import D: $(cat err)"
E=$(import Wing6535 0.8,1.0 15 e15/rep01.csv) || fail "import E: $(cat err)"
F=$(import Wing8235 0.5,0.8 20 "$R"/rep0[4-6].csv) || fail "import F: $(cat err)"
for id in "$A" "$B" "$C" "$D" "$E" "$F"; do
	case $id in '' | *[!0-9]*)
		echo "FAIL: import did not print a run id ('$id'); cannot go on"
		exit 1 ;;
	esac
done
reference 20 "$R"/rep*.csv; mA=$mean cA=$ci95 pA=$lpw
reference 20 "$R"/rep0[1-5].csv; mB=$mean cB=$ci95
reference 20 "$R"/rep0[6-9].csv "$R"/rep10.csv; mC=$mean cC=$ci95
reference 15 s15/rep0[1-3].csv; mD=$mean cD=$ci95
reference 15 e15/rep01.csv; mE=$mean
check "analyse: one repetition has no ci95" [ "$ci95" = null ]
reference 20 "$R"/rep0[4-6].csv; mF=$mean cF=$ci95 pF=$lpw pcF=$lpwci
db_sum=$(sha256sum <"$DB")

# --- runs --------------------------------------------------------------------------------
ids() { # the ids of runs ARGS..., from the CSV
	wb --db "$DB" runs --format csv "$@" | awk -F, 'NR > 1 { printf "%s ", $1 }'
}
check "runs lists every run" [ "$(ids)" = "$A $B $C $D $E $F " ]
check "runs --wing" [ "$(ids --wing Wing6535)" = "$B $E " ]
check "runs --veins" [ "$(ids --veins 0.8,1)" = "$C $E " ]
check "runs --freq" [ "$(ids --freq 15)" = "$D $E " ]
check "runs --wing --veins --freq" [ "$(ids --wing Wing8235 --veins 0.5,0.8 --freq 20)" = "$A $F " ]
check "runs --wing of no run" [ "$(ids --wing Wing00)" = "" ]

wb --db "$DB" runs --format csv >runs.csv 2>err || fail "runs --format csv: $(cat err)"
check "runs CSV header" [ "$(head -1 runs.csv)" = "id,state,wing,inner_mm,outer_mm,wing_mass_g,freq_hz,amplitude_deg,k,reps_recorded,reps_planned,operator,queued_at,started_at,ended_at,state_reason,analysis,mean_lift_n,ci95_n,lift_per_watt,source" ]
check "runs CSV: run A's line" grep -q "^$A,done,Wing8235,0\\.5,0\\.8,,20,45,1\\.28,10,10,\"Ann Lee, lab 2\",20[0-9-]*T[0-9:]*Z," runs.csv
lineA=$(grep "^$A," runs.csv | sed 's/"[^"]*"//')
lineE=$(grep "^$E," runs.csv)
check "runs CSV: A's mean lift, ci95, lift per watt" \
	equal "$(echo "$lineA" | awk -F, '{ print $18 }')" "$mA"
check "runs CSV: A's ci95" equal "$(echo "$lineA" | awk -F, '{ print $19 }')" "$cA"
check "runs CSV: A's lift per watt" equal "$(echo "$lineA" | awk -F, '{ print $20 }')" "$pA"
check "runs CSV: one repetition, no ci95" [ "$(echo "$lineE" | awk -F, '{ print $10 "/" $11 ":" $19 }')" = "1/1:" ]

wb --db "$DB" runs --format json --wing Wing8235 --freq 20 --veins 0.5,0.8 >runs.json 2>err ||
	fail "runs --format json: $(cat err)"
check "runs JSON: two runs" [ "$(grep -c '^  "id": ' runs.json)" -eq 2 ]
check "runs JSON: A's mean lift exactly as analyse's" grep -q "^  \"mean_lift_n\": $mA,\$" runs.json
check "runs JSON: F's ci95 exactly as analyse's" grep -q "^  \"ci95_n\": $cF,\$" runs.json
check "runs JSON: the operator" grep -q '^  "operator": "Ann Lee, lab 2",$' runs.json
check "runs JSON: veins_mm an array" grep -q '^  "veins_mm": \[$' runs.json
check "runs JSON: unknown mass is null" grep -q '^  "wing_mass_g": null,$' runs.json

wb --db "$DB" runs >runs.txt 2>err || fail "runs: $(cat err)"
check "runs table: a header and six runs" [ "$(wc -l <runs.txt)" -eq 7 ]
check "runs table: run A" grep -Eq "^ *$A +done +import +Wing8235 +0\\.5/0\\.8 .* 10/10 .*\\+- .*Ann Lee, lab 2\$" runs.txt
check "runs table: run E, no ci95" grep -Eq "^ *$E +done +import +Wing6535 +0\\.8/1 .* 1/1 +[0-9.]+ +[0-9.]+ " runs.txt
# The lift column: one number of decimals, never "0 +- 0".
checks=$((checks + 1))
awk 'NR > 1 { for (i = 1; i <= NF; i++) if ($i ~ /\//) r = i; }
	NR > 1 { print $(r + 1) }' runs.txt | awk -F. '{ print length($2) }' | sort -u |
	awk 'END { exit NR != 1 }' || fail "runs table: the mean lifts differ in decimals: $(cat runs.txt)"

refused 2 '^wingbench: --veins: ' --db "$DB" runs --veins 0.5
refused 2 '^wingbench: --veins: ' --db "$DB" runs --veins 0.5,x
refused 2 '^wingbench: --veins: ' --db "$DB" runs --veins -1,2
refused 2 '^wingbench: --wing: .*wing8235' --db "$DB" runs --wing wing8235
refused 2 '^wingbench: --freq: ' --db "$DB" runs --freq 20Hz
refused 2 '^wingbench: --freq: ' --db "$DB" runs --freq 0
refused 2 '^wingbench: --format: expected table, csv or json' --db "$DB" runs --format xml
refused 2 'unknown option' --db "$DB" runs --frob
refused 2 'one RUN at a time' --db "$DB" runs 3 4
refused 2 '^wingbench: RUN: expected a run id' --db "$DB" runs x
refused 2 'run 999: no such run' --db "$DB" runs 999

# --- compare ---------------------------------------------------------------------------------
# JSON cells flattened to "WING INNER/OUTER FREQ VALUE CI95 RUN N_RUNS".
cells() {
	awk -v m="$1" '
		/^ \{/ { delete v; arr = ""; next }
		/^  "veins_mm": \[$/ { inarr = 1; next }
		inarr && /^  \]/ { v["veins_mm"] = arr; inarr = 0; next }
		inarr { x = $1; sub(/,$/, "", x); arr = arr (arr == "" ? "" : "/") x + 0; next }
		/^  "/ { k = $1; gsub(/[":]/, "", k); x = $2; sub(/,$/, "", x); gsub(/"/, "", x); v[k] = x }
		/^ \}/ { print v["wing"], v["veins_mm"], v["freq_hz"], v[m], v["ci95"], v["run"], v["n_runs"] }'
}
# A row is one wing, a layout with one vein pair: by layout, a table per
# vein pair (its layouts), by veins, a table per layout (its vein pairs).
wb --db "$DB" compare --by layout --format json >cmp.json 2>err || fail "compare --by layout: $(cat err)"
cells mean_lift_n <cmp.json >cmp.txt
check "compare by layout JSON: four wings by two frequencies" [ "$(wc -l <cmp.txt)" -eq 8 ]
check "compare by layout: the vein pairs' tables in order" \
	[ "$(awk '{ print $2, $1 }' cmp.txt | uniq | tr '\n' ' ')" = "0.5/0.8 Wing6535 0.5/0.8 Wing8235 0.8/1 Wing6535 0.8/1 Wing8235 " ]
check "compare by layout: Wing6535 0.8/1 at 15 Hz is E, one repetition" grep -qx "Wing6535 0.8/1 15 $mE null $E 1" cmp.txt
check "compare by layout: Wing6535 0.5/0.8 at 20 Hz is B" grep -qx "Wing6535 0.5/0.8 20 $mB $cB $B 1" cmp.txt
check "compare by layout: Wing8235 0.5/0.8 at 15 Hz is D" grep -qx "Wing8235 0.5/0.8 15 $mD $cD $D 1" cmp.txt
check "compare by layout: Wing8235 0.5/0.8 at 20 Hz is F, the newer of two" grep -qx "Wing8235 0.5/0.8 20 $mF $cF $F 2" cmp.txt
check "compare by layout: Wing8235 0.8/1 at 20 Hz is C, not mixed with 0.5/0.8" grep -qx "Wing8235 0.8/1 20 $mC $cC $C 1" cmp.txt
check "compare by layout: an empty cell" grep -qx "Wing6535 0.5/0.8 15 null null null 0" cmp.txt

wb --db "$DB" compare --by veins --format json >cmp.json 2>err || fail "compare --by veins: $(cat err)"
cells mean_lift_n <cmp.json >cmp.txt
check "compare by veins: the layouts' tables in order" \
	[ "$(awk '{ print $1, $2 }' cmp.txt | uniq | tr '\n' ' ')" = "Wing6535 0.5/0.8 Wing6535 0.8/1 Wing8235 0.5/0.8 Wing8235 0.8/1 " ]
check "compare by veins: Wing8235 0.5/0.8 at 15 Hz is D, never Wing6535's" grep -qx "Wing8235 0.5/0.8 15 $mD $cD $D 1" cmp.txt
check "compare by veins: Wing8235 0.5/0.8 at 20 Hz is F" grep -qx "Wing8235 0.5/0.8 20 $mF $cF $F 2" cmp.txt
check "compare by veins: Wing6535 0.8/1 at 15 Hz is E" grep -qx "Wing6535 0.8/1 15 $mE null $E 1" cmp.txt

# The fixing option: the vein pairs of one layout, the layouts of one pair.
wb --db "$DB" compare --by veins --wing Wing8235 --format json >cmp.json 2>err ||
	fail "compare --by veins --wing: $(cat err)"
cells mean_lift_n <cmp.json >cmp.txt
check "compare --by veins --wing: Wing8235 only" [ "$(awk '{ print $1 }' cmp.txt | sort -u)" = Wing8235 ]
wb --db "$DB" compare --by layout --veins 0.5,0.8 >cmp.txt 2>err || fail "compare --by layout --veins: $(cat err)"
check "compare --by layout --veins: one table" [ "$(grep -c '^mean_lift_n' cmp.txt)" -eq 1 ]
check "compare --by layout --veins: its title names the pair" grep -q '^mean_lift_n (N) +- ci95, veins 0.5/0.8 mm$' cmp.txt
refused 2 '^wingbench: --wing: compare --by layout compares layouts' --db "$DB" compare --by layout --wing Wing8235
refused 2 '^wingbench: --veins: compare --by veins compares vein pairs' --db "$DB" compare --by veins --veins 0.5,0.8

wb --db "$DB" compare --by layout --metric lift_per_watt --freq 20 --format json >cmp.json 2>err ||
	fail "compare --metric lift_per_watt: $(cat err)"
cells lift_per_watt <cmp.json >cmp.txt
check "compare lift_per_watt: F's, with its ci95" grep -qx "Wing8235 0.5/0.8 20 $pF $pcF $F 2" cmp.txt
check "compare lift_per_watt: one column, the three wings measured at 20 Hz" [ "$(wc -l <cmp.txt)" -eq 3 ]

# CSV: long, every (wing, frequency), an empty cell empty.
wb --db "$DB" compare --by veins --freq 20,15 --freq 10 --format csv >cmp.csv 2>err ||
	fail "compare --format csv: $(cat err)"
check "compare CSV header" [ "$(head -1 cmp.csv)" = "wing,inner_mm,outer_mm,freq_hz,mean_lift_n,ci95,run,analysis,n_runs" ]
check "compare CSV: four wings by three columns" [ "$(wc -l <cmp.csv)" -eq 13 ]
check "compare CSV: the columns in the order asked" \
	[ "$(awk -F, 'NR > 1 && NR < 5 { printf "%s ", $4 }' cmp.csv)" = "20 15 10 " ]
row=$(grep '^Wing8235,0.5,0.8,20,' cmp.csv)
check "compare CSV: F's cell ($row)" equal "$(echo "$row" | cut -d, -f5)" "$mF"
check "compare CSV: F's ci95" equal "$(echo "$row" | cut -d, -f6)" "$cF"
check "compare CSV: F's run and n_runs" [ "$(echo "$row" | cut -d, -f7,9)" = "$F,2" ]
check "compare CSV: an empty cell" grep -qx 'Wing8235,0.5,0.8,10,,,,,0' cmp.csv
row=$(grep '^Wing6535,0.8,1,15,' cmp.csv)
check "compare CSV: E's cell, no ci95" [ "$(echo "$row" | cut -d, -f6,7)" = ",$E" ]
check "compare CSV: E's value" equal "$(echo "$row" | cut -d, -f5)" "$mE"

# The table: one per vein pair, each value with the digits its column
# needs: one number of decimals a column, "+- " only with an interval.
wb --db "$DB" compare --by layout --freq 20 --freq 15,10 >cmp.txt 2>err || fail "compare: $(cat err)"
check "compare table: two tables of two rows, a blank line between" [ "$(wc -l <cmp.txt)" -eq 9 ]
check "compare table: the tables named" [ "$(grep -c '^mean_lift_n (N) +- ci95, veins ' cmp.txt)" -eq 2 ]
check "compare table: the columns in order" grep -Eq '^wing +20 Hz +15 Hz +10 Hz$' cmp.txt
check "compare table: Wing8235 0.5/0.8 row" grep -Eq '^Wing8235 +0\.[0-9]+ \+- 0\.[0-9]+ +0\.[0-9]+ \+- 0\.[0-9]+ +-$' cmp.txt
check "compare table: Wing6535 0.8/1, one repetition at 15 Hz" grep -Eq '^Wing6535 +- +0\.[0-9]+ +-$' cmp.txt
# Every value of a column to the same decimals.
checks=$((checks + 1))
awk '/^Wing/ { for (i = 2; i <= NF; i++) if ($i ~ /^[0-9]/) { split($i, p, "."); print length(p[2]) } }' cmp.txt |
	sort -u | awk 'END { exit NR > 2 }' || fail "compare table: decimals differ within the tables: $(cat cmp.txt)"
check "compare table: aligned" [ "$(awk '/^Wing|^wing/ { print length($0) }' cmp.txt | sort -u | wc -l)" -le 2 ]
wb --db "$DB" compare --by veins --metric power_loading_g_per_w >cmp.txt 2>err ||
	fail "compare --metric power_loading_g_per_w: $(cat err)"
check "compare table: the metric named" grep -q '^power_loading_g_per_w (g/W) +- ci95, Wing8235$' cmp.txt
check "compare table: veins rows" grep -Eq '^0\.8/1 ' cmp.txt

refused 2 '^wingbench: --by: expected layout or veins, got "wing"' --db "$DB" compare --by wing
refused 2 '\-\-by is required' --db "$DB" compare
refused 2 '^wingbench: --metric: expected mean_lift_n, peak_lift_n, lift_per_watt or power_loading_g_per_w' \
	--db "$DB" compare --by layout --metric lift
refused 2 '^wingbench: --freq: ' --db "$DB" compare --by layout --freq 20,
refused 2 '^wingbench: --freq: ' --db "$DB" compare --by layout --freq 20,-5
refused 2 '^wingbench: --format: ' --db "$DB" compare --by layout --format tsv
refused 2 '^wingbench: --order: expected a filter order from 1 to 16, got "0"' --db "$DB" compare --by layout --order 0
refused 2 'unknown option' --db "$DB" compare --by layout --frob

# --- export ------------------------------------------------------------------------------------
wb --db "$DB" export "$A" --csv exp >written 2>err || fail "export: $(cat err)"
check "export: the files written, one a line" \
	[ "$(tr '\n' ' ' <written)" = "exp/rig.ini exp/FT90017.cal exp/rep01.csv exp/rep02.csv exp/rep03.csv exp/rep04.csv exp/rep05.csv exp/rep06.csv exp/rep07.csv exp/rep08.csv exp/rep09.csv exp/rep10.csv exp/run.json " ]
check "export: the rig file as recorded" cmp -s exp/rig.ini "$R/rig.ini"
check "export: the calibration as recorded" cmp -s exp/FT90017.cal "$R/FT90017.cal"
check "export: no temporary file left" [ "$(find exp -name '.*' | wc -l)" -eq 0 ]
for i in 01 02 03 04 05 06 07 08 09 10; do
	checks=$((checks + 1))
	[ "$(head -1 exp/rep$i.csv)" = "t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger" ] ||
		fail "export: rep$i.csv header"
	# The same numbers, whatever their notation.
	awk -F, 'NR == FNR { a[FNR] = $0; n = FNR; next }
		{ m = split(a[FNR], o, ","); if (NF != 10 || m != 10) bad++
		  for (i = 1; i <= NF; i++) if ($i + 0 != o[i] + 0) bad++ }
		END { exit bad > 0 || FNR != n }' "$R/rep$i.csv" "exp/rep$i.csv" ||
		fail "export: rep$i.csv differs from the original's values"
done
wb analyse --rig exp/rig.ini --freq 20 --json exp/rep*.csv >exp.json 2>err || fail "analyse of the export: $(cat err)"
check "export analyses to the original's mean lift, exactly" [ "$(json_key mean_lift_n <exp.json)" = "$mA" ]
reference 20 "$R"/rep*.csv
check "export analyses to the original's results, all of them" \
	[ "$(grep -v '"file"' exp.json)" = "$(grep -v '"file"' ref.json)" ]

# run.json: what a technician would otherwise have to remember.
checks=$((checks + 1))
/usr/bin/python3 - "$A" "$mA" <<'PY' || fail "export: run.json"
import json, sys
d = json.load(open("exp/run.json"))
run = d["run"]
assert d["format"] == "wingbench run 1", d["format"]
assert run["id"] == int(sys.argv[1]) and run["wing"] == "Wing8235", run
assert run["veins_mm"] == [0.5, 0.8] and run["freq_hz"] == 20 and run["amplitude_deg"] == 45
assert run["k"] == 1.28 and run["operator"] == "Ann Lee, lab 2" and run["wing_mass_g"] is None
assert d["source"] == "import" and len(d["imported_from"]) == 10, d["source"]
assert d["rig"] == "rig.ini" and d["calibration"] == "FT90017.cal"
assert d["repetitions"] == [f"rep{i:02d}.csv" for i in range(1, 11)]
a = d["analyses"]
assert len(a) == 1 and a[0]["default"] is True and a[0]["filter"]["order"] == 4, a
assert a[0]["filter"]["cutoff_mult"] == 8 and a[0]["mean_lift_n"] == float(sys.argv[2])
PY
# The folder travels: analysed and imported again without remembering.
wb analyse --from exp --json >from.json 2>err || fail "analyse --from: $(cat err)"
check "analyse --from: the original's mean lift" [ "$(json_key mean_lift_n <from.json)" = "$mA" ]
wb --db "$tmp/other.db" import --from exp >other.id 2>err || fail "import --from: $(cat err)"
wb --db "$tmp/other.db" runs --format csv >other.csv 2>err || fail "runs of the import --from: $(cat err)"
check "import --from: the run's details" \
	grep -q "^1,done,Wing8235,0\\.5,0\\.8,,20,45,1\\.28,10,10,\"Ann Lee, lab 2\"," other.csv
check "import --from: the same mean lift" \
	equal "$(sed 's/"[^"]*"//' other.csv | awk -F, 'NR == 2 { print $18 }')" "$mA"
refused 2 'import: --from exp: .*only --operator and --freq-tolerance go with it' \
	--db "$tmp/other.db" import --from exp --wing Wing6535
refused 2 'analyse: --from exp: .*no --rig, --freq or REP' analyse --from exp --freq 20
cp -r exp broken
sed -i 's/"freq_hz": 20,/"freq_hz": "20",/' broken/run.json
refused 2 '^wingbench: broken/run\.json: run\.freq_hz: expected the nominal frequency' \
	--db "$tmp/other.db" import --from broken
sed -i 's/"rig": "rig.ini"/"rig": "..\/rig.ini"/' exp/run.json
refused 2 '^wingbench: exp/run\.json: rig: expected the rig file' analyse --from exp
sed -i 's/"rig": "..\/rig.ini"/"rig": "rig.ini"/' exp/run.json
refused 2 '^wingbench: nofolder/run\.json: No such file' analyse --from nofolder

# Existing files are never overwritten, and nothing is written then.
before=$(ls -l --time-style=+%s.%N exp)
refused 2 '^wingbench: exp/rig\.ini: exists, not overwritten' --db "$DB" export "$A" --csv exp
check "a refused export changed the folder" [ "$(ls -l --time-style=+%s.%N exp)" = "$before" ]
mkdir part
echo keep >part/rep03.csv
refused 2 '^wingbench: part/rep03\.csv: exists, not overwritten' --db "$DB" export "$D" --csv part
check "a refused export wrote other files" [ "$(ls -A part)" = rep03.csv ]
check "a refused export changed the existing file" [ "$(cat part/rep03.csv)" = keep ]

# A trace changed after it was recorded is refused; nothing is left.
trace=$tmp/wb.traces/run-$(printf %06d "$B")/rep-02.wbt
check "the trace is where the store puts it" [ -f "$trace" ]
chmod u+w "$trace"
byte=$(od -An -tu1 -j 300000 -N 1 "$trace" | tr -d ' ')
# shellcheck disable=SC2059
printf "\\$(printf %03o $(((byte + 1) % 256)))" | dd of="$trace" bs=1 seek=300000 conv=notrunc 2>/dev/null
refused 2 "^wingbench: .*/run-00000$B/rep-02\\.wbt: SHA-256 [0-9a-f]+, recorded [0-9a-f]+: the trace was changed after it was recorded" \
	--db "$DB" export "$B" --csv changed
check "a refused export left its folder" [ ! -e changed ]
mkdir changed2
refused 2 'the trace was changed' --db "$DB" export "$B" --csv changed2
check "a refused export left files" [ -z "$(ls -A changed2)" ]
# The byte put back: the trace is as recorded again.
# shellcheck disable=SC2059
printf "\\$(printf %03o "$byte")" | dd of="$trace" bs=1 seek=300000 conv=notrunc 2>/dev/null
wb --db "$DB" export "$E" --csv other >/dev/null 2>err || fail "export of another run: $(cat err)"

refused 2 'which run' --db "$DB" export --csv y
refused 2 '^wingbench: RUN: expected a run id' --db "$DB" export x --csv y
refused 2 '^wingbench: RUN: ' --db "$DB" export 0 --csv y
refused 2 '\-\-csv DIR is required' --db "$DB" export "$A"
refused 2 'one run at a time' --db "$DB" export "$A" "$B" --csv y
refused 2 'unknown option' --db "$DB" export "$A" --csv y --json
refused 2 "run 999: no such run" --db "$DB" export 999 --csv y
refused 1 '^wingbench: nowhere/y: ' --db "$DB" export "$A" --csv nowhere/y
check "refused exports made a folder" [ ! -e y ]

check "runs, compare and export wrote to the database" [ "$(sha256sum <"$DB")" = "$db_sum" ]

# --- a database the user may only read -----------------------------------------------------
# runs, compare and export work on it. (As root, the checks are made as
# nobody: root may write anything.)
mkdir ro ro-out
chmod 755 "$tmp"
cp "$DB" ro/ && cp -r "$tmp/wb.traces" ro/
chmod -R a-w ro && chmod 777 ro-out
as_reader() {
	if [ "$(id -u)" -eq 0 ]; then
		setpriv --reuid=nobody --regid=nogroup --clear-groups "$WINGBENCH" "$@"
	else
		"$WINGBENCH" "$@"
	fi
}
checks=$((checks + 1))
as_reader --db ro/wb.db runs >ro.txt 2>err || fail "runs on a read-only database: $(cat err)"
check "runs on a read-only database: every run" [ "$(wc -l <ro.txt)" -eq 7 ]
checks=$((checks + 1))
as_reader --db ro/wb.db compare --by layout >/dev/null 2>err || fail "compare on a read-only database: $(cat err)"
checks=$((checks + 1))
as_reader --db ro/wb.db export "$D" --csv ro-out/d >/dev/null 2>err || fail "export from a read-only database: $(cat err)"
check "nothing written beside the read-only database" [ "$(ls -A ro)" = "wb.db
wb.traces" ]
chmod -R u+w ro

# --- replayed filters, listed and compared ----------------------------------------------------
out=$(wb --db "$DB" replay "$F" --order 6 --save 2>err) || fail "replay --save: $(cat err)"
aF=$(echo "$out" | awk '/^saved as analysis/ { print $4 }')
wb --db "$DB" runs "$F" >an.txt 2>err || fail "runs RUN: $(cat err)"
check "runs RUN: the run named" grep -q "^run $F: done Wing8235, veins 0.5/0.8 mm, 20 Hz" an.txt
check "runs RUN: the default analysis and the replay's" [ "$(grep -Ec '^ +[0-9]+  (yes|no) ' an.txt)" -eq 2 ]
check "runs RUN: the replay's, order 6, not default" grep -Eq "^ +$aF  no +6 +40 +8 x f " an.txt
wb --db "$DB" runs "$F" --format json >an.json 2>err || fail "runs RUN --format json: $(cat err)"
check "runs RUN JSON: two analyses" [ "$(grep -c '^   "id": ' an.json)" -eq 2 ]
# compare with the filter options: that analysis for each run, or the
# runs without one named.
refused 2 "^wingbench: runs $B, $C, $D, $E: no analysis with order 6" \
	--db "$DB" compare --by layout --order 6
for id in "$B" "$C" "$D" "$E"; do
	wb --db "$DB" replay "$id" --order 6 --save >/dev/null 2>err || fail "replay $id --save: $(cat err)"
done
wb --db "$DB" compare --by layout --order 6 --format csv >cmp6.csv 2>err || fail "compare --order 6: $(cat err)"
check "compare --order 6: F's cell is the replay's analysis" \
	[ "$(grep '^Wing8235,0.5,0.8,20,' cmp6.csv | cut -d, -f7,8)" = "$F,$aF" ]
check "compare --order 6: the mean lift is the run's (a filter does not change it)" \
	equal "$(grep '^Wing8235,0.5,0.8,20,' cmp6.csv | cut -d, -f5)" "$mF"
wb --db "$DB" compare --by layout --format csv >cmp4.csv 2>err || fail "compare: $(cat err)"
check "compare without filter options: still the default analyses" \
	[ "$(grep '^Wing8235,0.5,0.8,20,' cmp4.csv | cut -d, -f8)" != "$aF" ]

# --- help ----------------------------------------------------------------------------------------
for cmd in runs compare export; do
	checks=$((checks + 1))
	if ! wb "$cmd" --help >out 2>err || ! grep -q "^usage: wingbench .*$cmd" out || [ -s err ]; then
		fail "$cmd --help"
	fi
done

finish
