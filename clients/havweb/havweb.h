// SPDX-License-Identifier: MIT
// havweb: the read-only web dashboard of a site (fleet, people, alerts, one device) over DDS.
#ifndef HAVWEB_H
#define HAVWEB_H

#include <limits.h>
#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/socket.h>

#include <havtune/havtune.h>
#include <havtune/ids.h>
#include <havtune/topics.h>

/** Default listen address: loopback only (havweb(8)). */
#define WEB_LISTEN_DEFAULT "127.0.0.1:8470"
/** Table sizes of the model: devices, (operator, day) entries, alerts. */
#define WEB_MAX_DEVICES 256
#define WEB_MAX_OPERATORS 256
#define WEB_MAX_ALERTS 512
/* A full table keeps taking what is current (a site that runs for months): a device silent
 * this long gives its slot to a new one; a person's day or an alert of the oldest day gives
 * its slot to one of a later day (an alert no longer raised first). */
#define WEB_STALE_DEVICE_S 3600.0
/** Trend points per device and how far back they go, s (one point per 0.2 s at most). */
#define WEB_TREND_POINTS 600
#define WEB_TREND_S 120.0
/** Tools shown per person and bands per spectrum (the IDL's bounds). */
#define WEB_TOOLS 64
#define WEB_BANDS 64

/** Who reads the pages' data ([http] read): auto is anyone on a loopback address, only a
 *  logged-in user on another (the data is people's exposure: personal). */
enum web_read { WEB_READ_AUTO, WEB_READ_ANYONE, WEB_READ_LOGGED_IN };

/** Everything havweb is configured with (the config file, then the command line). */
typedef struct web_opts {
	char listen[80];            /**< "ADDR:PORT" or "[ADDR]:PORT", a loopback address */
	char assets[PATH_MAX];      /**< folder of the pages; "" until web_assets_default */
	long dds_domain;            /**< 0..232, -1: Cyclone's default */
	char prefix[HAV_TOPIC_PREFIX_MAX + 1];
	double duration_s;          /**< stop after this long (tests), 0: run until a signal */
	char users[PATH_MAX];       /**< the user file ([http] users), "": nobody logs in */
	double session_minutes;     /**< idle time after which a session ends, 0.01..1440 */
	double session_max_hours;   /**< a session's whole lifetime, however busy, 0.001..168 */
	char tls_cert[PATH_MAX];    /**< PEM certificate (chain) for https, "": plain http */
	char tls_key[PATH_MAX];     /**< its PEM private key */
	char store[PATH_MAX];       /**< havfleet's record store ([store] path), "": none */
	char server_names[256];     /**< [http] server_names: host names it answers to, "" none */
	long max_sessions;          /**< [http] max_sessions: sessions held at once, 8..4096 */
	int listen_line;            /**< the config line of listen (0: the default or none) */
	enum web_read read;         /**< [http] read (WEB_READ_AUTO) */
} web_opts;

/** Default [store] path: the file havfleet's unit writes (StateDirectory=havfleet). */
#define WEB_STORE_DEFAULT "/var/lib/havfleet/records.db"

/** Default of [http] max_sessions. */
#define WEB_SESSIONS_DEFAULT 128

/** Default idle expiry of a session, minutes. */
#define WEB_SESSION_MINUTES_DEFAULT 30

/** Default lifetime of a session however busy it is, hours (a shift: then log in again). */
#define WEB_SESSION_MAX_HOURS_DEFAULT 12

/**
 * Whether a request's Host header names this server: an IPv4 or [IPv6] address, localhost,
 * or one of names (comma-separated, [http] server_names), each with or without a port. A
 * page of another site that rebinds its own name to this address (DNS rebinding) sends its
 * name, which is none of these. NULL or empty: not.
 */
int web_host_ok(const char *host, const char *names);

/** Whether an address is a loopback one (127.0.0.0/8, ::1). */
int web_addr_loopback(const struct sockaddr_storage *ss);
/** Whether another host than loopback may be served: TLS and a user file configured. */
int web_remote_ok(const web_opts *o);
/** Defaults, then $HAV_TOPIC_PREFIX (hav_client_topic_prefix_env).
 *  @return 0, or -EINVAL with the message in err (a $HAV_TOPIC_PREFIX that is not one) */
int web_opts_default(web_opts *o, char *err, size_t errlen);
/**
 * Apply a config file ([http] listen, assets, users, session_minutes, tls_cert, tls_key;
 * [dds] domain, topic_prefix; [store] path); a listen address of another host than loopback is refused
 * unless the file configures TLS and users.
 * @return 0, or -EINVAL with "FILE:LINE: key: problem" in err (exit 2)
 */
int web_config_load(web_opts *o, const char *path, char *err, size_t errlen);
/** Every key with its value in o, one "section.key = value" per line. */
void web_config_print(const web_opts *o, FILE *out);
/**
 * Parse a listen address and refuse any that is not loopback (127.0.0.0/8 or ::1) unless
 * remote_ok.
 * @param s          "A.B.C.D:PORT", "[IPV6]:PORT" or "localhost:PORT"; PORT 0..65535 (0: any)
 * @param what       the option or key for the message ("--listen", "listen")
 * @param remote_ok  another host's address is accepted too (web_remote_ok)
 * @param ss         receives the socket address
 * @return 0, or -EINVAL with one line in err
 */
int web_listen_parse(const char *s, const char *what, int remote_ok, struct sockaddr_storage *ss,
		     char *err, size_t errlen);
/**
 * Fill o->assets when empty: the tree's web/ next to a build's bin/ (../../web of the
 * executable), else HAV_DATADIR/web. Then check the folder holds index.html.
 * @return 0, or -ENOENT with "assets DIR: ..." in err
 */
int web_assets_check(web_opts *o, char *err, size_t errlen);

/* ---- users (users.c) */

/** What a user may do: nothing but read (anonymous, viewer) or act (supervisor). */
enum { WEB_ROLE_ANONYMOUS = 0, WEB_ROLE_VIEWER = 1, WEB_ROLE_SUPERVISOR = 2 };
#define WEB_USER_NAME_MAX 47
#define WEB_USER_LINE_MAX 400
#define WEB_USERS_MAX 1000
#define WEB_PASSWORD_MAX 1024

typedef struct web_user {
	char name[WEB_USER_NAME_MAX + 1];
	int role;
	char hash[128]; /**< crypto_pwhash_str: crypto_pwhash_STRBYTES (128) with the NUL */
} web_user;

typedef struct web_users {
	web_user *u;
	size_t n;
} web_users;

/** "anonymous", "viewer" or "supervisor". */
const char *web_role_name(int role);
/** Whether a user name is 1..47 characters of a device id's set (it is a Command's sender). */
int web_user_name_valid(const char *s);
/**
 * Read the user file, checked like a state file (a link, FIFO, device or a file writable by
 * group or others is refused).
 * @return 0, or -EINVAL with "FILE:LINE: field: problem" (or "FILE: problem") in err
 */
int web_users_load(const char *path, web_users *out, char *err, size_t errlen);
/** Free what web_users_load gave (NULL-safe). */
void web_users_free(web_users *u);
/**
 * Check a name and password (an unknown name is verified against a dummy hash all the same).
 * @return the user's role, or 0 (WEB_ROLE_ANONYMOUS) when they do not match
 */
int web_users_check(const web_users *u, const char *name, const char *password);

/*
 * Failed logins by name: failures in a row make a name wait 1, 2, 4 ... up to
 * WEB_LOGIN_MAX_WAIT_S before its password is checked again, and one request at a time checks
 * a name's password (an audit: parallel guesses ran at the hash's speed). Unknown names count
 * the same (nothing tells them apart); a success forgets a name, and so does an hour without a
 * try after its wait. A name's count is never pushed out by others': WEB_LOGIN_NAMES names are
 * held, at most WEB_LOGIN_PER_CLIENT of them first failed by one client (an IPv4 address, an
 * IPv6 /64) and WEB_LOGIN_PER_NETWORK by one network (an IPv4 /24, an IPv6 /48); a new name
 * beyond a limit is refused until an entry is forgotten. Thread-safe.
 */
#define WEB_LOGIN_NAMES 4096
#define WEB_LOGIN_PER_CLIENT 64
#define WEB_LOGIN_PER_NETWORK 256
#define WEB_LOGIN_MAX_WAIT_S 300
#define WEB_LOGIN_FORGET_S 3600
/** A client as the limits count it: family (4 or 6), then 4 bytes of an IPv4 address or the
 *  8 of an IPv6 /64; all zero: unknown. */
#define WEB_CLIENT_KEY_SIZE 9

/** web_logins_begin: no claim; *wait s until the name's wait ends (or its check does) */
#define WEB_LOGIN_WAIT (-1)
/** ... this client (or its network) first failed WEB_LOGIN_PER_CLIENT (PER_NETWORK) names
 *  that are still held */
#define WEB_LOGIN_CLIENT_FULL (-2)
/** ... every entry is held (WEB_LOGIN_NAMES names failing within the hour) */
#define WEB_LOGIN_TABLE_FULL (-3)

typedef struct web_logins web_logins;

/** An empty table; NULL without memory. */
web_logins *web_logins_create(void);
/** Free (NULL-safe). */
void web_logins_destroy(web_logins *l);
/**
 * Claim the check of a valid name's password at now (s, a monotonic clock).
 * @param client  the requesting client (WEB_CLIENT_KEY_SIZE bytes)
 * @param wait    receives the seconds to wait first when it may not be checked now
 * @return the claim (>= 0) for web_logins_end, or WEB_LOGIN_WAIT, WEB_LOGIN_CLIENT_FULL or
 *         WEB_LOGIN_TABLE_FULL
 */
int web_logins_begin(web_logins *l, const char *name, const unsigned char *client, double now,
		     double *wait);
/** Release a claim: a success (ok) forgets the name, a failure doubles its wait from now. */
void web_logins_end(web_logins *l, int claim, int ok, double now);

/**
 * Add or replace NAME's line (havweb passwd): temp file FILE.tmp (0600), fsync, rename.
 * @return 1 replaced, 0 added, or -errno with one line in err
 */
int web_users_passwd(const char *path, const char *name, const char *role, const char *password,
		     char *err, size_t errlen);

/* ---- the model (dds.c): the latest state of the site, shared by the DDS and HTTP threads */

typedef struct web_model web_model;

/** The views the HTTP side asks for. */
enum web_view { WEB_V_DEVICES, WEB_V_OPERATORS, WEB_V_ALERTS, WEB_V_DEVICE };

/** An empty model; NULL on no memory. */
web_model *web_model_create(void);
/** How long a device is silent before a full table reuses its slot (WEB_STALE_DEVICE_S;
 *  tests shorten it). */
void web_model_stale_after(web_model *m, double seconds);
/** Free it (NULL-safe); the DDS thread must have stopped. */
void web_model_destroy(web_model *m);
/**
 * Join the DDS domain and start the thread that takes samples into m.
 * @param domain  0..232 or -1
 * @param prefix  topic prefix (HAV_TOPIC_PREFIX_RULE)
 * @return 0, or -EIO with the DDS problem in err
 */
int web_dds_start(web_model *m, long domain, const char *prefix, char *err, size_t errlen);
/** Stop the DDS thread, leave the domain and wake every event waiter (they end). */
void web_dds_stop(web_model *m);
/**
 * Take one sample into the model (the DDS thread does; tests call it directly).
 * @param t       HAV_T_EXPOSURE, _SETPOINT, _SPECTRUM, _STATUS, _PARTIAL, _OPERATOR or _ALERT;
 *                any other is ignored
 * @param sample  a sample of t's type (havtune/havtune.h), its strings untrusted bytes
 */
void web_model_put(web_model *m, enum hav_topic t, const void *sample);
/** Turn the rows changed since their last event, each at most every 0.1 s, into events. */
void web_model_flush(web_model *m);
/**
 * Write a view as JSON (docs/web.md) under the model's lock.
 * @param v    the view
 * @param id   WEB_V_DEVICE: the device id as the devices view gives it (escaped: a hostile
 *             id's escape), any bytes (compared, never echoed); else NULL
 * @param out  receives the JSON
 * @return 0, or -ENOENT (WEB_V_DEVICE: no such device)
 */
int web_model_json(web_model *m, enum web_view v, const char *id, FILE *out);
/** The number of the latest event: a new stream starts after it (0: none yet). */
uint64_t web_model_event_seq(web_model *m);
/**
 * Wait for the next event after *seq (a small JSON object, one line) at most timeout_ms.
 * @param seq  in: the last event seen (web_model_event_seq at first); out: the one returned.
 *             An event overwritten in the ring before it was read is skipped.
 * @param buf  receives the event's JSON, NUL-terminated
 * @param n    size of buf (WEB_EVENT_MAX holds any)
 * @return 1 an event, 0 timed out, -1 the model stops (end the stream)
 */
int web_model_next_event(web_model *m, uint64_t *seq, char *buf, size_t n, int timeout_ms);
/** Largest event, bytes with the NUL: a row whose every string is at its IDL bound and all
 *  escaped (4 characters a byte), an alert's message of 255 bytes, 8 tools of a person. */
#define WEB_EVENT_MAX 8192

/**
 * Publish a Command (the web role's only write) and wait up to 2 s for its readers' acks.
 * @return 0; -ENOTCONN when no reader (havd, havfleet) is matched; -ETIMEDOUT when one did not
 *         ack in 2 s (gone, its lease not yet over); -EIO otherwise
 */
int web_dds_command(web_model *m, const havtune_Command *c);

/**
 * Wait until the alert's state is state (havfleet took an acknowledgement), at most timeout_ms.
 * @param id     the alert id as /api/ack takes it (raw: compared with the model's escape of it)
 * @param state  "acknowledged", say
 * @param ack_by receives its ack_by (escaped) when it is reached; may be NULL
 * @return 1 reached, 0 timed out (or no such alert), -1 the model stops
 */
int web_model_alert_wait(web_model *m, const char *id, const char *state, int timeout_ms,
			 char *ack_by, size_t n);

/* ---- history (history.c): a person's days from havfleet's record store, read only */

typedef struct web_history web_history;

/** Days one /api/history answer holds (the newest; more are counted in not_shown). */
#define WEB_HISTORY_DAYS 366
/** Days of a PDF report /api/history.pdf draws at most. */
#define WEB_REPORT_DAYS 31

/** A history over the store at path ("": none; the file is opened at the first request). */
web_history *web_history_create(const char *path);
/** Close and free (NULL-safe). */
void web_history_destroy(web_history *h);
/**
 * Check a history request's parameters.
 * @param op        operator id (HAV_OPERATOR_ID_RULE), required
 * @param from, to  days YYYY-MM-DD (hav_records_day_valid) or NULL; from not after to
 * @return 0, or -EINVAL with "FIELD: problem" in err
 */
int web_history_args(const char *op, const char *from, const char *to, char *err, size_t errlen);
/**
 * /api/history: {"operator","from","to","eav","elv","days":[{day,a8,points,status,amendment,
 * sealed,seal_seq,tools_total,tools:[{device,ahv,trigger_time_s,a8,points,amendment,sealed}]}],
 * "not_shown","max"}, newest day first. The arguments checked by web_history_args.
 * @return 0, -ENOENT (no store: none configured, or no file yet), -EIO, -ENOMEM; err says what
 */
int web_history_json(web_history *h, const char *op, const char *from, const char *to,
		     FILE *out, char *err, size_t errlen);
/** /api/history.csv: havfleet history --csv's header and rows (formula-like text led by ').
 *  @return as web_history_json */
int web_history_csv(web_history *h, const char *op, const char *from, const char *to,
		    FILE *out, char *err, size_t errlen);
/** The assessment report (havfleet report's, common/report.h) of the person's days from..to
 *  as a PDF in *buf (malloc'd, *len bytes). @return 0; -ENOENT no day in the range; -EINVAL
 *  more than WEB_REPORT_DAYS days; -EIO, -ENOMEM (err says why) */
int web_history_pdf(web_history *h, const char *op, const char *from, const char *to,
		    char **buf, size_t *len, char *err, size_t errlen);

/* ---- HTTP (http.c) */

typedef struct web_http web_http;

/**
 * Start serving on the address (loopback, checked by web_listen_parse).
 * @param ss      the address
 * @param m       the model the API reads and the commands go through
 * @param o       the folder of the pages (assets), the sessions' idle time and lifetime,
 *                server_names (web_host_ok),
 *                max_sessions (logged-in sessions held at once) and read (WEB_READ_AUTO,
 *                which main resolves by the address, counts as logged_in)
 * @param users   who may log in (NULL or none: read-only for everyone)
 * @param cert_pem, key_pem  PEM texts for https (both), or NULL for plain http
 * @param hist    the record store's history (the history views answer 503 without a store)
 * @return the server, or NULL after one log line
 */
web_http *web_http_start(const struct sockaddr_storage *ss, web_model *m, const web_opts *o,
			 const web_users *users, const char *cert_pem, const char *key_pem,
			 web_history *hist);
/** The port it listens on (the one chosen when asked for 0). */
unsigned web_http_port(const web_http *h);
/** Stop serving (the SSE streams end first: web_dds_stop before) and free (NULL-safe). */
void web_http_stop(web_http *h);

/** One log line on stderr (journald takes it under systemd): "havweb: ...". */
void web_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

#endif
