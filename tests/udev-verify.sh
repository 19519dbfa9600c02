#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# The udev rule as udev reads it and applies it:
#
#   udev-verify.sh RULES-FILE
#
# systemd 252 has no `udevadm verify` (253 does), so the rule goes through
# `udevadm test` on made-up Comedi devices (/dev/comedi0, a card, and
# /dev/comedi0_subd1, one of its subdevices) and on one that is not
# Comedi's: the rule must parse without a complaint, give the first two
# the group wingbench and mode 0660, and leave the third alone.
#
# All of it inside a mount namespace of its own (unshare -m): the
# machine's rules, /sys/devices/virtual, /dev and /run are covered there by
# empty folders, so nothing of the machine is read or changed. The group
# wingbench is added to a copy of /etc/group when the machine has none.
#
# Skips (77), saying why, without udevadm (Debian: udev) or without a
# mount namespace (unshare, and the right to mount).
set -u
[ $# -eq 1 ] || { echo "usage: udev-verify.sh RULES-FILE"; exit 2; }
rules=$(realpath "$1")
name=$(basename "$rules")

if ! command -v udevadm >/dev/null; then
	echo "SKIP: no udevadm (Debian: udev)"
	exit 77
fi
if ! command -v unshare >/dev/null || ! unshare -m --propagation private true 2>/dev/null; then
	echo "SKIP: no mount namespace here (unshare -m: needs root or CAP_SYS_ADMIN)"
	exit 77
fi

tmp=$(mktemp -d)
trap 'rm -rf --one-file-system "$tmp"' EXIT
cp /etc/group "$tmp/group"
grep -q '^wingbench:' "$tmp/group" || echo 'wingbench:x:990:' >>"$tmp/group"
gid=$(sed -n 's/^wingbench:[^:]*:\([0-9]*\):.*/\1/p' "$tmp/group")

# Runs in the namespace: covers what udevadm reads and writes, makes the
# devices under an empty /sys/devices/virtual, tests each.
cat >"$tmp/inside.sh" <<'EOF'
set -eu
tmp=$1 rules=$2
for d in /etc/udev/rules.d /run/udev/rules.d /usr/local/lib/udev/rules.d \
	/usr/lib/udev/rules.d /lib/udev/rules.d; do
	[ -d "$d" ] && mount -t tmpfs none "$d"
done
mkdir -p "$tmp/dev"
mount --rbind /dev "$tmp/dev"
mount -t tmpfs none /dev
touch /dev/null
mount --bind "$tmp/dev/null" /dev/null
mount -t tmpfs none /run
mkdir -p /run/udev/rules.d
cp "$rules" /run/udev/rules.d/
mount --bind "$tmp/group" /etc/group
mount -t tmpfs none /sys/devices/virtual
device() {	# device NAME SUBSYSTEM MAJOR MINOR
	mkdir -p "/sys/devices/virtual/$2/$1"
	printf 'MAJOR=%s\nMINOR=%s\nDEVNAME=%s\n' "$3" "$4" "$1" >"/sys/devices/virtual/$2/$1/uevent"
	printf '%s:%s\n' "$3" "$4" >"/sys/devices/virtual/$2/$1/dev"
	ln -s "../../../../class/$2" "/sys/devices/virtual/$2/$1/subsystem"
}
device comedi0 comedi 98 0
device comedi0_subd1 comedi 98 48
device ttyS9 tty 4 73
# sd-device refuses a syspath not on sysfs unless told, as systemd's own
# tests tell it.
export SYSTEMD_DEVICE_VERIFY_SYSFS=0
for dev in comedi/comedi0 comedi/comedi0_subd1 tty/ttyS9; do
	udevadm test --action=add "/sys/devices/virtual/$dev" >"$tmp/${dev#*/}.log" 2>&1
done
EOF
if ! unshare -m --propagation private bash "$tmp/inside.sh" "$tmp" "$rules" 2>"$tmp/inside.err"; then
	cat "$tmp/inside.err"
	echo "FAIL: udevadm test could not run"
	exit 1
fi

fail=0
bad() { echo "FAIL: $*"; fail=1; }
for dev in comedi0 comedi0_subd1 ttyS9; do
	log="$tmp/$dev.log"
	grep -q "Reading rules file: .*/$name" "$log" || bad "$dev: udevadm did not read $name"
	# Every line that names the rule file: reading it, or a GROUP or MODE
	# it set. Anything else is a complaint (an unknown key, a bad value,
	# an unknown group).
	grep -F "$name" "$log" | grep -v "Reading rules file" |
		grep -Ev "$name:[0-9]+ (GROUP $gid|MODE 0660)\$" >"$tmp/complaints" || true
	if [ -s "$tmp/complaints" ]; then
		cat "$tmp/complaints"
		bad "$dev: udev has something to say about $name (above)"
	fi
done
for dev in comedi0 comedi0_subd1; do
	for what in "GROUP $gid" "MODE 0660"; do
		grep -q "$name:[0-9]* $what\$" "$tmp/$dev.log" || bad "/dev/$dev: no $what from $name"
	done
done
grep -q "$name:[0-9]* \(GROUP\|MODE\)" "$tmp/ttyS9.log" && bad "/dev/ttyS9 (not Comedi's) matched $name"
if [ $fail -ne 0 ]; then
	echo "--- udevadm test /sys/devices/virtual/comedi/comedi0:"
	cat "$tmp/comedi0.log"
else
	grep -h "$name:" "$tmp/comedi0.log" "$tmp/comedi0_subd1.log"
	echo "$name: /dev/comedi0 and /dev/comedi0_subd1 to group wingbench ($gid), mode 0660; /dev/ttyS9 untouched"
fi
exit $fail
