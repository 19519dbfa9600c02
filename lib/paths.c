/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "paths.h"

#include "config.h"

const char *wb_default_state_dir(void)
{
	return WB_STATE_DIR;
}

const char *wb_default_db_path(void)
{
	return WB_STATE_DIR "/wingbench.db";
}

const char *wb_default_socket_path(void)
{
	return WB_RUNTIME_DIR "/wingbenchd.sock";
}

const char *wb_default_rig_path(void)
{
	return WB_SYSCONF_DIR "/rig.ini";
}
