#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench filter as a technician runs it: every golden filter case
# (zero-phase and causal) against SciPy's output, t_s passing through byte
# for byte, and every kind of bad input refused with exit status 2, a
# message that says where, and nothing on stdout.
#
# Environment: WINGBENCH (the built command), WB_GOLDEN (../shared/golden),
# optionally WB_WRAPPER, a command put before every wingbench run (e.g.
# "valgrind -q --error-exitcode=99 --leak-check=full"). Needs only sh and
# awk.

set -u

: "${WINGBENCH:?WINGBENCH must name the wingbench command}"
: "${WB_GOLDEN:?WB_GOLDEN must name the golden data folder}"
W=$WINGBENCH
# wb ARGS: runs wingbench, under $WB_WRAPPER when set (split into words on
# purpose).
wb() {
	# shellcheck disable=SC2086
	${WB_WRAPPER:-} "$W" "$@"
}
CASES=$WB_GOLDEN/filters/cases.json
[ -r "$CASES" ] || { echo "no $CASES"; exit 1; }

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cli-filter.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
cd "$tmp" || exit 1

failures=0
checks=0
fail() {
	echo "FAIL: $*"
	failures=$((failures + 1))
}
pass() {
	checks=$((checks + 1))
}

# max |y - ref| <= 1e-5 * max |ref| between column $2 of file $1 (header
# skipped) and column $4 of file $3; also the same number of rows.
compare() {
	awk -F, -v col="$2" -v rcol="$4" -v what="$5" '
		NR == FNR { if (FNR > 1) y[++n] = $col; next }
		FNR > 1 { r = $rcol; m++
			d = y[m] - r; if (d < 0) d = -d; if (d > maxd) maxd = d
			if (r < 0) r = -r; if (r > maxr) maxr = r }
		END {
			if (n != m) { printf "%s: %d rows, reference has %d\n", what, n, m; exit 1 }
			if (!(maxd <= 1e-5 * maxr)) {
				printf "%s: max |y - ref| = %g, allowed %g\n", what, maxd, 1e-5 * maxr
				exit 1
			}
		}' "$1" "$3"
}

# The cases: one line "file order atten stopband rate" each, from the
# pretty-printed cases.json, without a JSON tool.
awk '
	function val(line) { sub(/^[^:]*:[ \t]*/, "", line); sub(/[ \t]*,?[ \t]*$/, "", line); gsub(/"/, "", line); return line }
	/"file":/        { f = val($0) }
	/"order":/       { o = val($0) }
	/"atten_db":/    { a = val($0) }
	/"stopband_hz":/ { s = val($0) }
	/"rate_hz":/     { r = val($0) }
	f != "" && o != "" && a != "" && s != "" && r != "" { print f, o, a, s, r; f = o = a = s = r = "" }
' "$CASES" > cases.txt
ncases=$(wc -l < cases.txt)
[ "$ncases" -ge 1 ] || { echo "no cases read from $CASES"; exit 1; }

# ---- golden cases ---------------------------------------------------------

while read -r file order atten stopband rate; do
	ref=$WB_GOLDEN/filters/$file
	opts="--order $order --atten $atten --stopband $stopband --rate $rate"
	awk -F, 'NR == 1 { print "x"; next } { print $1 }' "$ref" > x.csv

	# shellcheck disable=SC2086
	if wb filter $opts x.csv > zp.csv 2> err.txt; then
		[ "$(head -n 1 zp.csv)" = x ] || fail "$file zero-phase: header is $(head -n 1 zp.csv)"
		compare zp.csv 1 "$ref" 3 "$file zero-phase" || fail "$file zero-phase"
		pass
	else
		fail "$file zero-phase: exit $?: $(cat err.txt)"
	fi
	# shellcheck disable=SC2086
	if wb filter $opts --causal < x.csv > causal.csv 2> err.txt; then
		compare causal.csv 1 "$ref" 2 "$file causal" || fail "$file causal"
		pass
	else
		fail "$file causal: exit $?: $(cat err.txt)"
	fi

	# Several columns at once, t_s among them and not first, CRLF line
	# ends, from stdin as "-": each column as it would be alone, t_s
	# untouched. t_s holds 1/3 s + i / rate written shortest (the first of
	# %.15g, %.16g, %.17g that reads back), so it must come back byte for
	# byte; it steps at the rate, so --rate agrees with it.
	awk -F, -v rate="$rate" '
		function shortest(v,   s, p) {
			for (p = 15; p < 17; p++) { s = sprintf("%." p "g", v); if (s + 0 == v) return s }
			return sprintf("%.17g", v)
		}
		NR == 1 { printf "a,t_s,b\r\n"; next }
		{ printf "%s,%s,%.17g\r\n", $1, shortest(1 / 3 + (NR - 2) / rate), -2 * $1 }
	' "$ref" > multi.csv
	# shellcheck disable=SC2086
	if wb filter $opts - < multi.csv > multi-out.csv 2> err.txt; then
		[ "$(head -n 1 multi-out.csv)" = a,t_s,b ] || fail "$file multi: header $(head -n 1 multi-out.csv)"
		tr -d '\r' < multi.csv | cut -d, -f2 > t-in.txt
		cut -d, -f2 multi-out.csv > t-out.txt
		cmp -s t-in.txt t-out.txt || fail "$file: t_s changed: $(diff t-in.txt t-out.txt | head -n 3)"
		compare multi-out.csv 1 "$ref" 3 "$file multi a" || fail "$file multi a"
		awk -F, 'NR > 1 { $3 = -$3 / 2 } { print $3 }' multi-out.csv > b.csv
		compare b.csv 1 "$ref" 3 "$file multi b" || fail "$file multi b"
		pass
	else
		fail "$file multi: exit $?: $(cat err.txt)"
	fi
done < cases.txt

# What it writes, it reads again.
wb filter --order 2 --atten 20 --stopband 999 --rate 2000 zp.csv > again.csv 2> err.txt ||
	fail "reading its own output: $(cat err.txt)"
pass

# t_s alone passes through, byte for byte, and gives the rate: i x 10 us
# ("1e-05", "3.0000000000000004e-05", "0.0001"), so 100 kHz.
awk 'BEGIN {
	print "t_s"
	for (i = 0; i < 40; i++) {
		v = i * 1e-05
		for (p = 15; p < 17; p++) { s = sprintf("%." p "g", v); if (s + 0 == v) break }
		if (p == 17) s = sprintf("%.17g", v)
		print s
	}
}' > t.csv
wb filter --order 4 --atten 40 --stopband 100 t.csv > t-out.csv 2> err.txt ||
	fail "t_s only: $(cat err.txt)"
cmp -s t.csv t-out.csv || fail "t_s only: output differs: $(diff t.csv t-out.csv | head -n 3)"
pass

# The rate comes from t_s: the same output as with --rate, which may
# differ from it by rounding (1e-6 relative) but not more.
awk 'BEGIN { print "t_s,a"; for (i = 0; i < 200; i++) printf "%s,%s\n", i / 2000, (i * 7919 % 101) / 100 }' > timed.csv
wb filter --order 4 --atten 40 --stopband 100 --rate 2000 timed.csv > with-rate.csv 2> err.txt ||
	fail "timed.csv with --rate: $(cat err.txt)"
wb filter --order 4 --atten 40 --stopband 100 timed.csv > from-t.csv 2> err.txt ||
	fail "timed.csv, rate from t_s: $(cat err.txt)"
cmp -s with-rate.csv from-t.csv || fail "rate from t_s: output differs from --rate 2000"
wb filter --order 4 --atten 40 --stopband 100 --rate 2000.001 timed.csv > near.csv 2> err.txt ||
	fail "--rate 2000.001 against t_s at 2000 Hz: $(cat err.txt)"
pass

# Zero-phase needs more samples than its padding (SciPy's sosfiltfilt
# raises ValueError at padlen or fewer): order 4 pads by 15, order 3 by 12.
awk 'BEGIN { print "t_s,a"; for (i = 0; i < 16; i++) printf "%s,%s\n", i / 2000, i % 3 }' > pad16.csv
head -n 16 pad16.csv > pad15.csv
wb filter --order 4 --atten 40 --stopband 100 pad16.csv > pad-out.csv 2> err.txt ||
	fail "16 rows, padding 15: $(cat err.txt)"
[ "$(wc -l < pad-out.csv)" -eq 17 ] || fail "16 rows, padding 15: $(wc -l < pad-out.csv) lines out"
wb filter --order 4 --atten 40 --stopband 100 --causal pad15.csv > pad-out.csv 2> err.txt ||
	fail "--causal, 15 rows: $(cat err.txt)"
pass

rep=$WB_GOLDEN/run-wing8235-20hz/rep01.csv
if [ -r "$rep" ]; then
	if wb filter --order 4 --atten 40 --stopband 160 --rate 2000 "$rep" > rep.csv 2> err.txt; then
		[ "$(head -n 1 rep.csv)" = "$(head -n 1 "$rep")" ] || fail "rep01: header changed"
		[ "$(wc -l < rep.csv)" -eq "$(wc -l < "$rep")" ] || fail "rep01: row count changed"
		cut -d, -f1 "$rep" | tr -d '\r' > t-in.txt
		cut -d, -f1 rep.csv > t-out.txt
		cmp -s t-in.txt t-out.txt || fail "rep01: t_s changed"
		pass
	else
		fail "rep01: exit $?: $(cat err.txt)"
	fi
fi

# ---- bad input: exit 2, a message that says where, empty stdout -----------

# expect STATUS PATTERN ARGS...: runs wingbench ARGS (stdin from stdin.csv),
# wants that exit status, a stderr line containing PATTERN (fixed string),
# starting "wingbench: ", and empty stdout.
: > stdin.csv
expect() {
	want=$1 pattern=$2
	shift 2
	wb "$@" < stdin.csv > out.txt 2> err.txt
	got=$?
	if [ "$got" -ne "$want" ]; then
		fail "wingbench $*: exit $got, expected $want ($(cat err.txt))"
	elif [ -s out.txt ]; then
		fail "wingbench $*: wrote to stdout: $(head -c 200 out.txt)"
	elif ! grep -qF -- "$pattern" err.txt; then
		fail "wingbench $*: message '$(cat err.txt)' lacks '$pattern'"
	elif ! grep -q '^wingbench: ' err.txt; then
		fail "wingbench $*: message '$(cat err.txt)' does not start 'wingbench: '"
	else
		pass
	fi
}

F="filter --order 4 --atten 40 --stopband 100 --rate 2000"
H='t_s,a,b'
# Longer than the padding of order 4 (15), t_s at 2000 Hz.
awk -v h="$H" 'BEGIN { print h; for (i = 0; i < 40; i++) printf "%s,1,2\n", i / 2000 }' > good.csv
printf '%s\n0,1,2\n0.0005,abc,2\n' "$H" > non-numeric.csv
printf '%s\n0,1,2\n0.0005,1\n' "$H" > missing.csv
printf '%s\n0,1,2\n0.0005,1,2,3\n' "$H" > ragged.csv
printf '%s\n0,1,2\n0.0005,nan,2\n' "$H" > nan.csv
printf '%s\n0,1,-inf\n' "$H" > inf.csv
printf '%s\n0,1,2\n0.0005,,2\n' "$H" > empty-field.csv
printf '%s\n0,1,2\n\n0.001,1,2\n' "$H" > empty-line.csv
printf '%s\n0,1,1e999\n' "$H" > huge.csv
printf 't_s,a,a\n0,1,2\n' > duplicate.csv
printf 't_s,,b\n0,1,2\n' > empty-name.csv
printf '%s\n' "$H" > header-only.csv
: > empty.csv
printf 'a,b\n1,2\n3,4\n' > no-t_s.csv
printf '%s\n0,1,2\n0.0005,1,2\n' "$H" > two-rows.csv
head -n 16 pad16.csv > fifteen-rows.csv
printf '%s\n0,1,2\n' "$H" > one-row.csv
awk -v h="$H" 'BEGIN { print h; for (i = 0; i < 40; i++) printf "%s,1,2\n", (i == 20 ? 21 : i) / 2000 }' > skipped.csv
awk -v h="$H" 'BEGIN { print h; for (i = 0; i < 40; i++) printf "%s,1,2\n", -i / 2000 }' > backwards.csv

# shellcheck disable=SC2086
{
expect 2 'non-numeric.csv:3: column 2 (a): expected a number, got "abc"' $F non-numeric.csv
expect 2 'missing.csv:3: column 3 (b): missing field: row has 2 fields, header has 3' $F missing.csv
expect 2 'ragged.csv:3: row has 4 fields, header has 3' $F ragged.csv
expect 2 'nan.csv:3: column 2 (a): expected a finite number, got "nan"' $F nan.csv
expect 2 'inf.csv:2: column 3 (b): expected a finite number, got "-inf"' $F inf.csv
expect 2 'empty-field.csv:3: column 2 (a): empty field' $F empty-field.csv
expect 2 'empty-line.csv:3: empty line' $F empty-line.csv
expect 2 'huge.csv:2: column 3 (b): number out of range, got "1e999"' $F huge.csv
expect 2 'duplicate.csv:1: column 3 (a): duplicate column name (also column 2)' $F duplicate.csv
expect 2 'empty-name.csv:1: column 2: empty column name' $F empty-name.csv
expect 2 'header-only.csv: no data rows (header only)' $F header-only.csv
expect 2 'empty.csv: empty file' $F empty.csv
expect 2 'stdin: empty file' $F
expect 2 'stdin: empty file' $F -
cp non-numeric.csv stdin.csv
expect 2 'stdin:3: column 2 (a): expected a number, got "abc"' $F
: > stdin.csv

expect 2 '--order: order must be 1..16' filter --order 0 --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--order: order must be 1..16' filter --order 17 --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--order: order must be 1..16' filter --order 99999999999999999999 --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--order: expected a whole number, got "4x"' filter --order 4x --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--order: expected a whole number, got "-1"' filter --order -1 --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--order: expected a whole number, got ""' filter --order= --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--atten: stop-band attenuation' filter --order 4 --atten 0 --stopband 100 --rate 2000 good.csv
expect 2 '--atten: stop-band attenuation' filter --order 4 --atten -3 --stopband 100 --rate 2000 good.csv
expect 2 '--atten: expected a number, got "40dB"' filter --order 4 --atten 40dB --stopband 100 --rate 2000 good.csv
expect 2 '--atten: expected a finite number, got "inf"' filter --order 4 --atten inf --stopband 100 --rate 2000 good.csv
expect 2 '--stopband: stop-band edge' filter --order 4 --atten 40 --stopband 0 --rate 2000 good.csv
expect 2 '--stopband: stop-band edge' filter --order 4 --atten 40 --stopband -5 --rate 2000 good.csv
expect 2 '--stopband: stop-band edge' filter --order 4 --atten 40 --stopband 1000 --rate 2000 good.csv
expect 2 '--stopband: stop-band edge' filter --order 4 --atten 40 --stopband 1500 --rate 2000 good.csv
expect 2 '--stopband: expected a number, got "abc"' filter --order 4 --atten 40 --stopband abc --rate 2000 good.csv
expect 2 '--stopband: number out of range, got "1e999"' filter --order 4 --atten 40 --stopband 1e999 --rate 2000 good.csv
expect 2 '--rate: sample rate' filter --order 4 --atten 40 --stopband 100 --rate 0 good.csv
expect 2 '--rate: expected a finite number, got "nan"' filter --order 4 --atten 40 --stopband 100 --rate nan good.csv
expect 2 '--rate: missing value' filter --order 4 --atten 40 --stopband 100 good.csv --rate
expect 2 'no-t_s.csv has no t_s column to take the rate from: --rate is needed' filter --order 4 --atten 40 --stopband 100 no-t_s.csv
expect 2 'good.csv: --rate 1000 Hz disagrees with t_s, which steps at 2000 Hz' filter --order 4 --atten 40 --stopband 100 --rate 1000 good.csv
expect 2 'good.csv: --rate 2000.1 Hz disagrees with t_s, which steps at 2000 Hz' filter --order 4 --atten 40 --stopband 100 --rate 2000.1 good.csv
expect 2 'one-row.csv: one row: t_s gives no rate, --rate is needed' filter --order 4 --atten 40 --stopband 100 --causal one-row.csv
expect 2 'skipped.csv:22: column 1 (t_s): time step 0.001 s' filter --order 4 --atten 40 --stopband 100 skipped.csv
expect 2 'skipped.csv:22: column 1 (t_s): time step 0.001 s' $F skipped.csv
expect 2 'backwards.csv:3: column 1 (t_s): time must increase' filter --order 4 --atten 40 --stopband 100 backwards.csv
expect 2 '--stopband: stop-band edge must lie between 0 Hz and half the sample rate (2000 Hz, from t_s)' filter --order 4 --atten 40 --stopband 1000 good.csv
expect 2 'two-rows.csv: 2 rows: the signal must be longer than the padding of 15 samples' $F two-rows.csv
expect 2 'fifteen-rows.csv: 15 rows: the signal must be longer than the padding of 15 samples' filter --order 4 --atten 40 --stopband 100 fifteen-rows.csv
expect 2 'one-row.csv: 1 row: the signal must be longer than the padding of 12 samples of a zero-phase filter of order 3, as SciPy' filter --order 3 --atten 40 --stopband 100 --rate 2000 one-row.csv
expect 2 'timed.csv:2: column 2 (a): order 16, 1000 dB from 1e-09 Hz at 2000 Hz gives a number that is not finite' filter --order 16 --atten 1000 --stopband 1e-9 timed.csv
cp two-rows.csv stdin.csv
expect 2 'stdin: 2 rows: the signal must be longer than the padding of 15 samples' $F
: > stdin.csv
expect 2 '--order is required' filter --atten 40 --stopband 100 --rate 2000 good.csv
expect 2 '--frob: unknown option' $F --frob good.csv
expect 2 '2 input files given' $F good.csv good.csv
expect 2 'frobnicate: unknown command (see wingbench --help)' frobnicate
expect 2 '--bogus: unknown option' --bogus filter
expect 2 '--db: missing value' --db

# Failures that are not the input's fault: exit 1.
expect 2 'no-such-file.csv: No such file or directory' $F no-such-file.csv
expect 2 '.: not a regular file: a folder' $F .
}

# ---- help and version ------------------------------------------------------

wb filter --help > help.txt 2>&1 && grep -q -- '--stopband' help.txt ||
	fail "wingbench filter --help"
wb --help > help.txt 2>&1 && grep -q '^  filter ' help.txt ||
	fail "wingbench --help does not list filter"
wb --version > version.txt 2>&1 && grep -q '^wingbench [0-9]' version.txt ||
	fail "wingbench --version: $(cat version.txt)"
# global options go before the subcommand
wb --db /nonexistent.db --socket /nonexistent.sock $F good.csv > out.txt 2> err.txt ||
	fail "global options: $(cat err.txt)"
pass

echo "$checks checks, $ncases golden cases, $failures failed"
[ "$failures" -eq 0 ]
