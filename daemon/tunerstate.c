// SPDX-License-Identifier: MIT
// The tuner's learned state files (see tunerstate.h).
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <havtune/ids.h>

#include "crc32.h"
#include "statefile.h"
#include "tunerstate.h"

static const char tstate_magic[8] = {'H', 'A', 'V', 'T', 'S', 'F', '0', '1'};

static void put32(unsigned char *b, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		b[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get32(const unsigned char *b)
{
	return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

__attribute__((format(printf, 3, 4)))
static void say(char *err, size_t errlen, const char *fmt, ...)
{
	va_list ap;

	if (!err || !errlen)
		return;
	va_start(ap, fmt);
	vsnprintf(err, errlen, fmt, ap);
	va_end(ap);
}

int hav_tstate_path(const char *dir, const char *dev, char *out, size_t outlen)
{
	if (!dir || !dev || !out || !hav_device_id_valid(dev))
		return -EINVAL;
	int n = snprintf(out, outlen, "%s/tuner-%s.state", dir, dev);
	return n < 0 || (size_t)n >= outlen ? -ENAMETOOLONG : 0;
}


int hav_tstate_write(const char *dir, const char *dev, const void *blob, size_t len, char *err,
		     size_t errlen)
{
	unsigned char buf[HAV_TSTATE_HEADER + HAV_TSTATE_MAX_BLOB + 4];
	char path[512], tmp[530];
	int fd, rc;

	if (!blob || !len || len > HAV_TSTATE_MAX_BLOB ||
	    hav_tstate_path(dir, dev, path, sizeof path) < 0) {
		say(err, errlen, "%s: bad arguments", dev ? dev : "(null)");
		return -EINVAL;
	}
	snprintf(tmp, sizeof tmp, "%s/.tuner-%s.state.tmp", dir, dev);
	memset(buf, 0, HAV_TSTATE_HEADER);
	memcpy(buf, tstate_magic, 8);
	put32(buf + 8, HAV_TSTATE_VERSION);
	put32(buf + 12, (uint32_t)len);
	memcpy(buf + 16, dev, strlen(dev));
	memcpy(buf + HAV_TSTATE_HEADER, blob, len);
	put32(buf + HAV_TSTATE_HEADER + len, hav_crc32(buf, HAV_TSTATE_HEADER + len));
	/* whatever has the temporary's name (a crash's leftover, a planted FIFO) is replaced */
	fd = hav_statefile_create(tmp, O_WRONLY, 0640, NULL, 0);
	if (fd < 0) {
		rc = fd;
		say(err, errlen, "%s", tmp);
		goto fail_msg;
	}
	rc = hav_statefile_write_all(fd, buf, HAV_TSTATE_HEADER + len + 4);
	if (!rc && fsync(fd) < 0)
		rc = -errno;
	if (close(fd) < 0 && !rc)
		rc = -errno;
	if (!rc && rename(tmp, path) < 0)
		rc = -errno;
	if (rc) {
		unlink(tmp); /* unchecked: the old state stays; a leftover is replaced next time */
		goto fail;
	}
	/* the rename itself must survive a power loss */
	if ((fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) >= 0) {
		if (fsync(fd) < 0)
			rc = -errno;
		close(fd); /* unchecked: a directory opened to be synced */
	}
	if (!rc)
		return 0;
fail:
	say(err, errlen, "%s", path);
fail_msg:
	if (err && errlen) {
		size_t k = strlen(err);
		snprintf(err + k, errlen - k, ": %s", strerror(-rc));
	}
	return rc;
}

int hav_tstate_parse(const void *file, size_t n, const char *dev, void *blob, size_t cap,
		     size_t *len, char *err, size_t errlen)
{
	const unsigned char *buf = file;
	char id[65];

	if (!file || !dev || !blob || !len) {
		say(err, errlen, "bad arguments");
		return -EINVAL;
	}
	if (n < HAV_TSTATE_HEADER + 4) {
		say(err, errlen, "torn: %ld bytes, shorter than the %ld-byte header", (long)n,
		    (long)HAV_TSTATE_HEADER + 4);
		return -EINVAL;
	}
	if (memcmp(buf, tstate_magic, 8)) {
		say(err, errlen, "bad magic (not a tuner state file)");
		return -EINVAL;
	}
	uint32_t ver = get32(buf + 8), bl = get32(buf + 12);
	if (ver != HAV_TSTATE_VERSION) {
		say(err, errlen, "file version %ld (expected %ld)", (long)ver,
		    (long)HAV_TSTATE_VERSION);
		return -EPROTONOSUPPORT;
	}
	if (bl == 0 || bl > HAV_TSTATE_MAX_BLOB || n != HAV_TSTATE_HEADER + bl + 4) {
		say(err, errlen, "torn: %ld bytes, the header says %ld", (long)n,
		    (long)HAV_TSTATE_HEADER + (long)bl + 4);
		return -EINVAL;
	}
	if (get32(buf + HAV_TSTATE_HEADER + bl) != hav_crc32(buf, HAV_TSTATE_HEADER + bl)) {
		say(err, errlen, "CRC mismatch (corrupt)");
		return -EINVAL;
	}
	memcpy(id, buf + 16, 64);
	id[64] = 0;
	if (strcmp(id, dev)) {
		/* the id is shown only when it is one: the file may hold any bytes there */
		say(err, errlen, "belongs to device \"%.63s\"",
		    hav_device_id_valid(id) ? id : "(not a valid id)");
		return -EINVAL;
	}
	if (bl > cap) {
		say(err, errlen, "blob of %ld bytes, room for %ld", (long)bl, (long)cap);
		return -EFBIG;
	}
	memcpy(blob, buf + HAV_TSTATE_HEADER, bl);
	*len = bl;
	return 0;
}

int hav_tstate_read(const char *dir, const char *dev, void *blob, size_t cap, size_t *len,
		    char *err, size_t errlen)
{
	unsigned char buf[HAV_TSTATE_HEADER + HAV_TSTATE_MAX_BLOB + 4];
	char path[512], why[200];
	ssize_t got;
	size_t n = 0;
	int fd, rc;

	if (!blob || !len || hav_tstate_path(dir, dev, path, sizeof path) < 0) {
		say(err, errlen, "%s: bad arguments", dev ? dev : "(null)");
		return -EINVAL;
	}
	/* a FIFO, device, socket, directory or link in its place is refused without blocking */
	fd = hav_statefile_open(path, O_RDONLY, err, errlen);
	if (fd < 0)
		return fd;
	/* the closes below: read only */
	while (n < sizeof buf) {
		got = read(fd, buf + n, sizeof buf - n);
		if (got < 0 && errno == EINTR)
			continue;
		if (got < 0) {
			rc = -errno;
			close(fd);
			say(err, errlen, "%s: %s", path, strerror(-rc));
			return rc;
		}
		if (got == 0)
			break;
		n += (size_t)got;
	}
	close(fd);
	rc = hav_tstate_parse(buf, n, dev, blob, cap, len, why, sizeof why);
	if (rc < 0)
		say(err, errlen, "%s: %s", path, why);
	return rc;
}
