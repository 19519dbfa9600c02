#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# vm.sh: runs a script inside a small QEMU guest whose kernel is Debian's own
# and whose only DAQ "hardware" is the kernel's comedi_test driver, so the
# project's Comedi code can be tested against the real kernel interface
# (ioctls, mmap'd buffer, blocking read, EPIPE on overrun) without a card.
#
#   vm.sh --cache DIR [--timeout SECONDS] [--mem MIB] [--keep]
#         [--bin PATH[:GUEST]]... [--file HOST:GUEST]... --script GUEST_SCRIPT
#
#   --cache DIR      where the kernel package and the files taken from it are
#                    kept between runs (created; safe to share between runs
#                    in parallel). Remove it to move to a newer kernel.
#   --timeout S      wall-clock limit for the guest, boot to power-off
#                    (default 60); QEMU is killed when it passes.
#   --mem MIB        guest memory (default 512). The initramfs lives in it.
#   --bin PATH       a host program for the guest, with every shared library
#                    ldd names for it; lands in /usr/bin/NAME unless a GUEST
#                    path is given.
#   --file H:G       a host file or folder copied to absolute guest path G.
#   --script FILE    a host file run in the guest by /bin/sh as the test.
#   --keep           leave the temporary folder (initramfs, console log) and
#                    print where it is.
#
# Exit status: the guest script's own status (so a guest script may itself
# exit 77 to skip); 77 when the guest cannot be run here at all (no kernel
# package to be had, QEMU or busybox-static missing) -- with
# WINGBENCH_VM_REQUIRED=1 in the environment those become failures (99);
# 99 when the guest did not report an end (crash, panic, timeout); 2 for a
# bad command line. It never exits 0 without the guest having run the script
# to its end and said so.
#
# Host needs: qemu-system-x86 (qemu-system-x86_64), busybox-static, cpio,
# gzip, apt-get/dpkg-deb (the kernel comes from Debian's linux-image-amd64),
# libcomedi0 (comedi_config). The network is used once, by apt-get download,
# to fill the cache; later runs do not ask apt anything.
#
# The guest's environment (what a script, and later wingbenchd, can rely on):
#   - Kernel: Debian's linux-image-amd64 target (the version first cached),
#     under TCG software emulation, 1 CPU, no network device, console on
#     ttyS0 (everything written to stdout/stderr reaches the host's stdout).
#   - Root filesystem: the initramfs itself, in RAM, all writable. /proc,
#     /sys, /dev (devtmpfs), /dev/pts, /dev/shm, /tmp (tmpfs, 1777) and /run
#     (tmpfs, 755) are mounted; /var/tmp, /var/lib, /var/log, /root exist.
#     Nothing survives power-off.
#   - Tools: busybox (sh, awk, sed, grep, ip, date, sleep, ...), every
#     applet linked in /usr/bin or /usr/sbin; /usr/sbin/comedi_config; the
#     --bin programs and their libraries at the paths the host has them
#     (Debian's merged /usr layout: /bin, /sbin, /lib, /lib64 are links
#     into /usr). No systemd, journald, udev or D-Bus: sd_notify() finds
#     no NOTIFY_SOCKET, and daemons should log to stderr.
#   - Users: /etc/passwd has root (0) and nobody; /etc/group has root (0),
#     wingbench (900, root a member) and nogroup; /etc/nsswitch.conf says
#     "files". /etc/hosts, /etc/hostname (wingbench-vm) and a fresh
#     /etc/machine-id exist; there is no /etc/localtime (UTC).
#   - The script runs as root with HOME=/root, cwd /tmp, LC_ALL=C, TZ=UTC,
#     stdin /dev/null, PATH=/usr/local/bin:/usr/sbin:/usr/bin, and
#     LD_LIBRARY_PATH=/usr/local/lib only when a --bin needs libraries from
#     outside the system folders (a build tree's), which are put there.
#     --bin and --file cannot place anything under /tmp, /run, /dev, /proc
#     or /sys: the mounts there would hide it.
#   - Network: only the loopback interface, up (127.0.0.1 and ::1).
#   - Clock: QEMU's RTC starts at the host's UTC time and the kernel sets the
#     system clock from it at boot (1 s resolution); CLOCK_MONOTONIC starts
#     near 0 at boot. Under TCG the guest clock follows the host's wall clock,
#     so timer-driven sample rates are real rates.
#   - Comedi: comedi.ko loaded with comedi_num_legacy_minors=4, so
#     /dev/comedi0 .. /dev/comedi3 exist, unattached, owned root:wingbench
#     mode 0660 (as a udev rule would make them); comedi_test.ko loaded with
#     noauto=1. A script attaches the test board itself, e.g.
#       comedi_config /dev/comedi0 comedi_test 1000000,100000
#     (amplitude in microvolts, period in microseconds).
#   - Variables: VM_KERNEL (kernel release).
#   - Failures of this setup end the run with status 125 and a "vm-init:"
#     line saying what failed.
#
# The end of the script is reported on the console as one line
#   @@VM-END <token> status=<N>
# where the token is drawn per run, so nothing the script prints can be
# taken for it. The guest then syncs and powers off; QEMU's own exit status
# says nothing about the guest, so only that line counts.

set -euo pipefail

prog=vm.sh
die() { echo "$prog: $*" >&2; exit 99; }
usage() {
	sed -n '/^#   vm.sh --cache/,/^# Exit status/p' "${BASH_SOURCE[0]}" |
		sed -e '$d' -e 's/^# \{0,1\}//' >&2
	exit 2
}

# The guest cannot be run here: skip, unless the caller insists on the test.
skip() {
	if [ "${WINGBENCH_VM_REQUIRED:-0}" = 1 ]; then
		echo "$prog: cannot run the guest (and WINGBENCH_VM_REQUIRED=1): $*" >&2
		exit 99
	fi
	echo "$prog: SKIP: $*" >&2
	exit 77
}

cache=
timeout_s=60
mem=512
keep=0
script=
bins=()
files=()

while [ $# -gt 0 ]; do
	case $1 in
	--cache) cache=${2:?}; shift 2 ;;
	--timeout) timeout_s=${2:?}; shift 2 ;;
	--mem) mem=${2:?}; shift 2 ;;
	--bin) bins+=("${2:?}"); shift 2 ;;
	--file) files+=("${2:?}"); shift 2 ;;
	--script) script=${2:?}; shift 2 ;;
	--keep) keep=1; shift ;;
	-h|--help) usage ;;
	*) echo "$prog: unknown argument '$1'" >&2; usage ;;
	esac
done
if [ -z "$cache" ] || [ -z "$script" ]; then
	usage
fi
if ! [[ $timeout_s =~ ^[1-9][0-9]*$ ]]; then
	echo "$prog: bad --timeout '$timeout_s'" >&2
	exit 2
fi
if ! [[ $mem =~ ^[1-9][0-9]*$ ]]; then
	echo "$prog: bad --mem '$mem'" >&2
	exit 2
fi
[ -r "$script" ] || { echo "$prog: cannot read script $script" >&2; exit 2; }

qemu=$(command -v qemu-system-x86_64) || skip "qemu-system-x86_64 not found (Debian: qemu-system-x86)"
busybox=/bin/busybox
# Debian's dynamically linked busybox would need its libraries too; only the
# static one is self-contained.
if ! [ -x "$busybox" ] || ldd "$busybox" >/dev/null 2>&1; then
	skip "no static busybox at $busybox (Debian: busybox-static)"
fi
command -v cpio >/dev/null || skip "cpio not found (Debian: cpio)"
comedi_config=/usr/sbin/comedi_config
[ -x "$comedi_config" ] || skip "$comedi_config not found (Debian: libcomedi0)"

# ---------------------------------------------------------------------------
# Kernel: Debian's current linux-image-amd64 target, fetched and unpacked
# once. Only vmlinuz (and the plain vmlinux inside it) and the two comedi
# modules are kept unpacked; the .deb stays too, so a lost extraction never
# needs the network again.

mkdir -p "$cache"
cache=$(cd "$cache" && pwd)

# kernel_ready DIR: DIR holds a complete extraction.
kernel_ready() {
	[ -s "$1/vmlinuz" ] && [ -s "$1/comedi.ko" ] && [ -s "$1/comedi_test.ko" ] && [ -s "$1/release" ]
}

# unpack_kernel DEB DEST: takes vmlinuz and the comedi modules out of DEB.
# Newer kernels may compress modules; the guest's busybox insmod cannot be
# relied on to decompress, so they are stored plain.
unpack_kernel() {
	local deb=$1 dest=$2 tmp f m
	tmp=$(mktemp -d "$cache/.unpack.XXXXXX")
	# Only the members needed: unpacking the whole 400 MB tree costs seconds.
	dpkg-deb --fsys-tarfile "$deb" |
		tar -x -C "$tmp" --wildcards './boot/vmlinuz-*' \
			'./lib/modules/*/kernel/drivers/comedi/comedi.ko*' \
			'./lib/modules/*/kernel/drivers/comedi/drivers/comedi_test.ko*' ||
		{ rm -rf "$tmp"; die "cannot unpack $deb"; }
	for f in "$tmp"/lib/modules/*/kernel/drivers/comedi/comedi.ko* \
		"$tmp"/lib/modules/*/kernel/drivers/comedi/drivers/comedi_test.ko*; do
		[ -e "$f" ] || continue	# an unmatched pattern: reported below
		case $f in
		*.ko) ;;
		*.ko.xz) xz -d "$f" ;;
		*.ko.zst) zstd -q -d --rm "$f" ;;
		*.ko.gz) gzip -d "$f" ;;
		*) rm -rf "$tmp"; die "unexpected module file ${f#"$tmp"}" ;;
		esac
	done
	mkdir -p "$dest"
	mv "$tmp"/boot/vmlinuz-* "$dest/vmlinuz"
	for m in comedi comedi_test; do
		f=$(find "$tmp/lib/modules" -name "$m.ko")
		[ -n "$f" ] || { rm -rf "$tmp"; die "$deb has no $m.ko"; }
		mv "$f" "$dest/$m.ko"
	done
	ls "$tmp/lib/modules" >"$dest/release"
	extract_elf "$dest/vmlinuz" "$dest/vmlinux" || rm -f "$dest/vmlinux"
	rm -rf "$tmp"
	kernel_ready "$dest" || die "extraction of $deb is incomplete"
}

# extract_elf BZIMAGE OUT: writes the uncompressed kernel ELF inside a
# bzImage to OUT, if it can be booted directly. Under TCG the kernel's own
# xz decompressor takes about 3.5 s of every boot; QEMU loads an ELF
# vmlinux through the PVH entry point instead, which skips it (and the
# BIOS's real-mode setup). The payload's place is in the setup header
# (boot protocol 2.08 and later, Documentation/arch/x86/boot.rst).
extract_elf() {
	local bz=$1 out=$2 setup_sects off len magic
	[ "$(od -An -c -j 514 -N4 "$bz" | tr -d ' ')" = HdrS ] || return 1
	[ "$(od -An -tu2 -j 518 -N2 "$bz" | tr -d ' ')" -ge $((0x208)) ] || return 1
	setup_sects=$(od -An -tu1 -j 497 -N1 "$bz" | tr -d ' ')
	[ "$setup_sects" -ne 0 ] || setup_sects=4
	read -r off len < <(od -An -tu4 -j 584 -N8 "$bz")
	off=$(( (setup_sects + 1) * 512 + off ))
	magic=$(od -An -tx1 -j "$off" -N4 "$bz" | tr -d ' ')
	# The build appends the uncompressed size after the stream:
	# decompressors are told to stop at the stream's end.
	case $magic in
	fd377a58) tail -c "+$((off + 1))" "$bz" | head -c "$len" | xz -dc --single-stream >"$out" 2>/dev/null ;;
	28b52ffd) tail -c "+$((off + 1))" "$bz" | head -c "$len" | zstd -dcq >"$out" 2>/dev/null ;;
	1f8b*) tail -c "+$((off + 1))" "$bz" | head -c "$len" | gzip -dcq >"$out" 2>/dev/null ;;
	*) return 1 ;;
	esac
	# Only a kernel with the PVH note (XEN_ELFNOTE_PHYS32_ENTRY, 0x12)
	# can be started this way.
	[ "$(od -An -c -j 1 -N3 "$out" | tr -d ' ')" = ELF ] &&
		readelf -n "$out" 2>/dev/null | grep -q 'note type: (0x00000012)'
}

# fetch_kernel: sets kdir to the cached kernel, fetching it on first use.
fetch_kernel() {
	local pkg deb dl log
	# Parallel runs sharing a cache wait for one another's download.
	exec 9>"$cache/.lock"
	flock 9
	if [ -s "$cache/current" ]; then
		kdir=$cache/$(cat "$cache/current")
		if kernel_ready "$kdir"; then
			exec 9>&-
			return
		fi
	fi

	pkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
		awk '$1 == "Depends:" && $2 ~ /^linux-image-[0-9]/ { print $2; exit }') || true
	[ -n "$pkg" ] || skip "apt knows no linux-image-amd64 (run apt-get update once)"

	deb=$(find "$cache" -maxdepth 1 -name "${pkg}_*_amd64.deb" | sort | tail -n 1)
	if [ -z "$deb" ]; then
		echo "$prog: fetching $pkg into $cache (once)" >&2
		dl=$(mktemp -d "$cache/.download.XXXXXX")
		log=$dl/apt.log
		# As root, apt downloads as its _apt user, which must be able to
		# write the folder; otherwise it falls back to root with a warning.
		if [ "$(id -u)" -eq 0 ] && getent passwd _apt >/dev/null; then
			chown _apt "$dl"
		fi
		# Bounded: an unreachable registry must end in a skip, not a hang.
		if ! (cd "$dl" && timeout 300 apt-get download -q \
			-o Acquire::Retries=1 -o Acquire::http::Timeout=30 \
			-o Acquire::https::Timeout=30 "$pkg") >"$log" 2>&1; then
			local why
			why=$(grep -E '^(E|W|Err):' "$log" | head -n 3 | tr '\n' ' ')
			rm -rf "$dl"
			skip "cannot download kernel package $pkg: ${why:-apt-get download failed}"
		fi
		deb=$(find "$dl" -maxdepth 1 -name "${pkg}_*_amd64.deb")
		[ -n "$deb" ] || { rm -rf "$dl"; skip "apt-get download gave no $pkg .deb"; }
		mv "$deb" "$cache/"
		deb=$cache/$(basename "$deb")
		rm -rf "$dl"
	fi

	kdir=$cache/$pkg
	rm -rf "$kdir"
	unpack_kernel "$deb" "$kdir"
	echo "$pkg" >"$cache/current"
	exec 9>&-
}

kdir=
fetch_kernel
release=$(cat "$kdir/release")

# ---------------------------------------------------------------------------
# Initramfs, rebuilt per run (a tenth of a second for 2 MB): cheaper than
# working out whether a --bin changed.

work=$(mktemp -d "${TMPDIR:-/tmp}/vm.XXXXXX")
if [ "$keep" = 1 ]; then
	trap 'echo "$prog: kept $work" >&2' EXIT
else
	trap 'rm -rf "$work"' EXIT
fi
root=$work/root

mkdir -p "$root"/{usr/bin,usr/sbin,usr/lib,usr/lib64,usr/local/bin,etc,proc,sys,dev,tmp,run,root,var/tmp,var/lib,var/log}
for d in bin sbin lib lib64; do
	ln -s "usr/$d" "$root/$d"
done
chmod 1777 "$root/tmp" "$root/var/tmp"
chmod 700 "$root/root"

local_libs=0

# check_guest_path PATH: refuses a place that a mount in the guest would
# hide (anything put there would silently be missing).
check_guest_path() {
	case $(realpath -m "$1")/ in
	/tmp/*|/run/*|/proc/*|/sys/*|/dev/*)
		die "$1: the guest mounts a fresh file system there" ;;
	esac
}

# put_lib NAME PATH: copies the shared object ldd found for NAME. System
# libraries keep their paths. Others (a build tree's, found through a
# RUNPATH that means nothing in the guest, perhaps under /tmp, which the
# guest mounts over) go to /usr/local/lib, which is then put on the guest's
# LD_LIBRARY_PATH.
put_lib() {
	local name=$1 lib dst
	# Symbolic links are kept: the loader's own path (/lib64/ld-linux...)
	# is written into every program, whatever it points to.
	lib=$(realpath -s "$2")
	case $(dirname "$lib") in
	/lib|/lib64|/usr/lib|/usr/lib64|/lib/x86_64-linux-gnu|/usr/lib/x86_64-linux-gnu)
		dst=$lib ;;
	*)
		dst=/usr/local/lib/$(basename "$name")
		local_libs=1 ;;
	esac
	[ -e "$root$dst" ] && return
	mkdir -p "$(dirname "$root$dst")"
	cp -L "$lib" "$root$dst"
}

# put_prog HOST GUEST: copies a program and, if dynamically linked, every
# library (and the loader) ldd lists for it.
put_prog() {
	local src=$1 dst=$2 out name arrow path rest
	if ! [ -f "$src" ] || ! [ -x "$src" ]; then
		die "--bin $src is not an executable file"
	fi
	check_guest_path "$dst"
	mkdir -p "$(dirname "$root$dst")"
	cp -L "$src" "$root$dst"
	# ldd fails on static programs and scripts: nothing more to copy.
	out=$(ldd "$src" 2>/dev/null) || return 0
	while read -r name arrow path rest; do
		if [ "$arrow" = "=>" ]; then
			case $path in
			/*) put_lib "$name" "$path" ;;
			"") ;;	# linux-vdso.so.1 => (...) on old ldd
			*) die "$src needs $name, which ldd cannot find ($path $rest)" ;;
			esac
		elif [[ $name == /* ]]; then
			put_lib "$name" "$name"	# the dynamic loader
		fi
	done <<<"$out"
}

cp "$busybox" "$root/usr/bin/busybox"
put_prog "$comedi_config" /usr/sbin/comedi_config
for b in ${bins[@]+"${bins[@]}"}; do
	if [[ $b == *:/* ]]; then
		put_prog "${b%:*}" "${b##*:}"
	else
		put_prog "$b" "/usr/bin/$(basename "$b")"
	fi
done
for f in ${files[@]+"${files[@]}"}; do
	src=${f%:*}
	dst=${f##*:}
	[[ $f == *:* && $dst == /* ]] || die "--file wants HOST:/GUEST/PATH, not '$f'"
	check_guest_path "$dst"
	[ -e "$src" ] || die "--file $src does not exist"
	mkdir -p "$(dirname "$root$dst")"
	cp -a "$src" "$root$dst"
done

# Applet links made here rather than by "busybox --install" in the guest:
# nothing to run before the shell exists, and a --bin of the same name wins.
while read -r applet; do
	[ -e "$root/$applet" ] || [ -L "$root/$applet" ] || ln -s /usr/bin/busybox "$root/$applet"
done < <("$busybox" --list-full)

mkdir -p "$root/lib/modules/$release"
cp "$kdir/comedi.ko" "$kdir/comedi_test.ko" "$root/lib/modules/$release/"

cat >"$root/etc/passwd" <<'EOF'
root:x:0:0:root:/root:/bin/sh
nobody:x:65534:65534:nobody:/nonexistent:/usr/sbin/nologin
EOF
cat >"$root/etc/group" <<'EOF'
root:x:0:
wingbench:x:900:root
nogroup:x:65534:
EOF
cat >"$root/etc/nsswitch.conf" <<'EOF'
passwd: files
group: files
shadow: files
hosts: files
EOF
cat >"$root/etc/hosts" <<'EOF'
127.0.0.1	localhost wingbench-vm
::1	localhost ip6-localhost ip6-loopback
EOF
echo wingbench-vm >"$root/etc/hostname"
: >"$root/etc/fstab"
# libsystemd's sd_id128_get_machine() and the journal want one.
od -An -N16 -tx1 /dev/urandom | tr -d ' \n' >"$root/etc/machine-id"
echo >>"$root/etc/machine-id"

cp "$script" "$root/vm-script"
token=$(od -An -N8 -tx8 /dev/urandom | tr -d ' \n')
ld_path=
[ "$local_libs" = 0 ] || ld_path=/usr/local/lib

# /init runs as PID 1. It must never exit (the kernel would panic); every
# path ends in poweroff -f. Setup failures still print the end line, with
# status 125, so the host reports them as the guest's failure, not a hang.
cat >"$root/init" <<EOF
#!/bin/sh
export PATH=/usr/local/bin:/usr/sbin:/usr/bin
end() {
	echo "@@VM-END $token status=\$1"
	sync
	poweroff -f
	sleep 60
}
fail() {
	echo "vm-init: \$*"
	end 125
}
mount -t devtmpfs devtmpfs /dev 2>/dev/null
# The kernel opens /dev/console before devtmpfs exists when the cpio has no
# node for it (it cannot be made without root on the host).
exec </dev/null >/dev/console 2>&1
mount -t proc proc /proc || fail "cannot mount /proc"
mount -t sysfs sysfs /sys || fail "cannot mount /sys"
mkdir -p /dev/pts /dev/shm
mount -t devpts -o gid=5,mode=620 devpts /dev/pts
mount -t tmpfs -o mode=1777,nosuid,nodev tmpfs /dev/shm
mount -t tmpfs -o mode=1777,nosuid,nodev tmpfs /tmp || fail "cannot mount /tmp"
mount -t tmpfs -o mode=755,nosuid,nodev tmpfs /run || fail "cannot mount /run"
hostname wingbench-vm
ip link set lo up || fail "cannot bring up lo"
m=/lib/modules/$release
insmod \$m/comedi.ko comedi_num_legacy_minors=4 || fail "insmod comedi.ko failed"
insmod \$m/comedi_test.ko noauto=1 || fail "insmod comedi_test.ko failed"
# devtmpfs makes the nodes asynchronously after insmod returns.
i=0
while [ ! -c /dev/comedi0 ] && [ \$i -lt 50 ]; do sleep 0.1; i=\$((i + 1)); done
[ -c /dev/comedi0 ] || fail "no /dev/comedi0 after insmod"
chgrp wingbench /dev/comedi[0-9]* && chmod 660 /dev/comedi[0-9]*
export HOME=/root LC_ALL=C TZ=UTC VM_KERNEL=$release
${ld_path:+export LD_LIBRARY_PATH=$ld_path}
echo "vm-init: ready, kernel $release, clock \$(date -u '+%Y-%m-%dT%H:%M:%SZ'), uptime \$(cut -d' ' -f1 /proc/uptime) s"
cd /tmp
/bin/sh /vm-script
end \$?
EOF
chmod 755 "$root/init"

# A console node lets the kernel's messages before /init reach /init's
# stdout; without root, /init opens it itself once devtmpfs is mounted.
mknod -m 600 "$root/dev/console" c 5 1 2>/dev/null || true

# -R 0:0: the guest's files belong to root whoever builds the archive.
(cd "$root" && find . -print0 | cpio --null -o -H newc -R 0:0 --quiet) |
	gzip -1 >"$work/initrd.gz"

# ---------------------------------------------------------------------------
# Boot. TCG only: KVM is not reliable on the machines this runs on, and TCG
# behaves the same everywhere. -nodefaults drops the VGA card, NIC and
# drives nobody uses; the serial port is the console.

kernel=$kdir/vmlinuz
[ -s "$kdir/vmlinux" ] && kernel=$kdir/vmlinux
# cryptomgr.notests: the crypto self-tests cost half a second under TCG and
# test nothing of ours.
cmdline="console=ttyS0 quiet panic=-1 cryptomgr.notests"

log=$work/console.log
mkfifo "$work/serial"
tr -d '\r' <"$work/serial" | tee "$log" &
reader=$!
# timeout puts itself in a process group of its own, so a signal meant for
# this test (meson's own timeout, ^C) would not reach QEMU: pass it on.
timeout --kill-after=5 "$timeout_s" \
	"$qemu" -accel tcg -nodefaults -no-user-config -display none \
	-m "$mem" -smp 1 -nic none -no-reboot -rtc base=utc \
	-serial stdio \
	-kernel "$kernel" -initrd "$work/initrd.gz" \
	-append "$cmdline" </dev/null >"$work/serial" 2>"$work/qemu.err" &
qpid=$!
trap 'kill "$qpid" 2>/dev/null; wait "$qpid" "$reader"; exit 143' TERM
trap 'kill "$qpid" 2>/dev/null; wait "$qpid" "$reader"; exit 130' INT
set +e
wait "$qpid"
qrc=$?
wait "$reader"
set -e
trap - TERM INT

status=$(sed -n "s/.*@@VM-END $token status=\([0-9][0-9]*\).*/\1/p" "$log" | tail -n 1)
if [ -z "$status" ]; then
	if [ "$qrc" -eq 124 ] || [ "$qrc" -eq 137 ]; then
		die "guest did not finish within $timeout_s s (QEMU killed)"
	fi
	[ -s "$work/qemu.err" ] && sed "s/^/$prog: qemu: /" "$work/qemu.err" >&2
	die "guest ended without reporting the script's end (QEMU status $qrc): crash or panic, see the console above"
fi
if [ "$status" -ne 0 ]; then
	echo "$prog: guest script exited with status $status" >&2
fi
exit "$status"
