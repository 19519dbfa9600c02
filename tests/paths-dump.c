/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Test helper: the default paths of lib/paths.h, one "name=value" a line,
 * so that tests/units-verify.sh can check the installed units against
 * what the command and the daemon use when nobody says.
 *
 *   paths-dump
 */
#include <stdio.h>

#include "paths.h"

int main(void)
{
	printf("state_dir=%s\n", wb_default_state_dir());
	printf("db_path=%s\n", wb_default_db_path());
	printf("socket_path=%s\n", wb_default_socket_path());
	printf("rig_path=%s\n", wb_default_rig_path());
	return ferror(stdout) || fflush(stdout) ? 1 : 0;
}
