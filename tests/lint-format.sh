#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
#
# Every C and C++ source and header of the tree is formatted as .clang-format
# says: clang-format --dry-run --Werror prints what would change.
set -u
src=${WB_SOURCE:?WB_SOURCE must name the source tree}
cd "$src" || exit 1
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
	mapfile -t files < <(git ls-files '*.c' '*.h' '*.cc')
else
	mapfile -t files < <(find filters lib daemon tools tests -name '*.[ch]' -o -name '*.cc' 2>/dev/null)
fi
[ ${#files[@]} -gt 0 ] || { echo "no source files found in $src"; exit 1; }
clang-format --dry-run --Werror --style=file "${files[@]}" || {
	echo "FAIL: the files above differ from .clang-format (clang-format -i FILE mends them)"
	exit 1
}
echo "${#files[@]} files formatted as .clang-format says"
