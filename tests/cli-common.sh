# SPDX-License-Identifier: GPL-3.0-or-later
#
# Sourced by the command-line tests (bash): ". cli-common.sh NAME".
# Checks the environment (WINGBENCH, WB_GOLDEN; optional WB_WRAPPER put
# before every wingbench run, e.g. valgrind), makes and enters a temporary
# folder removed at the end, and gives the helpers below. A test ends with
# "finish".

set -u

: "${WINGBENCH:?WINGBENCH must name the wingbench command}"
: "${WB_GOLDEN:?WB_GOLDEN must name the golden data folder}"
RUN=$WB_GOLDEN/run-wing8235-20hz

# wb ARGS: runs wingbench, under $WB_WRAPPER when set (split into words on
# purpose).
wb() {
	# shellcheck disable=SC2086
	${WB_WRAPPER:-} "$WINGBENCH" "$@"
}

# The generated cases' seed: WB_SEED=<n> replays a failure (as the unit
# tests' tests/testutil.h; the default is fixed).
SEED=${WB_SEED:-20261212}
echo "# WB_SEED=$SEED"
RANDOM=$SEED

# choose VAR WORD...: VAR = one of the words. draw VAR LO HI: VAR = a
# number in [LO, HI), 4 decimals. Both from the seeded $RANDOM of this
# shell (never call them in $(...): a subshell reseeds it).
choose() {
	local var=$1
	shift
	shift $((RANDOM % $#))
	printf -v "$var" '%s' "$1"
}
draw() {
	local r=$RANDOM
	printf -v "$1" '%s' "$(awk -v lo="$2" -v hi="$3" -v r="$r" 'BEGIN { printf "%.4f", lo + (hi - lo) * r / 32768 }')"
}

# sim DIR FREQ [key=value...]: a run recorded on the simulated rig
# (tests/simrun.c) into DIR, beside the golden run's rig file and
# calibration (what the simulated rig's built-in calibration is); prints
# its truth, "mean_lift_n mean_power_w crank_hz".
sim() {
	: "${SIMRUN:?SIMRUN must name tests/simrun}"
	mkdir -p "$1" && cp "$RUN/rig.ini" "$RUN/FT90017.cal" "$1/" && "$SIMRUN" "$@"
}

tmp=$(mktemp -d "${TMPDIR:-/tmp}/${1:-cli}.XXXXXX") || exit 1
# Closed trace files are read-only: make them removable first.
trap 'chmod -R u+w "$tmp" 2>/dev/null; rm -rf "$tmp"' EXIT INT TERM
cd "$tmp" || exit 1

failures=0
checks=0
fail() {
	echo "FAIL: $*"
	failures=$((failures + 1))
}

# check DESCRIPTION COMMAND...: the command succeeds.
check() {
	local what=$1
	shift
	checks=$((checks + 1))
	"$@" || fail "$what"
}

# refused STATUS PATTERN ARGS...: wingbench ARGS exits STATUS, says
# something matching PATTERN (grep -E) on stderr, one line that starts
# with "wingbench: ", and nothing on stdout.
refused() {
	local want=$1 pattern=$2 st
	shift 2
	checks=$((checks + 1))
	wb "$@" >out 2>err
	st=$?
	if [ "$st" -ne "$want" ]; then
		fail "$*: exit $st, expected $want ($(cat err))"
	elif [ -s out ]; then
		fail "$*: wrote to stdout on failure"
	elif ! grep -Eq -e "$pattern" err; then
		fail "$*: stderr '$(cat err)' does not match '$pattern'"
	elif ! grep -q '^wingbench: ' err; then
		fail "$*: message does not start with 'wingbench: '"
	elif [ "$(wc -l <err)" -ne 1 ]; then
		fail "$*: more than one line on stderr: $(cat err)"
	fi
}

finish() {
	echo "$checks checks, $failures failures"
	[ "$failures" -eq 0 ]
}
