/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/basic/atomicfile: an output file appears whole or not at all; an
 * existing one is replaced whole (keeping its mode) or kept; what is not a
 * regular file is written into (FIFO, device) or refused (folder), and
 * nothing of a failed write is left behind.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "atomicfile.h"

static char dir[] = "/tmp/test-atomicfile-XXXXXX";

static const char *path_of(const char *name)
{
	static char buf[4][512];
	static int k;
	k = (k + 1) % 4;
	snprintf(buf[k], sizeof(buf[k]), "%s/%s", dir, name);
	return buf[k];
}

static char *slurp(const char *path)
{
	FILE *f = fopen(path, "r");
	char *buf = calloc(1, 4096);
	assert_non_null(f);
	assert_non_null(buf);
	size_t n = fread(buf, 1, 4095, f);
	buf[n] = 0;
	fclose(f);
	return buf;
}

static void spit(const char *path, const char *text, mode_t mode)
{
	FILE *f = fopen(path, "w");
	assert_non_null(f);
	fputs(text, f);
	fclose(f);
	assert_int_equal(chmod(path, mode), 0);
}

/* Files in the test folder other than the ones named: no temporary file
 * may stay behind. */
static int strays(const char *const *keep, size_t nkeep)
{
	DIR *d = opendir(dir);
	struct dirent *de;
	int n = 0;

	assert_non_null(d);
	while ((de = readdir(d))) {
		bool known = strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0;
		for (size_t i = 0; i < nkeep; i++)
			known |= strcmp(de->d_name, keep[i]) == 0;
		n += !known;
	}
	closedir(d);
	return n;
}

static void write_text(const char *path, unsigned flags, const char *text, int want)
{
	wb_error e;
	wb_atomic_file *f = wb_atomic_file_open(path, flags, &e);

	if (want < 0 && !f) {
		assert_int_equal(-e.code, want);
		return;
	}
	assert_non_null(f);
	fputs(text, wb_atomic_file_stream(f));
	assert_int_equal(wb_atomic_file_commit(f, &e), want);
}

static void test_new_and_replace(void **state)
{
	const char *keep[] = { "a.txt" };
	struct stat st;
	wb_error e;

	(void)state;
	/* A new file has 0666 less the umask, without the process's umask
	 * ever being changed. */
	mode_t old = umask(022);
	write_text(path_of("a.txt"), 0, "one\n", 0);
	assert_int_equal(umask(old), 022);
	assert_int_equal(stat(path_of("a.txt"), &st), 0);
	assert_int_equal(st.st_mode & 07777, 0644);
	char *t = slurp(path_of("a.txt"));
	assert_string_equal(t, "one\n");
	free(t);

	/* Replaced whole, keeping its mode. */
	assert_int_equal(chmod(path_of("a.txt"), 0640), 0);
	write_text(path_of("a.txt"), 0, "two\n", 0);
	assert_int_equal(stat(path_of("a.txt"), &st), 0);
	assert_int_equal(st.st_mode & 07777, 0640);
	t = slurp(path_of("a.txt"));
	assert_string_equal(t, "two\n");
	free(t);
	assert_int_equal(strays(keep, 1), 0);

	/* Until the commit the old file is all there is; abort keeps it. */
	wb_atomic_file *f = wb_atomic_file_open(path_of("a.txt"), 0, &e);
	assert_non_null(f);
	fputs("three\n", wb_atomic_file_stream(f));
	fflush(wb_atomic_file_stream(f));
	assert_string_not_equal(wb_atomic_file_path(f), path_of("a.txt"));
	assert_string_equal(wb_atomic_file_target(f), path_of("a.txt"));
	t = slurp(path_of("a.txt"));
	assert_string_equal(t, "two\n");
	free(t);
	assert_null(wb_atomic_file_abort(f));
	t = slurp(path_of("a.txt"));
	assert_string_equal(t, "two\n");
	free(t);
	assert_int_equal(strays(keep, 1), 0);
	assert_null(wb_atomic_file_abort(NULL));
	unlink(path_of("a.txt"));
}

static void test_noreplace(void **state)
{
	const char *keep[] = { "b.txt" };
	wb_error e;

	(void)state;
	spit(path_of("b.txt"), "mine\n", 0644);
	assert_null(wb_atomic_file_open(path_of("b.txt"), WB_ATOMIC_NOREPLACE, &e));
	assert_int_equal(e.code, EEXIST);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.message, "exists, not overwritten");

	/* One that appears while writing is not replaced either. */
	unlink(path_of("b.txt"));
	wb_atomic_file *f = wb_atomic_file_open(path_of("b.txt"), WB_ATOMIC_NOREPLACE, &e);
	assert_non_null(f);
	fputs("late\n", wb_atomic_file_stream(f));
	spit(path_of("b.txt"), "mine\n", 0644);
	assert_int_equal(wb_atomic_file_commit(f, &e), -EEXIST);
	char *t = slurp(path_of("b.txt"));
	assert_string_equal(t, "mine\n");
	free(t);
	assert_int_equal(strays(keep, 1), 0);
	unlink(path_of("b.txt"));
}

static void test_refused(void **state)
{
	const char *keep[] = { "ro.txt", "sub" };
	wb_error e;

	(void)state;
	spit(path_of("ro.txt"), "keep\n", 0444);
	assert_null(wb_atomic_file_open(path_of("ro.txt"), 0, &e));
	assert_int_equal(e.code, EACCES);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.message, "read-only: not replaced");
	assert_int_equal(mkdir(path_of("sub"), 0755), 0);
	assert_null(wb_atomic_file_open(path_of("sub"), 0, &e));
	assert_int_equal(e.code, EISDIR);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_null(wb_atomic_file_open("", 0, &e));
	assert_int_equal(e.code, EINVAL);
	/* A folder that does not exist: what the system says, about it. */
	assert_null(wb_atomic_file_open(path_of("none/x.txt"), 0, &e));
	assert_int_equal(e.code, ENOENT);
	assert_int_equal(strays(keep, 2), 0);
	chmod(path_of("ro.txt"), 0644);
	unlink(path_of("ro.txt"));
	rmdir(path_of("sub"));
}

static void test_symlinks(void **state)
{
	const char *keep[] = { "target.txt", "link.txt", "dangling.txt", "new.txt" };
	struct stat st;
	char *t;

	(void)state;
	spit(path_of("target.txt"), "old\n", 0600);
	assert_int_equal(symlink("target.txt", path_of("link.txt")), 0);
	write_text(path_of("link.txt"), 0, "through\n", 0);
	/* The link stays a link; its target was replaced. */
	assert_int_equal(lstat(path_of("link.txt"), &st), 0);
	assert_true(S_ISLNK(st.st_mode));
	t = slurp(path_of("target.txt"));
	assert_string_equal(t, "through\n");
	free(t);
	assert_int_equal(stat(path_of("target.txt"), &st), 0);
	assert_int_equal(st.st_mode & 07777, 0600);

	/* A dangling link names a new file, beside the link. */
	assert_int_equal(symlink("new.txt", path_of("dangling.txt")), 0);
	write_text(path_of("dangling.txt"), 0, "born\n", 0);
	t = slurp(path_of("new.txt"));
	assert_string_equal(t, "born\n");
	free(t);
	assert_int_equal(lstat(path_of("dangling.txt"), &st), 0);
	assert_true(S_ISLNK(st.st_mode));
	assert_int_equal(strays(keep, 4), 0);
	for (size_t i = 0; i < 4; i++)
		unlink(path_of(keep[i]));
}

static void test_devices_and_fifos(void **state)
{
	wb_error e;

	(void)state;
	/* Written into, not replaced. */
	write_text("/dev/null", 0, "gone\n", 0);
	struct stat st;
	assert_int_equal(stat("/dev/null", &st), 0);
	assert_true(S_ISCHR(st.st_mode));
	/* A full device fails at the commit, with the system's reason. */
	wb_atomic_file *f = wb_atomic_file_open("/dev/full", 0, &e);
	assert_non_null(f);
	fputs("nowhere\n", wb_atomic_file_stream(f));
	assert_int_equal(wb_atomic_file_commit(f, &e), -ENOSPC);
	assert_int_equal(e.code, ENOSPC);
	assert_string_equal(e.file, "/dev/full");
	assert_int_equal(stat("/dev/full", &st), 0);
	assert_true(S_ISCHR(st.st_mode));

	/* A FIFO gets the bytes. */
	assert_int_equal(mkfifo(path_of("fifo"), 0600), 0);
	pid_t pid = fork();
	assert_true(pid >= 0);
	if (pid == 0) {
		char buf[64] = "";
		int fd = open(path_of("fifo"), O_RDONLY);
		ssize_t n = read(fd, buf, sizeof(buf) - 1);
		_exit(n == 6 && memcmp(buf, "piped\n", 6) == 0 ? 0 : 1);
	}
	write_text(path_of("fifo"), 0, "piped\n", 0);
	int status;
	assert_int_equal(waitpid(pid, &status, 0), pid);
	assert_true(WIFEXITED(status) && WEXITSTATUS(status) == 0);
	assert_int_equal(lstat(path_of("fifo"), &st), 0);
	assert_true(S_ISFIFO(st.st_mode));
	unlink(path_of("fifo"));
}

/* Threads writing files at once each get their own, whole. */
static void *writer(void *p)
{
	long k = (long)(intptr_t)p;
	char name[64], text[64];
	wb_error e;

	snprintf(name, sizeof(name), "%s/t%ld.txt", dir, k);
	snprintf(text, sizeof(text), "thread %ld\n", k);
	for (int i = 0; i < 50; i++) {
		wb_atomic_file *f = wb_atomic_file_open(name, 0, &e);
		if (!f)
			return (void *)1;
		fputs(text, wb_atomic_file_stream(f));
		if (wb_atomic_file_commit(f, &e) < 0)
			return (void *)1;
	}
	return NULL;
}

static void test_threads(void **state)
{
	pthread_t t[4];
	void *r;

	(void)state;
	for (long k = 0; k < 4; k++)
		assert_int_equal(pthread_create(&t[k], NULL, writer, (void *)(intptr_t)k), 0);
	for (long k = 0; k < 4; k++) {
		assert_int_equal(pthread_join(t[k], &r), 0);
		assert_null(r);
	}
	for (long k = 0; k < 4; k++) {
		char name[32], want[32];
		snprintf(name, sizeof(name), "t%ld.txt", k);
		snprintf(want, sizeof(want), "thread %ld\n", k);
		char *got = slurp(path_of(name));
		assert_string_equal(got, want);
		free(got);
		unlink(path_of(name));
	}
	assert_int_equal(strays(NULL, 0), 0);
}

static int setup(void **state)
{
	(void)state;
	return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
	char cmd[512];
	(void)state;
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", dir);
	return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_new_and_replace),   cmocka_unit_test(test_noreplace),
		cmocka_unit_test(test_refused),           cmocka_unit_test(test_symlinks),
		cmocka_unit_test(test_devices_and_fifos), cmocka_unit_test(test_threads),
	};
	return cmocka_run_group_tests(tests, setup, teardown);
}
