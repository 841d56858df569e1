// SPDX-License-Identifier: MIT
// havfleet's exposure record store: one SQLite file of the rows per (operator, device, day)
// and per (operator, day), sealed day by day into a SHA-256 hash chain, each seal optionally
// signed with the site's Ed25519 key. No DDS here: havfleet feeds it partials; the commands
// `havfleet seal | verify | history` work on the file. Schema, canonical encoding and how an
// auditor verifies: docs/records.md.
#ifndef HAV_RECORDS_H
#define HAV_RECORDS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define HAV_RECORDS_SCHEMA 4     /**< the schema version this program writes (user_version) */
#define HAV_RECORDS_FLAGS  16    /**< flag_s entries kept (Partial.flag_s bound) */
#define HAV_RECORDS_MODES  16    /**< mode_s entries kept (Partial.mode_s bound) */

/** One partial exposure as the store keeps it (a havtune Partial sample, less its live
 *  fields active and run_ahv). Strings are C strings within their arrays. */
typedef struct hav_records_partial {
	char device_id[64];
	char operator_id[64];     /**< "unassigned": stored, but counted to nobody's day */
	char day[32];             /**< YYYY-MM-DD */
	char daemon_id[64];       /**< the publishing havd ("" when unknown) */
	char trigger[16];         /**< always | fop | level ("" when unknown) */
	double ahw[3];            /**< a_hw x y z over the trigger time, m/s^2 */
	double ahv, trigger_s, a8, points, excluded_s, idle_s;
	uint32_t flags_seen;
	unsigned n_flags;         /**< entries of flag_s, 0..HAV_RECORDS_FLAGS */
	double flag_s[HAV_RECORDS_FLAGS];
	double declared_ahv;      /**< NaN: none configured */
	double declared_a8;       /**< NaN: none */
	int64_t calib_time_s;     /**< 0: no check on record */
	double calib_deviation_pct; /**< NaN: none */
	/* schema 3: the tool and the instrument chain, the absorber's modes */
	char tool_model[64];      /**< the tool's model (havd.conf [operators] models); "" none */
	char sensor_model[32];    /**< the handle sensor's model as its producer said; "" unknown */
	double sensitivity_mv[3]; /**< its sensitivity per handle axis, mV per m/s^2, 1e-3..1e5;
				   *   0: none (a digital sensor, as the shm header says); NaN unknown */
	char mounting[16];        /**< adaptor | clamp | stud | adhesive | magnet; "" not
				   *   recorded or not said (put keeps "unknown" as "") */
	unsigned n_modes;         /**< entries of mode_s, 0..HAV_RECORDS_MODES */
	double mode_s[HAV_RECORDS_MODES]; /**< trigger time in absorber mode i, s (Partial.mode_s:
				   *   the order of dsp/partial.h enum hav_partial_mode) */
} hav_records_partial;

typedef struct hav_records hav_records;

/** hav_records_open flags. */
enum {
	HAV_RECORDS_CREATE = 1,   /**< make the file (and its schema) when it does not exist */
	HAV_RECORDS_READONLY = 2, /**< read only (verify, history): the file is not changed, not
				   *   even its journal mode; a file of an older schema is read into
				   *   memory and migrated there */
};

/**
 * Open (or create) a store. The path, and its -wal, -shm and -journal companions when they
 * exist, must be regular files (a symbolic link is not followed, a FIFO is never opened); an
 * existing file must be a havfleet store of this or an older schema (older ones are migrated,
 * one version at a time, each step in its own transaction).
 * @param path   the database file
 * @param flags  0, HAV_RECORDS_CREATE or HAV_RECORDS_READONLY
 * @param err    one line naming the file on failure
 * @return the store, or NULL with errno: ENOENT (no file and no CREATE), EINVAL (not a regular
 *         file, not a havfleet store), EPROTO (a newer schema than HAV_RECORDS_SCHEMA), EIO
 *         (SQLite failed, the file is damaged), ENOMEM
 */
hav_records *hav_records_open(const char *path, int flags, char *err, size_t errlen);

/** Write what is buffered (one try), then close. NULL-safe. */
void hav_records_close(hav_records *r);

/**
 * 1 when the store was of an older schema and opened read only: it was read into memory and
 * migrated there (the file untouched), so it is a snapshot of the file at the open; a reader
 * that keeps a store open (havweb) opens such a one anew for each request.
 */
int hav_records_is_copy(const hav_records *r);

/** The schema version of an open store (HAV_RECORDS_SCHEMA once open). */
int hav_records_version(const hav_records *r);

/** 1 when this open found the file there but empty (no schema) and made a store of it: a
 *  store truncated to nothing is made anew, so havfleet says so as an ALERT line. */
int hav_records_was_empty(const hav_records *r);

/**
 * Load the site's Ed25519 private key (PEM, PKCS#8) that signs every seal from now on. The
 * file must be a regular file, not a link, of at most 64 KiB.
 * @return 0, -EINVAL (hostile file, not PEM, not Ed25519; err names the file), -errno
 */
int hav_records_set_key(hav_records *r, const char *pem_path, char *err, size_t errlen);

/**
 * Take a partial (state, not events): buffered until hav_records_flush. Checks ids, day and
 * numbers as havfleet's join does; the schema-3 fields (the tool's model, the sensor chain, the
 * modes) describe the measurement, and one that breaks its rules is kept as not recorded, the
 * partial taken all the same (docs/records.md). While writes fail (a full disk) the buffer grows to 50 000
 * partials, then keeps only the latest partial of each key.
 * @return 0, -EINVAL (bad values), -ENOMEM (no memory, or 50 000 different keys waiting)
 */
int hav_records_put(hav_records *r, const hav_records_partial *p);

/**
 * Write the buffered partials in one transaction: each device row is inserted, or updated
 * when it differs (an identical partial changes nothing); a partial of a sealed row that
 * differs becomes the next amendment row; each person's day touched is recomputed from its
 * device rows (latest amendment each) the same way. A partial of a closed day (one whose rows
 * a prune moved to an export) is dropped and counted (hav_records_closed_refused), and so is
 * one below its row (hav_records_lower_refused). On failure (a full disk, I/O) nothing of the
 * batch is written and it stays buffered for the next call.
 * @param rows_written  rows inserted or changed (may be NULL)
 * @return 0, -ENOSPC (disk or database full), -EBUSY (locked too long), -EIO; err says what
 */
int hav_records_flush(hav_records *r, size_t *rows_written, char *err, size_t errlen);

/**
 * Partials a flush refused since the store was opened because their day is closed: a prune
 * moved its rows to an export (docs/records.md, closed_day), and a row made here would be a
 * second amendment 0 of it, its person's day recomputed from this one tool. Refused partials
 * are dropped, not kept for the next flush.
 * @param last  receives the last one's DAY/OPERATOR/DEVICE ("" when none; may be NULL)
 * @return how many
 */
size_t hav_records_closed_refused(const hav_records *r, char *last, size_t lastlen);

/**
 * Partials a flush refused since the store was opened because they are below the row they
 * would replace (the latest amendment of their day, person and tool): a trigger time or an
 * A(8) lower than the row's. A partial is cumulative, so such a one is forged, replayed, or
 * from a daemon that lost its state: it would erase a measured dose (in place, or of a sealed
 * day as its next amendment). Dropped, not kept for the next flush; a later partial above the
 * row is written as ever.
 * @param last  receives the last one's DAY/OPERATOR/DEVICE ("" when none; may be NULL)
 * @return how many
 */
size_t hav_records_lower_refused(const hav_records *r, char *last, size_t lastlen);

/**
 * Limit the database to this many pages (PRAGMA max_page_count): a quota, and how the tests
 * make a full disk. @return the limit in force, or -EIO
 */
long hav_records_max_pages(hav_records *r, long pages);

/** Partials buffered, not yet written. */
size_t hav_records_pending(const hav_records *r);

/**
 * Seal the final rows of a day, or of every day before a day: each unsealed row, in the
 * order (day, table, operator, device, amendment), gets the next seal number, seal =
 * SHA-256(previous seal || canonical encoding) and, with a key, the Ed25519 signature of the
 * seal. Written with synchronous=FULL in one transaction.
 * @param day     seal this day only (YYYY-MM-DD), or NULL
 * @param before  with day NULL: seal every day strictly before this one (YYYY-MM-DD)
 * @param n_rows  rows sealed (may be NULL)
 * @return 0, -EINVAL (bad day), -ENOSPC, -EBUSY, -EIO
 */
int hav_records_seal(hav_records *r, const char *day, const char *before, size_t *n_rows,
		     char *err, size_t errlen);

/** The result of hav_records_verify. */
typedef struct hav_records_verdict {
	size_t rows;              /**< sealed rows verified */
	size_t days;              /**< distinct days among them */
	size_t signed_rows;       /**< rows whose signature was checked */
	size_t unsealed;          /**< live (not yet sealed) rows, not part of the chain */
	int64_t first, last;      /**< the seal numbers verified (first > last: none) */
	uint8_t start[32];        /**< the seal the chain starts after: zeros, or the checkpoint
				   *   of a prune (the last seal of its export) */
	uint8_t head[32];         /**< the last seal verified (start when none) */
	char bad[320];            /**< the first bad record, one line ("" when good) */
} hav_records_verdict;

/**
 * Verify the store: PRAGMA integrity_check, then every sealed row of both tables in seal
 * order: the numbers 1..N without a gap, each seal recomputed from the previous one and the
 * row, and, with pub_pem, each signature by that key (a row without one is bad).
 * @param pub_pem  the site's Ed25519 public key (PEM), or NULL: the chain only
 * @return 0 good, 1 a bad record (v->bad names it: table, day, operator, device, amendment),
 *         -EINVAL (bad key file: err), -EIO (unreadable store: err)
 */
int hav_records_verify(hav_records *r, const char *pub_pem, hav_records_verdict *v, char *err,
		       size_t errlen);

/** History output formats. */
enum { HAV_RECORDS_JSON = 0, HAV_RECORDS_CSV = 1 };

/**
 * The device rows of one operator or one device (every amendment), oldest day first, as JSON
 * lines or CSV with a header row (the same field order: docs/records.md). In CSV a text field
 * that starts with = + - @, a tab or a CR is led by a ' (a spreadsheet keeps it as text).
 * @param operator_id, device_id  exactly one non-NULL (checked by the caller)
 * @param from, to  days, inclusive, or NULL
 * @return rows printed, or -EIO
 */
long hav_records_history(hav_records *r, const char *operator_id, const char *device_id,
			 const char *from, const char *to, int format, FILE *out, char *err,
			 size_t errlen);

/** What hav_records_prune moved. */
typedef struct hav_records_pruned {
	int64_t first, last;      /**< the seal numbers moved to the export (0, 0: none) */
	size_t rows;              /**< rows moved */
} hav_records_pruned;

/**
 * Retention: move the oldest sealed rows, those of days before `before` up to the first seal
 * of a later day (a prefix of the chain), into a new store `export_path` (never an existing
 * file), written with synchronous = FULL and verified on its own (its chain, its first and
 * last seals) before anything is removed; then, in one transaction, record the checkpoint
 * (the last pruned row's seal number, seal, signature and the export's name) and delete those
 * rows. The store's chain then starts after the checkpoint (hav_records_verify), and the
 * export's chain ends at it, so the files verify one by one and link up. Live rows and later
 * amendments of old days stay. Nothing sealed before that day: 0 and no export made.
 * @return 0 (out: what moved), -EINVAL, -EEXIST (the export exists), -ENOSPC, -EIO; err says
 *         what, and on any failure nothing was removed from the store
 */
int hav_records_prune(hav_records *r, const char *before, const char *export_path,
		      hav_records_pruned *out, char *err, size_t errlen);

/** The oldest day with a sealed row into day (YYYY-MM-DD). @return 1, 0 none (day ""), or
 *  -EIO (err says why) */
int hav_records_oldest_sealed(hav_records *r, char day[32], char *err, size_t errlen);

/** A sealed row's place in the chain, or a live row's lack of one. */
typedef struct hav_records_sealinfo {
	int64_t seq;              /**< the seal number; 0: live, not sealed yet */
	uint8_t seal[32];         /**< SHA-256 chain value (zero while live) */
	int is_signed;            /**< a signature is stored (hav_records_verify checks it) */
} hav_records_sealinfo;

#define HAV_RECORDS_DAY_TOOLS 64  /**< tools of a person's day loaded (Operator.tools bound) */

/** A person's day as stored: the latest amendment of the day row and of each tool's row. */
typedef struct hav_records_day {
	char operator_id[64];
	char day[32];
	int amendment;            /**< of the person's day row */
	double a8, points;        /**< A(8) m/s^2 (ISO 5349-1 eq. 3), points */
	char status[16];          /**< below_eav | above_eav | above_elv */
	hav_records_sealinfo seal;
	size_t n_tools;           /**< tool rows in tools[] (device order) */
	size_t n_more;            /**< tool rows beyond HAV_RECORDS_DAY_TOOLS, not loaded */
	size_t n_amended;         /**< rows of that day with an amendment number > 0 (both tables) */
	struct hav_records_tool {
		hav_records_partial p;  /**< NULL columns read back as NaN (numbers) or "" */
		int amendment;
		int schema3;            /**< 1: the row holds schema 3's fields (encoding 2); 0:
					 *   sealed before them (its tool model, sensor chain and
					 *   modes not recorded) */
		hav_records_sealinfo seal;
	} tools[HAV_RECORDS_DAY_TOOLS];
} hav_records_day;

/**
 * The days of one person that have a day row, oldest first.
 * @param from, to  days, inclusive, or NULL
 * @param days      receives up to cap days (YYYY-MM-DD)
 * @return the number of such days (may exceed cap: only cap are written), or -EIO
 */
long hav_records_days(hav_records *r, const char *operator_id, const char *from, const char *to,
		      char (*days)[32], size_t cap, char *err, size_t errlen);

/**
 * Load one person's day: the latest amendment of its day row and of each of its tool rows.
 * @return 1 loaded, 0 no such day (d zeroed), -EINVAL (bad id or day), -EIO (err says why)
 */
int hav_records_day_load(hav_records *r, const char *operator_id, const char *day,
			 hav_records_day *d, char *err, size_t errlen);

/**
 * The canonical encoding of a row (what a seal hashes; docs/records.md): a device row by its
 * encoding version (column encoding: 1, sealed before schema 3, or 2). Exposed for tests.
 * @return bytes written to buf (at most cap), or the bytes needed when larger than cap, or
 *         -ENOENT (no such row), -EINVAL (table not device_day or operator_day), -EBADMSG (a
 *         row of encoding 1 with values in schema 3's columns, which it does not cover),
 *         -EPROTO (an encoding version other than 1 or 2)
 */
long hav_records_canonical(hav_records *r, const char *table, int64_t seal_seq, uint8_t *buf,
			   size_t cap);

#define HAV_RECORDS_SEAL_HEX 65  /**< a seal's 64 hex digits and the NUL */

/** A seal (32 bytes) as 64 lowercase hex digits into out. */
void hav_records_seal_hex(const uint8_t seal[32], char out[HAV_RECORDS_SEAL_HEX]);

/** Is s a day YYYY-MM-DD (a real date from 1970)? */
int hav_records_day_valid(const char *s);

#endif
