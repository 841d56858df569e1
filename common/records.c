// SPDX-License-Identifier: MIT
// havfleet's exposure record store on SQLite, sealed with SHA-256 and Ed25519 (records.h).
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <openssl/evp.h>
#include <openssl/pem.h>
#include <sqlite3.h>

#include <havtune/ids.h>
#include <havtune/shm_abi.h>

#include "day.h"
#include "exposure.h"
#include "cli.h"
#include "records.h"
#include "statefile.h"

#ifndef HAV_RECORDS_PENDING_MAX
#define HAV_RECORDS_PENDING_MAX 50000
#endif
/* partials buffered before the buffer is compacted to the latest of each key (then, when
 * every one is a different key, refused) */
#define PENDING_MAX HAV_RECORDS_PENDING_MAX
#define KEY_FILE_MAX 65536
#define SEAL_LEN 32
#define SIG_LEN 64

struct dirty {
	char op[64], day[32];
};

/* A refused partial's DAY/OPERATOR/DEVICE, as hav_records_*_refused give it */
#define LAST_KEY_SIZE 160

struct hav_records {
	sqlite3 *db;
	char path[512];
	int version;
	int was_empty;          /* an existing empty file made into a store at this open */
	EVP_PKEY *key;
	hav_records_partial *pend;
	size_t n_pend, cap_pend;
	struct dirty *dirty;
	size_t n_dirty, cap_dirty;
	size_t closed;          /* partials dropped at a flush: their day is closed (a prune moved
				 * its rows: closed_day) */
	char closed_last[LAST_KEY_SIZE]; /* the last of them, DAY/OPERATOR/DEVICE */
	size_t lower;           /* partials dropped at a flush: below the row they would replace */
	char lower_last[LAST_KEY_SIZE];  /* the last of them, DAY/OPERATOR/DEVICE */
	sqlite3_stmt *enc_st[2]; /* encode_row's query of each table, prepared at its first use */
	int copy;                /* an older store read into memory (migrate_copy): a snapshot */
};

/* The sealed columns of each table, in the order of the canonical encoding (records.md). */
#define DEV_COLS "day, operator_id, device_id, amendment, daemon_id, trigger, ahw_x, ahw_y, " \
	"ahw_z, ahv, trigger_s, a8, points, excluded_s, idle_s, flags_seen, flag_s, "         \
	"declared_ahv, declared_a8, ratio, calib_time_s, calib_deviation_pct"
#define DEV_NCOLS 22
#define DEV_CONTENT 4   /* columns from daemon_id on: what a partial sets */
#define DEV_TRIGGER_S 10 /* trigger_s's place in DEV_COLS */
#define DEV_A8 11        /* a8's */
/* Schema 3 (migration 2 -> 3) added these after sig: the row's canonical encoding version
 * (DEV_ENC1: the 22 columns above, what every row sealed before schema 3 has; DEV_ENC2: those,
 * then these 8), the tool and the instrument chain, the time per absorber mode. */
#define DEV_COLS3 "encoding, tool_model, sensor_model, sensitivity_x, sensitivity_y, " \
	"sensitivity_z, mounting, mode_s"
#define DEV_NCOLS3 8
#define DEV_ALL DEV_COLS ", " DEV_COLS3
#define DEV_NALL (DEV_NCOLS + DEV_NCOLS3)
#define DEV_ENC DEV_NCOLS   /* the encoding column's place in DEV_ALL */
#define DEV_ENC1 1
#define DEV_ENC2 2
#define OP_COLS "day, operator_id, amendment, a8, points, status, tools"
#define OP_NCOLS 7
#define OP_CONTENT 3
/* The last day a closed_day row of checkpoint c can close: a checkpoint of version 4 on, the
 * (UTC) day it was made (a prune's --before is at most the local today); the one interval the
 * migration to version 4 gave a checkpoint before it, the day after that migration (it ends
 * the day before the earliest day left, which may be a local tomorrow); neither past tomorrow
 * (`made` and `migrated` are not signed). verify_checkpoints refuses a day past it, a flush
 * honours none: a forged checkpoint closing 1970..9999 silenced all recording (an audit) */
#define CLOSED_BOUND(c)                                                                   \
	"CASE WHEN " c ".digest >= 2 THEN min(substr(" c ".made, 1, 10), date('now', "    \
	"'+1 day')) ELSE (SELECT min(date(substr(migrated, 1, 10), '+1 day'), date('now', " \
	"'+1 day')) FROM schema WHERE version = 4) END"
/* A person's day's tools: each tool's latest amendment, in device order (person_day) */
#define TOOLS_OF_DAY                                                                    \
	"SELECT a8, points FROM device_day d WHERE day = ?1 AND operator_id = ?2 AND "  \
	"amendment = (SELECT max(amendment) FROM device_day e WHERE e.day = d.day AND " \
	"e.operator_id = d.operator_id AND e.device_id = d.device_id) ORDER BY device_id"

static int say(char *err, size_t errlen, int rc, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
static int say(char *err, size_t errlen, int rc, const char *fmt, ...)
{
	va_list ap;

	if (err && errlen) {
		va_start(ap, fmt);
		vsnprintf(err, errlen, fmt, ap);
		va_end(ap);
	}
	return rc;
}

/* A string from the file, for a message: anything but an id's characters escaped. */
static void esc(char *out, size_t cap, const unsigned char *s)
{
	size_t o = 0;

	for (; s && *s && o + 5 < cap; s++) {
		if ((*s >= 'a' && *s <= 'z') || (*s >= 'A' && *s <= 'Z') || (*s >= '0' && *s <= '9') ||
		    *s == '.' || *s == '_' || *s == '-')
			out[o++] = (char)*s;
		else
			o += (size_t)snprintf(out + o, cap - o, "\\x%02x", *s);
	}
	out[o] = 0;
}

/* SQLite's text about a file (it may quote the file's bytes): one printable line. */
static void esc_msg(char *out, size_t cap, const unsigned char *s)
{
	size_t o = 0;

	for (; s && *s && o + 5 < cap; s++) {
		if (*s == '\n')
			o += (size_t)snprintf(out + o, cap - o, "; ");
		else if (*s >= 0x20 && *s < 0x7f && *s != '\\')
			out[o++] = (char)*s;
		else
			o += (size_t)snprintf(out + o, cap - o, "\\x%02x", *s);
	}
	out[o] = 0;
}

/* SQLite's last message on r's connection, escaped (the store is used from one thread) */
static const char *emsg(sqlite3 *db)
{
	static char buf[400];

	esc_msg(buf, sizeof buf, (const unsigned char *)(db ? sqlite3_errmsg(db) : "no memory"));
	return buf;
}

static int sqlite_rc(int rc)
{
	switch (rc & 0xff) {
	case SQLITE_OK:
	case SQLITE_DONE:
	case SQLITE_ROW: return 0;
	case SQLITE_FULL: return -ENOSPC;
	case SQLITE_BUSY:
	case SQLITE_LOCKED: return -EBUSY;
	case SQLITE_NOMEM: return -ENOMEM;
	case SQLITE_NOTADB: return -EINVAL;
	default: return -EIO;
	}
}

/* --- days --- */

void hav_records_seal_hex(const uint8_t seal[SEAL_LEN], char out[HAV_RECORDS_SEAL_HEX])
{
	static const char digit[] = "0123456789abcdef";

	for (int i = 0; i < SEAL_LEN; i++) {
		out[2 * i] = digit[seal[i] >> 4];
		out[2 * i + 1] = digit[seal[i] & 15];
	}
	out[2 * SEAL_LEN] = 0;
}

int hav_records_day_valid(const char *s)
{
	time_t t;

	return hav_day_parse(s, &t) == 0;
}

/* --- hostile files --- */

/* 0: no such file; 1: a regular file; -EINVAL: something else (err names it). */
static int regular_or_absent(const char *path, char *err, size_t errlen)
{
	struct stat st;

	if (lstat(path, &st) < 0)
		return errno == ENOENT ? 0 : say(err, errlen, -errno, "%s: %s", path, strerror(errno));
	if (!S_ISREG(st.st_mode))
		return say(err, errlen, -EINVAL, "%s: %s, not a regular file", path,
			   hav_statefile_kind(st.st_mode));
	return 1;
}

/* A small regular file read whole (never through a link, never a FIFO waited on). */
static int read_small(const char *path, char **out, size_t *len, char *err, size_t errlen)
{
	struct stat st;
	char *buf;
	ssize_t n;
	size_t got = 0;
	int fd, rc = regular_or_absent(path, err, errlen);

	if (rc == 0)
		return say(err, errlen, -ENOENT, "%s: no such file", path);
	if (rc < 0)
		return rc;
	fd = open(path, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
	if (fd < 0)
		return say(err, errlen, errno == ELOOP ? -EINVAL : -errno, "%s: %s", path,
			   errno == ELOOP ? "a symbolic link, not a regular file" : strerror(errno));
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode) || st.st_size > KEY_FILE_MAX) {
		close(fd);
		return say(err, errlen, -EINVAL, "%s: not a regular file of at most %d bytes", path,
			   KEY_FILE_MAX);
	}
	buf = malloc((size_t)st.st_size + 1);
	if (!buf) {
		close(fd);
		return say(err, errlen, -ENOMEM, "%s: out of memory", path);
	}
	while (got < (size_t)st.st_size && (n = read(fd, buf + got, (size_t)st.st_size - got)) > 0)
		got += (size_t)n;
	close(fd);
	buf[got] = 0;
	*out = buf;
	*len = got;
	return 0;
}

static EVP_PKEY *load_key(const char *path, int private_key, char *err, size_t errlen)
{
	char *pem = NULL;
	size_t len = 0;
	EVP_PKEY *k;
	BIO *b;

	if (read_small(path, &pem, &len, err, errlen) < 0)
		return NULL;
	b = BIO_new_mem_buf(pem, (int)len);
	k = !b ? NULL : private_key ? PEM_read_bio_PrivateKey(b, NULL, NULL, NULL)
				     : PEM_read_bio_PUBKEY(b, NULL, NULL, NULL);
	BIO_free(b);
	free(pem);
	if (!k) {
		say(err, errlen, -EINVAL, "%s: not a PEM %s key", path,
		    private_key ? "private (PKCS#8)" : "public");
		return NULL;
	}
	if (EVP_PKEY_id(k) != EVP_PKEY_ED25519) {
		EVP_PKEY_free(k);
		say(err, errlen, -EINVAL, "%s: not an Ed25519 key", path);
		return NULL;
	}
	return k;
}

/* --- schema and migrations --- */

static int exec(sqlite3 *db, const char *sql)
{
	return sqlite_rc(sqlite3_exec(db, sql, NULL, NULL, NULL));
}

/* Version 0 (an empty file) -> 1: the first schema (docs/records.md). */
static int migrate_0_1(sqlite3 *db)
{
	static const char sql[] =
		"CREATE TABLE schema (version INTEGER NOT NULL, migrated TEXT NOT NULL);"
		"CREATE TABLE device_day ("
		" id INTEGER PRIMARY KEY,"
		" day TEXT NOT NULL, operator_id TEXT NOT NULL, device_id TEXT NOT NULL,"
		" amendment INTEGER NOT NULL,"
		" daemon_id TEXT NOT NULL, trigger TEXT NOT NULL,"
		" ahw_x REAL, ahw_y REAL, ahw_z REAL, ahv REAL, trigger_s REAL, a8 REAL,"
		" points REAL, excluded_s REAL, idle_s REAL, flags_seen INTEGER, flag_s BLOB,"
		" declared_ahv REAL, declared_a8 REAL, ratio REAL,"
		" calib_time_s INTEGER, calib_deviation_pct REAL,"
		" seal_seq INTEGER UNIQUE, seal BLOB, sig BLOB,"
		" UNIQUE (day, operator_id, device_id, amendment));"
		"CREATE TABLE operator_day ("
		" id INTEGER PRIMARY KEY,"
		" day TEXT NOT NULL, operator_id TEXT NOT NULL, amendment INTEGER NOT NULL,"
		" a8 REAL, points REAL, status TEXT NOT NULL, tools INTEGER NOT NULL,"
		" seal_seq INTEGER UNIQUE, seal BLOB, sig BLOB,"
		" UNIQUE (day, operator_id, amendment));"
		"CREATE INDEX device_day_device ON device_day (device_id, day);";
	return exec(db, sql);
}

/* Version 2: retention. The chain of a store may start after a seal whose rows were pruned
 * (exported to another store first): each prune leaves its checkpoint, the last pruned row's
 * seal number, seal and signature, and the name of the export that holds the rows. */
static int migrate_1_2(sqlite3 *db)
{
	return exec(db, "CREATE TABLE checkpoint (seal_seq INTEGER NOT NULL UNIQUE,"
		    " seal BLOB NOT NULL, sig BLOB, export TEXT NOT NULL, made TEXT NOT NULL);");
}

/* Version 3: the tool's model, the handle sensor (model, sensitivity per axis, mounting) and
 * the trigger time per absorber mode, and each row's canonical encoding version. The rows
 * already there get encoding 1 (the column's default: no row is rewritten), so a sealed row
 * keeps the bytes its seal was made of; a live row is sealed later, with encoding 2, which
 * covers the new columns (NULL in it: not recorded). */
static int migrate_2_3(sqlite3 *db)
{
	return exec(db, "ALTER TABLE device_day ADD COLUMN encoding INTEGER NOT NULL DEFAULT 1;"
		    "ALTER TABLE device_day ADD COLUMN tool_model TEXT;"
		    "ALTER TABLE device_day ADD COLUMN sensor_model TEXT;"
		    "ALTER TABLE device_day ADD COLUMN sensitivity_x REAL;"
		    "ALTER TABLE device_day ADD COLUMN sensitivity_y REAL;"
		    "ALTER TABLE device_day ADD COLUMN sensitivity_z REAL;"
		    "ALTER TABLE device_day ADD COLUMN mounting TEXT;"
		    "ALTER TABLE device_day ADD COLUMN mode_s BLOB;"
		    "UPDATE device_day SET encoding = 2 WHERE seal_seq IS NULL;");
}

/* Version 4: closed days. A prune moves the sealed prefix of the chain to an export; a late
 * partial of a day whose rows went must not make a new row of it here (a second amendment 0 of a
 * day the export holds, and the person's day recomputed from that one tool), so the store keeps
 * the days each prune moved (`closed_day`, one row a day, signed with the checkpoint: its digest
 * 2 covers them) and a flush refuses partials of those days; a day whose rows all stayed (live,
 * or a later amendment) is not closed. A checkpoint made before version 4 did not keep its
 * days: the latest one gets, unsigned (its `digest` stays 1), the interval of the days before the
 * earliest day still in the store (every day it moved is among them; a day of no rows there is
 * closed too), or none when the store holds no row. */
static int migrate_3_4(sqlite3 *db)
{
	return exec(db, "ALTER TABLE checkpoint ADD COLUMN digest INTEGER NOT NULL DEFAULT 1;"
		    "CREATE TABLE closed_day (seal_seq INTEGER NOT NULL, from_day TEXT NOT NULL,"
		    " to_day TEXT NOT NULL);"
		    "INSERT INTO closed_day SELECT c.seal_seq, '1970-01-01', date(m.d, '-1 day') "
		    "FROM (SELECT max(seal_seq) AS seal_seq FROM checkpoint) AS c, (SELECT min(day) "
		    "AS d FROM (SELECT day FROM device_day UNION ALL SELECT day FROM operator_day)) "
		    "AS m WHERE c.seal_seq IS NOT NULL AND m.d IS NOT NULL;");
}

/* migrations[n] takes a store from version n to n + 1 */
static int (*const migrations[])(sqlite3 *) = {migrate_0_1, migrate_1_2, migrate_2_3,
					       migrate_3_4};
_Static_assert(sizeof migrations / sizeof *migrations == HAV_RECORDS_SCHEMA,
	       "one migration per schema version");

static int migrate(hav_records *r, char *err, size_t errlen)
{
	char sql[160], date[HAV_UTC_SIZE];
	int rc;

	hav_utc_string((int64_t)time(NULL), date, sizeof date);
	while (r->version < HAV_RECORDS_SCHEMA) {
		if ((rc = exec(r->db, "BEGIN IMMEDIATE")) < 0)
			return say(err, errlen, rc, "%s: cannot migrate: %s", r->path,
				   emsg(r->db));
		rc = migrations[r->version](r->db);
		snprintf(sql, sizeof sql, "INSERT INTO schema VALUES (%d, '%s'); PRAGMA user_version = %d",
			 r->version + 1, date, r->version + 1);
		if (rc == 0)
			rc = exec(r->db, sql);
		if (rc == 0)
			rc = exec(r->db, "COMMIT");
		if (rc < 0) {
			say(err, errlen, rc, "%s: migration %d -> %d failed: %s", r->path, r->version,
			    r->version + 1, emsg(r->db));
			(void)exec(r->db, "ROLLBACK");
			return rc;
		}
		r->version++;
	}
	return 0;
}

static int int_query(sqlite3 *db, const char *sql, long long *out)
{
	sqlite3_stmt *st;
	int rc = sqlite3_prepare_v2(db, sql, -1, &st, NULL);

	if (rc != SQLITE_OK)
		return sqlite_rc(rc);
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW)
		*out = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	return rc == SQLITE_ROW ? 0 : rc == SQLITE_DONE ? -ENOENT : sqlite_rc(rc);
}

/* Every column this program reads, in each table of a store of version v, is there: a file
 * with the right names but other columns is not a havfleet store (exit 2), not an SQL error
 * in the middle of a verify or a report. Prepared only, never stepped. */
static int columns_ok(hav_records *r, int v, char *err, size_t errlen)
{
	const char *const cols[5][2] = {
		{"schema", "version, migrated"},
		{"device_day", v >= 3 ? "id, " DEV_ALL ", seal_seq, seal, sig"
				      : "id, " DEV_COLS ", seal_seq, seal, sig"},
		{"operator_day", "id, " OP_COLS ", seal_seq, seal, sig"},
		{"checkpoint", v >= 4 ? "seal_seq, seal, sig, export, made, digest"
				      : "seal_seq, seal, sig, export, made"},
		{"closed_day", "seal_seq, from_day, to_day"},
	};

	for (int t = 0; t < (v >= 4 ? 5 : v >= 2 ? 4 : 3); t++) {
		char sql[1600];
		sqlite3_stmt *st;
		snprintf(sql, sizeof sql, "SELECT %s FROM %s LIMIT 0", cols[t][1], cols[t][0]);
		if (sqlite3_prepare_v2(r->db, sql, -1, &st, NULL) != SQLITE_OK)
			return say(err, errlen, -EINVAL, "%s: not a havfleet store (%s: %s)", r->path,
				   cols[t][0], emsg(r->db));
		sqlite3_finalize(st);
	}
	return 0;
}

static int check_store(hav_records *r, char *err, size_t errlen)
{
	long long v = 0, n = 0;
	int rc = int_query(r->db, "PRAGMA user_version", &v);

	if (rc < 0)
		return say(err, errlen, rc == -EINVAL ? -EINVAL : rc, "%s: %s", r->path,
			   rc == -EINVAL ? "not a havfleet store (not an SQLite database)"
					 : emsg(r->db));
	if (v > HAV_RECORDS_SCHEMA)
		return say(err, errlen, -EPROTO, "%s: schema version %lld is newer than this "
			   "havfleet's %d", r->path, v, HAV_RECORDS_SCHEMA);
	if (v < 0)
		return say(err, errlen, -EINVAL, "%s: not a havfleet store (user_version %lld)",
			   r->path, v);
	rc = int_query(r->db, "SELECT count(*) FROM sqlite_master", &n);
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	if (v == 0 && n > 0)
		return say(err, errlen, -EINVAL, "%s: not a havfleet store (tables of another "
			   "program, no schema version)", r->path);
	/* the three tables as tables (not views: a hostile file's view could be a query that
	 * never ends), and nothing that runs code on a read or write (a trigger) */
	if (v > 0 && (int_query(r->db, "SELECT count(*) FROM sqlite_master WHERE type = 'table' "
				"AND name IN ('schema', 'device_day', 'operator_day', 'checkpoint', "
				"'closed_day')", &n) < 0 || n != 3 + (v >= 2) + (v >= 4) ||
		      int_query(r->db, "SELECT count(*) FROM sqlite_master WHERE type IN ('view', "
				"'trigger')", &n) < 0 || n != 0))
		return say(err, errlen, -EINVAL, "%s: not a havfleet store (its tables are not "
			   "tables, or it holds views or triggers)", r->path);
	if (v > 0 && (int_query(r->db, "SELECT count(*) FROM device_day", &n) < 0 ||
		      int_query(r->db, "SELECT count(*) FROM operator_day", &n) < 0 ||
		      (v >= 2 && int_query(r->db, "SELECT count(*) FROM checkpoint", &n) < 0) ||
		      int_query(r->db, "SELECT max(version) FROM schema", &n) < 0 || n != v))
		return say(err, errlen, -EINVAL, "%s: not a havfleet store (its tables or schema "
			   "version are missing)", r->path);
	if (v > 0 && (rc = columns_ok(r, (int)v, err, errlen)) < 0)
		return rc;
	r->version = (int)v;
	return 0;
}

/* A store's file and its companions (SQLite's WAL, shared memory, rollback journal). */
static const char *const store_sfx[] = {"", "-wal", "-shm", "-journal"};
#define STORE_NSFX (sizeof store_sfx / sizeof *store_sfx)

/* Remove a store this program made (a failed export): unchecked, what is left is named by the
 * next attempt's "exists". */
static void remove_store_files(const char *path)
{
	for (size_t i = 0; i < STORE_NSFX; i++) {
		char f[600];
		snprintf(f, sizeof f, "%s%s", path, store_sfx[i]);
		(void)unlink(f);  /* unchecked: ENOENT for the companions never made */
	}
}

/* An older store opened read only (an export made before an upgrade, an auditor's copy): its
 * pages copied into memory and migrated there, the file untouched, so that verify, history
 * and the report read every schema alike. 0 or -errno (err says why). */
static int migrate_copy(hav_records *r, char *err, size_t errlen)
{
	sqlite3 *mem = NULL;
	sqlite3_backup *b;
	int rc = sqlite3_open_v2(":memory:", &mem, SQLITE_OPEN_READWRITE, NULL);

	if (rc == SQLITE_OK && (b = sqlite3_backup_init(mem, "main", r->db, "main"))) {
		rc = sqlite3_backup_step(b, -1);
		rc = sqlite3_backup_finish(b) == SQLITE_OK && rc == SQLITE_DONE ? SQLITE_OK : rc;
	} else if (rc == SQLITE_OK) {
		rc = sqlite3_errcode(mem);
	}
	if (rc != SQLITE_OK) {
		rc = say(err, errlen, sqlite_rc(rc) ? sqlite_rc(rc) : -EIO, "%s: cannot read it into "
			 "memory to migrate it (schema version %d, opened read only): %s", r->path,
			 r->version, mem ? emsg(mem) : "no memory");
		sqlite3_close(mem);
		return rc;
	}
	sqlite3_close(r->db);
	r->db = mem;
	r->copy = 1;
	(void)sqlite3_db_config(r->db, SQLITE_DBCONFIG_DEFENSIVE, 1, NULL);
	(void)sqlite3_db_config(r->db, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, NULL);
	return migrate(r, err, errlen);
}

hav_records *hav_records_open(const char *path, int flags, char *err, size_t errlen)
{
	hav_records *r;
	char p[600];
	int rc, exists = 0;

	if (!path || !*path || strlen(path) >= sizeof r->path) {
		say(err, errlen, -EINVAL, "%s: bad path", path ? path : "(null)");
		errno = EINVAL;
		return NULL;
	}
	for (size_t i = 0; i < STORE_NSFX; i++) {
		snprintf(p, sizeof p, "%s%s", path, store_sfx[i]);
		rc = regular_or_absent(p, err, errlen);
		if (rc < 0) {
			errno = -rc;
			return NULL;
		}
		if (i == 0)
			exists = rc;
	}
	if (!exists && !(flags & HAV_RECORDS_CREATE)) {
		say(err, errlen, -ENOENT, "%s: no such file", path);
		errno = ENOENT;
		return NULL;
	}
	r = calloc(1, sizeof *r);
	if (!r) {
		say(err, errlen, -ENOMEM, "%s: out of memory", path);
		errno = ENOMEM;
		return NULL;
	}
	snprintf(r->path, sizeof r->path, "%s", path);
	rc = sqlite3_open_v2(path, &r->db, SQLITE_OPEN_NOFOLLOW |
			     ((flags & HAV_RECORDS_READONLY) ? SQLITE_OPEN_READONLY
			      : SQLITE_OPEN_READWRITE | (exists ? 0 : SQLITE_OPEN_CREATE)), NULL);
	if (rc != SQLITE_OK) {
		rc = say(err, errlen, sqlite_rc(rc), "%s: cannot open: %s", path,
			 r->db ? emsg(r->db) : sqlite3_errstr(rc));
		goto fail;
	}
	sqlite3_busy_timeout(r->db, 5000);
	sqlite3_extended_result_codes(r->db, 0);
	/* a file from outside is hostile: no writes to the schema behind SQLite's back, no SQL
	 * functions or virtual tables run from what the schema holds */
	(void)sqlite3_db_config(r->db, SQLITE_DBCONFIG_DEFENSIVE, 1, NULL);
	(void)sqlite3_db_config(r->db, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, NULL);
	if ((rc = check_store(r, err, errlen)) < 0)
		goto fail;
	if (flags & HAV_RECORDS_READONLY) {
		/* nothing to read: an empty file is where a store could be made, not a store (a
		 * store truncated or replaced must not verify as one that is merely empty) */
		if (r->version == 0) {
			rc = say(err, errlen, -EINVAL, "%s: not a havfleet store (an empty file, no "
				 "schema)", path);
			goto fail;
		}
		if (r->version == HAV_RECORDS_SCHEMA ||
		    (rc = migrate_copy(r, err, errlen)) == 0)
			return r;
		goto fail;
	}
	/* an existing file without a schema becomes a store, but says so (hav_records_was_empty):
	 * a store truncated to nothing was made anew at start, every record gone unsaid */
	r->was_empty = exists && r->version == 0;
	if ((rc = exec(r->db, "PRAGMA journal_mode = WAL")) < 0 ||
	    (rc = exec(r->db, "PRAGMA synchronous = NORMAL")) < 0) {
		rc = say(err, errlen, rc, "%s: %s", path, emsg(r->db));
		goto fail;
	}
	if ((rc = migrate(r, err, errlen)) < 0)
		goto fail;
	return r;
fail:
	sqlite3_close(r->db);
	free(r);
	errno = rc == -ENOSPC ? ENOSPC : rc == -EPROTO ? EPROTO : rc == -EINVAL ? EINVAL : EIO;
	return NULL;
}

void hav_records_close(hav_records *r)
{
	if (!r)
		return;
	if (r->n_pend)
		(void)hav_records_flush(r, NULL, NULL, 0);
	for (int t = 0; t < 2; t++)
		sqlite3_finalize(r->enc_st[t]);
	sqlite3_close(r->db);
	EVP_PKEY_free(r->key);
	free(r->pend);
	free(r->dirty);
	free(r);
}

int hav_records_is_copy(const hav_records *r)
{
	return r && r->copy;
}

int hav_records_version(const hav_records *r)
{
	return r ? r->version : -EINVAL;
}

int hav_records_was_empty(const hav_records *r)
{
	return r && r->was_empty;
}

int hav_records_set_key(hav_records *r, const char *pem_path, char *err, size_t errlen)
{
	EVP_PKEY *k;

	if (!r || !pem_path)
		return say(err, errlen, -EINVAL, "no key file");
	k = load_key(pem_path, 1, err, errlen);
	if (!k)
		return -EINVAL;
	EVP_PKEY_free(r->key);
	r->key = k;
	return 0;
}

/* --- the canonical encoding --- */

struct enc {
	uint8_t *buf;
	size_t cap, len;
};

static void enc_bytes(struct enc *e, const void *p, size_t n)
{
	/* n 0: an empty BLOB, whose pointer SQLite gives as NULL (memcpy takes no NULL) */
	if (n && e->len + n <= e->cap)
		memcpy(e->buf + e->len, p, n);
	e->len += n;
}

static void enc_be(struct enc *e, uint64_t v, int n)
{
	uint8_t b[8];

	for (int i = 0; i < n; i++)
		b[i] = (uint8_t)(v >> (8 * (n - 1 - i)));
	enc_bytes(e, b, (size_t)n);
}

static void enc_null(struct enc *e)
{
	enc_bytes(e, "N", 1);
}

static void enc_int(struct enc *e, int64_t v)
{
	enc_bytes(e, "I", 1);
	enc_be(e, (uint64_t)v, 8);
}

/* NaN is stored as NULL by SQLite: so it is encoded */
static void enc_double(struct enc *e, double d)
{
	uint64_t u;

	if (isnan(d)) {
		enc_null(e);
		return;
	}
	memcpy(&u, &d, sizeof u);
	enc_bytes(e, "D", 1);
	enc_be(e, u, 8);
}

static void enc_lv(struct enc *e, const char *tag, const void *p, size_t n)
{
	enc_bytes(e, tag, 1);
	enc_be(e, (uint64_t)n, 4);
	enc_bytes(e, p, n);
}

static void enc_text(struct enc *e, const char *s)
{
	enc_lv(e, "T", s, strlen(s));
}

/* Column i of a statement, by its storage class (a value altered to another type differs). */
static void enc_column(struct enc *e, sqlite3_stmt *st, int i)
{
	switch (sqlite3_column_type(st, i)) {
	case SQLITE_NULL: enc_null(e); break;
	case SQLITE_INTEGER: enc_int(e, sqlite3_column_int64(st, i)); break;
	case SQLITE_FLOAT: enc_double(e, sqlite3_column_double(st, i)); break;
	case SQLITE_TEXT:
		enc_lv(e, "T", sqlite3_column_text(st, i), (size_t)sqlite3_column_bytes(st, i));
		break;
	default: enc_lv(e, "B", sqlite3_column_blob(st, i), (size_t)sqlite3_column_bytes(st, i));
	}
}

/* Seconds as stored in flag_s and mode_s: IEEE-754 binary64, big-endian, 8 bytes each. */
#define TIMES_MAX (HAV_RECORDS_FLAGS > HAV_RECORDS_MODES ? HAV_RECORDS_FLAGS : HAV_RECORDS_MODES)
static size_t times_blob(const double *v, unsigned n, uint8_t out[TIMES_MAX * 8])
{
	struct enc e = {out, TIMES_MAX * 8, 0};

	for (unsigned i = 0; i < n && i < TIMES_MAX; i++) {
		uint64_t u;
		memcpy(&u, &v[i], sizeof u);
		enc_be(&e, u, 8);
	}
	return e.len;
}

/* The times of a blob as times_blob made it into v (at most cap); their number. */
static unsigned times_of(const uint8_t *b, int len, double *v, unsigned cap)
{
	unsigned n = 0;

	for (int k = 0; b && k + 8 <= len && n < cap; k += 8) {
		uint64_t u = 0;
		for (int j = 0; j < 8; j++)
			u = u << 8 | b[k + j];
		memcpy(&v[n++], &u, sizeof u);
	}
	return n;
}

static size_t flag_blob(const hav_records_partial *p, uint8_t out[TIMES_MAX * 8])
{
	return times_blob(p->flag_s, p->n_flags, out);
}

static double ratio_of(const hav_records_partial *p)
{
	double q = isfinite(p->declared_a8) && p->declared_a8 > 0 ? p->a8 / p->declared_a8 : NAN;

	return isfinite(q) ? q : NAN; /* a declared A(8) of 1e-310: not a ratio (+inf) */
}

/* A partial's device-row content (the columns from daemon_id on), as stored. */
static void enc_partial_content(struct enc *e, const hav_records_partial *p)
{
	uint8_t fb[TIMES_MAX * 8];
	size_t fl = flag_blob(p, fb);

	enc_text(e, p->daemon_id);
	enc_text(e, p->trigger);
	for (int i = 0; i < 3; i++)
		enc_double(e, p->ahw[i]);
	enc_double(e, p->ahv);
	enc_double(e, p->trigger_s);
	enc_double(e, p->a8);
	enc_double(e, p->points);
	enc_double(e, p->excluded_s);
	enc_double(e, p->idle_s);
	enc_int(e, p->flags_seen);
	enc_lv(e, "B", fb, fl);
	enc_double(e, p->declared_ahv);
	enc_double(e, p->declared_a8);
	enc_double(e, ratio_of(p));
	enc_int(e, p->calib_time_s);
	enc_double(e, p->calib_deviation_pct);
}

/* A text of schema 3 as stored: "" (none, unknown, not recorded) is NULL. */
static void enc_text_or_null(struct enc *e, const char *s)
{
	if (*s)
		enc_text(e, s);
	else
		enc_null(e);
}

/* A partial's schema-3 columns (DEV_COLS3 but encoding), as stored: "", NaN and no modes are
 * NULL, as in a row of encoding 1, so that a partial that brings none of them is the same as
 * such a row (a restart makes no amendment of a day sealed before the migration). */
static void enc_partial_3(struct enc *e, const hav_records_partial *p)
{
	uint8_t mb[TIMES_MAX * 8];

	enc_text_or_null(e, p->tool_model);
	enc_text_or_null(e, p->sensor_model);
	for (int i = 0; i < 3; i++)
		enc_double(e, p->sensitivity_mv[i]);
	enc_text_or_null(e, p->mounting);
	if (p->n_modes)
		enc_lv(e, "B", mb, times_blob(p->mode_s, p->n_modes, mb));
	else
		enc_null(e);
}

/* --- put and flush --- */

static int finite_nonneg(double v)
{
	return isfinite(v) && v >= 0;
}

static int word_ok(const char *s, size_t cap)
{
	size_t n = strnlen(s, cap);

	if (n == cap)
		return 0;
	for (size_t i = 0; i < n; i++)
		if (s[i] < 'a' || s[i] > 'z')
			return 0;
	return 1;
}

/* "" (none) or a model name of at most cap - 1 characters (hav_model_valid) */
static int model_ok(const char *s, size_t cap)
{
	return memchr(s, 0, cap) && (!*s || hav_model_valid(s, cap - 1));
}

/* The schema-3 fields describe the measurement; they are not the dose. A value that breaks
 * their rules (text that could forge a CSV field or a log line, a sensitivity no sensor has,
 * more time in the modes than the trigger time, a mounting a later havd may name) is kept as
 * not recorded, never a reason to refuse the partial: its dose is recorded whatever they say.
 * What means "none" is kept one way (stored NULL: "", NaN, no modes; the mounting "unknown"
 * too), so that a partial that brings none of them is the same as a row sealed before
 * schema 3 and makes no amendment of it. */
static void clean_3(hav_records_partial *p)
{
	double m = 0, limit = (p->trigger_s + p->excluded_s) * (1 + 1e-9) + 1e-6;
	int bad = p->n_modes > HAV_RECORDS_MODES, any = 0;

	if (!model_ok(p->tool_model, sizeof p->tool_model))
		p->tool_model[0] = 0;
	if (!model_ok(p->sensor_model, sizeof p->sensor_model))
		p->sensor_model[0] = 0;
	if (!memchr(p->mounting, 0, sizeof p->mounting) ||
	    hav_shm_mounting_from_name(p->mounting) <= HAV_SHM_MOUNT_UNKNOWN)
		p->mounting[0] = 0;
	for (int i = 0; i < 3; i++)
		if (!(p->sensitivity_mv[i] >= 1e-3 && p->sensitivity_mv[i] <= 1e5))
			p->sensitivity_mv[i] = NAN;
	/* each span's time went to one mode and to trigger_s or excluded_s: hav_partial_check's
	 * rule, with its rounding allowance */
	for (unsigned i = 0; i < p->n_modes && !bad; i++) {
		bad = !finite_nonneg(p->mode_s[i]);
		m += p->mode_s[i];
		any |= p->mode_s[i] > 0;
	}
	if (bad || !any || !(m <= limit)) {
		p->n_modes = 0;
		memset(p->mode_s, 0, sizeof p->mode_s);
	}
}

static int partial_ok(const hav_records_partial *p)
{
	if (!memchr(p->device_id, 0, sizeof p->device_id) ||
	    !memchr(p->operator_id, 0, sizeof p->operator_id) ||
	    !memchr(p->daemon_id, 0, sizeof p->daemon_id) || !hav_device_id_valid(p->device_id) ||
	    (strcmp(p->operator_id, HAV_OPERATOR_UNASSIGNED) &&
	     !hav_operator_id_valid(p->operator_id)) ||
	    (p->daemon_id[0] && !hav_device_id_valid(p->daemon_id)) ||
	    !memchr(p->day, 0, sizeof p->day) || !hav_records_day_valid(p->day) ||
	    !word_ok(p->trigger, sizeof p->trigger) || p->n_flags > HAV_RECORDS_FLAGS)
		return 0;
	double s2 = 0;
	for (int i = 0; i < 3; i++) {
		if (!finite_nonneg(p->ahw[i]))
			return 0;
		s2 += p->ahw[i] * p->ahw[i];
	}
	for (unsigned i = 0; i < p->n_flags; i++)
		if (!finite_nonneg(p->flag_s[i]))
			return 0;
	/* the day's figures as ISO 5349-1 computes them from one another (a_hv the root sum of
	 * its axes'): a forged A(8) would be recorded, and sealed, against its own a_hv */
	return hav_exposure_consistent(p->ahv, p->trigger_s, p->a8, p->points) &&
	       fabs(sqrt(s2) - p->ahv) <= 1e-6 * p->ahv + 1e-9 && finite_nonneg(p->excluded_s) &&
	       finite_nonneg(p->idle_s) &&
	       (isnan(p->declared_ahv) || finite_nonneg(p->declared_ahv)) &&
	       (isnan(p->declared_a8) || finite_nonneg(p->declared_a8)) && p->calib_time_s >= 0 &&
	       (isnan(p->calib_deviation_pct) || isfinite(p->calib_deviation_pct));
}

static int key_cmp(const hav_records_partial *a, const hav_records_partial *b)
{
	int c = strcmp(a->day, b->day);

	if (!c)
		c = strcmp(a->operator_id, b->operator_id);
	if (!c)
		c = strcmp(a->device_id, b->device_id);
	return c;
}

static const hav_records_partial *sort_base;

/* by key, then by arrival: the last of each key is the latest state */
static int pend_cmp(const void *a, const void *b)
{
	size_t i = *(const size_t *)a, j = *(const size_t *)b;
	int c = key_cmp(&sort_base[i], &sort_base[j]);

	return c ? c : (i > j) - (i < j);
}

/* Keep only the latest partial of each key (state, not events: the earlier ones of a key
 * would be written over by it anyway). 0, or -ENOMEM. */
static int compact(hav_records *r)
{
	size_t *idx = malloc(r->n_pend * sizeof *idx), n = 0;
	hav_records_partial *out;

	if (!idx)
		return -ENOMEM;
	out = malloc(r->cap_pend * sizeof *out);
	if (!out) {
		free(idx);
		return -ENOMEM;
	}
	for (size_t i = 0; i < r->n_pend; i++)
		idx[i] = i;
	sort_base = r->pend;
	qsort(idx, r->n_pend, sizeof *idx, pend_cmp);
	for (size_t i = 0; i < r->n_pend; i++)
		if (i + 1 == r->n_pend || key_cmp(&r->pend[idx[i]], &r->pend[idx[i + 1]]))
			out[n++] = r->pend[idx[i]];
	free(idx);
	free(r->pend);
	r->pend = out;
	r->n_pend = n;
	return 0;
}

int hav_records_put(hav_records *r, const hav_records_partial *p)
{
	if (!r || !p || !partial_ok(p))
		return -EINVAL;
	hav_records_partial kept = *p;
	clean_3(&kept);
	/* a long outage (a full disk): the buffer keeps the latest state of each key */
	if (r->n_pend >= PENDING_MAX && compact(r) < 0)
		return -ENOMEM;
	if (r->n_pend >= r->cap_pend) {
		size_t c = r->cap_pend ? r->cap_pend * 2 : 256;
		hav_records_partial *n;
		if (r->n_pend >= PENDING_MAX)
			return -ENOMEM;
		n = realloc(r->pend, c * sizeof *n);
		if (!n)
			return -ENOMEM;
		r->pend = n;
		r->cap_pend = c;
	}
	r->pend[r->n_pend++] = kept;
	return 0;
}

long hav_records_max_pages(hav_records *r, long pages)
{
	char sql[64];
	long long n;

	if (!r || pages < 1)
		return -EINVAL;
	snprintf(sql, sizeof sql, "PRAGMA max_page_count = %ld", pages);
	return int_query(r->db, sql, &n) < 0 ? -EIO : (long)n;
}

size_t hav_records_pending(const hav_records *r)
{
	return r ? r->n_pend : 0;
}

static int mark_dirty(hav_records *r, const char *op, const char *day)
{
	for (size_t i = 0; i < r->n_dirty; i++)
		if (!strcmp(r->dirty[i].op, op) && !strcmp(r->dirty[i].day, day))
			return 0;
	if (r->n_dirty >= r->cap_dirty) {
		size_t c = r->cap_dirty ? r->cap_dirty * 2 : 64;
		struct dirty *n = realloc(r->dirty, c * sizeof *n);
		if (!n)
			return -ENOMEM;
		r->dirty = n;
		r->cap_dirty = c;
	}
	snprintf(r->dirty[r->n_dirty].op, sizeof r->dirty[0].op, "%s", op);
	snprintf(r->dirty[r->n_dirty].day, sizeof r->dirty[0].day, "%s", day);
	r->n_dirty++;
	return 0;
}

static int prep(hav_records *r, sqlite3_stmt **st, const char *sql)
{
	return sqlite_rc(sqlite3_prepare_v2(r->db, sql, -1, st, NULL));
}

static void bind_double(sqlite3_stmt *st, int i, double v)
{
	if (isnan(v))
		sqlite3_bind_null(st, i);
	else
		sqlite3_bind_double(st, i, v);
}

static void bind_text_or_null(sqlite3_stmt *st, int i, const char *s)
{
	if (*s)
		sqlite3_bind_text(st, i, s, -1, SQLITE_TRANSIENT);
	else
		sqlite3_bind_null(st, i);
}

/* Bind a partial's content to parameters ?5.. ?30 (the columns from daemon_id on, DEV_ALL):
 * written from schema 3 on, so of encoding 2. */
static void bind_partial(sqlite3_stmt *st, const hav_records_partial *p)
{
	uint8_t fb[TIMES_MAX * 8], mb[TIMES_MAX * 8];
	size_t fl = flag_blob(p, fb), ml = times_blob(p->mode_s, p->n_modes, mb);

	sqlite3_bind_text(st, 5, p->daemon_id, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 6, p->trigger, -1, SQLITE_TRANSIENT);
	for (int i = 0; i < 3; i++)
		bind_double(st, 7 + i, p->ahw[i]);
	bind_double(st, 10, p->ahv);
	bind_double(st, 11, p->trigger_s);
	bind_double(st, 12, p->a8);
	bind_double(st, 13, p->points);
	bind_double(st, 14, p->excluded_s);
	bind_double(st, 15, p->idle_s);
	sqlite3_bind_int64(st, 16, p->flags_seen);
	sqlite3_bind_blob(st, 17, fb, (int)fl, SQLITE_TRANSIENT);
	bind_double(st, 18, p->declared_ahv);
	bind_double(st, 19, p->declared_a8);
	bind_double(st, 20, ratio_of(p));
	sqlite3_bind_int64(st, 21, p->calib_time_s);
	bind_double(st, 22, p->calib_deviation_pct);
	sqlite3_bind_int(st, 23, DEV_ENC2);
	bind_text_or_null(st, 24, p->tool_model);
	bind_text_or_null(st, 25, p->sensor_model);
	for (int i = 0; i < 3; i++)
		bind_double(st, 26 + i, p->sensitivity_mv[i]);
	bind_text_or_null(st, 29, p->mounting);
	if (ml)
		sqlite3_bind_blob(st, 30, mb, (int)ml, SQLITE_TRANSIENT);
	else
		sqlite3_bind_null(st, 30);
}

struct stmts {
	sqlite3_stmt *dev_get, *dev_ins, *dev_upd, *op_parts, *op_get, *op_ins, *op_upd;
};

static void stmts_free(struct stmts *s)
{
	sqlite3_finalize(s->dev_get);
	sqlite3_finalize(s->dev_ins);
	sqlite3_finalize(s->dev_upd);
	sqlite3_finalize(s->op_parts);
	sqlite3_finalize(s->op_get);
	sqlite3_finalize(s->op_ins);
	sqlite3_finalize(s->op_upd);
}

static int stmts_prepare(hav_records *r, struct stmts *s)
{
	int rc;

	memset(s, 0, sizeof *s);
	if ((rc = prep(r, &s->dev_get, "SELECT id, amendment, seal_seq, " DEV_ALL " FROM device_day "
		       "WHERE day = ?1 AND operator_id = ?2 AND device_id = ?3 "
		       "ORDER BY amendment DESC LIMIT 1")) < 0 ||
	    (rc = prep(r, &s->dev_ins, "INSERT INTO device_day (" DEV_ALL ") VALUES (?1, ?2, ?3, ?4, "
		       "?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, "
		       "?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30)")) < 0 ||
	    (rc = prep(r, &s->dev_upd, "UPDATE device_day SET daemon_id = ?5, trigger = ?6, "
		       "ahw_x = ?7, ahw_y = ?8, ahw_z = ?9, ahv = ?10, trigger_s = ?11, a8 = ?12, "
		       "points = ?13, excluded_s = ?14, idle_s = ?15, flags_seen = ?16, "
		       "flag_s = ?17, declared_ahv = ?18, declared_a8 = ?19, ratio = ?20, "
		       "calib_time_s = ?21, calib_deviation_pct = ?22, encoding = ?23, "
		       "tool_model = ?24, sensor_model = ?25, sensitivity_x = ?26, "
		       "sensitivity_y = ?27, sensitivity_z = ?28, mounting = ?29, mode_s = ?30 "
		       "WHERE id = ?1 AND seal_seq IS NULL")) < 0 ||
	    /* each tool's latest amendment, in device order: every instance sums alike */
	    (rc = prep(r, &s->op_parts, TOOLS_OF_DAY)) < 0 ||
	    (rc = prep(r, &s->op_get, "SELECT id, amendment, seal_seq, " OP_COLS " FROM "
		       "operator_day WHERE day = ?1 AND operator_id = ?2 "
		       "ORDER BY amendment DESC LIMIT 1")) < 0 ||
	    (rc = prep(r, &s->op_ins, "INSERT INTO operator_day (" OP_COLS ") VALUES (?1, ?2, ?3, "
		       "?4, ?5, ?6, ?7)")) < 0 ||
	    (rc = prep(r, &s->op_upd, "UPDATE operator_day SET a8 = ?4, points = ?5, status = ?6, "
		       "tools = ?7 WHERE id = ?1 AND seal_seq IS NULL")) < 0)
		stmts_free(s);
	return rc;
}

/* Encode columns [from, to) of the current row of st (offset: columns before them). */
static size_t enc_row_cols(struct enc *e, sqlite3_stmt *st, int off, int from, int to)
{
	for (int i = from; i < to; i++)
		enc_column(e, st, off + i);
	return e->len;
}

static int step_done(sqlite3_stmt *st)
{
	int rc = sqlite3_step(st);

	sqlite3_reset(st);
	return rc == SQLITE_DONE ? 0 : sqlite_rc(rc);
}

/* write_partial: the partial is below the row it would replace (hav_exposure_goes_back) */
#define WRITE_LOWER 2

/* A partial a flush does not store, counted and named (DAY/OPERATOR/DEVICE) in last, a
 * hav_records_*_refused buffer; 0 for the flush to go on. */
static int refused(const hav_records_partial *p, char last[LAST_KEY_SIZE], size_t *count)
{
	snprintf(last, LAST_KEY_SIZE, "%s/%s/%s", p->day, p->operator_id, p->device_id);
	(*count)++;
	return 0;
}

/* One partial into device_day: 1 written, 0 unchanged, WRITE_LOWER refused, <0 error. */
static int write_partial(hav_records *r, struct stmts *s, const hav_records_partial *p)
{
	uint8_t a[2048], b[2048];
	struct enc ea = {a, sizeof a, 0}, eb = {b, sizeof b, 0};
	int64_t id = 0, amend = -1;
	int sealed = 0, rc, same = 0, lower = 0;
	sqlite3_stmt *ins = s->dev_ins;

	sqlite3_bind_text(s->dev_get, 1, p->day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(s->dev_get, 2, p->operator_id, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(s->dev_get, 3, p->device_id, -1, SQLITE_TRANSIENT);
	rc = sqlite3_step(s->dev_get);
	if (rc == SQLITE_ROW) {
		id = sqlite3_column_int64(s->dev_get, 0);
		amend = sqlite3_column_int64(s->dev_get, 1);
		sealed = sqlite3_column_type(s->dev_get, 2) != SQLITE_NULL;
		/* the content, not the encoding version: a row of encoding 1 (its schema-3
		 * columns NULL) is the same as a partial that brings none of them */
		enc_row_cols(&ea, s->dev_get, 3, DEV_CONTENT, DEV_NCOLS);
		enc_row_cols(&ea, s->dev_get, 3, DEV_ENC + 1, DEV_NALL);
		enc_partial_content(&eb, p);
		enc_partial_3(&eb, p);
		same = ea.len == eb.len && ea.len <= sizeof a && !memcmp(a, b, ea.len);
		/* a partial is cumulative: its trigger time and A(8) (its energy) never go back.
		 * One below the row (a forged or replayed sample, a daemon that lost its state)
		 * would erase a person's measured dose, in place or, of a sealed day, as its next
		 * amendment (an audit) */
		lower = hav_exposure_goes_back(p->trigger_s, p->a8,
					       sqlite3_column_double(s->dev_get, 3 + DEV_TRIGGER_S),
					       sqlite3_column_double(s->dev_get, 3 + DEV_A8));
	}
	sqlite3_reset(s->dev_get);
	if (rc != SQLITE_ROW && rc != SQLITE_DONE)
		return sqlite_rc(rc);
	if (same)
		return 0;
	if (lower)
		return WRITE_LOWER;
	if (amend >= 0 && !sealed) {
		bind_partial(s->dev_upd, p);
		sqlite3_bind_int64(s->dev_upd, 1, id);
		rc = step_done(s->dev_upd);
	} else {
		/* new, or a late partial of a sealed row: the next amendment, never an UPDATE */
		sqlite3_bind_text(ins, 1, p->day, -1, SQLITE_TRANSIENT);
		sqlite3_bind_text(ins, 2, p->operator_id, -1, SQLITE_TRANSIENT);
		sqlite3_bind_text(ins, 3, p->device_id, -1, SQLITE_TRANSIENT);
		sqlite3_bind_int64(ins, 4, amend + 1);
		bind_partial(ins, p);
		rc = step_done(ins);
	}
	if (rc < 0)
		return rc;
	if (strcmp(p->operator_id, HAV_OPERATOR_UNASSIGNED) &&
	    mark_dirty(r, p->operator_id, p->day) < 0)
		return -ENOMEM;
	return 1;
}

/* A person's day as the store makes it from its tools' rows (each tool's latest amendment, in
 * device order: TOOLS_OF_DAY prepared in st): A(8) by ISO 5349-1 eq. 3, the points summed, the
 * tools counted. write_operator writes it, verify_days checks the file's against it. SQLite's
 * result code (SQLITE_DONE when read) */
static int person_day(sqlite3_stmt *st, const char *day, const char *op, double *a8,
		      double *points, int64_t *tools)
{
	double sq = 0;
	int rc;

	*points = 0;
	*tools = 0;
	sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 2, op, -1, SQLITE_TRANSIENT);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		double v = sqlite3_column_double(st, 0);
		sq += v * v; /* ISO 5349-1 eq. 3 */
		*points += sqlite3_column_double(st, 1);
		(*tools)++;
	}
	sqlite3_reset(st);
	*a8 = sqrt(sq);
	return rc;
}

/* A person's day recomputed from its device rows: 1 written, 0 unchanged, <0 error. */
static int write_operator(struct stmts *s, const char *op, const char *day)
{
	double points, a8;
	int64_t tools, id = 0, amend = -1;
	int rc, sealed = 0, same = 0;
	const char *status;
	uint8_t a[256], b[256];
	struct enc ea = {a, sizeof a, 0}, eb = {b, sizeof b, 0};
	sqlite3_stmt *st;

	if ((rc = person_day(s->op_parts, day, op, &a8, &points, &tools)) != SQLITE_DONE)
		return sqlite_rc(rc);
	status = hav_exposure_status_name(hav_exposure_status_of(a8));

	sqlite3_bind_text(s->op_get, 1, day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(s->op_get, 2, op, -1, SQLITE_TRANSIENT);
	rc = sqlite3_step(s->op_get);
	if (rc == SQLITE_ROW) {
		id = sqlite3_column_int64(s->op_get, 0);
		amend = sqlite3_column_int64(s->op_get, 1);
		sealed = sqlite3_column_type(s->op_get, 2) != SQLITE_NULL;
		enc_row_cols(&ea, s->op_get, 3, OP_CONTENT, OP_NCOLS);
		enc_double(&eb, a8);
		enc_double(&eb, points);
		enc_text(&eb, status);
		enc_int(&eb, tools);
		same = ea.len == eb.len && ea.len <= sizeof a && !memcmp(a, b, ea.len);
	}
	sqlite3_reset(s->op_get);
	if (rc != SQLITE_ROW && rc != SQLITE_DONE)
		return sqlite_rc(rc);
	if (same)
		return 0;
	st = amend >= 0 && !sealed ? s->op_upd : s->op_ins;
	sqlite3_bind_int64(st, 1, id);
	if (st == s->op_ins) {
		sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
		sqlite3_bind_text(st, 2, op, -1, SQLITE_TRANSIENT);
		sqlite3_bind_int64(st, 3, amend + 1);
	}
	bind_double(st, 4, a8);
	bind_double(st, 5, points);
	sqlite3_bind_text(st, 6, status, -1, SQLITE_STATIC);
	sqlite3_bind_int64(st, 7, tools);
	rc = step_done(st);
	return rc < 0 ? rc : 1;
}

int hav_records_flush(hav_records *r, size_t *rows_written, char *err, size_t errlen)
{
	struct stmts s;
	size_t n = 0;
	int rc;

	if (rows_written)
		*rows_written = 0;
	if (!r)
		return -EINVAL;
	if (!r->n_pend)
		return 0;
	/* the latest of each key only: the earlier ones would be written over in the batch */
	if (r->n_pend > 1 && compact(r) < 0)
		return say(err, errlen, -ENOMEM, "%s: out of memory", r->path);
	if ((rc = exec(r->db, "BEGIN IMMEDIATE")) < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	if ((rc = stmts_prepare(r, &s)) < 0) {
		say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
		(void)exec(r->db, "ROLLBACK");
		return rc;
	}
	r->n_dirty = 0;
	/* the closed days, read in the transaction: a prune by another process (havfleet
	 * prune) adds to them; only those within CLOSED_BOUND */
	sqlite3_stmt *closed = NULL;
	if ((rc = prep(r, &closed, "SELECT 1 FROM closed_day AS d JOIN checkpoint AS c ON "
		       "c.seal_seq = d.seal_seq WHERE ?1 BETWEEN d.from_day AND d.to_day AND ?1 <= "
		       CLOSED_BOUND("c") " LIMIT 1")) < 0) {
		say(err, errlen, rc, "%s: the closed days are unreadable: %s", r->path,
		    emsg(r->db));
		stmts_free(&s);
		(void)exec(r->db, "ROLLBACK");
		return rc;
	}
	size_t closed_now = 0, lower_now = 0;
	for (size_t i = 0; i < r->n_pend && rc >= 0; i++) {
		const hav_records_partial *p = &r->pend[i];
		sqlite3_bind_text(closed, 1, p->day, -1, SQLITE_TRANSIENT);
		rc = sqlite3_step(closed);
		sqlite3_reset(closed);
		if (rc == SQLITE_ROW) {
			rc = refused(p, r->closed_last, &closed_now);
			continue;
		}
		rc = rc == SQLITE_DONE ? write_partial(r, &s, p) : sqlite_rc(rc);
		if (rc == WRITE_LOWER) {
			rc = refused(p, r->lower_last, &lower_now);
			continue;
		}
		n += rc > 0;
	}
	sqlite3_finalize(closed);
	for (size_t i = 0; i < r->n_dirty && rc >= 0; i++) {
		rc = write_operator(&s, r->dirty[i].op, r->dirty[i].day);
		n += rc > 0;
	}
	if (rc >= 0)
		rc = exec(r->db, "COMMIT");
	if (rc < 0) {
		say(err, errlen, rc, "%s: %s (%zu partials kept to write again)", r->path,
		    rc == -ENOSPC ? "disk or database full" : emsg(r->db), r->n_pend);
		stmts_free(&s);
		(void)exec(r->db, "ROLLBACK");
		return rc;
	}
	stmts_free(&s);
	r->n_pend = 0;
	r->closed += closed_now;
	r->lower += lower_now;
	if (rows_written)
		*rows_written = n;
	return 0;
}

size_t hav_records_closed_refused(const hav_records *r, char *last, size_t lastlen)
{
	if (last && lastlen)
		snprintf(last, lastlen, "%s", r && r->closed ? r->closed_last : "");
	return r ? r->closed : 0;
}

size_t hav_records_lower_refused(const hav_records *r, char *last, size_t lastlen)
{
	if (last && lastlen)
		snprintf(last, lastlen, "%s", r && r->lower ? r->lower_last : "");
	return r ? r->lower : 0;
}

/* --- sealing --- */

static const char *const tables[2] = {"device_day", "operator_day"};

/* A device row's encoding version (its encoding column at i): DEV_ENC1 or DEV_ENC2; -EBADMSG
 * for a row of encoding 1 with values in its schema-3 columns (which its seal does not
 * cover: they were added after it); -EPROTO for any other version (an INTEGER 1 or 2 only). */
static int dev_encoding(sqlite3_stmt *st, int i)
{
	int64_t v = sqlite3_column_type(st, i) == SQLITE_INTEGER ? sqlite3_column_int64(st, i) : 0;

	if (v == DEV_ENC1)
		for (int k = i + 1; k < i + DEV_NCOLS3; k++)
			if (sqlite3_column_type(st, k) != SQLITE_NULL)
				return -EBADMSG;
	return v == DEV_ENC1 || v == DEV_ENC2 ? (int)v : -EPROTO;
}

/* The canonical encoding of row id of table t (0 device_day, 1 operator_day): docs/records.md,
 * operator_day's and device_day's encoding 1 (table, seal number, DEV_COLS) and device_day's
 * encoding 2 (encoding 1, then DEV_COLS3 from its version on). */
static long encode_row(hav_records *r, int t, int64_t id, uint8_t *buf, size_t cap)
{
	char sql[400];
	struct enc e = {buf, cap, 0};
	int rc;

	/* prepared once per handle: a verify encodes every sealed row of the store */
	if (!r->enc_st[t]) {
		snprintf(sql, sizeof sql, "SELECT seal_seq, %s FROM %s WHERE id = ?1",
			 t ? OP_COLS : DEV_ALL, tables[t]);
		if ((rc = prep(r, &r->enc_st[t], sql)) < 0)
			return rc;
	}
	sqlite3_stmt *st = r->enc_st[t];
	sqlite3_bind_int64(st, 1, id);
	rc = sqlite3_step(st);
	if (rc != SQLITE_ROW) {
		sqlite3_reset(st);
		return rc == SQLITE_DONE ? -ENOENT : sqlite_rc(rc);
	}
	rc = t ? DEV_ENC1 : dev_encoding(st, 1 + DEV_ENC);
	enc_text(&e, tables[t]);
	enc_column(&e, st, 0);
	enc_row_cols(&e, st, 1, 0, t ? OP_NCOLS : rc == DEV_ENC2 ? DEV_NALL : DEV_NCOLS);
	sqlite3_reset(st);
	return rc < 0 ? rc : (long)e.len;
}

long hav_records_canonical(hav_records *r, const char *table, int64_t seal_seq, uint8_t *buf,
			   size_t cap)
{
	char sql[96];
	long long id;
	int t;

	if (!r || !table)
		return -EINVAL;
	if (!strcmp(table, tables[0]))
		t = 0;
	else if (!strcmp(table, tables[1]))
		t = 1;
	else
		return -EINVAL;
	snprintf(sql, sizeof sql, "SELECT id FROM %s WHERE seal_seq = %lld", tables[t],
		 (long long)seal_seq);
	if (int_query(r->db, sql, &id) < 0)
		return -ENOENT;
	return encode_row(r, t, id, buf, cap);
}

static int seal_hash(const uint8_t prev[SEAL_LEN], const uint8_t *p, size_t n,
		     uint8_t out[SEAL_LEN])
{
	EVP_MD_CTX *c = EVP_MD_CTX_new();
	unsigned len = 0;
	int ok = c && EVP_DigestInit_ex(c, EVP_sha256(), NULL) &&
		 EVP_DigestUpdate(c, prev, SEAL_LEN) && EVP_DigestUpdate(c, p, n) &&
		 EVP_DigestFinal_ex(c, out, &len) && len == SEAL_LEN;

	EVP_MD_CTX_free(c);
	return ok ? 0 : -EIO;
}

static int sign_seal(EVP_PKEY *k, const uint8_t seal[SEAL_LEN], uint8_t sig[SIG_LEN])
{
	EVP_MD_CTX *c = EVP_MD_CTX_new();
	size_t len = SIG_LEN;
	int ok = c && EVP_DigestSignInit(c, NULL, NULL, NULL, k) &&
		 EVP_DigestSign(c, sig, &len, seal, SEAL_LEN) && len == SIG_LEN;

	EVP_MD_CTX_free(c);
	return ok ? 0 : -EIO;
}

static int check_sig(EVP_PKEY *k, const uint8_t seal[SEAL_LEN], const void *sig, size_t n)
{
	EVP_MD_CTX *c = EVP_MD_CTX_new();
	int ok = c && n == SIG_LEN && EVP_DigestVerifyInit(c, NULL, NULL, NULL, k) &&
		 EVP_DigestVerify(c, sig, n, seal, SEAL_LEN) == 1;

	EVP_MD_CTX_free(c);
	return ok;
}

/* What a checkpoint's signature signs: SHA-256 of a label of its own (so that no seal's
 * signature can pass for it), `havtune records checkpoint N` with its NUL, N its digest version,
 * the seal number (8 bytes, big-endian) and the seal; digest 2 then the days it closed
 * (closed_day rows of that seal number, each one day: from_day = to_day, a valid day),
 * ascending, 10 bytes each. A row that is not one valid day is -EBADMSG (a forged or broken
 * closed day). */
static int checkpoint_digest(hav_records *r, int version, int64_t seq,
			     const uint8_t seal[SEAL_LEN], uint8_t out[SEAL_LEN])
{
	static const char *const label[2] = {"havtune records checkpoint 1",
					      "havtune records checkpoint 2"};
	uint8_t be[8];
	sqlite3_stmt *st;
	unsigned int len = 0;
	EVP_MD_CTX *c = EVP_MD_CTX_new();
	int rc = SQLITE_DONE, ok;

	for (int i = 0; i < 8; i++)
		be[i] = (uint8_t)((uint64_t)seq >> (56 - 8 * i));
	ok = c && EVP_DigestInit_ex(c, EVP_sha256(), NULL) &&
	     EVP_DigestUpdate(c, label[version == 2], strlen(label[version == 2]) + 1) &&
	     EVP_DigestUpdate(c, be, 8) && EVP_DigestUpdate(c, seal, SEAL_LEN);
	if (ok && version == 2) {
		if ((rc = prep(r, &st, "SELECT from_day, to_day FROM closed_day WHERE seal_seq = ?1 "
			       "ORDER BY from_day")) < 0) {
			EVP_MD_CTX_free(c);
			return rc;
		}
		sqlite3_bind_int64(st, 1, seq);
		while ((rc = sqlite3_step(st)) == SQLITE_ROW && ok) {
			const char *f = (const char *)sqlite3_column_text(st, 0);
			const char *t = (const char *)sqlite3_column_text(st, 1);
			if (!f || !t || strcmp(f, t) || !hav_records_day_valid(f)) {
				rc = SQLITE_MISMATCH;
				break;
			}
			ok = EVP_DigestUpdate(c, f, 10);
		}
		sqlite3_finalize(st);
	}
	ok = ok && rc == SQLITE_DONE && EVP_DigestFinal_ex(c, out, &len) && len == SEAL_LEN;
	EVP_MD_CTX_free(c);
	if (rc == SQLITE_MISMATCH)
		return -EBADMSG;
	return ok ? 0 : rc != SQLITE_DONE ? sqlite_rc(rc) : -EIO;
}

/* Where the store's chain starts: after its latest checkpoint (seal 0, 32 zero bytes, when
 * nothing was ever pruned); its signature is verify_checkpoints' to check. */
static int chain_start(hav_records *r, int64_t *seq, uint8_t seal[SEAL_LEN])
{
	sqlite3_stmt *st;
	int rc;

	*seq = 0;
	memset(seal, 0, SEAL_LEN);
	rc = prep(r, &st, "SELECT seal_seq, seal FROM checkpoint ORDER BY seal_seq DESC LIMIT 1");
	if (rc < 0)
		return rc;
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW) {
		*seq = sqlite3_column_int64(st, 0);
		if (sqlite3_column_bytes(st, 1) == SEAL_LEN)
			memcpy(seal, sqlite3_column_blob(st, 1), SEAL_LEN);
		else
			rc = SQLITE_CORRUPT;
	}
	sqlite3_finalize(st);
	return rc == SQLITE_ROW || rc == SQLITE_DONE ? 0 : sqlite_rc(rc);
}

/* The checkpoints and their closed days (what a flush refuses: an edit there would silence
 * recording, not change a record): each closed day a valid day (or interval) of a checkpoint
 * there; each checkpoint's digest 1 or 2, a digest-2 checkpoint's days one day each; with the
 * site's key the chain's start signed (as ever), and every signed digest-2 checkpoint's
 * signature over its days good. 0, or 1 with v->bad naming the first problem. */
static int verify_checkpoints(hav_records *r, EVP_PKEY *pub, int64_t start,
			      hav_records_verdict *v)
{
	sqlite3_stmt *st;
	/* what a prune or the migration could have closed (CLOSED_BOUND), and a checkpoint made
	 * after tomorrow */
	int rc = prep(r, &st, "SELECT d.seal_seq, d.from_day, d.to_day, c.seal_seq, c.digest, "
		      "substr(c.made, 1, 10), " CLOSED_BOUND("c") ", substr(c.made, 1, 10) > "
		      "date('now', '+1 day') FROM closed_day AS d LEFT JOIN checkpoint AS c ON "
		      "c.seal_seq = d.seal_seq ORDER BY d.seal_seq, d.from_day");
	if (rc < 0)
		return say(v->bad, sizeof v->bad, 1, "%s: the closed days are unreadable (%s)",
			   r->path, emsg(r->db));
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const char *f = (const char *)sqlite3_column_text(st, 1);
		const char *t = (const char *)sqlite3_column_text(st, 2);
		const char *made = (const char *)sqlite3_column_text(st, 5);
		const char *bound = (const char *)sqlite3_column_text(st, 6);
		int beyond = !bound || (t && strcmp(t, bound) > 0) || sqlite3_column_int(st, 7);
		long long seq = sqlite3_column_int64(st, 0), dv = sqlite3_column_int64(st, 4);
		char qf[64], qt[64], why[160] = "";
		if (sqlite3_column_type(st, 3) == SQLITE_NULL)
			snprintf(why, sizeof why, "of no checkpoint");
		else if (!f || !t || !hav_records_day_valid(f) || !hav_records_day_valid(t) ||
			 strcmp(f, t) > 0)
			snprintf(why, sizeof why, "not a day");
		else if (dv >= 2 && beyond)
			snprintf(why, sizeof why, "after the day its checkpoint was made (%.10s), or "
				 "made after today: a prune closes past days only", made ? made : "");
		else if (dv == 1 && beyond)
			snprintf(why, sizeof why, "past %s, the day after the migration to version "
				 "4: only that migration gave a checkpoint days", bound ? bound :
				 "(none)");
		if (*why) {
			(void)hav_cli_quote(f ? f : "", qf, sizeof qf);
			(void)hav_cli_quote(t ? t : "", qt, sizeof qt);
			sqlite3_finalize(st);
			return say(v->bad, sizeof v->bad, 1, "%s: closed day %s..%s (seal %lld): %s",
				   r->path, qf, qt, seq, why);
		}
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE)
		return say(v->bad, sizeof v->bad, 1, "%s: the closed days are unreadable (%s)",
			   r->path, emsg(r->db));
	if ((rc = prep(r, &st, "SELECT seal_seq, seal, sig, digest FROM checkpoint ORDER BY "
		       "seal_seq")) < 0)
		return say(v->bad, sizeof v->bad, 1, "%s: the checkpoint is unreadable (%s)",
			   r->path, emsg(r->db));
	int bad = 0;
	while (!bad && (rc = sqlite3_step(st)) == SQLITE_ROW) {
		int64_t seq = sqlite3_column_int64(st, 0);
		int64_t dv = sqlite3_column_int64(st, 3);
		int has_sig = sqlite3_column_bytes(st, 2) == SIG_LEN;
		uint8_t seal[SEAL_LEN], cd[SEAL_LEN];
		const char *why = NULL;
		int drc = 0;
		if (sqlite3_column_bytes(st, 1) != SEAL_LEN || (dv != 1 && dv != 2)) {
			why = "not a checkpoint (its seal or digest version)";
		} else {
			memcpy(seal, sqlite3_column_blob(st, 1), SEAL_LEN);
			drc = checkpoint_digest(r, (int)dv, seq, seal, cd);
			if (drc == -EBADMSG)
				why = "its closed days are not one day each";
			else if (drc < 0)
				why = "its digest cannot be made";
			/* the chain's start must be signed in a signed store (as ever); a later
			 * checkpoint's signature, when it has one, must hold over its days */
			else if (pub && (seq == start || has_sig) &&
				 (!has_sig ||
				  !check_sig(pub, cd, sqlite3_column_blob(st, 2), SIG_LEN)))
				why = has_sig ? "its signature is not by the site's key" : "not signed";
		}
		if (why)
			bad = say(v->bad, sizeof v->bad, 1, "%s: checkpoint (seal %lld%s): %s", r->path,
				  (long long)seq, seq == start ? ", the chain's start" : "", why);
	}
	sqlite3_finalize(st);
	if (!bad && rc != SQLITE_DONE)
		bad = say(v->bad, sizeof v->bad, 1, "%s: the checkpoint is unreadable (%s)", r->path,
			  emsg(r->db));
	return bad;
}


struct day_span {
	char from[HAV_DAY_SIZE], to[HAV_DAY_SIZE];
};

static int span_cmp(const void *a, const void *b)
{
	return strcmp(((const struct day_span *)a)->from, ((const struct day_span *)b)->from);
}

/* The days a prune split may have left in the store without all their tools: those closed by
 * the chain's start or by a checkpoint with a signature (verify_checkpoints has checked both
 * with the key), never by an unsigned one below the start, which anyone can write (a review:
 * such a checkpoint made verify_days skip a forged person's day). Sorted by from, with to
 * made the running maximum, so that a day is in their union when the last span starting at
 * or before it reaches it. *n spans in *out (free it); 0 or -ENOMEM / an SQLite error. */
static int trusted_closed(hav_records *r, struct day_span **out, size_t *n)
{
	sqlite3_stmt *st;
	size_t cap = 0;
	int rc = prep(r, &st, "SELECT c.from_day, c.to_day FROM closed_day AS c JOIN checkpoint "
		      "AS k ON k.seal_seq = c.seal_seq WHERE k.seal_seq = (SELECT max(seal_seq) "
		      "FROM checkpoint) OR length(k.sig) = ?1");

	*out = NULL;
	*n = 0;
	if (rc < 0)
		return rc;
	sqlite3_bind_int(st, 1, SIG_LEN);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const char *f = (const char *)sqlite3_column_text(st, 0);
		const char *t = (const char *)sqlite3_column_text(st, 1);
		if (!f || !t)
			continue; /* verify_checkpoints named it already */
		if (*n == cap) {
			struct day_span *g = realloc(*out, (cap = cap ? 2 * cap : 64) * sizeof **out);
			if (!g) {
				sqlite3_finalize(st);
				return -ENOMEM;
			}
			*out = g;
		}
		snprintf((*out)[*n].from, HAV_DAY_SIZE, "%s", f);
		snprintf((*out)[*n].to, HAV_DAY_SIZE, "%s", t);
		(*n)++;
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE)
		return sqlite_rc(rc);
	if (*n)
		qsort(*out, *n, sizeof **out, span_cmp);
	for (size_t i = 1; i < *n; i++)
		if (strcmp((*out)[i].to, (*out)[i - 1].to) < 0)
			memcpy((*out)[i].to, (*out)[i - 1].to, HAV_DAY_SIZE);
	return 0;
}

static int day_in(const struct day_span *sp, size_t n, const char *day)
{
	size_t lo = 0, hi = n; /* the first span starting after day */

	while (lo < hi) {
		size_t mid = lo + (hi - lo) / 2;
		if (strcmp(sp[mid].from, day) <= 0)
			lo = mid + 1;
		else
			hi = mid;
	}
	return lo > 0 && strcmp(sp[lo - 1].to, day) >= 0;
}

/* Each person's day (its latest amendment) as the store makes it from its tools (person_day):
 * a row written into the file by another hand is sealed and signed with the rest at the next
 * seal, so the chain alone cannot tell an A(8) that is not its tools' (an audit). 0, or 1
 * with v->bad naming the first such day. */
static int verify_days(hav_records *r, hav_records_verdict *v)
{
	sqlite3_stmt *ops, *tl;
	struct day_span *sp;
	size_t nsp;
	int rc = trusted_closed(r, &sp, &nsp), bad = 0;

	if (rc < 0)
		return say(v->bad, sizeof v->bad, 1, "%s: the closed days are unreadable (%s)",
			   r->path, rc == -ENOMEM ? "out of memory" : emsg(r->db));
	rc = prep(r, &ops, "SELECT day, operator_id, amendment, a8, points, tools FROM "
		  "operator_day o WHERE amendment = (SELECT max(amendment) FROM operator_day p "
		  "WHERE p.day = o.day AND p.operator_id = o.operator_id) ORDER BY day, "
		  "operator_id");
	if (rc < 0) {
		free(sp);
		return say(v->bad, sizeof v->bad, 1, "%s: the people's days are unreadable (%s)",
			   r->path, emsg(r->db));
	}
	if ((rc = prep(r, &tl, TOOLS_OF_DAY)) < 0) {
		sqlite3_finalize(ops);
		free(sp);
		return say(v->bad, sizeof v->bad, 1, "%s: the tools' days are unreadable (%s)",
			   r->path, emsg(r->db));
	}
	while (!bad && (rc = sqlite3_step(ops)) == SQLITE_ROW) {
		const char *day = (const char *)sqlite3_column_text(ops, 0);
		const char *op = (const char *)sqlite3_column_text(ops, 1);
		double a8 = sqlite3_column_double(ops, 3), points = sqlite3_column_double(ops, 4);
		long long tools = sqlite3_column_int64(ops, 5);
		int64_t n;
		double want, pts;
		char qd[64], qo[160];
		/* a day a prune split: its tools are in the export (a tool's amendment 0 moved, a
		 * later amendment of another, sealed after a newer day, left) */
		if (day && day_in(sp, nsp, day))
			continue;
		if ((rc = person_day(tl, day ? day : "", op ? op : "", &want, &pts, &n)) !=
		    SQLITE_DONE)
			break;
		if (fabs(a8 - want) > 1e-9 * want + 1e-12 || fabs(points - pts) > 1e-9 * pts + 1e-9 ||
		    tools != n)
			bad = say(v->bad, sizeof v->bad, 1, "%s: operator_day day %s operator %s "
				  "amendment %lld: A(8) %.6g, points %.6g, %lld tools, where its tools' "
				  "rows give %.6g, %.6g, %lld (ISO 5349-1 eq. 3): a row not made by the "
				  "store", r->path, hav_cli_quote(day ? day : "", qd, sizeof qd),
				  hav_cli_quote(op ? op : "", qo, sizeof qo),
				  (long long)sqlite3_column_int64(ops, 2), a8, points, tools, want, pts,
				  (long long)n);
	}
	sqlite3_finalize(tl);
	sqlite3_finalize(ops);
	free(sp);
	if (!bad && rc != SQLITE_DONE)
		bad = say(v->bad, sizeof v->bad, 1, "%s: the people's days are unreadable (%s)",
			  r->path, emsg(r->db));
	return bad;
}

/* The seal of the row numbered seq (either table); -ENOENT when there is none. */
static int seal_of(hav_records *r, int64_t seq, uint8_t seal[SEAL_LEN])
{
	sqlite3_stmt *st;
	int rc = prep(r, &st, "SELECT seal FROM (SELECT seal_seq, seal FROM device_day "
		      "UNION ALL SELECT seal_seq, seal FROM operator_day) WHERE seal_seq = ?1");

	memset(seal, 0, SEAL_LEN);
	if (rc < 0)
		return rc;
	sqlite3_bind_int64(st, 1, seq);
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW && sqlite3_column_bytes(st, 0) == SEAL_LEN)
		memcpy(seal, sqlite3_column_blob(st, 0), SEAL_LEN);
	sqlite3_finalize(st);
	return rc == SQLITE_ROW ? 0 : rc == SQLITE_DONE ? -ENOENT : sqlite_rc(rc);
}

/* The highest seal number of the store's rows (0: none sealed). */
static int last_seq(hav_records *r, long long *last)
{
	return int_query(r->db, "SELECT coalesce(max(s), 0) FROM (SELECT max(seal_seq) AS s FROM "
			 "device_day UNION ALL SELECT max(seal_seq) FROM operator_day)", last);
}

/* The chain's last seal: its newest sealed row, or where it starts when none is left. */
static int chain_head(hav_records *r, int64_t *seq, uint8_t seal[SEAL_LEN])
{
	long long last = 0;
	int rc = chain_start(r, seq, seal);

	if (rc < 0 || (rc = last_seq(r, &last)) < 0 || last <= *seq)
		return rc;
	*seq = last;
	return seal_of(r, last, seal);
}

struct to_seal {
	int t;
	int64_t id;
};

static int seal_rows(hav_records *r, const char *day, const char *before, size_t *count)
{
	sqlite3_stmt *st, *set_seq[2] = {NULL, NULL}, *set_seal[2] = {NULL, NULL};
	struct to_seal *rows = NULL;
	size_t n = 0, cap = 0;
	uint8_t prev[SEAL_LEN], seal[SEAL_LEN], sig[SIG_LEN], buf[2048];
	int64_t seq;
	int rc;

	if ((rc = chain_head(r, &seq, prev)) < 0)
		return rc;
	rc = prep(r, &st, "SELECT 0 AS t, id, day, operator_id, device_id, amendment FROM "
		  "device_day WHERE seal_seq IS NULL AND (day = ?1 OR (?1 IS NULL AND day < ?2)) "
		  "UNION ALL SELECT 1, id, day, operator_id, '', amendment FROM operator_day "
		  "WHERE seal_seq IS NULL AND (day = ?1 OR (?1 IS NULL AND day < ?2)) "
		  "ORDER BY 3, 1, 4, 5, 6");
	if (rc < 0)
		return rc;
	if (day)
		sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
	if (before)
		sqlite3_bind_text(st, 2, before, -1, SQLITE_TRANSIENT);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (n == cap) {
			struct to_seal *m = realloc(rows, (cap = cap ? cap * 2 : 64) * sizeof *m);
			if (!m) {
				rc = SQLITE_NOMEM;
				break;
			}
			rows = m;
		}
		rows[n].t = sqlite3_column_int(st, 0);
		rows[n++].id = sqlite3_column_int64(st, 1);
	}
	sqlite3_finalize(st);
	rc = rc == SQLITE_DONE ? 0 : sqlite_rc(rc);
	for (int t = 0; t < 2 && rc == 0; t++) {
		char sql[128];
		snprintf(sql, sizeof sql, "UPDATE %s SET seal_seq = ?2 WHERE id = ?1", tables[t]);
		rc = prep(r, &set_seq[t], sql);
		snprintf(sql, sizeof sql, "UPDATE %s SET seal = ?2, sig = ?3 WHERE id = ?1", tables[t]);
		if (rc == 0)
			rc = prep(r, &set_seal[t], sql);
	}
	for (size_t i = 0; i < n && rc == 0; i++) {
		int t = rows[i].t;
		long len;
		sqlite3_bind_int64(set_seq[t], 1, rows[i].id);
		sqlite3_bind_int64(set_seq[t], 2, ++seq);
		if ((rc = step_done(set_seq[t])) < 0)
			break;
		len = encode_row(r, t, rows[i].id, buf, sizeof buf);
		if (len < 0 || (size_t)len > sizeof buf) {
			rc = len < 0 ? (int)len : -EIO;
			break;
		}
		if ((rc = seal_hash(prev, buf, (size_t)len, seal)) < 0)
			break;
		if (r->key && (rc = sign_seal(r->key, seal, sig)) < 0)
			break;
		sqlite3_bind_int64(set_seal[t], 1, rows[i].id);
		sqlite3_bind_blob(set_seal[t], 2, seal, SEAL_LEN, SQLITE_TRANSIENT);
		if (r->key)
			sqlite3_bind_blob(set_seal[t], 3, sig, SIG_LEN, SQLITE_TRANSIENT);
		else
			sqlite3_bind_null(set_seal[t], 3);
		if ((rc = step_done(set_seal[t])) < 0)
			break;
		memcpy(prev, seal, SEAL_LEN);
	}
	for (int t = 0; t < 2; t++) {
		sqlite3_finalize(set_seq[t]);
		sqlite3_finalize(set_seal[t]);
	}
	free(rows);
	*count = rc == 0 ? n : 0;
	return rc;
}

int hav_records_seal(hav_records *r, const char *day, const char *before, size_t *n_rows,
		     char *err, size_t errlen)
{
	size_t n = 0;
	int rc;

	if (n_rows)
		*n_rows = 0;
	if (!r || (day && !hav_records_day_valid(day)) || (!day && !hav_records_day_valid(before)))
		return say(err, errlen, -EINVAL, "seal: a day YYYY-MM-DD is needed");
	/* the pending partials first: they belong in the day before it closes */
	if ((rc = hav_records_flush(r, NULL, err, errlen)) < 0)
		return rc;
	(void)exec(r->db, "PRAGMA synchronous = FULL");
	if ((rc = exec(r->db, "BEGIN IMMEDIATE")) == 0) {
		rc = seal_rows(r, day, before, &n);
		if (rc == 0)
			rc = exec(r->db, "COMMIT");
		if (rc < 0) {
			say(err, errlen, rc, "%s: sealing failed: %s", r->path,
			    rc == -ENOSPC ? "disk or database full" : emsg(r->db));
			(void)exec(r->db, "ROLLBACK");
		}
	} else {
		say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	}
	(void)exec(r->db, "PRAGMA synchronous = NORMAL");
	if (rc == 0 && n_rows)
		*n_rows = n;
	return rc;
}

/* --- verification --- */

int hav_records_verify(hav_records *r, const char *pub_pem, hav_records_verdict *v, char *err,
		       size_t errlen)
{
	sqlite3_stmt *st;
	EVP_PKEY *pub = NULL;
	uint8_t prev[SEAL_LEN] = {0}, seal[SEAL_LEN], buf[2048];
	int64_t want = 1;
	long long n;
	int rc, bad = 0;

	if (!r || !v)
		return -EINVAL;
	memset(v, 0, sizeof *v);
	if (pub_pem && !(pub = load_key(pub_pem, 0, err, errlen)))
		return -EINVAL;
	rc = prep(r, &st, "PRAGMA integrity_check");
	if (rc == 0) {
		rc = sqlite3_step(st);
		if (rc == SQLITE_ROW && strcmp((const char *)sqlite3_column_text(st, 0), "ok")) {
			char m[200];
			esc_msg(m, sizeof m, sqlite3_column_text(st, 0));
			(void)say(v->bad, sizeof v->bad, 1, "%s: the file is corrupt (integrity_check: %s)",
				 r->path, m);
			bad = 1;
		}
		rc = rc == SQLITE_ROW ? 0 : sqlite_rc(rc);
		sqlite3_finalize(st);
	}
	if (rc < 0 || bad) {
		EVP_PKEY_free(pub);
		if (rc < 0 && !bad) {
			(void)say(v->bad, sizeof v->bad, 1, "%s: the file is corrupt (%s)", r->path,
				 emsg(r->db));
			bad = 1;
		}
		return 1;
	}
	/* the chain starts after the store's checkpoint (what was pruned is in its export),
	 * whose signature is checked like a row's */
	{
		int64_t start;
		if ((rc = chain_start(r, &start, prev)) < 0) {
			EVP_PKEY_free(pub);
			(void)say(v->bad, sizeof v->bad, 1, "%s: the checkpoint is unreadable (%s)",
				  r->path, emsg(r->db));
			return 1;
		}
		v->first = start + 1;
		v->last = start;
		memcpy(v->start, prev, SEAL_LEN);
		memcpy(v->head, prev, SEAL_LEN);
		want = start + 1;
		if (verify_checkpoints(r, pub, start, v)) {
			EVP_PKEY_free(pub);
			return 1;
		}
	}
	rc = prep(r, &st, "SELECT t, id, seal_seq, seal, sig, day, operator_id, device_id, amendment "
		  "FROM (SELECT 0 AS t, id, seal_seq, seal, sig, day, operator_id, device_id, "
		  "amendment FROM device_day WHERE seal_seq IS NOT NULL UNION ALL SELECT 1, id, "
		  "seal_seq, seal, sig, day, operator_id, '', amendment FROM operator_day WHERE "
		  "seal_seq IS NOT NULL) ORDER BY seal_seq, t");
	while (rc == 0 && (rc = sqlite3_step(st)) == SQLITE_ROW) {
		int t = sqlite3_column_int(st, 0);
		rc = 0;
		int64_t seq = sqlite3_column_int64(st, 2);
		const char *why = NULL;
		long len = encode_row(r, t, sqlite3_column_int64(st, 1), buf, sizeof buf);

		if (sqlite3_column_type(st, 2) != SQLITE_INTEGER || seq != want)
			why = seq < want ? "seal number repeated or out of order"
					 : "seal number out of order: a sealed record before it is missing";
		else if (len == -EBADMSG)
			why = "it has values in columns its encoding 1 does not seal (schema 3's, "
			      "added after it was sealed)";
		else if (len == -EPROTO)
			why = "its encoding version is neither 1 nor 2 (altered)";
		else if (len < 0 || (size_t)len > sizeof buf ||
			 seal_hash(prev, buf, (size_t)len, seal) < 0 ||
			 sqlite3_column_bytes(st, 3) != SEAL_LEN ||
			 memcmp(seal, sqlite3_column_blob(st, 3), SEAL_LEN))
			why = "its seal does not match its contents and the chain (altered, replaced, "
			      "or a record before it removed or reordered)";
		else if (pub && sqlite3_column_type(st, 4) == SQLITE_NULL)
			why = "not signed";
		else if (pub && !check_sig(pub, seal, sqlite3_column_blob(st, 4),
					   (size_t)sqlite3_column_bytes(st, 4)))
			why = "its signature is not by the site's key";
		if (why) {
			char d[64], o[160], dv[160];
			esc(d, sizeof d, sqlite3_column_text(st, 5));
			esc(o, sizeof o, sqlite3_column_text(st, 6));
			esc(dv, sizeof dv, sqlite3_column_text(st, 7));
			(void)say(v->bad, sizeof v->bad, 1, "%s: %s day %s operator %s%s%s amendment %lld "
				 "(seal %lld): %s", r->path, tables[t], d, o, t ? "" : " device ",
				 t ? "" : dv, (long long)sqlite3_column_int64(st, 8), (long long)seq,
				 why);
			bad = 1;
			break;
		}
		memcpy(prev, seal, SEAL_LEN);
		memcpy(v->head, seal, SEAL_LEN);
		v->last = seq;
		want++;
		v->rows++;
		v->signed_rows += pub != NULL;
	}
	if (rc == SQLITE_ROW || rc == SQLITE_DONE)
		rc = 0;
	else if (rc > 0)
		rc = sqlite_rc(rc);
	if (st)
		sqlite3_finalize(st);
	EVP_PKEY_free(pub);
	if (rc < 0 && !bad) {
		(void)say(v->bad, sizeof v->bad, 1, "%s: the file is corrupt (%s)", r->path,
			 emsg(r->db));
		return 1;
	}
	if (bad || verify_days(r, v))
		return 1;
	if (int_query(r->db, "SELECT count(DISTINCT day) FROM (SELECT day FROM device_day WHERE "
		      "seal_seq IS NOT NULL UNION ALL SELECT day FROM operator_day WHERE seal_seq "
		      "IS NOT NULL)", &n) == 0)
		v->days = (size_t)n;
	if (int_query(r->db, "SELECT (SELECT count(*) FROM device_day WHERE seal_seq IS NULL) + "
		      "(SELECT count(*) FROM operator_day WHERE seal_seq IS NULL)", &n) == 0)
		v->unsealed = (size_t)n;
	return 0;
}

/* --- retention: the chain's oldest part moved to an export store --- */

/* The seal number up to which rows may be pruned: the rows of days before `before` that come
 * before the first seal of a later day (a prefix of the chain, so what is left still starts
 * at one seal); 0 when there is nothing. */
static int prune_upto(hav_records *r, const char *before, int64_t after, int64_t *upto)
{
	long long later = 0, last = 0;
	int rc = last_seq(r, &last);
	sqlite3_stmt *st;

	*upto = 0;
	if (rc < 0)
		return rc;
	rc = prep(r, &st, "SELECT min(s) FROM (SELECT min(seal_seq) AS s FROM device_day WHERE "
		  "seal_seq IS NOT NULL AND day >= ?1 UNION ALL SELECT min(seal_seq) FROM "
		  "operator_day WHERE seal_seq IS NOT NULL AND day >= ?1)");
	if (rc < 0)
		return rc;
	sqlite3_bind_text(st, 1, before, -1, SQLITE_TRANSIENT);
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL)
		later = sqlite3_column_int64(st, 0);
	sqlite3_finalize(st);
	if (rc != SQLITE_ROW)
		return sqlite_rc(rc);
	*upto = later ? later - 1 : last;
	if (*upto <= after)
		*upto = 0;
	return 0;
}

static int copy_rows(hav_records *r, int64_t from, int64_t upto)
{
	sqlite3_stmt *st;
	int rc = 0;

	for (int t = 0; t < 2 && rc == 0; t++) {
		char sql[1400];
		/* the columns named: a later migration's added column must not shift them */
		const char *cols = t ? "id, " OP_COLS ", seal_seq, seal, sig"
				     : "id, " DEV_ALL ", seal_seq, seal, sig";
		snprintf(sql, sizeof sql, "INSERT INTO x.%s (%s) SELECT %s FROM main.%s WHERE "
			 "seal_seq BETWEEN ?1 AND ?2 ORDER BY seal_seq", tables[t], cols, cols,
			 tables[t]);
		if ((rc = prep(r, &st, sql)) < 0)
			break;
		sqlite3_bind_int64(st, 1, from);
		sqlite3_bind_int64(st, 2, upto);
		rc = step_done(st);
		sqlite3_finalize(st);
	}
	if (rc == 0)
		rc = exec(r->db, "INSERT INTO x.checkpoint (seal_seq, seal, sig, export, made, "
			  "digest) SELECT seal_seq, seal, sig, export, made, digest FROM "
			  "main.checkpoint WHERE seal_seq = (SELECT max(seal_seq) FROM "
			  "main.checkpoint);"
			  "INSERT INTO x.closed_day SELECT * FROM main.closed_day WHERE seal_seq = "
			  "(SELECT max(seal_seq) FROM main.checkpoint)");
	return rc;
}

/* Record the checkpoint (the row at seal `upto`: its seal, and with the key the checkpoint's
 * own signature) and delete the rows exported, from..upto. */
static int cut_rows(hav_records *r, int64_t from, int64_t upto, const char *export_path)
{
	sqlite3_stmt *st;
	char made[HAV_UTC_SIZE];
	uint8_t seal[SEAL_LEN], digest[SEAL_LEN], sig[SIG_LEN];
	int rc;

	hav_utc_string((int64_t)time(NULL), made, sizeof made);
	if ((rc = seal_of(r, upto, seal)) < 0)
		return rc;
	/* the days whose rows move (each once): closed from now on, and signed with the
	 * checkpoint (its digest 2) */
	if ((rc = prep(r, &st, "INSERT INTO closed_day SELECT ?2, day, day FROM (SELECT day FROM "
		       "device_day WHERE seal_seq BETWEEN ?1 AND ?2 UNION SELECT day FROM "
		       "operator_day WHERE seal_seq BETWEEN ?1 AND ?2)")) < 0)
		return rc;
	sqlite3_bind_int64(st, 1, from);
	sqlite3_bind_int64(st, 2, upto);
	rc = step_done(st);
	sqlite3_finalize(st);
	if (rc < 0)
		return rc;
	if (r->key && ((rc = checkpoint_digest(r, 2, upto, seal, digest)) < 0 ||
		       (rc = sign_seal(r->key, digest, sig)) < 0))
		return rc;
	rc = prep(r, &st, "INSERT INTO checkpoint (seal_seq, seal, sig, export, made, digest) "
		  "VALUES (?1, ?2, ?3, ?4, ?5, 2)");
	if (rc < 0)
		return rc;
	sqlite3_bind_int64(st, 1, upto);
	sqlite3_bind_blob(st, 2, seal, SEAL_LEN, SQLITE_TRANSIENT);
	if (r->key)
		sqlite3_bind_blob(st, 3, sig, SIG_LEN, SQLITE_TRANSIENT);
	else
		sqlite3_bind_null(st, 3);
	sqlite3_bind_text(st, 4, export_path, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 5, made, -1, SQLITE_TRANSIENT);
	rc = step_done(st);
	sqlite3_finalize(st);
	for (int t = 0; t < 2 && rc == 0; t++) {
		char sql[120];
		snprintf(sql, sizeof sql, "DELETE FROM %s WHERE seal_seq BETWEEN ?1 AND ?2", tables[t]);
		if ((rc = prep(r, &st, sql)) < 0)
			break;
		sqlite3_bind_int64(st, 1, from);
		sqlite3_bind_int64(st, 2, upto);
		rc = step_done(st);
		sqlite3_finalize(st);
	}
	return rc;
}

int hav_records_prune(hav_records *r, const char *before, const char *export_path,
		      hav_records_pruned *out, char *err, size_t errlen)
{
	hav_records *x;
	hav_records_verdict v;
	uint8_t start_seal[SEAL_LEN], head[SEAL_LEN];
	int64_t start, upto;
	long long signed_rows = 0;
	sqlite3_stmt *st;
	int rc;

	if (out)
		memset(out, 0, sizeof *out);
	if (!r || !hav_records_day_valid(before) || !export_path || !*export_path)
		return say(err, errlen, -EINVAL, "prune: a day YYYY-MM-DD and an export file are "
			   "needed");
	if ((rc = hav_records_flush(r, NULL, err, errlen)) < 0)
		return rc;
	if ((rc = chain_start(r, &start, start_seal)) < 0 ||
	    (rc = prune_upto(r, before, start, &upto)) < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	if (!upto)
		return 0;   /* nothing sealed before that day: no export is made */
	/* a signed chain stays signed: its checkpoint is signed too, so the key is needed */
	if (!r->key && (rc = int_query(r->db, "SELECT count(*) FROM device_day WHERE sig IS NOT "
				      "NULL", &signed_rows)) == 0 && signed_rows > 0)
		return say(err, errlen, -EINVAL, "%s: its seals are signed: pruning needs the "
			   "site's signing key ([store] signing_key)", r->path);
	/* SQLite reads "file:" names as URIs (a name that could reach another file) */
	if (!strncmp(export_path, "file:", 5))
		return say(err, errlen, -EINVAL, "%s: an export is a file name, not a URI",
			   export_path);
	/* 1. the export: a new store (never an existing file) with the rows and the checkpoint
	 *    the chain started from, written whole with synchronous = FULL */
	if ((rc = regular_or_absent(export_path, err, errlen)) != 0)
		return rc < 0 ? rc : say(err, errlen, -EEXIST, "%s: exists: an export is never "
					 "written over", export_path);
	if (!(x = hav_records_open(export_path, HAV_RECORDS_CREATE, err, errlen))) {
		rc = -(errno ? errno : EIO);
		remove_store_files(export_path);  /* this call's own, half made */
		return rc;
	}
	hav_records_close(x);
	rc = prep(r, &st, "ATTACH DATABASE ?1 AS x");
	if (rc == 0) {
		sqlite3_bind_text(st, 1, export_path, -1, SQLITE_TRANSIENT);
		rc = step_done(st);
		sqlite3_finalize(st);
	}
	if (rc == 0 && (rc = exec(r->db, "PRAGMA x.synchronous = FULL")) == 0 &&
	    (rc = exec(r->db, "BEGIN IMMEDIATE")) == 0) {
		rc = copy_rows(r, start + 1, upto);
		rc = rc ? rc : exec(r->db, "COMMIT");
		if (rc)
			(void)exec(r->db, "ROLLBACK");
	}
	if (rc < 0)
		say(err, errlen, rc, "%s: the export failed: %s", export_path,
		    rc == -ENOSPC ? "disk or database full" : emsg(r->db));
	if (exec(r->db, "DETACH DATABASE x") < 0 && rc == 0)
		rc = say(err, errlen, -EIO, "%s: %s", export_path, emsg(r->db));
	/* 2. the export read back on its own: its chain holds and ends at seal `upto` */
	if (rc == 0 && !(x = hav_records_open(export_path, HAV_RECORDS_READONLY, err, errlen)))
		rc = -EIO;
	if (rc == 0) {
		int vr = hav_records_verify(x, NULL, &v, err, errlen);
		hav_records_close(x);
		if ((rc = seal_of(r, upto, head)) < 0)
			say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
		else if (vr != 0 || v.first != start + 1 || v.last != upto ||
			 memcmp(v.start, start_seal, SEAL_LEN) || memcmp(v.head, head, SEAL_LEN))
			rc = say(err, errlen, -EIO, "%s: the export does not verify (%s); nothing "
				 "was pruned", export_path, v.bad[0] ? v.bad : "not the rows pruned");
	}
	if (rc < 0) {
		/* the export is this call's own file (it did not exist): a failed one is removed,
		 * so that a retry under the same name can be made */
		remove_store_files(export_path);
		return rc;
	}
	/* 3. only then: the checkpoint and the rows' removal, one transaction, synchronous */
	(void)exec(r->db, "PRAGMA synchronous = FULL");
	if ((rc = exec(r->db, "BEGIN IMMEDIATE")) == 0) {
		rc = cut_rows(r, start + 1, upto, export_path);
		rc = rc ? rc : exec(r->db, "COMMIT");
		if (rc) {
			say(err, errlen, rc, "%s: pruning failed (the export %s is whole): %s",
			    r->path, export_path, emsg(r->db));
			(void)exec(r->db, "ROLLBACK");
		}
	} else {
		say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	}
	(void)exec(r->db, "PRAGMA synchronous = NORMAL");
	if (rc == 0 && out) {
		out->first = start + 1;
		out->last = upto;
		out->rows = v.rows;
	}
	return rc;
}

/* --- a person's day, read back (the report) --- */

long hav_records_days(hav_records *r, const char *operator_id, const char *from, const char *to,
		      char (*days)[32], size_t cap, char *err, size_t errlen)
{
	sqlite3_stmt *st;
	long n = 0;
	int rc;

	if (!r || !operator_id || !hav_operator_id_valid(operator_id) ||
	    (from && !hav_records_day_valid(from)) || (to && !hav_records_day_valid(to)) ||
	    (cap && !days))
		return say(err, errlen, -EINVAL, "bad operator id, day or buffer");
	rc = prep(r, &st, "SELECT DISTINCT day FROM operator_day WHERE operator_id = ?1 AND "
		  "(?2 IS NULL OR day >= ?2) AND (?3 IS NULL OR day <= ?3) ORDER BY day");
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	sqlite3_bind_text(st, 1, operator_id, -1, SQLITE_TRANSIENT);
	if (from)
		sqlite3_bind_text(st, 2, from, -1, SQLITE_TRANSIENT);
	if (to)
		sqlite3_bind_text(st, 3, to, -1, SQLITE_TRANSIENT);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		const unsigned char *d = sqlite3_column_text(st, 0);
		if ((size_t)n < cap)
			snprintf(days[n], sizeof days[n], "%s", d ? (const char *)d : "");
		n++;
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	return n;
}

static double col_double(sqlite3_stmt *st, int i)
{
	return sqlite3_column_type(st, i) == SQLITE_NULL ? NAN : sqlite3_column_double(st, i);
}

static void col_text(sqlite3_stmt *st, int i, char *out, size_t cap)
{
	const unsigned char *t = sqlite3_column_text(st, i);

	snprintf(out, cap, "%s", t ? (const char *)t : "");
}

/* A times column (flag_s, mode_s) into v, at most cap. */
static unsigned col_times(sqlite3_stmt *st, int i, double *v, unsigned cap)
{
	const uint8_t *b = sqlite3_column_blob(st, i);  /* first: then its size (SQLite's rule) */

	return times_of(b, sqlite3_column_bytes(st, i), v, cap);
}

/* seal_seq, seal, sig at columns i, i + 1, i + 2 */
static void col_seal(sqlite3_stmt *st, int i, hav_records_sealinfo *s)
{
	memset(s, 0, sizeof *s);
	if (sqlite3_column_type(st, i) == SQLITE_NULL)
		return;
	s->seq = sqlite3_column_int64(st, i);
	if (sqlite3_column_bytes(st, i + 1) == SEAL_LEN)
		memcpy(s->seal, sqlite3_column_blob(st, i + 1), SEAL_LEN);
	s->is_signed = sqlite3_column_bytes(st, i + 2) == SIG_LEN;
}

int hav_records_oldest_sealed(hav_records *r, char day[32], char *err, size_t errlen)
{
	sqlite3_stmt *st;
	int rc = prep(r, &st, "SELECT min(day) FROM (SELECT min(day) AS day FROM device_day WHERE "
		      "seal_seq IS NOT NULL UNION ALL SELECT min(day) FROM operator_day WHERE "
		      "seal_seq IS NOT NULL)");

	day[0] = 0;
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	rc = sqlite3_step(st);
	if (rc == SQLITE_ROW && sqlite3_column_type(st, 0) != SQLITE_NULL)
		col_text(st, 0, day, 32);
	sqlite3_finalize(st);
	if (rc != SQLITE_ROW)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	return day[0] != 0;
}

/* A device row (DEV_ALL, then seal_seq, seal, sig) into a tool. */
static void read_tool(sqlite3_stmt *st, struct hav_records_tool *t)
{
	hav_records_partial *p = &t->p;

	memset(t, 0, sizeof *t);
	col_text(st, 0, p->day, sizeof p->day);
	col_text(st, 1, p->operator_id, sizeof p->operator_id);
	col_text(st, 2, p->device_id, sizeof p->device_id);
	t->amendment = sqlite3_column_int(st, 3);
	col_text(st, 4, p->daemon_id, sizeof p->daemon_id);
	col_text(st, 5, p->trigger, sizeof p->trigger);
	for (int i = 0; i < 3; i++)
		p->ahw[i] = col_double(st, 6 + i);
	p->ahv = col_double(st, 9);
	p->trigger_s = col_double(st, 10);
	p->a8 = col_double(st, 11);
	p->points = col_double(st, 12);
	p->excluded_s = col_double(st, 13);
	p->idle_s = col_double(st, 14);
	p->flags_seen = (uint32_t)sqlite3_column_int64(st, 15);
	p->n_flags = col_times(st, 16, p->flag_s, HAV_RECORDS_FLAGS);
	p->declared_ahv = col_double(st, 17);
	p->declared_a8 = col_double(st, 18);
	/* 19: ratio, made from a8 and declared_a8 again by whoever shows it */
	p->calib_time_s = sqlite3_column_int64(st, 20);
	p->calib_deviation_pct = col_double(st, 21);
	for (int i = 0; i < 3; i++)
		p->sensitivity_mv[i] = NAN;
	/* schema 3's columns: what encoding 2 seals; a row of encoding 1 has none recorded (and
	 * values there, which its seal does not cover, are not shown as the record) */
	if ((t->schema3 = dev_encoding(st, DEV_ENC) == DEV_ENC2)) {
		col_text(st, DEV_ENC + 1, p->tool_model, sizeof p->tool_model);
		col_text(st, DEV_ENC + 2, p->sensor_model, sizeof p->sensor_model);
		for (int i = 0; i < 3; i++)
			p->sensitivity_mv[i] = col_double(st, DEV_ENC + 3 + i);
		col_text(st, DEV_ENC + 6, p->mounting, sizeof p->mounting);
		p->n_modes = col_times(st, DEV_ENC + 7, p->mode_s, HAV_RECORDS_MODES);
	}
	col_seal(st, DEV_NALL, &t->seal);
}

int hav_records_day_load(hav_records *r, const char *operator_id, const char *day,
			 hav_records_day *d, char *err, size_t errlen)
{
	sqlite3_stmt *st;
	long long n;
	int rc, found = 0;

	if (!r || !d || !operator_id || !hav_operator_id_valid(operator_id) ||
	    !hav_records_day_valid(day))
		return say(err, errlen, -EINVAL, "bad operator or day");
	memset(d, 0, sizeof *d);
	snprintf(d->operator_id, sizeof d->operator_id, "%s", operator_id);
	snprintf(d->day, sizeof d->day, "%s", day);
	/* the person's day: its latest amendment */
	rc = prep(r, &st, "SELECT amendment, a8, points, status, seal_seq, seal, sig FROM "
		  "operator_day WHERE day = ?1 AND operator_id = ?2 ORDER BY amendment DESC LIMIT 1");
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 2, operator_id, -1, SQLITE_TRANSIENT);
	if ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		found = 1;
		d->amendment = sqlite3_column_int(st, 0);
		d->a8 = col_double(st, 1);
		d->points = col_double(st, 2);
		col_text(st, 3, d->status, sizeof d->status);
		col_seal(st, 4, &d->seal);
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_ROW && rc != SQLITE_DONE)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	if (!found) {
		memset(d, 0, sizeof *d);
		return 0;
	}
	/* each tool's latest amendment, in device order (as the day row was made) */
	rc = prep(r, &st, "SELECT " DEV_ALL ", seal_seq, seal, sig FROM device_day AS a WHERE "
		  "day = ?1 AND operator_id = ?2 AND amendment = (SELECT max(amendment) FROM "
		  "device_day AS b WHERE b.day = a.day AND b.operator_id = a.operator_id AND "
		  "b.device_id = a.device_id) ORDER BY device_id");
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 2, operator_id, -1, SQLITE_TRANSIENT);
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		if (d->n_tools < HAV_RECORDS_DAY_TOOLS)
			read_tool(st, &d->tools[d->n_tools++]);
		else
			d->n_more++;
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	rc = prep(r, &st, "SELECT (SELECT count(*) FROM device_day WHERE day = ?1 AND "
		  "operator_id = ?2 AND amendment > 0) + (SELECT count(*) FROM operator_day WHERE "
		  "day = ?1 AND operator_id = ?2 AND amendment > 0)");
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	sqlite3_bind_text(st, 1, day, -1, SQLITE_TRANSIENT);
	sqlite3_bind_text(st, 2, operator_id, -1, SQLITE_TRANSIENT);
	rc = sqlite3_step(st);
	n = rc == SQLITE_ROW ? sqlite3_column_int64(st, 0) : 0;
	sqlite3_finalize(st);
	if (rc != SQLITE_ROW)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	d->n_amended = (size_t)n;
	return 1;
}

/* --- history --- */

/* What history selects: DEV_ALL, then these (the seal, as hex) */
#define HIST_COLS DEV_ALL ", seal_seq, seal"
#define HIST_SEAL DEV_NALL

enum { HIST_VALUE, HIST_TIMES, HIST_TRIPLE };

/* The fields in their order (docs/records.md): the columns of encoding 1 and the seal, then
 * schema 3's (only a row of encoding 2 has them: another one prints them as not recorded). */
static const struct hist_field {
	const char *name;
	int col;                  /* its first column among HIST_COLS */
	int kind;                 /* HIST_TIMES: a times blob; HIST_TRIPLE: three REAL columns */
	int enc2;                 /* schema 3's */
} hist_fields[] = {
	{"day", 0, HIST_VALUE, 0}, {"operator_id", 1, HIST_VALUE, 0},
	{"device_id", 2, HIST_VALUE, 0}, {"amendment", 3, HIST_VALUE, 0},
	{"daemon_id", 4, HIST_VALUE, 0}, {"trigger", 5, HIST_VALUE, 0},
	{"ahw_x", 6, HIST_VALUE, 0}, {"ahw_y", 7, HIST_VALUE, 0}, {"ahw_z", 8, HIST_VALUE, 0},
	{"ahv", 9, HIST_VALUE, 0}, {"trigger_s", 10, HIST_VALUE, 0}, {"a8", 11, HIST_VALUE, 0},
	{"points", 12, HIST_VALUE, 0}, {"excluded_s", 13, HIST_VALUE, 0},
	{"idle_s", 14, HIST_VALUE, 0}, {"flags_seen", 15, HIST_VALUE, 0},
	{"flag_s", 16, HIST_TIMES, 0}, {"declared_ahv", 17, HIST_VALUE, 0},
	{"declared_a8", 18, HIST_VALUE, 0}, {"ratio", 19, HIST_VALUE, 0},
	{"calib_time_s", 20, HIST_VALUE, 0}, {"calib_deviation_pct", 21, HIST_VALUE, 0},
	{"seal_seq", HIST_SEAL, HIST_VALUE, 0}, {"seal", HIST_SEAL + 1, HIST_VALUE, 0},
	{"tool_model", DEV_ENC + 1, HIST_VALUE, 1}, {"sensor_model", DEV_ENC + 2, HIST_VALUE, 1},
	{"sensitivity_mv", DEV_ENC + 3, HIST_TRIPLE, 1}, {"mounting", DEV_ENC + 6, HIST_VALUE, 1},
	{"mode_s", DEV_ENC + 7, HIST_TIMES, 1}};
#define HIST_N (int)(sizeof hist_fields / sizeof *hist_fields)

static void json_string(FILE *out, const unsigned char *s)
{
	fputc('"', out);
	for (; s && *s; s++) {
		if (*s == '"' || *s == '\\')
			fprintf(out, "\\%c", *s);
		else if (*s < 0x20 || *s >= 0x7f)
			fprintf(out, "\\u%04x", *s);
		else
			fputc(*s, out);
	}
	fputc('"', out);
}

static void csv_string(FILE *out, const unsigned char *s)
{
	int quote = 0;
	/* a field a spreadsheet would run as a formula (OWASP "CSV injection": = + - @, a tab, a
	 * CR) is led by a ' and so stays text: a device id may start with -, and an edited store
	 * holds anything. Numbers are never text here (print_value), so none is changed. */
	int formula = s && (*s == '=' || *s == '+' || *s == '-' || *s == '@' || *s == '\t' ||
			    *s == '\r');

	for (const unsigned char *c = s; c && *c; c++)
		quote |= *c == ',' || *c == '"' || *c < 0x20;
	if (quote)
		fputc('"', out);
	if (formula)
		fputc('\'', out);
	for (; s && *s; s++) {
		if (*s == '"')
			fputc('"', out);
		fputc(*s < 0x20 ? '?' : *s, out);
	}
	if (quote)
		fputc('"', out);
}

/* a number; one that is not finite (NaN, or an infinity a hostile store holds) is JSON's
 * null, an empty CSV field: JSON has no inf */
static void print_number(FILE *out, double v, int format)
{
	if (isfinite(v))
		fprintf(out, "%.17g", v);
	else
		fputs(format == HAV_RECORDS_JSON ? "null" : "", out);
}

/* a JSON array, or ;-separated in CSV */
static void print_list(FILE *out, const double *v, int n, int format)
{
	int json = format == HAV_RECORDS_JSON;

	fputs(json ? "[" : "", out);
	for (int k = 0; k < n; k++) {
		fputs(k ? (json ? "," : ";") : "", out);
		print_number(out, v[k], format);
	}
	fputs(json ? "]" : "", out);
}

/* One field of the current row; enc2: the row is of encoding 2 (it has schema 3's fields). */
static void print_value(FILE *out, sqlite3_stmt *st, const struct hist_field *f, int format,
			int enc2)
{
	double v[TIMES_MAX];
	int i = f->col;

	if (f->kind == HIST_TRIPLE) {
		for (int k = 0; k < 3; k++)
			v[k] = enc2 ? col_double(st, i + k) : NAN;
		print_list(out, v, 3, format);
		return;
	}
	switch (f->enc2 && !enc2 ? SQLITE_NULL : sqlite3_column_type(st, i)) {
	case SQLITE_NULL: fputs(format == HAV_RECORDS_JSON ? "null" : "", out); break;
	case SQLITE_INTEGER: fprintf(out, "%lld", (long long)sqlite3_column_int64(st, i)); break;
	case SQLITE_FLOAT: print_number(out, sqlite3_column_double(st, i), format); break;
	case SQLITE_BLOB:
		if (f->kind == HIST_TIMES) {
			print_list(out, v, (int)col_times(st, i, v, TIMES_MAX), format);
		} else {
			const uint8_t *b = sqlite3_column_blob(st, i);
			int n = sqlite3_column_bytes(st, i);
			fputs(format == HAV_RECORDS_JSON ? "\"" : "", out);
			for (int k = 0; k < n; k++)
				fprintf(out, "%02x", b[k]);
			fputs(format == HAV_RECORDS_JSON ? "\"" : "", out);
		}
		break;
	default:
		if (format == HAV_RECORDS_JSON)
			json_string(out, sqlite3_column_text(st, i));
		else
			csv_string(out, sqlite3_column_text(st, i));
	}
}

long hav_records_history(hav_records *r, const char *operator_id, const char *device_id,
			 const char *from, const char *to, int format, FILE *out, char *err,
			 size_t errlen)
{
	sqlite3_stmt *st;
	long n = 0;
	int rc;

	if (!r || !out || (!operator_id == !device_id))
		return -EINVAL;
	rc = prep(r, &st, operator_id
		  ? "SELECT " HIST_COLS " FROM device_day WHERE operator_id = ?1 AND "
		    "(?2 IS NULL OR day >= ?2) AND (?3 IS NULL OR day <= ?3) "
		    "ORDER BY day, operator_id, device_id, amendment"
		  : "SELECT " HIST_COLS " FROM device_day WHERE device_id = ?1 AND "
		    "(?2 IS NULL OR day >= ?2) AND (?3 IS NULL OR day <= ?3) "
		    "ORDER BY day, operator_id, device_id, amendment");
	if (rc < 0)
		return say(err, errlen, rc, "%s: %s", r->path, emsg(r->db));
	sqlite3_bind_text(st, 1, operator_id ? operator_id : device_id, -1, SQLITE_TRANSIENT);
	if (from)
		sqlite3_bind_text(st, 2, from, -1, SQLITE_TRANSIENT);
	if (to)
		sqlite3_bind_text(st, 3, to, -1, SQLITE_TRANSIENT);
	if (format == HAV_RECORDS_CSV)
		for (int i = 0; i < HIST_N; i++)
			fprintf(out, "%s%s", hist_fields[i].name, i + 1 < HIST_N ? "," : "\n");
	while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
		int enc2 = dev_encoding(st, DEV_ENC) == DEV_ENC2;
		if (format == HAV_RECORDS_JSON)
			fputc('{', out);
		for (int i = 0; i < HIST_N; i++) {
			if (format == HAV_RECORDS_JSON)
				fprintf(out, "\"%s\":", hist_fields[i].name);
			print_value(out, st, &hist_fields[i], format, enc2);
			fputs(i + 1 < HIST_N ? "," : format == HAV_RECORDS_JSON ? "}\n" : "\n", out);
		}
		n++;
	}
	sqlite3_finalize(st);
	if (rc != SQLITE_DONE)
		return say(err, errlen, sqlite_rc(rc), "%s: %s", r->path, emsg(r->db));
	return n;
}
