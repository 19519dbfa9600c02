#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# The daemon's commands (start, status, watch, stop, demo) as a technician
# uses them: demo's whole job and what it leaves behind; each command
# without a daemon; start's options refused with their names; a run
# followed with --wait (a table, --json), a sweep, one that fails, one
# stopped in the middle, watch's plain lines and exit status; a user
# outside the group refused. The protocol itself is tests/daemon-*.py's.
. "$(dirname "$0")/cli-common.sh" cli-daemon

: "${WINGBENCHD:?WINGBENCHD must name wingbenchd}"
export WINGBENCHD
export TMPDIR=$tmp/tmp
mkdir -p "$TMPDIR"
PY=/usr/bin/python3

# --- demo ------------------------------------------------------------------
wb demo --speed 8 >demo.out 2>demo.err
st=$?
check "demo exits 0 ($(tail -3 demo.err))" test "$st" -eq 0
for want in "mean lift" "lift per watt" "rep-10.wbt" "Wing8235" "0.5/0.8" "10 repetitions"; do
	check "demo prints '$want'" grep -q "$want" demo.out
done
lift=$(awk '/^mean lift / { print $3 }' demo.out)
check "demo's mean lift $lift N is the simulated rig's ~0.26 N" \
	awk -v x="$lift" 'BEGIN { exit !(x > 0.25 && x < 0.27) }'
check "demo leaves no folder behind" test -z "$(ls -A "$TMPDIR")"
check "demo leaves no daemon running" bash -c "! pgrep -f '[w]ingbenchd --rig $TMPDIR' >/dev/null"

wb demo --speed 8 --keep >keep.out 2>/dev/null
kept=$(sed -n 's/^the demo.s folder, kept: \([^ ]*\) .*/\1/p' keep.out)
check "demo --keep says where ($kept)" test -f "$kept/wingbench.db"
if [ -f "$kept/wingbench.db" ]; then
	wb --db "$kept/wingbench.db" runs >runs.out 2>&1
	check "the demo's run is recorded as the simulated rig's" grep -Eq "done +sim +Wing8235" runs.out
	wb --db "$kept/wingbench.db" compare --by veins >cmp.out 2>&1
	check "compare leaves the simulated run out" grep -q "no done run" cmp.out
	wb --db "$kept/wingbench.db" compare --by veins --include-sim >cmp.out 2>&1
	check "compare --include-sim shows it" grep -q "^0.5/0.8 " cmp.out
	chmod -R u+w "$kept"
	rm -rf "$kept"
fi
refused 2 "--speed: expected 0.1 to 100" demo --speed 0
refused 2 "unexpected argument" demo now

# --- no daemon -------------------------------------------------------------
for cmd in status "watch" "stop" "start --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282"; do
	# shellcheck disable=SC2086
	wb --socket "$tmp/none.sock" $cmd >out 2>err
	st=$?
	check "$cmd without a daemon exits 1 ($st)" test "$st" -eq 1
	check "$cmd without a daemon says so" grep -q "no daemon answers at $tmp/none.sock" err
	check "$cmd without a daemon says how to start one" grep -q "wingbench demo runs one" err
done

# --- start's options, before any daemon is asked -----------------------------
refused 2 "--wing, --veins and --k are required" start --freq 20 --amplitude 45
refused 2 "--freq" start --wing Wing8235 --veins 0.5,0.8 --freq 20,x --amplitude 45 --k 1.282
refused 2 "--reps: expected 1 or more" start --wing Wing8235 --veins 0.5,0.8 --freq 20 \
	--amplitude 45 --k 1.282 --reps 0
refused 2 "--wing" start --wing Wing82x --veins 0.5,0.8 --freq 20 --amplitude 45 --k 1.282
refused 2 "--k" start --wing Wing8235 --veins 0.5,0.8 --freq 20 --amplitude 45 --k 0.5
refused 2 "RUN" stop 0
refused 2 "RUN" watch x

# --- a daemon of the test's own ----------------------------------------------
mkdir -p rig state
cp "$RUN/FT90017.cal" rig/
sed -e 's/^\[daq\]$/[daq]\nsource = sim/' -e 's/^settle_s = .*/settle_s = 3/' \
	-e 's/^measure_s = .*/measure_s = 1.5/' "$RUN/rig.ini" >rig/rig.ini
SOCK=$tmp/state/wingbenchd.sock
"$WINGBENCHD" --rig rig/rig.ini --state-dir state --socket "$SOCK" --sim-speed 8 \
	--seed "$SEED" 2>daemon.log &
daemon=$!
trap 'kill $daemon 2>/dev/null; chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT INT TERM
for _ in $(seq 100); do
	[ -S "$SOCK" ] && break
	sleep 0.1
done
d() { wb --socket "$SOCK" "$@"; }
START=(start --wing Wing8235 --veins 0.5,0.8 --amplitude 45 --k 1.282)

d status >status.out 2>&1
check "status names the source" grep -q "^source        sim at 2000 Hz" status.out
check "status: no run" grep -q "^run           none" status.out
d status --json >status.json
check "status --json is the daemon's status" $PY -c '
import json, sys
s = json.load(open(sys.argv[1]))
assert s["daemon"]["source"]["kind"] == "sim" and s["run"] is None and s["queue"] == []
' status.json

# A settle time the controller cannot see a lock in: the daemon's
# refusal, named by the option.
refused 2 "--settle: 0.2 s at 20 Hz is less than the 8 crank cycles" \
	--socket "$SOCK" "${START[@]}" --freq 20 --settle 0.2

# Two repetitions, followed: the results table.
d "${START[@]}" --freq 20 --reps 2 --wait >wait.out 2>wait.err
st=$?
check "start --wait exits 0 for a done run ($st: $(tail -2 wait.err))" test "$st" -eq 0
check "start --wait prints the results" grep -q "^mean lift  .* N   +- " wait.out
check "start --wait prints both repetitions" test "$(grep -c 'rep-0[12].wbt' wait.out)" -eq 2
check "start --wait's progress went to stderr" grep -q "repetition 2/2" wait.err

# A sweep as JSON: one document, a run a frequency, in order.
d "${START[@]}" --freq 15,25 --reps 1 --wait --json >sweep.json 2>/dev/null
check "a sweep with --wait --json: two runs, done, at 15 and 25 Hz" $PY -c '
import json, sys
d = json.load(open(sys.argv[1]))
assert [(r["state"], r["results"]["freq_hz"]) for r in d] == [("done", 15), ("done", 25)], d
assert d[0]["run"] + 1 == d[1]["run"] and d[0]["reason"] is None
' sweep.json

# A run that fails (10 cycles from rest is too short a settle to lock):
# exit 1, the reason said.
d "${START[@]}" --freq 20 --reps 1 --settle 0.5 --wait >fail.out 2>fail.err
st=$?
check "start --wait exits 1 for a failed run ($st)" test "$st" -eq 1
check "the failure's reason is printed" grep -q "did not lock onto 20 Hz" fail.out

# Queued without --wait: the id alone; stopped in the middle; watched.
id=$(d "${START[@]}" --freq 20 --reps 3 2>/dev/null)
check "start prints the run's id ($id)" grep -Eq '^[0-9]+$' <<<"$id"
queued=$(d "${START[@]}" --freq 20 --reps 1 2>/dev/null)
for _ in $(seq 200); do
	d status --json 2>/dev/null | $PY -c '
import json, sys
r = json.load(sys.stdin)["run"]
sys.exit(0 if r and r["rep"] >= 2 else 1)' && break
	sleep 0.05
done
d status >status.out 2>&1
check "status shows the run in progress" grep -q "^run           $id, repetition 2/3" status.out
check "status shows the queue" grep -q "^queue         $queued" status.out
d stop "$queued" >stop.out 2>&1
check "stop RUN aborts a queued run" grep -q "^run $queued: aborted" stop.out
d stop >stop.out 2>&1
check "stop aborts the run in progress" grep -q "^run $id: aborted" stop.out
d watch "$id" >watch.out 2>watch.err
st=$?
check "watch of an aborted run exits 1 ($st)" test "$st" -eq 1
refused 1 "run $id is aborted" --socket "$SOCK" stop "$id"
refused 2 "no such run" --socket "$SOCK" stop 999

# watch without RUN, off a terminal: plain lines until the daemon is idle.
id=$(d "${START[@]}" --freq 20 --reps 1 2>/dev/null)
d watch >watch.out 2>watch.err
st=$?
check "watch follows the run to its end (exit $st)" test "$st" -eq 0
check "watch prints progress lines" grep -Eq "^run $id  repetition 1/1  measure .* Hz  run .* saturated 0  overruns 0" watch.err
check "watch prints the live lift" grep -q "live lift 0\.[0-9]* N" watch.err
check "watch says the run is done" grep -q "^run $id: done" watch.err
refused 1 "no run is in progress or queued" --socket "$SOCK" watch

# A user outside the group wingbench may look, not start.
if [ "$(id -u)" -eq 0 ] && command -v setpriv >/dev/null; then
	chmod 0755 "$tmp" "$tmp/state"
	nobody=(setpriv --reuid=65534 --regid=65534 --clear-groups)
	"${nobody[@]}" "$WINGBENCH" --socket "$SOCK" status >out 2>&1
	check "a user outside the group reads status" grep -q "^source        sim" out
	"${nobody[@]}" "$WINGBENCH" --socket "$SOCK" "${START[@]}" --freq 20 >out 2>err
	st=$?
	check "a user outside the group is refused start (exit $st)" test "$st" -eq 1
	check "the refusal says who may" grep -q "not permitted: .*group wingbench" err
	"${nobody[@]}" "$WINGBENCH" --socket "$SOCK" stop >out 2>err
	check "a user outside the group is refused stop" grep -q "not permitted" err
else
	echo "# not root: the user outside the group is not tried"
fi

# SIGTERM in the middle of a repetition: it is closed as aborted, its
# trace kept and readable, and the daemon ends cleanly.
# The repetition it is in when seen measuring (the first, or on a loaded
# machine the second) is the one cut short.
id=$(d "${START[@]}" --freq 20 --reps 2 2>/dev/null)
krep=
for _ in $(seq 200); do
	krep=$(d status --json 2>/dev/null | $PY -c '
import json, sys
r = json.load(sys.stdin)["run"]
print(r["rep"] if r and r["phase"] == "measure" else "")')
	[ -n "$krep" ] && break
	sleep 0.05
done
kill "$daemon"
wait "$daemon"
st=$?
check "the daemon ends cleanly on SIGTERM ($st)" test "$st" -eq 0
wb --db state/wingbench.db runs --format json >runs.json 2>&1
check "the run in flight at SIGTERM (repetition ${krep:-none seen}) is aborted, its repetition kept" \
	$PY -c '
import json, sys
r = [r for r in json.load(open(sys.argv[1])) if r["id"] == int(sys.argv[2])][0]
assert r["state"] == "aborted" and r["reps_recorded"] == int(sys.argv[3]), r
' runs.json "$id" "${krep:-0}"
# Its trace reads back (replay's checks pass): analysed as far as it
# goes, or, stopped before a whole measured cycle, refused for that.
wb --db state/wingbench.db replay "$id" --allow-truncated >replay.out 2>&1
check "its trace reads back ($(tail -1 replay.out))" grep -Eq \
	"^  1  repetition 1 +0\.2|rep-01.wbt: repetition 1: [0-9]+ crank trigger edges after tare and settle" \
	replay.out

# --- wingbenchd refuses to start, saying why ----------------------------------
daemon_refused() {	# daemon_refused STATUS PATTERN ARGS...
	local want=$1 pattern=$2 st
	shift 2
	checks=$((checks + 1))
	timeout 10 "$WINGBENCHD" "$@" >out 2>err
	st=$?
	if [ "$st" -ne "$want" ]; then
		fail "wingbenchd $*: exit $st, expected $want ($(cat err))"
	elif ! grep -Eq -e "$pattern" err; then
		fail "wingbenchd $*: stderr '$(cat err)' does not match '$pattern'"
	fi
}
printf '[daq]\nrate_hz = 2000\n' >nosource.ini
daemon_refused 2 "nosource.ini: daq.source: required" --rig nosource.ini --state-dir state \
	--socket "$tmp/x.sock"
printf '[daq]\nsource = comedi\ndevice = %s/comedi9\n' "$tmp" >nodevice.ini
daemon_refused 2 "nodevice.ini:3: daq.device: cannot open $tmp/comedi9" --rig nodevice.ini \
	--state-dir state --socket "$tmp/x.sock"
touch afile
daemon_refused 1 "afile: not a folder" --rig rig/rig.ini --state-dir afile --socket "$tmp/x.sock"
daemon_refused 2 "missing.ini: No such file" --rig missing.ini --state-dir state \
	--socket "$tmp/x.sock"
if [ "$(id -u)" -eq 0 ] && command -v setpriv >/dev/null; then
	mkdir -p rootonly && chmod 0755 rootonly
	checks=$((checks + 1))
	setpriv --reuid=65534 --regid=65534 --clear-groups "$WINGBENCHD" --rig rig/rig.ini \
		--state-dir rootonly --socket "$tmp/x.sock" >out 2>err
	st=$?
	[ "$st" -eq 1 ] && grep -q "rootonly: Permission denied: the state folder must be" err ||
		fail "a state folder it cannot write: exit $st, $(cat err)"
fi
check "no daemon is left running" bash -c "! pgrep -f '[w]ingbenchd --rig rig/rig.ini' >/dev/null"
finish
