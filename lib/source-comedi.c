/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Comedi source ([daq] source = comedi): the DAQ card. Not built yet:
 * this stand-in refuses, so that a rig file naming it says so instead of
 * failing somewhere later. Its replacement opens rig->daq.device with
 * comedilib (lib/meson.build's comedi_dep) and refuses any speed but 1.
 */
#include <errno.h>

#include "rig.h"
#include "source-private.h"

wb_source *wb_source_comedi_new(const struct wb_rig *rig, double speed, wb_error *ret_err)
{
	long line = wb_rig_key_line(rig, "daq.source");

	(void)speed;
	wb_error_set(ret_err, ENOTSUP, rig->path, line > 0 ? (size_t)line : 0, "daq.source",
	             "the Comedi source is not built yet");
	return NULL;
}
