#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# A full disk during import: on a small tmpfs, filled to leave a seeded
# amount of room from almost none to nearly enough, an import either
# works or fails with "No space left on device" (exit 1), leaving no row,
# no trace file and no staging folder; once space is freed, it works.
# Needs root (mount); skipped with the reason otherwise.
#
# Environment: WINGBENCH, WB_GOLDEN, SIMRUN; WB_SEED (optional).

. "$(dirname "$0")/cli-common.sh" cli-disk

if [ "$(id -u)" -ne 0 ]; then
	echo "SKIP: mounting a tmpfs needs root"
	exit 77
fi
command -v sqlite3 >/dev/null || { echo "SKIP: sqlite3 (the command) is not installed"; exit 77; }
mkdir disk
if ! mount -t tmpfs -o size=12m tmpfs disk 2>err; then
	echo "SKIP: cannot mount a tmpfs here: $(cat err)"
	exit 77
fi
trap 'umount "$tmp/disk" 2>/dev/null; chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT INT TERM

sim run 20 reps=3 measure=2.0 >/dev/null || { echo "FAIL: simrun"; exit 1; }
DB=disk/lab.db
IMPORT=(import --rig run/rig.ini --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282)

# The first import, with room: how much a run takes.
wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>err || { echo "FAIL: import: $(cat err)"; exit 1; }
run_kb=$(du -sk disk/lab.traces/run-000001 | cut -f1)
echo "# a run takes ${run_kb} kB on disk"

# nothing_left WHEN RUNS: RUNS runs, their files and no others.
nothing_left() {
	checks=$((checks + 1))
	local n files
	n=$(sqlite3 "$DB" 'SELECT count(*) FROM run')
	files=$(find disk/lab.traces -name '*.wbt' | wc -l)
	[ "$n" -eq "$2" ] || fail "$1: $n runs, expected $2"
	[ "$files" -eq $(($2 * 3)) ] || fail "$1: $files trace files for $2 runs"
	[ -z "$(ls -A disk/lab.traces/.staging 2>/dev/null)" ] || fail "$1: a staging folder left"
	[ "$(sqlite3 "$DB" 'PRAGMA integrity_check')" = ok ] || fail "$1: integrity_check"
}

runs=1
full=0
for i in $(seq 1 8); do
	rm -f disk/filler
	free_kb=$(df -k --output=avail disk | tail -1)
	# Leave from 0 to 1.2 runs' worth of room.
	leave=$((RANDOM % (run_kb * 12 / 10 + 1)))
	fill=$((free_kb - leave))
	[ "$fill" -gt 0 ] && dd if=/dev/zero of=disk/filler bs=1k count="$fill" 2>/dev/null
	"$WINGBENCH" --db "$DB" "${IMPORT[@]}" run/rep0*.csv >out 2>err
	st=$?
	if [ "$st" -eq 0 ]; then
		runs=$((runs + 1))
	else
		full=$((full + 1))
		checks=$((checks + 1))
		[ "$st" -eq 1 ] || fail "full disk, ${leave} kB free: exit $st, expected 1"
		grep -q 'No space left on device' err || fail "full disk, ${leave} kB free: $(cat err)"
	fi
	nothing_left "${leave} kB free" "$runs"
	# Space freed: it works again.
	rm -f disk/filler
	checks=$((checks + 1))
	if wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>err; then
		runs=$((runs + 1))
	else
		fail "after freeing space: $(cat err)"
	fi
	nothing_left "space freed again" "$runs"
	# Older runs out of the way, so that the disk holds the next ones.
	if [ "$runs" -ge 3 ]; then
		umount disk && mount -t tmpfs -o size=12m tmpfs disk
		wb --db "$DB" "${IMPORT[@]}" run/rep0*.csv >/dev/null 2>err || fail "import on a fresh disk: $(cat err)"
		runs=1
	fi
done
echo "# $full of 8 imports ran out of space"
check "some import ran out of space" [ "$full" -gt 0 ]

finish
