// SPDX-License-Identifier: MIT
// Opening the files of havd's state and runtime directories, and the programs' configuration
// files: regular files only, never a FIFO or a device waited on (state files: never a link
// followed either).
#ifndef HAV_STATEFILE_H
#define HAV_STATEFILE_H

/*
 * Whoever can write the state directory can plant a FIFO (an open(2) that blocks until a writer
 * comes), a device, a socket, a directory or a symbolic link (to a file havd must not read or
 * truncate) under a name havd uses. Every state file is therefore opened through these two:
 * an existing file is checked with lstat(2) before it is opened (a device is never opened at
 * all), opened with O_NOFOLLOW | O_NONBLOCK and checked again with fstat(2) on the descriptor;
 * a file to be renamed over a state file is created with O_CREAT | O_EXCL | O_NOFOLLOW after
 * whatever had its name is removed.
 */

#include <stddef.h>
#include <sys/types.h>

/**
 * Open an existing state file, refusing anything but a regular file.
 * @param path   the file
 * @param flags  O_RDONLY, O_WRONLY or O_RDWR, optionally | O_APPEND (no O_CREAT)
 * @param err    one-line reason on failure, naming the path: "PATH: a FIFO, not a regular file"
 * @return a descriptor (O_CLOEXEC, in blocking mode); -ENOENT when there is no such file;
 *         -EINVAL when it is not a regular file (or flags hold O_CREAT); -errno of the failing
 *         call otherwise (-EACCES, -EIO, -ENOTDIR, ...)
 */
int hav_statefile_open(const char *path, int flags, char *err, size_t errlen);

/**
 * Create the temporary file that will be renamed over a state file: a file of that name left
 * by a crash, or planted there, is unlinked first; the new one is made with O_EXCL | O_NOFOLLOW.
 * @param flags  O_WRONLY or O_RDWR, optionally | O_APPEND
 * @param mode   permissions of the new file
 * @param err    one-line reason on failure, naming the path
 * @return a descriptor (O_CLOEXEC) or -errno of the failing call
 */
int hav_statefile_create(const char *path, int flags, mode_t mode, char *err, size_t errlen);

/**
 * Write all of n bytes (a short write is continued, EINTR retried).
 * @return 0 or -errno of the failing write
 */
int hav_statefile_write_all(int fd, const void *p, size_t n);

/**
 * Open a configuration file to read: a regular file, or a symbolic link to one (configuration
 * under /etc is often a link, made by an administrator or a configuration tool: followed, not
 * refused as a state file's would be). A directory (read as an empty file it was "configuration
 * ok"), a FIFO (whose open(2) blocked a start, or a reload on SIGHUP), a socket or a device is
 * refused before it is opened, and again on the descriptor (a swap between the two).
 * @param err  one-line reason on failure, naming the path: "PATH: a FIFO, not a regular file"
 * @return a descriptor (O_RDONLY | O_CLOEXEC, in blocking mode); -ENOENT; -EINVAL when it is no
 *         regular file; -errno of the failing call otherwise
 */
int hav_conffile_open(const char *path, char *err, size_t errlen);

/** The kind of a file in words for a message ("a FIFO", "a directory", "a symbolic link"...). */
const char *hav_statefile_kind(mode_t mode);

#endif
