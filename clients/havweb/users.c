// SPDX-License-Identifier: MIT
// havweb's user file ([http] users): one "NAME ROLE HASH" line per user, HASH libsodium's
// crypto_pwhash_str (argon2id); read like a state file (a regular file, never a link followed,
// writable by its owner only), written by `havweb passwd` atomically (temp file, fsync, rename);
// the failed logins by name that make a name wait before its password is checked again.
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <sodium.h>

#include "havweb.h"

const char *web_role_name(int role)
{
	return role == WEB_ROLE_SUPERVISOR ? "supervisor" : role == WEB_ROLE_VIEWER ? "viewer"
										  : "anonymous";
}

/* "viewer" or "supervisor" as its role; 0 for anything else. */
static int role_of(const char *s)
{
	return !strcmp(s, "viewer") ? WEB_ROLE_VIEWER
				    : !strcmp(s, "supervisor") ? WEB_ROLE_SUPERVISOR : 0;
}

int web_user_name_valid(const char *s)
{
	size_t n = strlen(s);

	return n > 0 && n <= WEB_USER_NAME_MAX && hav_device_id_valid(s);
}

/* Open the file as a state file: no link, FIFO or device, and nobody but its owner writes it. */
static FILE *open_checked(const char *path, char *err, size_t errlen)
{
	struct stat st;
	int fd;

	if (lstat(path, &st) < 0) {
		snprintf(err, errlen, "%.200s: %s", path, strerror(errno));
		return NULL;
	}
	if (!S_ISREG(st.st_mode)) {
		snprintf(err, errlen, "%.200s: %s, not a regular file", path,
			 S_ISLNK(st.st_mode) ? "a symbolic link" : S_ISFIFO(st.st_mode) ? "a FIFO"
				 : S_ISDIR(st.st_mode) ? "a directory" : "not a file");
		return NULL;
	}
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
	if (fd < 0) {
		snprintf(err, errlen, "%.200s: %s", path, strerror(errno));
		return NULL;
	}
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		snprintf(err, errlen, "%.200s: not a regular file", path);
		close(fd);
		return NULL;
	}
	if (st.st_mode & (S_IWGRP | S_IWOTH)) {
		snprintf(err, errlen, "%.200s: writable by %s (mode %04o): chmod go-w it", path,
			 st.st_mode & S_IWOTH ? "others" : "its group",
			 (unsigned)(st.st_mode & 07777));
		close(fd);
		return NULL;
	}
	FILE *f = fdopen(fd, "r");
	if (!f) {
		snprintf(err, errlen, "%.200s: %s", path, strerror(errno));
		close(fd);
	}
	return f;
}

/* The hash an unknown name is verified against (made by web_users_load, before any thread). */
static char dummy[crypto_pwhash_STRBYTES];

void web_users_free(web_users *u)
{
	if (!u)
		return;
	sodium_memzero(u->u, u->n * sizeof *u->u);
	free(u->u);
	u->u = NULL;
	u->n = 0;
}

int web_users_load(const char *path, web_users *out, char *err, size_t errlen)
{
	char line[WEB_USER_LINE_MAX + 2];
	int ln = 0, rc = 0;
	FILE *f;

	out->u = NULL;
	out->n = 0;
	if (!*dummy && crypto_pwhash_str(dummy, "-", 1, crypto_pwhash_OPSLIMIT_INTERACTIVE,
					 crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0) {
		snprintf(err, errlen, "%.200s: no memory to hash", path);
		return -EINVAL;
	}
	if (!(f = open_checked(path, err, errlen)))
		return -EINVAL;
	while (fgets(line, sizeof line, f)) {
		char name[WEB_USER_LINE_MAX + 2], role[WEB_USER_LINE_MAX + 2],
			hash[WEB_USER_LINE_MAX + 2], extra[2];
		size_t len = strlen(line);
		ln++;
		if (len && line[len - 1] == '\n')
			line[--len] = 0;
		else if (!feof(f)) {
			snprintf(err, errlen, "%.200s:%d: line longer than %d characters", path, ln,
				 WEB_USER_LINE_MAX);
			goto bad;
		}
		const char *p = line + strspn(line, " \t");
		if (!*p || *p == '#')
			continue;
		if (sscanf(p, "%s %s %s %1s", name, role, hash, extra) != 3) {
			snprintf(err, errlen, "%.200s:%d: expected NAME ROLE HASH", path, ln);
			goto bad;
		}
		if (!web_user_name_valid(name)) {
			snprintf(err, errlen, "%.200s:%d: name: not 1..%d of [A-Za-z0-9._-]", path,
				 ln, WEB_USER_NAME_MAX);
			goto bad;
		}
		if (!role_of(role)) {
			snprintf(err, errlen, "%.200s:%d: role: \"%.20s\" is neither viewer nor "
				 "supervisor", path, ln, role);
			goto bad;
		}
		if (strncmp(hash, "$argon2id$", 10) || strlen(hash) >= crypto_pwhash_STRBYTES) {
			snprintf(err, errlen, "%.200s:%d: hash: not an argon2id crypto_pwhash_str "
				 "string (havweb passwd writes one)", path, ln);
			goto bad;
		}
		for (size_t i = 0; i < out->n; i++)
			if (!strcmp(out->u[i].name, name)) {
				snprintf(err, errlen, "%.200s:%d: name: %s is listed twice", path,
					 ln, name);
				goto bad;
			}
		if (out->n >= WEB_USERS_MAX) {
			snprintf(err, errlen, "%.200s:%d: more than %d users", path, ln,
				 WEB_USERS_MAX);
			goto bad;
		}
		web_user *nu = realloc(out->u, (out->n + 1) * sizeof *out->u);
		if (!nu) {
			snprintf(err, errlen, "%.200s: no memory", path);
			goto bad;
		}
		out->u = nu;
		web_user *w = &out->u[out->n++];
		memset(w, 0, sizeof *w);
		/* both lengths checked above (the name's rule, the hash's bound): copied whole,
		 * with memcpy so that no compiler reads a possible truncation into them */
		size_t nl = strlen(name), hl = strlen(hash);
		if (nl >= sizeof w->name || hl >= sizeof w->hash) {
			snprintf(err, errlen, "%.200s:%d: name or hash too long", path, ln);
			goto bad;
		}
		memcpy(w->name, name, nl + 1);
		memcpy(w->hash, hash, hl + 1);
		w->role = role_of(role);
	}
	if (ferror(f)) {
		snprintf(err, errlen, "%.200s: read error", path);
		goto bad;
	}
	fclose(f);
	return 0;
bad:
	rc = -EINVAL;
	fclose(f);
	web_users_free(out);
	return rc;
}

/* One password verification at a time: each takes argon2id's interactive memory (64 MiB),
 * and a connection per login attempt must not multiply it (64 connections: 4 GiB). Logins
 * wait their turn; the failed ones already wait a second. */
static pthread_mutex_t verify_lock = PTHREAD_MUTEX_INITIALIZER;

static int verify_one(const char *hash, const char *password)
{
	int ok;

	pthread_mutex_lock(&verify_lock);
	ok = crypto_pwhash_str_verify(hash, password, strlen(password)) == 0;
	pthread_mutex_unlock(&verify_lock);
	return ok;
}

int web_users_check(const web_users *u, const char *name, const char *password)
{
	const web_user *w = NULL;

	for (size_t i = 0; i < u->n; i++)
		if (!strcmp(u->u[i].name, name))
			w = &u->u[i];
	if (!w) {
		/* an unknown name costs a verification too: the time does not tell it apart */
		if (*dummy)
			(void)verify_one(dummy, password);
		return 0;
	}
	if (!verify_one(w->hash, password))
		return 0;
	return w->role;
}

int web_users_passwd(const char *path, const char *name, const char *role, const char *password,
		     char *err, size_t errlen)
{
	web_users u = {NULL, 0};
	char hash[crypto_pwhash_STRBYTES], tmp[PATH_MAX + 8];
	struct stat st;
	int fd, r = role_of(role);
	FILE *f;

	if (!web_user_name_valid(name)) {
		snprintf(err, errlen, "NAME: not 1..%d of [A-Za-z0-9._-]", WEB_USER_NAME_MAX);
		return -EINVAL;
	}
	if (!r) {
		snprintf(err, errlen, "ROLE: \"%.20s\" is neither viewer nor supervisor", role);
		return -EINVAL;
	}
	if (!*password || strlen(password) > WEB_PASSWORD_MAX) {
		snprintf(err, errlen, "password: expected 1..%d characters on standard input",
			 WEB_PASSWORD_MAX);
		return -EINVAL;
	}
	if (lstat(path, &st) == 0 || errno != ENOENT) {
		if (web_users_load(path, &u, err, errlen) < 0)
			return -EINVAL;
	}
	if (crypto_pwhash_str(hash, password, strlen(password), crypto_pwhash_OPSLIMIT_INTERACTIVE,
			      crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0) {
		snprintf(err, errlen, "no memory to hash the password");
		web_users_free(&u);
		return -ENOMEM;
	}
	if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) {
		snprintf(err, errlen, "%.200s: path too long", path);
		web_users_free(&u);
		return -EINVAL;
	}
	(void)unlink(tmp); /* one left by a crash, or planted */
	fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
	if (fd < 0 || !(f = fdopen(fd, "w"))) {
		snprintf(err, errlen, "%.200s: %s", tmp, strerror(errno));
		if (fd >= 0)
			close(fd);
		web_users_free(&u);
		return -EIO;
	}
	int replaced = 0;
	for (size_t i = 0; i < u.n; i++) {
		if (!strcmp(u.u[i].name, name)) {
			fprintf(f, "%s %s %s\n", name, role, hash);
			replaced = 1;
		} else {
			fprintf(f, "%s %s %s\n", u.u[i].name, web_role_name(u.u[i].role),
				u.u[i].hash);
		}
	}
	if (!replaced)
		fprintf(f, "%s %s %s\n", name, role, hash);
	web_users_free(&u);
	if (fflush(f) != 0 || fsync(fileno(f)) != 0) {
		snprintf(err, errlen, "%.200s: %s", tmp, strerror(errno));
		fclose(f);
		unlink(tmp);
		return -EIO;
	}
	if (fclose(f) != 0 || rename(tmp, path) != 0) {
		snprintf(err, errlen, "%.200s: %s", path, strerror(errno));
		unlink(tmp);
		return -EIO;
	}
	/* the rename itself durable: the folder synced */
	char dir[PATH_MAX];
	snprintf(dir, sizeof dir, "%s", path);
	char *sl = strrchr(dir, '/');
	if (sl)
		*(sl == dir ? sl + 1 : sl) = 0;
	else
		snprintf(dir, sizeof dir, ".");
	int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (dfd >= 0) {
		(void)fsync(dfd);
		close(dfd);
	}
	return replaced;
}

/* ---- Failed logins by name */

struct web_logins {
	pthread_mutex_t mu;
	struct login_fails {
		char name[WEB_USER_NAME_MAX + 2]; /* a valid name (web_user_name_valid), "" free */
		unsigned char client[WEB_CLIENT_KEY_SIZE]; /* who failed it first */
		int fails;                        /* in a row */
		int busy;                         /* a request checks its password now */
		double until;                     /* no password checked before (the caller's clock) */
	} e[WEB_LOGIN_NAMES];
};

web_logins *web_logins_create(void)
{
	web_logins *l = calloc(1, sizeof *l);

	if (l)
		pthread_mutex_init(&l->mu, NULL);
	return l;
}

void web_logins_destroy(web_logins *l)
{
	if (!l)
		return;
	pthread_mutex_destroy(&l->mu);
	free(l);
}

/* Whether two clients are of one network: an IPv4 /24, an IPv6 /48 (a site's allocation,
 * which holds 65536 /64s: a review filled the table from one /58). */
static int same_network(const unsigned char *a, const unsigned char *b)
{
	return a[0] == b[0] && !memcmp(a + 1, b + 1, a[0] == 6 ? 6 : 3);
}

/* The name's entry or a new one (>= 0), or WEB_LOGIN_CLIENT_FULL / WEB_LOGIN_TABLE_FULL with
 * *wait the seconds until one of the entries in the way is forgotten. A live entry (claimed,
 * or within WEB_LOGIN_FORGET_S after its wait) is never taken for another name: the table's,
 * each client's and each network's limits bound what an attacker can push in, where any rule
 * of eviction let a name be pushed out (a review: with 1023 names failing twice, alternating
 * the victim and one more name evicted each by the other, and the victim was guessed without
 * a wait). Under mu. */
static int login_entry(web_logins *l, const char *name, const unsigned char *client,
		       double now, double *wait)
{
	int k = -1, mine = 0, near = 0;
	double soonest_all = INFINITY, soonest_mine = INFINITY, soonest_near = INFINITY;

	for (int i = 0; i < WEB_LOGIN_NAMES; i++) {
		struct login_fails *x = &l->e[i];
		if (x->name[0] && !x->busy && x->until + WEB_LOGIN_FORGET_S < now)
			memset(x, 0, sizeof *x); /* forgotten */
		if (x->name[0] && !strcmp(x->name, name))
			return i;
		if (!x->name[0]) {
			if (k < 0)
				k = i;
			continue;
		}
		double end = x->busy ? now + 1 : x->until + WEB_LOGIN_FORGET_S;
		soonest_all = fmin(soonest_all, end);
		if (same_network(x->client, client)) {
			near++;
			soonest_near = fmin(soonest_near, end);
			if (!memcmp(x->client, client, WEB_CLIENT_KEY_SIZE)) {
				mine++;
				soonest_mine = fmin(soonest_mine, end);
			}
		}
	}
	if (mine >= WEB_LOGIN_PER_CLIENT) {
		*wait = soonest_mine - now;
		return WEB_LOGIN_CLIENT_FULL;
	}
	if (near >= WEB_LOGIN_PER_NETWORK) {
		*wait = soonest_near - now;
		return WEB_LOGIN_CLIENT_FULL;
	}
	if (k < 0) {
		*wait = soonest_all - now;
		return WEB_LOGIN_TABLE_FULL;
	}
	snprintf(l->e[k].name, sizeof l->e[k].name, "%s", name);
	memcpy(l->e[k].client, client, WEB_CLIENT_KEY_SIZE);
	return k;
}

int web_logins_begin(web_logins *l, const char *name, const unsigned char *client, double now,
		     double *wait)
{
	pthread_mutex_lock(&l->mu);
	int k = login_entry(l, name, client, now, wait);
	if (k >= 0) {
		*wait = l->e[k].busy ? 1 : l->e[k].until - now;
		if (*wait <= 0)
			l->e[k].busy = 1;
		else
			k = WEB_LOGIN_WAIT;
	}
	pthread_mutex_unlock(&l->mu);
	return k;
}

void web_logins_end(web_logins *l, int claim, int ok, double now)
{
	if (claim < 0 || claim >= WEB_LOGIN_NAMES)
		return;
	pthread_mutex_lock(&l->mu);
	struct login_fails *e = &l->e[claim];
	if (ok) {
		memset(e, 0, sizeof *e);
	} else {
		e->busy = 0;
		e->until = now + fmin(ldexp(1.0, e->fails), WEB_LOGIN_MAX_WAIT_S);
		e->fails++;
	}
	pthread_mutex_unlock(&l->mu);
}
