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

#include "ingest.h"
#include <havtune/ids.h>

#include "cli.h"
#include "crc32.h"
#include "journal.h"
#include "tunerstate.h"

static const char hav_tstate_magic[8] = {'H', 'A', 'V', 'T', 'S', 'F', '0', '1'};

static void hav_put32(unsigned char *b, uint32_t v)
{
	for (int i = 0; i < 4; i++)
		b[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t hav_get32(const unsigned char *b)
{
	return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

__attribute__((format(printf, 3, 4)))
static void hav_say(char *err, size_t errlen, const char *fmt, ...)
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

static int hav_write_all(int fd, const unsigned char *b, size_t n)
{
	while (n) {
		ssize_t w = write(fd, b, n);
		if (w < 0) {
			if (errno == EINTR)
				continue;
			return -errno;
		}
		b += w;
		n -= (size_t)w;
	}
	return 0;
}

int hav_tstate_write(const char *dir, const char *dev, const void *blob, size_t len, char *err,
		     size_t errlen)
{
	unsigned char buf[HAV_TSTATE_HEADER + HAV_TSTATE_MAX_BLOB + 4];
	char path[512], tmp[530];
	int fd, rc;

	if (!blob || !len || len > HAV_TSTATE_MAX_BLOB ||
	    hav_tstate_path(dir, dev, path, sizeof path) < 0) {
		hav_say(err, errlen, "%s: bad arguments", dev ? dev : "(null)");
		return -EINVAL;
	}
	snprintf(tmp, sizeof tmp, "%s/.tuner-%s.state.tmp", dir, dev);
	memset(buf, 0, HAV_TSTATE_HEADER);
	memcpy(buf, hav_tstate_magic, 8);
	hav_put32(buf + 8, HAV_TSTATE_VERSION);
	hav_put32(buf + 12, (uint32_t)len);
	memcpy(buf + 16, dev, strlen(dev));
	memcpy(buf + HAV_TSTATE_HEADER, blob, len);
	hav_put32(buf + HAV_TSTATE_HEADER + len, hav_crc32(buf, HAV_TSTATE_HEADER + len));
	fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
	if (fd < 0) {
		rc = -errno;
		hav_say(err, errlen, "%s", tmp);
		goto fail_msg;
	}
	rc = hav_write_all(fd, buf, HAV_TSTATE_HEADER + len + 4);
	if (!rc && fsync(fd) < 0)
		rc = -errno;
	if (close(fd) < 0 && !rc)
		rc = -errno;
	if (!rc && rename(tmp, path) < 0)
		rc = -errno;
	if (rc) {
		unlink(tmp);
		goto fail;
	}
	/* the rename itself must survive a power loss */
	if ((fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC)) >= 0) {
		if (fsync(fd) < 0)
			rc = -errno;
		close(fd);
	}
	if (!rc)
		return 0;
fail:
	hav_say(err, errlen, "%s", path);
fail_msg:
	if (err && errlen) {
		size_t k = strlen(err);
		snprintf(err + k, errlen - k, ": %s", strerror(-rc));
	}
	return rc;
}

int hav_tstate_read(const char *dir, const char *dev, void *blob, size_t cap, size_t *len,
		    char *err, size_t errlen)
{
	unsigned char buf[HAV_TSTATE_HEADER + HAV_TSTATE_MAX_BLOB + 4];
	char path[512], id[65];
	struct stat st;
	ssize_t got;
	size_t n = 0;
	int fd;

	if (!blob || !len || hav_tstate_path(dir, dev, path, sizeof path) < 0) {
		hav_say(err, errlen, "%s: bad arguments", dev ? dev : "(null)");
		return -EINVAL;
	}
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		int rc = -errno;
		hav_say(err, errlen, "%s: %s", path, strerror(-rc));
		return rc;
	}
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		hav_say(err, errlen, "%s: not a regular file", path);
		return -EINVAL;
	}
	while (n < sizeof buf && (got = read(fd, buf + n, sizeof buf - n)) > 0)
		n += (size_t)got;
	close(fd);
	if (n < HAV_TSTATE_HEADER + 4) {
		hav_say(err, errlen, "%s: torn: %ld bytes, shorter than the %ld-byte header", path,
			(long)n, (long)HAV_TSTATE_HEADER + 4);
		return -EINVAL;
	}
	if (memcmp(buf, hav_tstate_magic, 8)) {
		hav_say(err, errlen, "%s: bad magic (not a tuner state file)", path);
		return -EINVAL;
	}
	uint32_t ver = hav_get32(buf + 8), bl = hav_get32(buf + 12);
	if (ver != HAV_TSTATE_VERSION) {
		hav_say(err, errlen, "%s: file version %ld (expected %ld)", path, (long)ver,
			(long)HAV_TSTATE_VERSION);
		return -EPROTONOSUPPORT;
	}
	if (bl == 0 || bl > HAV_TSTATE_MAX_BLOB || n != HAV_TSTATE_HEADER + bl + 4) {
		hav_say(err, errlen, "%s: torn: %ld bytes, the header says %ld", path, (long)n,
			(long)HAV_TSTATE_HEADER + (long)bl + 4);
		return -EINVAL;
	}
	if (hav_get32(buf + HAV_TSTATE_HEADER + bl) != hav_crc32(buf, HAV_TSTATE_HEADER + bl)) {
		hav_say(err, errlen, "%s: CRC mismatch (corrupt)", path);
		return -EINVAL;
	}
	memcpy(id, buf + 16, 64);
	id[64] = 0;
	if (strcmp(id, dev)) {
		char q[4 * sizeof id];
		hav_say(err, errlen, "%s: belongs to device \"%s\"", path,
			hav_cli_quote(id, q, sizeof q));
		return -EINVAL;
	}
	if (bl > cap) {
		hav_say(err, errlen, "%s: blob of %ld bytes, room for %ld", path, (long)bl, (long)cap);
		return -EFBIG;
	}
	memcpy(blob, buf + HAV_TSTATE_HEADER, bl);
	*len = bl;
	return 0;
}
