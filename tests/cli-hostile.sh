#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# Every command that takes a file, given what is not one: a FIFO, a
# folder, /dev/zero, a symlink (to a good file: it works), a file of a
# hostile size (sparse, far beyond what any reader takes) or rate. Each
# runs under `ulimit -v` of 2 GB and a time limit, and must end in
# seconds with exit 0 or 2 and a message, never killed, never blocked.
# Outputs get a FIFO (with a reader), a symlink (its target written), a
# read-only file (refused, untouched), /dev/null and /dev/full ("No space
# left on device").
#
# Environment: WINGBENCH, WB_GOLDEN, SIMRUN, CSV2TRACE.

. "$(dirname "$0")/cli-common.sh" cli-hostile

cp "$RUN"/rig.ini "$RUN"/FT90017.cal "$RUN"/rep01.csv "$RUN"/rep02.csv .
DB=$tmp/lab.db
wb --db "$DB" import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 \
	--k 1.282 rep01.csv rep02.csv >/dev/null 2>err || { echo "FAIL: import: $(cat err)"; exit 1; }

# The address-space limit: 2 GB, but not under AddressSanitizer, which
# reserves terabytes of shadow memory before main() (its own allocator
# limit, 2 GB, stands in).
if [ -n "${ASAN_OPTIONS:-}" ] || ldd "$WINGBENCH" 2>/dev/null | grep -q libasan; then
	export ASAN_OPTIONS="${ASAN_OPTIONS:-}:allocator_may_return_null=1:max_allocation_size_mb=2048"
	vlimit=unlimited
else
	vlimit=2000000
fi

# bounded WANT PATTERN ARGS...: wingbench ARGS, under 2 GB of address space
# and 20 s, exits WANT (0, or 2 with PATTERN on stderr), is not killed.
bounded() {
	local want=$1 pattern=$2 st
	shift 2
	checks=$((checks + 1))
	(ulimit -v "$vlimit" && exec timeout -s KILL 20 "$WINGBENCH" "$@") >out 2>err </dev/null
	st=$?
	if [ "$st" -eq 137 ] || [ "$st" -eq 124 ]; then
		fail "$*: killed or out of time (exit $st)"
	elif [ "$st" -ne "$want" ]; then
		fail "$*: exit $st, expected $want: $(head -2 err)"
	elif [ "$want" -ne 0 ] && ! grep -Eq -e "$pattern" err; then
		fail "$*: '$(head -2 err)' does not match '$pattern'"
	elif [ "$want" -ne 0 ] && ! grep -q '^wingbench: ' err; then
		fail "$*: no message"
	fi
}

# --- inputs that are not files ---------------------------------------------------------
mkfifo fifo.csv fifo.cal fifo.ini fifo.db
mkdir dir.csv
ln -s rep01.csv link.csv
ln -s rig.ini link.ini
ln -s nowhere.csv dangling.csv
sed 's/^calibration = .*/calibration = fifo.cal/' rig.ini >fifocal.ini
for bad in fifo.csv dir.csv /dev/zero; do
	bounded 2 'not a regular file|Is a directory' analyse --rig rig.ini --freq 20 rep01.csv "$bad"
	bounded 2 'not a regular file|Is a directory' filter --order 4 --atten 40 --stopband 100 "$bad"
	bounded 2 'not a regular file|Is a directory' --db "$DB" import --rig rig.ini --wing Wing8235 \
		--veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282 rep01.csv "$bad"
done
for bad in fifo.ini dir.csv /dev/zero; do
	bounded 2 'not a regular file|Is a directory' analyse --rig "$bad" --freq 20 rep01.csv
done
bounded 2 'fifocal\.ini:[0-9]+: sensor\.calibration: .*not a regular file' \
	analyse --rig fifocal.ini --freq 20 rep01.csv
for bad in fifo.cal dir.csv /dev/zero; do
	bounded 2 'not a regular file|Is a directory' calibration show "$bad"
done
bounded 2 'not a regular file|Is a directory' --db fifo.db runs
bounded 2 'not a regular file|Is a directory' --db dir.csv runs
bounded 2 'dangling\.csv: No such file' analyse --rig rig.ini --freq 20 rep01.csv dangling.csv
# A symlink to a good file is that file.
bounded 0 '' analyse --rig link.ini --freq 20 rep02.csv link.csv
mkdir from && cp rig.ini FT90017.cal from/ && mkfifo from/run.json
bounded 2 'run\.json: .*not a regular file' analyse --from from

# --- hostile sizes -------------------------------------------------------------------
truncate -s 100G huge.csv huge.wbt huge.cal huge.ini
bounded 2 'huge\.csv: larger than' analyse --rig rig.ini --freq 20 rep01.csv huge.csv
bounded 2 'huge\.csv: larger than' filter --order 4 --atten 40 --stopband 100 huge.csv
bounded 2 'huge\.cal: larger than' calibration show huge.cal
bounded 2 'huge\.ini: larger than' analyse --rig huge.ini --freq 20 rep01.csv
printf 'WBTRACE\0' | dd of=huge.wbt conv=notrunc 2>/dev/null
bounded 2 'huge\.wbt: larger than' analyse --rig rig.ini --freq 20 rep01.csv huge.wbt
# A header of a million columns, rows of a hundred thousand fields.
awk 'BEGIN { for (i = 0; i < 1000000; i++) printf "c%d%s", i, i < 999999 ? "," : "\n"; print "1" }' >wide.csv
bounded 2 'wide\.csv' analyse --rig rig.ini --freq 20 rep01.csv wide.csv
bounded 2 'wide\.csv' filter --order 4 --atten 40 --stopband 100 wide.csv
# A line of 100 MB without a line end.
head -c 100000000 /dev/zero | tr '\0' 1 >long.csv
bounded 2 'long\.csv' analyse --rig rig.ini --freq 20 rep01.csv long.csv

# --- hostile rates ----------------------------------------------------------------------
# t_s stepping at 1 GHz, or at 0.01 Hz: the resampler is never asked.
awk -F, -v OFS=, 'NR > 1 { $1 = (NR - 2) * 1e-9 } { print }' rep01.csv >fast.csv
awk -F, -v OFS=, 'NR > 1 { $1 = (NR - 2) * 100 } { print }' rep01.csv >slow.csv
bounded 2 'fast\.csv: recorded at 1e\+09 Hz, more than 64 times' analyse --rig rig.ini --freq 20 fast.csv
bounded 2 'slow\.csv: recorded at 0\.01 Hz, more than 64 times' analyse --rig rig.ini --freq 20 slow.csv
bounded 2 'more than 64 times' --db "$DB" import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 \
	--freq 20 --amplitude 45 --k 1.282 slow.csv
bounded 0 '' filter --order 4 --atten 40 --stopband 100 fast.csv
# Rig rates and filters at the ends of their ranges.
sed 's/^rate_hz = .*/rate_hz = 1e-3/' rig.ini >slowrig.ini
bounded 2 'rate' analyse --rig slowrig.ini --freq 20 rep01.csv
bounded 2 'rings for more than' analyse --rig rig.ini --freq 20 --atten 1000 rep01.csv
bounded 2 'rings for more than' analyse --rig rig.ini --freq 20 --cutoff-mult 1e-9 rep01.csv
bounded 2 'rings for more than|half the ensemble rate' analyse --rig rig.ini --freq 20 --cutoff-hz 999.999999 rep01.csv
bounded 2 'rings for more than' --db "$DB" replay 1 --atten 500
bounded 2 'a cycle would be' analyse --rig rig.ini --freq 0.001 rep01.csv
bounded 2 'a cycle would be' analyse --rig rig.ini --freq 1e-308 rep01.csv
bounded 2 '' filter --order 16 --atten 1000 --stopband 1e-9 rep01.csv
bounded 2 'cycles' --db "$DB" plot run 1 --cycles 4000000000 -o x.png

# --- outputs ------------------------------------------------------------------------------
mkfifo out.fifo
timeout 30 cat out.fifo >from-fifo.csv &
reader=$!
bounded 0 '' analyse --rig rig.ini --freq 20 --trace-out out.fifo rep01.csv rep02.csv
# A reader that got no writer (the command failed first) is let go: an
# empty writer gives it its end of file.
timeout 2 sh -c ': >out.fifo' 2>/dev/null &
wait "$reader"
checks=$((checks + 1))
[ "$(head -1 from-fifo.csv)" = phase,t_s,lift_n ] || fail "--trace-out into a FIFO: $(head -c 80 from-fifo.csv)"
checks=$((checks + 1))
[ -p out.fifo ] || fail "--trace-out replaced the FIFO"
echo old >target.csv
ln -s target.csv out-link.csv
bounded 0 '' analyse --rig rig.ini --freq 20 --trace-out out-link.csv rep01.csv rep02.csv
checks=$((checks + 1))
[ -L out-link.csv ] && [ "$(head -1 target.csv)" = phase,t_s,lift_n ] ||
	fail "--trace-out through a symlink: the link replaced, or its target not written"
echo keep >ro.csv
chmod 444 ro.csv
bounded 2 'ro\.csv: .*(read-only|Permission denied)' analyse --rig rig.ini --freq 20 --trace-out ro.csv rep01.csv rep02.csv
checks=$((checks + 1))
[ "$(cat ro.csv)" = keep ] || fail "--trace-out wrote over a read-only file"
bounded 0 '' analyse --rig rig.ini --freq 20 --trace-out /dev/null rep01.csv rep02.csv
checks=$((checks + 1))
[ -c /dev/null ] || fail "/dev/null is no longer a device"
if [ -w /dev/full ]; then
	(ulimit -v "$vlimit" && exec timeout -s KILL 20 "$WINGBENCH" analyse --rig rig.ini --freq 20 \
		--trace-out /dev/full rep01.csv rep02.csv) >out 2>err
	st=$?
	checks=$((checks + 1))
	[ "$st" -eq 1 ] && grep -q 'No space left on device' err ||
		fail "--trace-out /dev/full: exit $st: $(cat err)"
	checks=$((checks + 1))
	[ -c /dev/full ] || fail "/dev/full is no longer a device"
	(timeout -s KILL 20 "$WINGBENCH" analyse --rig rig.ini --freq 20 rep01.csv >/dev/full) 2>err
	st=$?
	checks=$((checks + 1))
	[ "$st" -eq 1 ] || fail "analyse >/dev/full: exit $st, expected 1: $(cat err)"
fi

# --- stored traces and the database -----------------------------------------------------
# (A stored trace cut short, recorded so, is refused by replay unless
# --allow-truncated: tests/test-pipeline.c; the schema lets no one change
# a stored repetition here to make one.)
# An escape sequence in --operator never reaches the terminal through runs.
wb --db "$DB" import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 \
	--k 1.282 --operator $'\e[31mred\e[0m\x9b' rep01.csv >/dev/null 2>err || fail "import: $(cat err)"
wb --db "$DB" runs >runs.txt 2>err || fail "runs: $(cat err)"
checks=$((checks + 1))
! grep -q $'\e' runs.txt && grep -q '\\x1b\[31mred' runs.txt || fail "runs: the escape reached the table: $(tail -1 runs.txt | od -c | head -3)"
# A new database where one may not write: said so (as nobody, when root).
mkdir -m 555 nowrite
if [ "$(id -u)" -eq 0 ]; then
	chmod 755 "$tmp"
	setpriv --reuid=nobody --regid=nogroup --clear-groups "$WINGBENCH" --db nowrite/new.db \
		import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282 \
		rep01.csv >out 2>err
else
	wb --db nowrite/new.db import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 \
		--amplitude 45 --k 1.282 rep01.csv >out 2>err
fi
checks=$((checks + 1))
grep -q 'cannot make a new database in .*nowrite: Permission denied' err || fail "new database in a read-only folder: $(cat err)"
# A relative database path above the working folder.
mkdir -p sub && (cd sub && "$WINGBENCH" --db ../lab.db runs >/dev/null 2>"$tmp/err") || fail "--db ../lab.db: $(cat err)"

finish
