#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench calibration show as a technician runs it: the golden
# FT90017.cal as a table and as JSON (values checked with awk: the basic
# offset folded in, the rated loads), the same file rewritten in lbf,
# lbf-in and in (converted to N and N-mm), and every kind of bad file or
# bad option refused with the right exit status, a "file:line: element:
# why" message on stderr and nothing on stdout.
#
# Environment: WINGBENCH (the built command), WB_GOLDEN (../shared/golden),
# optionally WB_WRAPPER, a command put before every wingbench run (e.g.
# "valgrind -q --error-exitcode=99 --leak-check=full"). Needs bash, sed,
# grep and awk; no JSON tool.

set -u

: "${WINGBENCH:?WINGBENCH must name the wingbench command}"
: "${WB_GOLDEN:?WB_GOLDEN must name the golden data folder}"
W=$WINGBENCH
GOLDEN=$WB_GOLDEN/run-wing8235-20hz/FT90017.cal
[ -r "$GOLDEN" ] || { echo "no $GOLDEN"; exit 1; }

# wb ARGS: runs wingbench, under $WB_WRAPPER when set (split into words on
# purpose).
wb() {
	# shellcheck disable=SC2086
	${WB_WRAPPER:-} "$W" "$@"
}

tmp=$(mktemp -d "${TMPDIR:-/tmp}/cli-calibration.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
cd "$tmp" || exit 1
cp "$GOLDEN" FT90017.cal

failures=0
checks=0
fail() {
	echo "FAIL: $*"
	failures=$((failures + 1))
}
pass() {
	checks=$((checks + 1))
}

# near GOT WANT TOL: |GOT - WANT| <= TOL
near() {
	awk -v g="$1" -v w="$2" -v t="$3" 'BEGIN { d = g - w; if (d < 0) d = -d; exit !(g != "" && d <= t) }'
}

# json_matrix FILE KEY ROW COL: element ROW, COL (0-based) of the 6x6 array
# KEY in wingbench's indented JSON (one number a line).
json_matrix() {
	awk -v key="\"$2\":" -v row="$3" -v col="$4" '
		$1 == key { on = 1; n = -1; next }
		on && /^[ \t]*-?[0-9]/ { n++; gsub(/[ ,]/, ""); if (n == row * 6 + col) { print; exit } }
		on && /^ []}]/ { exit }
	' "$1"
}

# json_vector FILE KEY I: element I of the array KEY
json_vector() {
	json_matrix "$1" "$2" 0 "$3"
}

# json_value FILE KEY: the scalar value of KEY (first occurrence)
json_value() {
	awk -v key="\"$2\":" '$1 == key { v = $2; gsub(/[",]/, "", v); print v; exit }' "$1"
}

# ---- the golden file, as a table -------------------------------------------

if wb calibration show FT90017.cal > table.txt 2> err.txt; then
	[ -s err.txt ] && fail "table: wrote to stderr: $(cat err.txt)"
	grep -q '^Serial  *FT90017$' table.txt || fail "table: no serial"
	grep -q '^Body style  *Nano17$' table.txt || fail "table: no body style"
	grep -q '^Family  *DAQ$' table.txt || fail "table: no family"
	grep -q '^Part number  *SI-25-0.25$' table.txt || fail "table: no part number"
	grep -q '^Date  *3/5/2026$' table.txt || fail "table: no date"
	grep -q '^File units  *force N, torque N-mm, distance mm, angles degrees$' table.txt ||
		fail "table: no file units"
	grep -q 'N and N-mm' table.txt || fail "table: does not say the values are in N and N-mm"
	grep -q '^BasicTransform .*Dz 6.096 mm' table.txt || fail "table: no Dz"
	grep -q '^UserAxis  *checked: agrees' table.txt || fail "table: UserAxis not checked"
	# the matrix rows: Tx G0 is the file's UserAxis Tx G0, 6.80088; Fz G4
	# is 60.29935 / 5.41651440383645 = 11.13250
	tx0=$(awk '$1 == "Tx" && NF == 7 { print $2 }' table.txt)
	near "$tx0" 6.80088 1e-5 || fail "table: Tx G0 is '$tx0', want 6.80088"
	fz4=$(awk '$1 == "Fz" && NF == 7 { print $6 }' table.txt)
	near "$fz4" 11.1325 1e-4 || fail "table: Fz G4 is '$fz4', want 11.1325"
	fz_rated=$(awk '$1 == "Fz" && $3 == "N" { print $2 }' table.txt)
	[ "$fz_rated" = 35 ] || fail "table: Fz rated '$fz_rated', want 35 N"
	tz_rated=$(awk '$1 == "Tz" && $3 == "N-mm" { print $2 }' table.txt)
	[ "$tz_rated" = 250 ] || fail "table: Tz rated '$tz_rated', want 250 N-mm"
	pass
else
	fail "table: exit $?: $(cat err.txt)"
fi

# ---- the golden file, as JSON ----------------------------------------------

if wb calibration show FT90017.cal --json > show.json 2> err.txt; then
	[ -s err.txt ] && fail "json: wrote to stderr: $(cat err.txt)"
	[ "$(head -n 1 show.json)" = "{" ] && [ "$(tail -n 1 show.json)" = "}" ] ||
		fail "json: not one object"
	awk '{ o += gsub(/[{[]/, ""); c += gsub(/[]}]/, "") } END { exit !(o == c && o > 0) }' show.json ||
		fail "json: brackets do not balance"
	[ "$(json_value show.json serial)" = FT90017 ] || fail "json: serial"
	[ "$(json_value show.json file_version)" = 1.1 ] || fail "json: file_version"
	[ "$(json_value show.json force)" = N ] || fail "json: file_units.force"
	[ "$(json_value show.json torque)" = N-mm ] || fail "json: file_units.torque"
	[ "$(json_value show.json calibrations)" = 1 ] || fail "json: calibrations"
	[ "$(json_value show.json user_axis_checked)" = true ] || fail "json: user_axis_checked"
	dz=$(json_value show.json dz_mm)
	near "$dz" 6.096 1e-12 || fail "json: dz_mm '$dz'"
	# UserAxis Tx = Axis Tx / scale + 6.096 Axis Fy / scale
	for g in 0 1 2 3 4 5; do
		fy=$(json_matrix show.json basic_matrix_n_nmm_per_v 1 $g)
		tx=$(json_matrix show.json basic_matrix_n_nmm_per_v 3 $g)
		got=$(json_matrix show.json matrix_n_nmm_per_v 3 $g)
		want=$(awk -v a="$tx" -v b="$fy" 'BEGIN { printf "%.17g", a + 6.096 * b }')
		near "$got" "$want" 1e-9 || fail "json: Tx G$g is '$got', want $want"
	done
	got=$(json_matrix show.json matrix_n_nmm_per_v 4 3)
	near "$got" -115.76323 1e-5 || fail "json: Ty G3 '$got', want -115.76323 (UserAxis)"
	got=$(json_matrix show.json basic_matrix_n_nmm_per_v 0 0)
	near "$got" 0.0054001517985962687 1e-15 || fail "json: basic Fx G0 '$got'"
	for i in 0 1 2 3 4 5; do
		r=$(json_vector show.json rated_n_nmm $i)
		w=$(echo 25 25 35 250 250 250 | cut -d' ' -f$((i + 1)))
		near "$r" "$w" 0 || fail "json: rated_n_nmm[$i] '$r', want $w"
	done
	pass
else
	fail "json: exit $?: $(cat err.txt)"
fi

# ---- the same file in lbf, lbf-in and in -----------------------------------
# The numbers stay, so every value is now in those units: rated Fx 25 lbf =
# 111.205540381513 N, Tx 250 lbf-in = 28246.2072569 N-mm, Dz 6.096 in =
# 154.8384 mm. lbf-in / (lbf in) = 1, so the UserAxis rows still agree.

sed -e 's/ForceUnits="N"/ForceUnits="lbf"/' -e 's/TorqueUnits="N-mm"/TorqueUnits="lbf-in"/' \
	-e 's/DistUnits="mm"/DistUnits="in"/' FT90017.cal > lbf.cal
if wb calibration show lbf.cal --json > lbf.json 2> err.txt; then
	r=$(json_vector lbf.json rated_n_nmm 0)
	near "$r" 111.205540381512 1e-9 || fail "lbf: rated Fx '$r'"
	r=$(json_vector lbf.json rated_n_nmm 3)
	near "$r" 28246.20725690418 1e-8 || fail "lbf: rated Tx '$r'"
	dz=$(json_value lbf.json dz_mm)
	near "$dz" 154.8384 1e-10 || fail "lbf: dz_mm '$dz'"
	got=$(json_matrix lbf.json matrix_n_nmm_per_v 3 0)
	near "$got" "$(awk 'BEGIN { printf "%.17g", 6.80088 * 4.4482216152605 * 25.4 }')" 1e-3 ||
		fail "lbf: Tx G0 '$got'"
	[ "$(json_value lbf.json user_axis_checked)" = true ] || fail "lbf: user_axis_checked"
	pass
else
	fail "lbf: exit $?: $(cat err.txt)"
fi
wb calibration show lbf.cal > lbf.txt 2> err.txt || fail "lbf table: $(cat err.txt)"
grep -q '^File units  *force lbf, torque lbf-in, distance in' lbf.txt || fail "lbf table: units"
grep -q '^Fx  *111.206 N$' lbf.txt || fail "lbf table: rated Fx"
pass

# version 1.0: no UserAxis rows
grep -v '<UserAxis' FT90017.cal | sed 's/CalFileVersion="1.1"/CalFileVersion="1.0"/' > v10.cal
if wb calibration show v10.cal > v10.txt 2> err.txt; then
	grep -q '^UserAxis  *not checked' v10.txt || fail "v1.0: says it checked UserAxis"
	wb calibration show --json v10.cal > v10.json 2> err.txt
	[ "$(json_value v10.json user_axis_checked)" = false ] || fail "v1.0 json: user_axis_checked"
	pass
else
	fail "v1.0: exit $?: $(cat err.txt)"
fi

# two calibrations, --index
awk '/<\/FTSensor>/ { while ((getline l < "lbf.cal") > 0) if (l ~ /Calibration|Axis|BasicTransform/) print l }
	{ print }' FT90017.cal > two.cal
if wb calibration show two.cal --index 1 --json > two.json 2> err.txt; then
	[ "$(json_value two.json force)" = lbf ] || fail "--index 1: force units $(json_value two.json force)"
	[ "$(json_value two.json calibrations)" = 2 ] || fail "--index 1: calibrations"
	[ "$(json_value two.json calibration_index)" = 1 ] || fail "--index 1: calibration_index"
	pass
else
	fail "--index 1: exit $?: $(cat err.txt)"
fi

# --help
if wb calibration --help > help.txt 2> err.txt; then
	grep -q '^Usage: wingbench calibration show FILE' help.txt || fail "--help: no usage line"
	grep -q 'matrix_n_nmm_per_v' help.txt || fail "--help: JSON keys not documented"
	[ -s err.txt ] && fail "--help: wrote to stderr"
	pass
else
	fail "--help: exit $?"
fi
wb --help | grep -q '^  calibration ' || fail "wingbench --help does not list calibration"

# ---- bad input: exit status, the message exactly, nothing on stdout -------

# expect STATUS MESSAGE ARGS...: runs wingbench ARGS, wants that exit
# status, stderr exactly "wingbench: MESSAGE" (MESSAGE ending in '*': that
# prefix) and empty stdout.
expect() {
	want=$1 msg=$2
	shift 2
	wb "$@" > out.txt 2> err.txt
	got=$?
	local line
	line=$(cat err.txt)
	if [ "$got" -ne "$want" ]; then
		fail "wingbench $*: exit $got, expected $want ($line)"
	elif [ -s out.txt ]; then
		fail "wingbench $*: wrote to stdout: $(head -c 200 out.txt)"
	elif [ "$(wc -l < err.txt)" -ne 1 ]; then
		fail "wingbench $*: $(wc -l < err.txt) lines on stderr: $line"
	elif [ "${msg%\*}" != "$msg" ]; then
		case $line in
		"wingbench: ${msg%\*}"*) pass ;;
		*) fail "wingbench $*: message '$line', want 'wingbench: $msg'" ;;
		esac
	elif [ "$line" != "wingbench: $msg" ]; then
		fail "wingbench $*: message '$line', want 'wingbench: $msg'"
	else
		pass
	fi
}

# bad files, made from the golden one (its Axis Fz is on line 7)
sed 's/60.29935    0.34828 /60.29935 /' FT90017.cal > five.cal
sed 's/60.29935    0.34828 /60.29935 0.34828 1 /' FT90017.cal > seven.cal
sed 's/18.36260/18.3626x/' FT90017.cal > letter.cal
sed 's/ForceUnits="N"/ForceUnits="mN"/' FT90017.cal > units.cal
sed 's/-115.76323/-115.86323/' FT90017.cal > user.cal
sed '/<BasicTransform/d' FT90017.cal > nobasic.cal
sed '/<Axis Name="Tz"/d' FT90017.cal > notz.cal
sed 's/<Axis Name="Fz"/<Axis Name="Fx"/' FT90017.cal > dup.cal
sed 's/NumGages="6"/NumGages="8"/' FT90017.cal > gauges.cal
sed '0,/scale="5.41651440383645"/s//scale="0"/' FT90017.cal > scale0.cal
sed 's/FTSensor/Sensor/g' FT90017.cal > root.cal
head -c 1000 FT90017.cal > cut.cal
printf 't_s,sg0,sg1\n0,1,2\n' > csv.cal
: > empty.cal
mkdir dir.cal

expect 2 'five.cal:7: Axis Fz: 5 values, expected 6' calibration show five.cal
expect 2 'seven.cal:7: Axis Fz: 7 values, expected 6' calibration show seven.cal --json
expect 2 'letter.cal:8: Axis Tx: value 3 (G2) is not a number: "18.3626x"' calibration show letter.cal
expect 2 'units.cal:4: Calibration: unknown ForceUnits "mN" (known: lbf lb klbf klb N kN kgf kg gf g)' \
	calibration show units.cal
expect 2 'user.cal:16: UserAxis Ty: value 4 (G3) is -115.86323, the Axis rows and the BasicTransform give *' \
	calibration show user.cal
expect 2 'nobasic.cal:4: Calibration: no BasicTransform' calibration show nobasic.cal
expect 2 'notz.cal:4: Calibration: no Axis Tz (5 of 6 Axis rows)' calibration show notz.cal
expect 2 'dup.cal:7: Axis Fx: second Axis Fx; the first is on line 5' calibration show dup.cal
expect 2 'gauges.cal:3: FTSensor: NumGages is 8, expected 6 (a six-gauge transducer)' \
	calibration show gauges.cal
expect 2 'scale0.cal:5: Axis Fx: scale is zero' calibration show scale0.cal
expect 2 'root.cal:3: Sensor: root element is <Sensor>, expected <FTSensor>: not an ATI calibration file' \
	calibration show root.cal
expect 2 'cut.cal:9: invalid XML: *' calibration show cut.cal
expect 2 'csv.cal:1: invalid XML: syntax error at column 1' calibration show csv.cal
expect 2 'empty.cal: empty file' calibration show empty.cal
expect 2 'FT90017.cal: calibration index 1 out of range: the file holds 1 (index 0..0)' \
	calibration show FT90017.cal --index 1
expect 2 'missing.cal: No such file or directory' calibration show missing.cal
expect 2 'dir.cal: not a regular file: a folder' calibration show dir.cal
if [ "$(id -u)" -ne 0 ]; then
	cp FT90017.cal locked.cal
	chmod 000 locked.cal
	expect 1 'locked.cal: Permission denied' calibration show locked.cal
fi

# bad options
expect 2 '--index: expected a whole number, got "x"' calibration show FT90017.cal --index x
expect 2 '--index: missing value (see wingbench calibration --help)' calibration show FT90017.cal --index
expect 2 '--bogus: unknown option (see wingbench calibration --help)' calibration show --bogus FT90017.cal
expect 2 'calibration: missing command, e.g. show (see wingbench calibration --help)' calibration
expect 2 'calibration: unknown command "list" (see wingbench calibration --help)' calibration list FT90017.cal
expect 2 'calibration show: missing FILE (see wingbench calibration --help)' calibration show
expect 2 'calibration show: one FILE only (see wingbench calibration --help)' calibration show FT90017.cal lbf.cal

echo "# $checks checks, $failures failures"
[ "$failures" -eq 0 ]
