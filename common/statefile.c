// SPDX-License-Identifier: MIT
// State files opened without following links or blocking (see statefile.h).
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "statefile.h"

int hav_statefile_write_all(int fd, const void *p, size_t n)
{
	const char *c = p;

	while (n) {
		ssize_t w = write(fd, c, n);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		c += w;
		n -= (size_t)w;
	}
	return 0;
}

const char *hav_statefile_kind(mode_t mode)
{
	if (S_ISREG(mode))
		return "a regular file";
	if (S_ISDIR(mode))
		return "a directory";
	if (S_ISLNK(mode))
		return "a symbolic link";
	if (S_ISFIFO(mode))
		return "a FIFO";
	if (S_ISSOCK(mode))
		return "a socket";
	if (S_ISCHR(mode))
		return "a character device";
	if (S_ISBLK(mode))
		return "a block device";
	return "of an unknown file type";
}

static int statefile_say(char *err, size_t errlen, const char *path, int rc, const char *what)
{
	if (err && errlen) {
		if (what)
			snprintf(err, errlen, "%s: %s, not a regular file", path, what);
		else
			snprintf(err, errlen, "%s: %s", path, strerror(-rc));
	}
	return rc;
}

/* A regular file opened (follow: through a symbolic link to one, as a configuration file is
 * opened; else a link is refused, as a state file is). */
static int open_regular(const char *path, int flags, int follow, char *err, size_t errlen)
{
	struct stat st;
	int fd, fl;

	if (!path || (flags & O_CREAT))
		return statefile_say(err, errlen, path ? path : "(null)", -EINVAL, NULL);
	/* (l)stat first: a device or a FIFO is refused before open(2) could block or act on it */
	if ((follow ? stat(path, &st) : lstat(path, &st)) < 0)
		return statefile_say(err, errlen, path, -errno, NULL);
	if (!S_ISREG(st.st_mode))
		return statefile_say(err, errlen, path, -EINVAL, hav_statefile_kind(st.st_mode));
	fd = open(path, flags | (follow ? 0 : O_NOFOLLOW) | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
	if (fd < 0) {
		int rc = -errno;
		/* swapped for a link or a socket between the lstat and the open */
		if (rc == -ELOOP)
			return statefile_say(err, errlen, path, -EINVAL, "a symbolic link");
		if (rc == -ENXIO)
			return statefile_say(err, errlen, path, -EINVAL, "a socket or a device");
		return statefile_say(err, errlen, path, rc, NULL);
	}
	/* the closes below: a file refused before anything was read from it */
	if (fstat(fd, &st) < 0) {
		int rc = -errno;
		close(fd);
		return statefile_say(err, errlen, path, rc, NULL);
	}
	if (!S_ISREG(st.st_mode)) {
		close(fd);
		return statefile_say(err, errlen, path, -EINVAL, hav_statefile_kind(st.st_mode));
	}
	fl = fcntl(fd, F_GETFL);
	if (fl < 0 || fcntl(fd, F_SETFL, fl & ~O_NONBLOCK) < 0) {
		int rc = -errno;
		close(fd);
		return statefile_say(err, errlen, path, rc, NULL);
	}
	return fd;
}

int hav_statefile_open(const char *path, int flags, char *err, size_t errlen)
{
	return open_regular(path, flags, 0, err, errlen);
}

int hav_conffile_open(const char *path, char *err, size_t errlen)
{
	return open_regular(path, O_RDONLY, 1, err, errlen);
}

int hav_statefile_create(const char *path, int flags, mode_t mode, char *err, size_t errlen)
{
	int fd;

	if (!path || (flags & O_CREAT))
		return statefile_say(err, errlen, path ? path : "(null)", -EINVAL, NULL);
	/* unchecked: ENOENT is the usual case, and any other failure (a directory of that name)
	 * shows up as the EEXIST of the exclusive create below, which names the path */
	(void)unlink(path);
	fd = open(path, flags | O_CREAT | O_EXCL | O_NOFOLLOW | O_NOCTTY | O_CLOEXEC, mode);
	if (fd < 0)
		return statefile_say(err, errlen, path, -errno, NULL);
	return fd;
}
