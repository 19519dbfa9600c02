#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench linkage as a technician runs it: the paper's Table 4 both ways
# (rod lengths -> k, swing, gamma_min; a, c, k, swing -> coupler, frame),
# text and JSON, a design analysed back through the command, and every kind
# of bad input refused with exit status 2, a "wingbench: linkage: "
# message and nothing on stdout.
#
# Environment: WINGBENCH (the built command), optionally WB_WRAPPER, a
# command put before every wingbench run (e.g. "valgrind -q
# --error-exitcode=99"). Needs only sh and awk.

set -u

: "${WINGBENCH:?WINGBENCH must name the wingbench command}"
W=$WINGBENCH
wb() {
	# shellcheck disable=SC2086
	${WB_WRAPPER:-} "$W" "$@"
}

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cli-linkage.XXXXXX") || exit 1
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

# value FILE KEY: the value of KEY in a "key value" table or in the
# indented JSON the command writes ("key": value,).
# value FILE KEY: KEY's value, from the JSON output by its name, or from
# the text output by its label in words.
value() {
	local label
	case $2 in
	k) label='quick-return ratio k (slow stroke / fast)' ;;
	swing_deg) label='swing of the rocker (flapping amplitude)' ;;
	gamma_min_deg) label='smallest transmission angle' ;;
	dead_centre_deg) label='crank angle between the dead centres' ;;
	coupler_mm) label='coupler length' ;;
	frame_mm) label='frame length (crank pivot to rocker pivot)' ;;
	branch) label='design branch' ;;
	*) label=$2 ;;
	esac
	awk -v key="$2" -v label="$label" '
		$1 == "\"" key "\":" { v = $2; sub(/,$/, "", v); gsub(/"/, "", v); print v; exit }
		index($0, label " ") == 1 { v = substr($0, length(label) + 1); split(v, w, " "); print w[1]; exit }
	' "$1"
}

# near FILE KEY WANT TOL
near() {
	v=$(value "$1" "$2")
	if [ -z "$v" ]; then
		fail "$1: no $2"
		return
	fi
	if awk -v v="$v" -v w="$3" -v t="$4" 'BEGIN { d = v - w; if (d < 0) d = -d; exit !(d <= t) }'; then
		pass
	else
		fail "$1: $2 = $v, expected $3 within $4"
	fi
}

# ok NAME ARGS...: exit 0, empty stderr, output in NAME.out
ok() {
	name=$1
	shift
	wb "$@" > "$name.out" 2> "$name.err"
	rc=$?
	if [ "$rc" -ne 0 ] || [ -s "$name.err" ]; then
		fail "$name: wingbench $*: exit $rc, stderr: $(cat "$name.err")"
		return 1
	fi
	pass
}

# bad NAME PATTERN ARGS...: exit 2, nothing on stdout, one line on stderr
# starting "wingbench: linkage: " and matching PATTERN (grep -E).
bad() {
	name=$1
	pattern=$2
	shift 2
	wb "$@" > "$name.out" 2> "$name.err"
	rc=$?
	if [ "$rc" -ne 2 ]; then
		fail "$name: wingbench $*: exit $rc, expected 2 ($(cat "$name.err"))"
		return
	fi
	if [ -s "$name.out" ]; then
		fail "$name: wingbench $*: stdout not empty: $(cat "$name.out")"
		return
	fi
	if [ "$(wc -l < "$name.err")" -ne 1 ] ||
	   ! grep -q '^wingbench: linkage: ' "$name.err" ||
	   ! grep -Eq -- "$pattern" "$name.err"; then
		fail "$name: wingbench $*: message \"$(cat "$name.err")\", expected /$pattern/"
		return
	fi
	pass
}

T4="--crank 3.48 --coupler 8.96 --rocker 10.00 --frame 10.04"
D4="--crank 3.48 --rocker 10 --k 1.282 --swing 45"

# ---- Table 4, rod lengths -> kinematics ------------------------------------

# shellcheck disable=SC2086
if ok t4 linkage $T4; then
	near t4.out k 1.282 0.0005
	near t4.out swing_deg 45 0.005
	near t4.out gamma_min_deg 40.02 0.01
	near t4.out dead_centre_deg 22.24 0.01
	if [ "$(value t4.out branch)" = near ]; then pass; else fail "t4: branch not near"; fi
	# Labels in words, with units: no field names.
	if grep -Eq '_deg|_mm|^k ' t4.out; then fail "t4: labels are field names: $(cat t4.out)"; else pass; fi
	if grep -q '^swing of the rocker (flapping amplitude) *45.00[0-9]* deg$' t4.out; then pass; else fail "t4: swing line"; fi
fi
# shellcheck disable=SC2086
if ok t4j linkage $T4 --json; then
	near t4j.out k 1.282 0.0005
	near t4j.out swing_deg 45 0.005
	near t4j.out gamma_min_deg 40.02 0.01
	near t4j.out frame_mm 10.04 1e-12
	if [ "$(head -c 1 t4j.out)" = "{" ] && [ "$(tail -n 1 t4j.out)" = "}" ]; then
		pass
	else
		fail "t4j: not one JSON object"
	fi
fi

# ---- Table 4, design -----------------------------------------------------

# shellcheck disable=SC2086
if ok d4 linkage design $D4; then
	near d4.out coupler_mm 8.96 0.005
	near d4.out frame_mm 10.04 0.005
	near d4.out k 1.282 1e-5
	near d4.out swing_deg 45 1e-4
	near d4.out gamma_min_deg 40.0 0.05
fi
# shellcheck disable=SC2086
if ok d4j linkage design $D4 --json; then
	near d4j.out coupler_mm 8.96 0.005
	near d4j.out frame_mm 10.04 0.005
	near d4j.out k 1.282 1e-12
	near d4j.out swing_deg 45 1e-9
	# The design's own lengths, analysed again (JSON carries all digits).
	b=$(value d4j.out coupler_mm)
	d=$(value d4j.out frame_mm)
	if ok back linkage --crank 3.48 --coupler "$b" --rocker 10 --frame "$d" --json; then
		near back.out k 1.282 1e-9
		near back.out swing_deg 45 1e-9
	fi
fi
# shellcheck disable=SC2086
if ok far linkage design $D4 --branch far; then
	near far.out coupler_mm 8.9565 0.0001
	near far.out frame_mm 15.0095 0.0001
	if [ "$(value far.out branch)" = far ]; then pass; else fail "far: branch not far"; fi
fi

# ---- help ----------------------------------------------------------------

if ok help linkage --help; then
	if grep -q '^Usage: wingbench linkage' help.out; then pass; else fail "help: no usage"; fi
fi
if ok help2 linkage design -h; then
	if grep -q 'design' help2.out; then pass; else fail "help2: no usage"; fi
fi
if ok top --help; then
	if grep -q '^  linkage ' top.out; then pass; else fail "wingbench --help does not list linkage"; fi
fi

# ---- bad input -------------------------------------------------------------

bad no-args '--crank is required' linkage
bad missing-frame '--frame is required' linkage --crank 3.48 --coupler 8.96 --rocker 10
bad missing-k '--k is required' linkage design --crank 3.48 --rocker 10 --swing 45
bad not-number '--crank: expected a number, got "3,48"' \
	linkage --crank 3,48 --coupler 8.96 --rocker 10 --frame 10.04
bad trailing '--rocker: expected a number, got "10mm"' \
	linkage --crank 3.48 --coupler 8.96 --rocker 10mm --frame 10.04
bad empty '--coupler: expected a number, got ""' \
	linkage --crank 3.48 --coupler "" --rocker 10 --frame 10.04
bad nan '--frame: expected a finite number, got "nan"' \
	linkage --crank 3.48 --coupler 8.96 --rocker 10 --frame nan
bad huge '--frame: number out of range' \
	linkage --crank 3.48 --coupler 8.96 --rocker 10 --frame 1e999
bad negative '--crank: expected a length above 0 mm, got "-3.48"' \
	linkage --crank -3.48 --coupler 8.96 --rocker 10 --frame 10.04
bad zero '--coupler: expected a length above 0 mm, got "0"' \
	linkage --crank 3.48 --coupler 0 --rocker 10 --frame 10.04
bad grashof "Grashof's condition fails" \
	linkage --crank 3 --coupler 8 --rocker 10 --frame 20
bad shortest 'crank \(5 mm\) must be the shortest link, but the coupler is 4 mm' \
	linkage --crank 5 --coupler 4 --rocker 10 --frame 10
bad k-one '--k: expected a quick-return ratio above 1' \
	linkage design --crank 3.48 --rocker 10 --k 1 --swing 45
bad k-below '--k: expected a quick-return ratio above 1' \
	linkage design --crank 3.48 --rocker 10 --k 0.78 --swing 45
bad swing-0 '--swing: expected an angle above 0 and below 180 deg' \
	linkage design --crank 3.48 --rocker 10 --k 1.282 --swing 0
bad swing-180 '--swing: expected an angle above 0 and below 180 deg' \
	linkage design --crank 3.48 --rocker 10 --k 1.282 --swing 180
bad too-small "design: no crank-rocker: .*crank's diameter, 6.96 mm" \
	linkage design --crank 3.48 --rocker 5 --k 1.282 --swing 45
bad impossible 'opposite sides of the frame line' \
	linkage design --crank 3.48 --rocker 10 --k 6 --swing 45
bad hint 'the near branch has one: --branch near' \
	linkage design --crank 3.48 --rocker 10 --k 1.5 --swing 60 --branch far
# shellcheck disable=SC2086
bad branch '--branch: expected near or far, got "left"' \
	linkage design $D4 --branch left
bad branch-analyse '--branch: only for linkage design' \
	linkage --crank 3.48 --coupler 8.96 --rocker 10 --frame 10.04 --branch far
# shellcheck disable=SC2086
bad coupler-design '--coupler: only for the rod-length form' \
	linkage design $D4 --coupler 9
bad unknown '--bogus: unknown option' linkage --bogus
bad short-unknown '-x: unknown option' linkage -x
bad missing-value '--crank: missing value' linkage --crank
# shellcheck disable=SC2086
bad extra 'extra: unexpected argument' linkage $T4 extra

echo "# $checks checks, $failures failures"
[ "$failures" -eq 0 ]
