#!/usr/bin/env bash
# wingbench setup: installs the Debian packages the build, tests and benchmarks
# need, configures and builds, then runs what was asked for.
#
#   tools/setup.sh            install and build only
#   tools/setup.sh demo       ... then run the main job: wingbench demo, a
#                             private wingbenchd on the simulated rig running
#                             ten repetitions, their results and comparison
#   tools/setup.sh test       ... then run the whole test suite (gcc, gcc
#                             with ASan+UBSan, clang -Werror with the
#                             libFuzzer targets) and print "N passed, N failed"
#
# Idempotent: packages already present are left alone, an existing build
# folder is reused. Run as root, or with sudo available, on Debian 12.
set -euo pipefail

top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$top"

packages=(
	build-essential meson ninja-build pkgconf
	libcomedi-dev libsoxr-dev libliquid-dev libsqlite3-dev sqlite3
	libsystemd-dev systemd libjansson-dev libexpat1-dev libinih-dev
	libcmocka-dev libdouble-conversion-dev
	python3 python3-numpy python3-scipy
	valgrind clang libclang-rt-14-dev clang-format
	gnuplot-nox groff-base man-db udev
	qemu-system-x86 busybox-static cpio
)

install_packages() {
	local missing=() p
	for p in "${packages[@]}"; do
		dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' ||
			missing+=("$p")
	done
	[ ${#missing[@]} -eq 0 ] && return 0
	local sudo=
	[ "$(id -u)" -eq 0 ] || sudo=sudo
	echo "setup: installing ${missing[*]}" >&2
	$sudo apt-get update -q
	DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
}

build() {	# build DIR [meson options...]
	local dir=$1; shift
	if [ -f "$dir/build.ninja" ]; then
		meson configure "$dir" "$@" >/dev/null
	else
		meson setup "$dir" "$@"
	fi
	ninja -C "$dir"
}

# Counts results from meson's own log of each build and prints the one
# summary line; fails when nothing ran or anything failed.
summarise() {
	/usr/bin/python3 - "$@" <<'PY'
import json, sys
passed = failed = skipped = 0
for log in sys.argv[1:]:
    try:
        lines = open(log).read().splitlines()
    except OSError:
        continue
    for line in lines:
        r = json.loads(line).get("result")
        if r in ("OK", "EXPECTEDFAIL"):
            passed += 1
        elif r == "SKIP":
            skipped += 1
        else:
            failed += 1
print(f"{passed} passed, {failed} failed" + (f", {skipped} skipped" if skipped else ""))
sys.exit(0 if passed > 0 and failed == 0 else 1)
PY
}

install_packages
# localstatedir=/var, sysconfdir=/etc: the daemon's state folder is
# /var/lib/wingbench, as systemd's StateDirectory= makes it, and its rig
# file /etc/wingbench/rig.ini (lib/paths.h), whatever the prefix.
dirs=(-Dlocalstatedir=/var -Dsysconfdir=/etc)
build build --buildtype=debugoptimized "${dirs[@]}"

case "${1:-}" in
"")
	;;
demo)
	exec build/tools/wingbench demo
	;;
test)
	rc=0
	logs=(build/meson-logs/testlog.json build-asan/meson-logs/testlog.json
	      build-clang/meson-logs/testlog.json)
	rm -f "${logs[@]}"
	meson test -C build --print-errorlogs --num-processes 2 || rc=1
	# The unit, golden, command-line and fuzz-corpus tests once more with
	# AddressSanitizer and UBSan; any report aborts the test and so fails it.
	build build-asan --buildtype=debug -Db_sanitize=address,undefined -Db_lundef=false \
		"${dirs[@]}"
	ASAN_OPTIONS=abort_on_error=1:detect_leaks=1 \
	UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
		meson test -C build-asan --suite unit --suite golden --suite cli --suite fuzz \
			--print-errorlogs --num-processes 2 || rc=1
	# clang, warnings as errors, with the libFuzzer targets (-Dfuzz=true)
	# and the sanitizers: builds everything, runs the unit and fuzz suites.
	CC=clang build build-clang --buildtype=debugoptimized -Dwerror=true -Dfuzz=true \
		-Db_sanitize=address,undefined -Db_lundef=false "${dirs[@]}"
	ASAN_OPTIONS=abort_on_error=1:detect_leaks=1 \
	UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
		meson test -C build-clang --suite unit --suite fuzz --suite fuzz-run --print-errorlogs \
			--num-processes 2 || rc=1
	summarise "${logs[@]}" || rc=1
	exit $rc
	;;
*)
	echo "usage: tools/setup.sh [demo|test]" >&2
	exit 2
	;;
esac
