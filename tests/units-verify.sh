#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# The daemon's systemd files as systemd reads them:
#
#   units-verify.sh SERVICE SOCKET SYSUSERS TMPFILES PATHS-DUMP MANPAGE...
#
# - `systemd-analyze verify` passes on the generated units without a word.
#   It needs ExecStart= to be an executable: a copy of the service names
#   the built daemon where there is one, a stub otherwise. The
#   Documentation= pages are looked up among MANPAGE... when man exists.
# - The units agree with lib/paths.c: ListenStream= is the command's
#   default socket, /var/lib/ + StateDirectory= its default state folder.
# - ExecStart= is where meson installs wingbenchd (once it is built).
# - The sysusers.d entry makes the user and its group, in an empty root;
#   the tmpfiles.d entry then makes the state and socket folders there,
#   owned by them, where the units and lib/paths.c put them.
# - `systemd-analyze security`'s figures for the service, printed: the
#   overall exposure at most 0.5, and each exposure it still counts (a
#   line marked ✗) named, with its reason, in the service's comments.
#
# No systemd needs to run: verify and security work on the files offline.
# Skips (77) only without systemd-analyze.
set -u
[ $# -ge 5 ] || { echo "usage: units-verify.sh SERVICE SOCKET SYSUSERS TMPFILES PATHS-DUMP MANPAGE..."; exit 2; }
service=$(realpath "$1") socket=$(realpath "$2") sysusers=$(realpath "$3") tmpfiles=$(realpath "$4")
paths_dump=$(realpath "$5")
shift 5
build=${WB_BUILD:?WB_BUILD must name the build tree}

if ! command -v systemd-analyze >/dev/null; then
	echo "SKIP: no systemd-analyze (Debian: systemd)"
	exit 77
fi

fail=0
bad() { echo "FAIL: $*"; fail=1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

unit_value() {	# unit_value FILE KEY: the value of the last KEY= line
	sed -n "s/^$2=//p" "$1" | tail -n 1
}

# The daemon's defaults, from the library the command and the daemon link.
"$paths_dump" >"$tmp/paths" || { echo "FAIL: $paths_dump"; exit 1; }
default() { sed -n "s/^$1=//p" "$tmp/paths"; }

# 1. The units and lib/paths.c agree.
listen=$(unit_value "$socket" ListenStream)
[ "$listen" = "$(default socket_path)" ] ||
	bad "wingbenchd.socket listens on $listen, the command connects to $(default socket_path)"
state="/var/lib/$(unit_value "$service" StateDirectory)"
[ "$state" = "$(default state_dir)" ] ||
	bad "the unit's StateDirectory= is $state, the daemon's default state folder is $(default state_dir): configure with -Dlocalstatedir=/var"
echo "socket $listen, state folder $state, rig file $(default rig_path)"

# 2. ExecStart= is where the daemon is installed.
exec_start=$(unit_value "$service" ExecStart)
exec_bin=${exec_start%% *}
installed_json="$build/meson-info/intro-installed.json"
daemon_built="$build/daemon/wingbenchd"
if [ -x "$daemon_built" ] && command -v python3 >/dev/null && [ -f "$installed_json" ]; then
	dest=$(python3 -c 'import json, sys
print(json.load(open(sys.argv[1])).get(sys.argv[2], ""))' "$installed_json" "$daemon_built")
	[ "$dest" = "$exec_bin" ] ||
		bad "ExecStart= runs $exec_bin, meson installs wingbenchd as ${dest:-nothing}"
else
	echo "note: no daemon built yet ($daemon_built): ExecStart= ($exec_bin) not checked against the install"
fi

# 3. systemd-analyze verify, on copies whose ExecStart= exists here.
mkdir "$tmp/units"
if [ -x "$daemon_built" ]; then
	bin=$daemon_built
else
	bin="$tmp/wingbenchd"
	printf '#!/bin/sh\nexit 0\n' >"$bin"
	chmod +x "$bin"
fi
sed "s|^ExecStart=$exec_bin|ExecStart=$bin|" "$service" >"$tmp/units/wingbenchd.service"
cp "$socket" "$tmp/units/wingbenchd.socket"
man_opt=--man=no
if command -v man >/dev/null && [ $# -gt 0 ]; then
	for page in "$@"; do
		section=${page##*.}
		mkdir -p "$tmp/man/man$section"
		cp "$page" "$tmp/man/man$section/"
	done
	export MANPATH="$tmp/man"
	man_opt=--man=yes
else
	echo "note: no man(1) or no pages given: Documentation= not checked"
fi
echo "systemd-analyze verify $man_opt wingbenchd.service wingbenchd.socket (ExecStart=$bin)"
out=$(cd "$tmp/units" && systemd-analyze verify "$man_opt" ./wingbenchd.service ./wingbenchd.socket 2>&1)
rc=$?
[ -z "$out" ] || printf '%s\n' "$out"
[ $rc -eq 0 ] || bad "systemd-analyze verify exited $rc"
[ -z "$out" ] || bad "systemd-analyze verify has something to say (above)"

# 4. The sysusers.d entry, applied to an empty root.
if command -v systemd-sysusers >/dev/null; then
	mkdir -p "$tmp/root/etc"
	if systemd-sysusers --root="$tmp/root" "$sysusers" >"$tmp/sysusers.out" 2>&1; then
		user=$(grep '^wingbench:' "$tmp/root/etc/passwd")
		group=$(grep '^wingbench:' "$tmp/root/etc/group")
		echo "sysusers: $user; $group"
		[ -n "$user" ] || bad "systemd-sysusers made no user wingbench"
		[ -n "$group" ] || bad "systemd-sysusers made no group wingbench"
		gid=$(echo "$group" | cut -d: -f3)
		[ "$(echo "$user" | cut -d: -f4)" = "$gid" ] ||
			bad "the user wingbench is not in the group wingbench"
		case $user in
		*/nologin | */false) ;;
		*) bad "the user wingbench has a login shell: $user" ;;
		esac
		# The folders, owned by the user made above.
		if command -v systemd-tmpfiles >/dev/null; then
			if systemd-tmpfiles --root="$tmp/root" --create "$tmpfiles" >"$tmp/tmpfiles.out" 2>&1; then
				# Numbers: the root's user, not the host's.
				want=$(echo "$user" | cut -d: -f3):$gid
				for dir in "$(default state_dir)" "$(dirname "$(default socket_path)")"; do
					owner=$(stat -c %u:%g "$tmp/root$dir" 2>/dev/null)
					[ "$owner" = "$want" ] ||
						bad "tmpfiles.d: $dir is owned by ${owner:-nobody: not made}, not wingbench ($want)"
				done
				echo "tmpfiles: $(default state_dir) $(stat -c %a "$tmp/root$(default state_dir)"), $(dirname "$(default socket_path)") $(stat -c %a "$tmp/root$(dirname "$(default socket_path)")")"
			else
				cat "$tmp/tmpfiles.out"
				bad "systemd-tmpfiles refused $tmpfiles"
			fi
		fi
	else
		cat "$tmp/sysusers.out"
		bad "systemd-sysusers refused $sysusers"
	fi
else
	echo "note: no systemd-sysusers: $sysusers not applied"
fi

# 5. What systemd thinks of the hardening: no worse than 0.5, and nothing
# open that the unit does not explain.
echo "systemd-analyze security --offline=yes wingbenchd.service:"
(cd "$tmp/units" && systemd-analyze security --offline=yes --no-pager ./wingbenchd.service 2>&1) \
	>"$tmp/security" || true
cat "$tmp/security"
score=$(sed -n 's/.*Overall exposure level for wingbenchd.service: \([0-9.]*\).*/\1/p' "$tmp/security")
if [ -z "$score" ]; then
	bad "systemd-analyze security gave no overall exposure"
elif ! awk -v s="$score" 'BEGIN { exit !(s <= 0.5) }'; then
	bad "the unit's exposure is $score, more than 0.5"
fi
while read -r name; do
	grep -qF -- "#   $name:" "$service" ||
		bad "systemd-analyze security counts $name, which the unit does not explain"
done < <(sed -n 's/^✗ \([^ ]*\) .*/\1/p' "$tmp/security")

[ $fail -eq 0 ] && echo "units verified"
exit $fail
