#!/bin/bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# wingbench plot as a lab uses it: the golden run imported into a private
# database (and a second run of another wing, fewer repetitions), its lift
# over one and three cycles, and the comparison of the two wings and of
# their vein pairs, as PNG and as SVG. Each picture must be whole (PNG
# signature and IEND chunk, SVG that parses as XML and ends with </svg>),
# of some size, with the axis labels and legend it promises, and nothing
# else left in its folder. Bad options and an unknown run exit 2, a
# missing or failing gnuplot exits 1; none of them leaves a file, nor
# changes one that was there. The database is only read.
#
# Environment: WINGBENCH, WB_GOLDEN; optionally WB_WRAPPER (e.g. valgrind).

. "$(dirname "$0")/cli-common.sh" cli-plot

if ! command -v gnuplot >/dev/null; then
	echo "SKIP: gnuplot is not installed (Debian: gnuplot-nox)"
	exit 77
fi

cp "$RUN"/rig.ini "$RUN"/FT90017.cal "$RUN"/rep*.csv .
DB=$tmp/lab.db
mkdir out

# --- the database ---------------------------------------------------------------
wb --db "$DB" import --rig rig.ini --wing Wing8235 --veins 0.5,0.8 --mass 1.55 --freq 20 \
	--amplitude 45 --k 1.282 rep*.csv >id1 2>err ||
	{ echo "FAIL: import of the golden run: $(cat err)"; exit 1; }
wb --db "$DB" import --rig rig.ini --wing Wing6535 --veins 0.5,1.0 --freq 20 \
	--amplitude 45 --k 1.282 rep01.csv rep02.csv rep03.csv rep04.csv >id2 2>err ||
	{ echo "FAIL: import of the second run: $(cat err)"; exit 1; }
id1=$(tail -1 id1)
id2=$(tail -1 id2)
case "$id1$id2" in
*[!0-9]* | "") echo "FAIL: import printed no run ids: '$id1' '$id2'"; exit 1 ;;
esac
db_sum=$(sha256sum "$DB")

# --- checks on a picture ----------------------------------------------------------
hex() { # N: the first N bytes of stdin in hex, no spaces
	od -An -tx1 -N"$1" | tr -d ' \n'
}

# png FILE WIDTH HEIGHT: a whole PNG of that size.
png() {
	local f=$1 sig end w h
	sig=$(hex 8 <"$f")
	end=$(tail -c 8 "$f" | hex 8)
	w=$((16#$(tail -c +17 "$f" | hex 4)))
	h=$((16#$(tail -c +21 "$f" | hex 4)))
	[ "$sig" = 89504e470d0a1a0a ] || { fail "$f: no PNG signature ($sig)"; return 1; }
	[ "$end" = 49454e44ae426082 ] || { fail "$f: does not end with the IEND chunk"; return 1; }
	if [ "$w" -ne "$2" ] || [ "$h" -ne "$3" ]; then
		fail "$f: ${w}x$h, expected $2x$3"
		return 1
	fi
	return 0
}

# svg FILE TEXT...: an SVG document, parsed as XML where python3 is, that
# holds each TEXT (labels, legend entries).
svg() {
	local f=$1 t
	shift
	grep -q '<svg' "$f" || { fail "$f: no <svg element"; return 1; }
	[ "$(tr -d ' \t\r\n' <"$f" | tail -c 6)" = '</svg>' ] ||
		{ fail "$f: does not end with </svg>"; return 1; }
	if command -v python3 >/dev/null &&
		! python3 -c 'import sys, xml.dom.minidom; xml.dom.minidom.parse(sys.argv[1])' "$f" \
			2>err; then
		fail "$f: not well-formed XML: $(tail -1 err)"
		return 1
	fi
	for t in "$@"; do
		grep -qF -- "$t" "$f" || fail "$f: lacks \"$t\""
	done
	return 0
}

# drawn FILE ARGS...: wingbench ARGS succeeds, quietly, and makes FILE, of
# some size, alone in its folder (no temporary file left beside it).
drawn() {
	local f=$1
	shift
	checks=$((checks + 1))
	rm -f "$f"
	if ! wb --db "$DB" "$@" >outp 2>err; then
		fail "$*: exit $?: $(cat err)"
		return 1
	fi
	# What it wrote, one line, as export says it.
	[ "$(cat outp)" = "$f" ] || fail "$*: printed '$(head -3 outp)', expected the path $f"
	[ -s err ] && fail "$*: wrote to stderr: $(head -3 err)"
	[ -f "$f" ] || { fail "$*: made no $f"; return 1; }
	[ "$(stat -c %s "$f")" -gt 8000 ] || fail "$*: $f is only $(stat -c %s "$f") bytes"
	local e
	for e in "$(dirname "$f")"/* "$(dirname "$f")"/.*; do
		case $e in
		"$f".?*) fail "$*: left behind: $e" ;;
		esac
	done
	return 0
}

# --- plot run --------------------------------------------------------------------
drawn out/run1.png plot run "$id1" -o out/run1.png && png out/run1.png 1200 760
drawn out/run3.svg plot run "$id1" --cycles 3 -o out/run3.svg &&
	svg out/run3.svg 'Time (ms)' 'Lift (N)' Wing8235 '[0.5, 0.8] mm' '20 Hz' '45°' 'k = 1.282' \
		'Chebyshev II, order 4, 40 dB' '10 repetitions' 'Ensemble average' 'Mean 0.2'
drawn out/run3.png plot run "$id1" --cycles 3 -o out/run3.png && png out/run3.png 1200 760
drawn out/phase.svg plot run "$id2" --cycles 2 --phase -o out/phase.svg &&
	svg out/phase.svg 't / T' 'Lift (N)' Wing6535 '[0.5, 1.0] mm' '4 repetitions'
drawn out/filter.svg plot run "$id1" --order 6 --atten 60 --cutoff-mult 5 -o out/filter.svg &&
	svg out/filter.svg 'order 6, 60 dB from 100 Hz (5 f)'
drawn out/hz.png plot run "$id1" --cutoff-hz 120 --size 800x500 -o out/hz.png &&
	png out/hz.png 800 500
drawn out/titled.svg plot run "$id1" --title 'Fig. 9: lift of Wing8235' -o out/titled.svg &&
	svg out/titled.svg 'Fig. 9: lift of Wing8235'
# Every whole cycle the run has: the script is bigger than a pipe holds.
cycles=$(wb --db "$DB" plot run "$id1" --cycles 100000 -o out/x.png 2>&1 |
	grep -o 'has [0-9]* whole cycles' | grep -o '[0-9]*')
checks=$((checks + 1))
if [ -z "$cycles" ]; then
	fail "--cycles 100000 did not say how many cycles the run has"
else
	drawn out/all.png plot run "$id1" --cycles "$cycles" -o out/all.png && png out/all.png 1200 760
fi
# A folder and name that need quoting in a gnuplot script.
mkdir "out/it's a \"folder\""
drawn "out/it's a \"folder\"/lift \\ 1.PNG" plot run "$id1" -o "out/it's a \"folder\"/lift \\ 1.PNG" &&
	png "out/it's a \"folder\"/lift \\ 1.PNG" 1200 760

# The SVG's own title is the figure's, not gnuplot's "Gnuplot".
checks=$((checks + 1))
grep -q '<title>Wing8235, veins \[0.5, 0.8\] mm, 20 Hz' out/run3.svg ||
	fail "run3.svg: its <title> is $(grep -o '<title>[^<]*' out/run3.svg | head -1)"
checks=$((checks + 1))
grep -q '<title>Fig. 9: lift of Wing8235</title>' out/titled.svg || fail "titled.svg: <title> not the --title"
# The sd across the repetitions has a panel of its own, on its own scale.
svg out/run3.svg 'sd (N)' '±1 sd (below: its width)'

# --- plot compare -------------------------------------------------------------------
# The two wings have different vein pairs: by layout, a panel per pair,
# never one line mixing them; by veins, a panel per layout.
drawn out/layout.png plot compare --by layout -o out/layout.png && png out/layout.png 1200 1140
drawn out/layout.svg plot compare --by layout -o out/layout.svg &&
	svg out/layout.svg 'Flapping frequency (Hz)' 'Mean lift (N)' Wing8235 Wing6535 '95 % CI' \
		'veins: inner 0.5 mm, outer 0.8 mm' 'veins: inner 0.5 mm, outer 1.0 mm' \
		'<title>Mean lift by wing layout</title>'
drawn out/one.png plot compare --by layout --veins 0.5,0.8 -o out/one.png && png out/one.png 1200 760
drawn out/veins.svg plot compare --by veins --freq 20 -o out/veins.svg &&
	svg out/veins.svg 'Mean lift by vein diameters' 'inner 0.5 mm, outer 0.8 mm' \
		'inner 0.5 mm, outer 1.0 mm'
drawn out/lpw.svg plot compare --by veins --wing Wing8235 --metric lift_per_watt -o out/lpw.svg &&
	svg out/lpw.svg 'Lift per watt (N/W)' 'inner 0.5 mm, outer 0.8 mm'
drawn out/pl.png plot compare --by layout --metric power_loading_g_per_w --freq 20,25 \
	--amplitude 45 --k 1.282 -o out/pl.png && png out/pl.png 1200 1140
# Refused: --veins with --by veins, --wing with --by layout (they fix the
# factor that is compared).

checks=$((checks + 1))
[ "$(sha256sum "$DB")" = "$db_sum" ] || fail "plotting changed the database"

# --- refused: exit status, message, no file, an old file untouched ---------------------
printf 'old picture\n' >out/keep.png
# refused STATUS PATTERN ARGS...: wingbench --db DB ARGS exits STATUS, says
# something matching PATTERN (grep -E) on stderr after "wingbench: ",
# nothing on stdout, and leaves out/ as it was.
refused() {
	local want=$1 pattern=$2 before after st
	shift 2
	checks=$((checks + 1))
	before=$(ls -A out)
	wb --db "$DB" "$@" >outp 2>err
	st=$?
	after=$(ls -A out)
	if [ "$st" -ne "$want" ]; then
		fail "$*: exit $st, expected $want ($(cat err))"
	elif [ -s outp ]; then
		fail "$*: wrote to stdout on failure"
	elif ! grep -Eq -e "$pattern" err; then
		fail "$*: stderr '$(cat err)' does not match '$pattern'"
	elif ! head -1 err | grep -q '^wingbench: '; then
		fail "$*: message does not start with 'wingbench: '"
	elif [ "$before" != "$after" ]; then
		fail "$*: changed out/: $(diff <(echo "$before") <(echo "$after") | tail -n +2)"
	elif [ "$(cat out/keep.png)" != 'old picture' ]; then
		fail "$*: overwrote an existing picture"
	fi
}

refused 2 'run 999: no such run' plot run 999 -o out/keep.png
refused 2 'run 999: no such run' plot run 999 -o out/new.png
refused 2 'RUN: expected a run id' plot run abc -o out/new.png
refused 2 'RUN: expected a run id' plot run 0 -o out/new.png
refused 2 'missing RUN' plot run -o out/new.png
refused 2 'one RUN only' plot run "$id1" "$id2" -o out/new.png
refused 2 '\-o FILE is required' plot run "$id1"
refused 2 'must end in \.png or \.svg' plot run "$id1" -o out/new.jpg
refused 2 'must end in \.png or \.svg' plot run "$id1" -o out/png
refused 2 '\-\-cycles: expected 1 or more' plot run "$id1" --cycles 0 -o out/new.png
refused 2 '\-\-cycles: expected a whole number' plot run "$id1" --cycles two -o out/new.png
refused 2 "\-\-cycles 100000: run $id1 has [0-9]+ whole cycles" plot run "$id1" --cycles 100000 \
	-o out/keep.png
refused 2 '\-\-cutoff-hz: give the cut-off as a multiple .* not both' plot run "$id1" --cutoff-mult 8 --cutoff-hz 100 -o out/new.png
refused 2 '\-\-atten: expected an attenuation above 0 dB, got -3' plot run "$id1" --atten -3 -o out/new.png
refused 2 '\-\-order: expected a filter order from 1 to 16, got "17"' plot run "$id1" --order 17 -o out/keep.png
refused 2 'half the ensemble rate' plot run "$id1" --cutoff-hz 1500 -o out/new.png
refused 2 '\-\-size: expected WIDTHxHEIGHT' plot run "$id1" --size 100 -o out/new.png
refused 2 '\-\-frob: unknown option' plot run "$id1" --frob -o out/new.png
refused 2 '-o: missing value' plot run "$id1" -o
refused 2 'expected run or compare' plot
refused 2 'draw: expected run or compare' plot draw
refused 2 '\-\-by is required' plot compare -o out/new.png
refused 2 '^wingbench: --wing: plot compare --by layout compares layouts' plot compare --by layout --wing Wing8235 -o out/new.png
refused 2 '^wingbench: --veins: plot compare --by veins compares vein pairs' plot compare --by veins --veins 0.5,0.8 -o out/new.png
refused 2 'out/keep\.png: exists, not overwritten \(--force replaces it\)' plot run "$id1" -o out/keep.png
refused 2 'out/keep\.png: exists, not overwritten' plot compare --by layout -o out/keep.png
refused 2 '\-\-by: expected layout or veins' plot compare --by wing -o out/new.png
refused 2 '\-\-metric: expected mean_lift_n' plot compare --by layout --metric lift -o out/new.png
refused 2 '\-\-freq: expected frequencies above 0 Hz, got "20,,25"' plot compare --by layout --freq 20,,25 -o out/new.png
refused 2 '\-\-freq: expected frequencies above 0 Hz, got "-5"' plot compare --by layout --freq -5 -o out/new.png
refused 2 '\-\-wing: expected a layout name' plot compare --by veins --wing wing8235 -o out/new.png
refused 2 '\-\-veins: expected two diameters' plot compare --by layout --veins 0.5 -o out/new.png
refused 2 'nothing to draw' plot compare --by layout --freq 7 -o out/keep.png
refused 2 'unexpected argument' plot compare --by layout extra -o out/new.png
refused 2 'nowhere\.db: No such file' --db "$tmp/nowhere.db" plot compare --by layout -o out/new.png
refused 2 'out/nofolder: No such file or directory' plot run "$id1" -o out/nofolder/new.png

# --- gnuplot missing or failing: exit 1, nothing left --------------------------------
# gone GNUPLOT_PATH PATTERN ARGS...: as refused 1, wingbench run with PATH
# GNUPLOT_PATH (the rest of the test keeps its own), by its absolute path and
# without WB_WRAPPER, which that PATH may not find.
gone() {
	local gp_path=$1 pattern=$2 before after st
	shift 2
	checks=$((checks + 1))
	before=$(ls -A out)
	PATH=$gp_path "$WINGBENCH" --db "$DB" "$@" >outp 2>err
	st=$?
	after=$(ls -A out)
	if [ "$st" -ne 1 ]; then
		fail "PATH=$gp_path $*: exit $st, expected 1 ($(cat err))"
	elif [ -s outp ]; then
		fail "PATH=$gp_path $*: wrote to stdout"
	elif ! grep -Eq -e "$pattern" err; then
		fail "PATH=$gp_path $*: stderr '$(cat err)' does not match '$pattern'"
	elif [ "$before" != "$after" ]; then
		fail "PATH=$gp_path $*: changed out/: $(diff <(echo "$before") <(echo "$after") | tail -n +2)"
	elif [ "$(cat out/keep.png)" != 'old picture' ]; then
		fail "PATH=$gp_path $*: overwrote an existing picture"
	fi
}
gone /nonexistent 'gnuplot not found' plot run "$id1" -o out/new.png
gone /nonexistent 'gnuplot not found' plot compare --by layout --force -o out/keep.png

# Fake gnuplots, shell builtins only: one that draws half a picture into the
# file it is told to and fails, one that fails without reading its script
# (the write into the pipe must fail, not kill wingbench), one that says
# nothing is wrong but draws nothing.
mkdir half early none
cat >half/gnuplot <<'EOF'
#!/bin/bash
while IFS= read -r line; do
	case $line in
	'set output "'*) out=${line#set output \"}; out=${out%\"} ;;
	esac
done
[ -n "${out:-}" ] && printf '\211PNG\r\n\032\nhalf' >"$out"
echo 'line 42: simulated failure' >&2
exit 1
EOF
printf '#!/bin/bash\nexit 3\n' >early/gnuplot
printf '#!/bin/bash\nwhile read -r line; do :; done\nexit 0\n' >none/gnuplot
chmod +x half/gnuplot early/gnuplot none/gnuplot
gone "$tmp/half:$PATH" 'gnuplot failed with exit status 1' plot run "$id1" -o out/new.png
gone "$tmp/half:$PATH" 'simulated failure' plot run "$id1" --force -o out/keep.png
gone "$tmp/half:$PATH" 'gnuplot failed' plot compare --by layout -o out/new.svg
gone "$tmp/early:$PATH" 'gnuplot failed with exit status 3' plot run "$id1" \
	--cycles "${cycles:-1}" -o out/new.png
gone "$tmp/none:$PATH" 'without drawing' plot run "$id1" --force -o out/keep.png

# A point without an error bar (a run of one repetition) is explained in
# the legend. (After the checks that the database is only read.)
wb --db "$DB" import --rig rig.ini --wing Wing6535 --veins 0.5,0.8 --freq 20 \
	--amplitude 45 --k 1.282 rep05.csv >/dev/null 2>err || fail "import of one repetition: $(cat err)"
drawn out/onerep.svg plot compare --by layout --veins 0.5,0.8 -o out/onerep.svg &&
	svg out/onerep.svg 'no bar: 1 repetition' Wing6535 Wing8235

# What gnuplot is given: a fake that keeps its script. At a single
# frequency the wings' points stay within 0.15 Hz of it (the dodge that
# keeps their bars apart is a fraction of the axis's margin).
mkdir keep
printf '#!/bin/bash\ncat >"%s/keep/script.gp"\nexit 1\n' "$tmp" >keep/gnuplot
chmod +x keep/gnuplot
PATH="$tmp/keep:$PATH" "$WINGBENCH" --db "$DB" plot compare --by layout --veins 0.5,0.8 --freq 20 \
	-o out/fake.png >/dev/null 2>&1
checks=$((checks + 1))
awk '/^\$p[0-9_]+ << EOD$/ { on = 1; next } /^EOD$/ { on = 0 } on { n++; d = $1 - 20; if (d < 0) d = -d; if (d > 0.15) bad++ }
	END { exit bad > 0 || n < 2 }' keep/script.gp || fail "single frequency: points drift: $(grep -A2 '<< EOD' keep/script.gp)"
# The filter options: each run's analysis with them (here, none yet).
refused 2 'no analysis with order 6' plot compare --by layout --order 6 -o out/new.png
wb --db "$DB" replay "$id1" --order 6 --save >/dev/null 2>&1 || fail "replay --save"
refused 2 "no analysis with order 6" plot compare --by layout --veins 0.5,0.8 --order 6 -o out/new.png

# --force replaces a picture; without it the old one stays (above).
drawn out/keep.png plot run "$id1" --force -o out/keep.png && png out/keep.png 1200 760

finish
