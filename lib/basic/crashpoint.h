/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Fault injection for the crash tests: the places where a writer can die
 * leaving files and rows behind call wb_crash_point(). With the
 * environment variable WB_CRASH_AT=N the N-th such call in the process
 * kills it with SIGKILL, as a power cut or kill -9 would; with
 * WB_CRASH_LOG=FILE each call appends its number and name to FILE first
 * (so a test knows how many points a command passes). Without them it
 * costs one load of a flag: the environment is read once.
 */

/* A point where a crash must cost nothing but the work under way. */
void wb_crash_point(const char *where);
