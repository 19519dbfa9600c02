#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# A crash during import or replay --save costs nothing but that command's
# work. The store's crash points (lib/basic/crashpoint.h) are each made to
# kill the command, then SIGKILL at seeded moments of a timed import; after
# every kill:
#   - PRAGMA integrity_check is ok, and foreign_key_check finds nothing;
#   - every repetition row's trace file is there, of the SHA-256 recorded;
#   - the next import works (it takes away what the killed one left), and
#     after it every trace file under the trace folder has its row;
#   - an analysis is there whole (its rows for every repetition) or not.
#
# Environment: WINGBENCH, WB_GOLDEN, SIMRUN; WB_SEED (optional).

. "$(dirname "$0")/cli-common.sh" cli-crash

command -v sqlite3 >/dev/null || { echo "SKIP: sqlite3 (the command) is not installed"; exit 77; }

sim run 20 reps=4 measure=1.0 >/dev/null || { echo "FAIL: simrun"; exit 1; }
DB=$tmp/lab.db
TR=$tmp/lab.traces
IMPORT=(import --rig run/rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282)

# consistent WHEN: the database and the trace folder agree as far as a
# crash can leave them: rows always have their files; files without rows
# only where recovery looks (a staging folder, a run folder no row names).
consistent() {
	local when=$1 ic fk
	checks=$((checks + 1))
	[ -f "$DB" ] || return 0
	ic=$(sqlite3 "$DB" 'PRAGMA integrity_check' 2>&1)
	fk=$(sqlite3 "$DB" 'PRAGMA foreign_key_check' 2>&1)
	[ "$ic" = ok ] || fail "$when: integrity_check: $ic"
	[ -z "$fk" ] || fail "$when: foreign_key_check: $fk"
	# Every row's file; the newest two runs' checked to the byte.
	sqlite3 -separator ' ' "$DB" 'SELECT trace_path, CASE WHEN run_id >= (SELECT max(id) - 1
		FROM run) THEN sha256 ELSE "" END FROM repetition' |
		while read -r path sha; do
			if [ ! -f "$TR/$path" ]; then
				echo "row without its file: $path"
			elif [ -n "$sha" ] && [ "$(sha256sum <"$TR/$path" | cut -d' ' -f1)" != "$sha" ]; then
				echo "file not as recorded: $path"
			fi
		done >bad.txt
	[ -s bad.txt ] && fail "$when: $(head -3 bad.txt)"
	# An analysis is whole: a mean per repetition of its run.
	local half
	half=$(sqlite3 "$DB" 'SELECT a.id FROM analysis a WHERE a.reps <>
		(SELECT count(*) FROM analysis_rep x WHERE x.analysis_id = a.id)
		OR a.reps <> (SELECT count(*) FROM repetition r WHERE r.run_id = a.run_id)')
	[ -z "$half" ] || fail "$when: analyses not whole: $half"
	return 0
}

# files_have_rows WHEN: after a recovering import, every trace file outside
# .quarantine has its row.
files_have_rows() {
	checks=$((checks + 1))
	sqlite3 "$DB" 'SELECT trace_path FROM repetition' | sort >rows.txt
	(cd "$TR" && find . -path ./.quarantine -prune -o -type f -name '*.wbt' -print |
		sed 's|^\./||' | sort) >files.txt
	if ! cmp -s rows.txt files.txt; then
		fail "$1: files and rows differ: $(diff rows.txt files.txt | head -5 | tr '\n' ' ')"
	fi
	[ -z "$(ls -A "$TR/.staging" 2>/dev/null)" ] || fail "$1: staging folders left: $(ls "$TR/.staging")"
}

# --- how many crash points an import passes -----------------------------------------
rm -f points
WB_CRASH_LOG=$tmp/points wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>err ||
	{ echo "FAIL: import: $(cat err)"; exit 1; }
npoints=$(wc -l <points)
echo "# an import passes $npoints crash points: $(awk '{ $1 = ""; print }' points | sort | uniq -c | tr -s ' ' | tr '\n' ';')"
check "at least 20 crash points in an import of four repetitions" [ "$npoints" -ge 20 ]
runs_before=$(sqlite3 "$DB" 'SELECT count(*) FROM run')
# From the import's own commit on, a kill leaves a whole run.
committed_at=$(grep -n 'store: after the commit' points | tail -1 | cut -d: -f1)

# --- the points, killed: every one that is not a block of a trace, and
# --- seeded blocks, at least 20 in all -----------------------------------------------
mapfile -t chosen < <(awk -v seed="$SEED" 'BEGIN { srand(seed) }
	!/trace: before a block/ || rand() < 0.4 { print NR }' points)
echo "# killed at ${#chosen[@]} of the $npoints points: ${chosen[*]}"
check "at least 20 crash points tried" [ "${#chosen[@]}" -ge 20 ]
for k in "${chosen[@]}"; do
	WB_CRASH_AT=$k "$WINGBENCH" --db "$DB" "${IMPORT[@]}" run/rep0*.csv >out 2>err
	st=$?
	checks=$((checks + 1))
	[ "$st" -eq 137 ] || fail "crash point $k: exit $st, expected a kill (137): $(cat err)"
	consistent "after crash point $k ($(sed -n "${k}p" points | cut -d' ' -f2-))"
	n=$(sqlite3 "$DB" 'SELECT count(*) FROM run')
	# The kill after the commit leaves a whole run; any other none.
	checks=$((checks + 1))
	want=$runs_before
	[ "$k" -ge "$committed_at" ] && want=$((runs_before + 1))
	[ "$n" -eq "$want" ] || fail "crash point $k: $n runs, expected $want"
	id=$(wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv 2>err)
	checks=$((checks + 1))
	case $id in
	'' | *[!0-9]*) fail "crash point $k: the next import failed: $(cat err)" ;;
	esac
	consistent "after the import that followed crash point $k"
	files_have_rows "after the import that followed crash point $k"
	runs_before=$(sqlite3 "$DB" 'SELECT count(*) FROM run')
done

# --- replay --save, killed at each of its points ----------------------------------------
rm -f rpoints
WB_CRASH_LOG=$tmp/rpoints wb --db "$DB" replay 1 --order 6 --save >/dev/null 2>err ||
	fail "replay --save: $(cat err)"
nr=$(wc -l <rpoints 2>/dev/null || echo 0)
checks=$((checks + 1))
[ "$nr" -ge 2 ] || fail "replay --save passes $nr crash points"
for k in $(seq 1 "$nr"); do
	before=$(sqlite3 "$DB" 'SELECT count(*) FROM analysis')
	WB_CRASH_AT=$k "$WINGBENCH" --db "$DB" replay 1 --order 5 --save >/dev/null 2>err
	st=$?
	checks=$((checks + 1))
	[ "$st" -eq 137 ] || fail "replay crash point $k: exit $st, expected a kill: $(cat err)"
	consistent "after replay crash point $k"
	after=$(sqlite3 "$DB" 'SELECT count(*) FROM analysis')
	checks=$((checks + 1))
	[ "$after" -eq "$before" ] || [ "$after" -eq $((before + 1)) ] || fail "replay crash point $k: $before -> $after analyses"
done

# --- SIGKILL at seeded moments of an import -----------------------------------------------
start=$(date +%s%N)
wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>err || fail "timed import: $(cat err)"
took_us=$((($(date +%s%N) - start) / 1000))
echo "# an import takes ${took_us} us; killed at seeded moments within it"
for i in $(seq 1 6); do
	delay_us=$((RANDOM * took_us / 32768))
	"$WINGBENCH" --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>&1 &
	pid=$!
	sleep "$(awk -v u="$delay_us" 'BEGIN { printf "%.6f", u / 1e6 }')"
	kill -9 "$pid" 2>/dev/null
	wait "$pid" 2>/dev/null
	consistent "after a kill at ${delay_us} us"
	id=$(wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv 2>err)
	checks=$((checks + 1))
	case $id in
	'' | *[!0-9]*) fail "after a kill at ${delay_us} us: the next import failed: $(cat err)" ;;
	esac
	files_have_rows "after a kill at ${delay_us} us"
done

finish
