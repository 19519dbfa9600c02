/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Where things are when nobody says: the daemon's state folder and its
 * results database, its control socket and the rig file, from the folders
 * the build was configured with (meson's localstatedir and sysconfdir,
 * in the generated config.h), so that the command and the daemon agree
 * without either holding a constant of its own.
 *
 * Under systemd the daemon's StateDirectory=wingbench is
 * /var/lib/wingbench and its RuntimeDirectory=wingbench /run/wingbench;
 * tools/setup.sh configures localstatedir=/var to match.
 */

/* localstatedir/lib/wingbench: the database and its trace folder. */
const char *wb_default_state_dir(void);

/* wb_default_state_dir()/wingbench.db. */
const char *wb_default_db_path(void);

/* /run/wingbench/wingbenchd.sock: the control socket. */
const char *wb_default_socket_path(void);

/* sysconfdir/wingbench/rig.ini: the rig the daemon runs. */
const char *wb_default_rig_path(void);
