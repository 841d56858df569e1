// SPDX-License-Identifier: MIT
// havweb's HTTP side (libmicrohttpd, a thread per connection): the pages, their static files
// (a fixed list, nothing else of the folder), the JSON API and the Server-Sent Events stream;
// with a user file, logins (sessions in a cookie, a CSRF token per session) and the
// supervisors' actions as POSTs that publish a DDS Command (an acknowledgement awaited on the
// Alert topic); a person's history from havfleet's record store, as JSON and CSV. Anything
// else than GET and HEAD on a page or a view, or than POST on an action, is 405.
#include <errno.h>
#include <arpa/inet.h>
#include <fcntl.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <math.h>
#include <pthread.h>
#include <poll.h>
#include <stdatomic.h>
#include <time.h>

#include <microhttpd.h>
#include <sodium.h>

#include "havweb.h"
#include "json.h"

#define SSE_KEEPALIVE_MS 10000
#define MAX_CONNECTIONS 64
/* Connections of one client (addr_key: an IPv4 address, an IPv6 /64) at once */
#define MAX_CONNECTIONS_PER_CLIENT 32
/* Event streams (one per open page, each holding a connection and its thread while it
 * lasts): at most MAX_STREAMS in all, so that MAX_CONNECTIONS - MAX_STREAMS connections are
 * always there for requests, and STREAMS_PER_CLIENT per client (an IPv4 address, an IPv6
 * /64: one host holds many addresses of its /64) */
#define MAX_STREAMS 48
#define STREAMS_PER_CLIENT 8

/* Sessions held at once (the oldest goes when a login needs room), the body of a POST, the
 * time a failed login costs, the cookie's name. */
#define SESSIONS_PER_USER 8
#define MAX_BODY 4096
/* A connection must send a whole request (headers and body) within this of its start or of its
 * last answer (conn_watch): MHD's timeout starts again at every byte, so a byte every few
 * seconds held a connection for ever (an audit: two addresses' 64 took the server) */
#define HEADER_DEADLINE_S 10.0
#define LOGIN_FAIL_DELAY_S 1
/* GnuTLS's cipher suites: TLS 1.3 and 1.2 only, forward-secret key exchange over elliptic
 * curves (ECDHE; no finite-field DH groups, which TLS 1.3 still offered) and authenticated
 * encryption (AES-GCM, ChaCha20-Poly1305) only, no SHA-1 signature: none of TLS 1.2's CBC
 * suites with SHA-1 MACs, plain-RSA key exchange or TLS 1.0/1.1 that GnuTLS's NORMAL still
 * offers (an audit; a review found the groups and the SHA-1 signatures). */
#define TLS_PRIORITIES "NORMAL:-VERS-ALL:+VERS-TLS1.3:+VERS-TLS1.2:-CIPHER-ALL:+AES-256-GCM:" \
		       "+AES-128-GCM:+CHACHA20-POLY1305:-MAC-ALL:+AEAD:-KX-ALL:+ECDHE-ECDSA:+ECDHE-RSA:" \
		       "-GROUP-ALL:+GROUP-X25519:+GROUP-SECP256R1:+GROUP-SECP384R1:" \
		       "+GROUP-SECP521R1:+GROUP-X448:-SIGN-RSA-SHA1:-SIGN-ECDSA-SHA1:" \
		       "-SIGN-DSA-SHA1:%SERVER_PRECEDENCE"
/* The 401 of an anonymous read where only users read */
#define READ_REFUSED "log in to read ([http] read = logged_in)"
#define COOKIE "havweb_session"
#define TOKEN_BYTES 32
/* How long /api/ack waits for havfleet's Alert sample that says "acknowledged". */
#define ACK_CONFIRM_MS 3000

struct session {
	int used, role;
	double last;                      /* CLOCK_MONOTONIC of its last request */
	double born;                      /* CLOCK_MONOTONIC of its login */
	char token[2 * TOKEN_BYTES + 1];  /* the cookie's value, hex */
	char csrf[2 * TOKEN_BYTES + 1];   /* the header's or form field's value, hex */
	char user[WEB_USER_NAME_MAX + 1];
};

struct web_http {
	struct MHD_Daemon *d;
	web_model *m;
	web_history *hist;
	const web_users *users;
	double idle_s;                    /* a session ends this long idle ([http] session_minutes) */
	double life_s;                    /* or this long after its login (session_max_hours) */
	int tls;
	int read_login;                   /* only a logged-in user reads the data ([http] read) */
	char assets[PATH_MAX];
	char names[256];                  /* [http] server_names (web_host_ok) */
	unsigned port;
	pthread_mutex_t mu;               /* the sessions */
	struct session *s;                /* nsess of them ([http] max_sessions) */
	int nsess;
	web_logins *logins;               /* failed logins by name (do_login) */
	_Atomic long full_said;           /* time(NULL) of the last line of a full login table */
	_Atomic long client_said;         /* ... of a client's or network's new names refused */
	pthread_mutex_t cwmu;             /* the connections, for the header deadline: */
	struct conn_watch {
		int used, fd, cut;
		double waiting;           /* mono s since it waits for a whole request; 0: not */
		unsigned char key[WEB_CLIENT_KEY_SIZE]; /* its client (addr_key) */
	} cw[MAX_CONNECTIONS];
	unsigned long refused_total;      /* connections refused over the per-client limit */
	_Atomic long refused_said;        /* time(NULL) of the last line about them */
	pthread_t sweeper;
	int sweeping;                     /* the sweeper runs (1), is told to stop (0) */
	unsigned long cut_total;          /* connections cut at the deadline */
	_Atomic long cut_said;            /* time(NULL) of the last line about them */
	pthread_mutex_t smu;              /* the event streams open: */
	struct stream_client {
		unsigned char key[WEB_CLIENT_KEY_SIZE]; /* its client (addr_key) */
		int n;
	} sc[MAX_STREAMS];                /* n > 0: a client with streams open */
};

/* A POST's body, gathered over the calls of the handler. */
struct req {
	size_t len;
	char body[MAX_BODY + 1];
};

/* The files of the assets folder that are served, with their type; nothing else is. */
static const struct {
	const char *name, *type;
} statics[] = {
	{"app.css", "text/css; charset=utf-8"},
	{"app.js", "text/javascript; charset=utf-8"},
	{"fleet.js", "text/javascript; charset=utf-8"},
	{"operators.js", "text/javascript; charset=utf-8"},
	{"alerts.js", "text/javascript; charset=utf-8"},
	{"device.js", "text/javascript; charset=utf-8"},
	{"login.js", "text/javascript; charset=utf-8"},
	{"history.js", "text/javascript; charset=utf-8"},
	{"favicon.svg", "image/svg+xml"},
};

static const struct {
	const char *path, *file;
} pages[] = {
	{"/", "index.html"},
	{"/operators", "operators.html"},
	{"/alerts", "alerts.html"},
	{"/device", "device.html"},
	{"/login", "login.html"},
	{"/history", "history.html"},
};

/* The headers of every response; an API response is never cached; over TLS the browser is
 * told to come back by https only (a year, RFC 6797), so no later visit starts in clear. */
static void headers(struct MHD_Connection *c, struct MHD_Response *r, const char *type, int api)
{
	MHD_add_response_header(r, "Content-Security-Policy",
				"default-src 'self'; script-src 'self'; style-src 'self'; "
				"img-src 'self' data:; object-src 'none'; frame-ancestors 'none'; "
				"form-action 'self'; base-uri 'none'");
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	MHD_add_response_header(r, "Content-Type", type);
	if (api)
		MHD_add_response_header(r, "Cache-Control", "no-store");
	if (MHD_get_connection_info(c, MHD_CONNECTION_INFO_PROTOCOL))
		MHD_add_response_header(r, "Strict-Transport-Security", "max-age=31536000");
}

static enum MHD_Result send_buf(struct MHD_Connection *c, unsigned status, const char *type,
				int api, char *body, size_t len, int own)
{
	struct MHD_Response *r = MHD_create_response_from_buffer(
		len, body, own ? MHD_RESPMEM_MUST_FREE : MHD_RESPMEM_PERSISTENT);
	enum MHD_Result rc;

	if (!r) {
		if (own)
			free(body);
		return MHD_NO;
	}
	headers(c, r, type, api);
	if (status == MHD_HTTP_METHOD_NOT_ALLOWED)
		MHD_add_response_header(r, "Allow", "GET, HEAD");
	/* every 503 here is a moment's (a report being drawn, a store being replaced) */
	if (status == MHD_HTTP_SERVICE_UNAVAILABLE)
		MHD_add_response_header(r, "Retry-After", "2");

	rc = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return rc;
}

static enum MHD_Result send_text(struct MHD_Connection *c, unsigned status, const char *text)
{
	return send_buf(c, status, "text/plain; charset=utf-8", 0, (char *)text, strlen(text), 0);
}

static enum MHD_Result send_file(struct web_http *h, struct MHD_Connection *c, const char *name,
				 const char *type)
{
	char p[PATH_MAX + 64];
	struct stat st;
	struct MHD_Response *r;
	enum MHD_Result rc;
	int fd;

	snprintf(p, sizeof p, "%s/%s", h->assets, name);
	fd = open(p, O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
	if (fd < 0)
		return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
	if (fstat(fd, &st) < 0 || !S_ISREG(st.st_mode)) {
		close(fd);
		return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
	}
	r = MHD_create_response_from_fd((uint64_t)st.st_size, fd);
	if (!r) {
		close(fd);
		return MHD_NO;
	}
	headers(c, r, type, 0);
	rc = MHD_queue_response(c, MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return rc;
}

static enum MHD_Result send_json(struct web_http *h, struct MHD_Connection *c, enum web_view v,
				 const char *id)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);
	int rc;

	if (!f)
		return MHD_NO;
	rc = web_model_json(h->m, v, id, f);
	if (fclose(f) != 0) {
		free(buf);
		return MHD_NO;
	}
	if (rc == -ENOENT) {
		free(buf);
		static const char nf[] = "{\"error\":\"no such device\"}\n";
		return send_buf(c, MHD_HTTP_NOT_FOUND, "application/json", 1, (char *)nf,
				sizeof nf - 1, 0);
	}
	return send_buf(c, MHD_HTTP_OK, "application/json", 1, buf, len, 1);
}

/* ---- Server-Sent Events ---------------------------------------------------------------- */

static enum MHD_Result send_err(struct MHD_Connection *c, unsigned status, const char *msg);
#define STR_(x) #x
#define STR(x) STR_(x)

struct sse {
	struct web_http *h;
	int slot;             /* its client's entry in h->sc */
	int fd;               /* the connection's socket (watched for the client's end), or -1 */
	web_model *m;
	uint64_t seq;
	int hello;
	size_t len, off;
	char ev[WEB_EVENT_MAX];
	char out[WEB_EVENT_MAX + 64];
	char token[2 * TOKEN_BYTES + 1]; /* [http] read = logged_in: the session it lives in */
};

static int session_alive(struct web_http *h, const char *token);
static int once_a_minute(_Atomic long *said);
static int session_of(struct web_http *h, struct MHD_Connection *c, struct session *out);

/* The client closed its end (an EventSource sends nothing after its request: a FIN is a page
 * closed): its slot is given back within a second, not at the second failed keep-alive. */
static int client_gone(int fd)
{
	struct pollfd p = {.fd = fd, .events = POLLRDHUP};

	return fd >= 0 && poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

/* The next event within SSE_KEEPALIVE_MS (1), none (0: a keep-alive is due), or the end
 * (< 0: havweb stopping, the client gone); waited for a second at a time. */
static int next_event(struct sse *s)
{
	for (int left = SSE_KEEPALIVE_MS; left > 0; left -= 1000) {
		/* where only users read, a stream ends with its session (logout, expiry) */
		if (s->token[0] && !session_alive(s->h, s->token))
			return -EACCES;
		int rc = web_model_next_event(s->m, &s->seq, s->ev, sizeof s->ev,
					      left < 1000 ? left : 1000);
		if (rc != 0)
			return rc;
		if (client_gone(s->fd))
			return -EPIPE;
	}
	return 0;
}

/* Called by the connection's own thread: blocks until an event, a keep-alive or the end. */
static ssize_t sse_read(void *cls, uint64_t pos, char *buf, size_t max)
{
	struct sse *s = cls;
	int rc, n;

	(void)pos;
	while (s->off == s->len) {
		s->off = 0;
		if (!s->hello) {
			/* at once, so that the browser's EventSource opens; retry after 1 s */
			n = snprintf(s->out, sizeof s->out, "retry: 1000\n: havweb events\n\n");
			s->hello = 1;
			s->seq = web_model_event_seq(s->m); /* the events from now on */
		} else if ((rc = next_event(s)) < 0) {
			return MHD_CONTENT_READER_END_OF_STREAM;
		} else if (rc == 0) {
			n = snprintf(s->out, sizeof s->out, ": keep-alive\n\n");
		} else {
			n = snprintf(s->out, sizeof s->out, "id: %llu\ndata: %s\n\n",
				     (unsigned long long)s->seq, s->ev);
		}
		s->len = n < 0 ? 0 : (size_t)n < sizeof s->out ? (size_t)n : sizeof s->out - 1;
	}
	size_t k = s->len - s->off < max ? s->len - s->off : max;
	memcpy(buf, s->out + s->off, k);
	s->off += k;
	return (ssize_t)k;
}

/* A client as the connection and stream limits count it: an IPv4 address (a v4-mapped IPv6
 * one too) or an IPv6 /64 (one host holds many addresses of its /64): family, then 4 or 8
 * bytes. */
static void addr_key(const struct sockaddr *sa, unsigned char key[WEB_CLIENT_KEY_SIZE])
{
	memset(key, 0, WEB_CLIENT_KEY_SIZE);
	if (sa && sa->sa_family == AF_INET) {
		key[0] = 4;
		memcpy(key + 1, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, 4);
	} else if (sa && sa->sa_family == AF_INET6) {
		const unsigned char *a =
			((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr.s6_addr;
		static const unsigned char v4mapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
		if (!memcmp(a, v4mapped, 12)) { /* ::ffff:a.b.c.d is that IPv4 client */
			key[0] = 4;
			memcpy(key + 1, a + 12, 4);
		} else {
			key[0] = 6;
			memcpy(key + 1, a, 8);
		}
	}
}

static void client_key(struct MHD_Connection *c, unsigned char key[WEB_CLIENT_KEY_SIZE])
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);

	addr_key(ci ? ci->client_addr : NULL, key);
}

/* A stream slot for this client: its entry in h->sc, or -1 when the limits are reached. */
static int stream_take(struct web_http *h, struct MHD_Connection *c)
{
	unsigned char key[WEB_CLIENT_KEY_SIZE];
	int slot = -1, free_slot = -1, n_open = 0;

	client_key(c, key);
	pthread_mutex_lock(&h->smu);
	for (int i = 0; i < MAX_STREAMS; i++) {
		n_open += h->sc[i].n;
		if (h->sc[i].n > 0 && !memcmp(h->sc[i].key, key, sizeof key))
			slot = i;
		else if (h->sc[i].n == 0 && free_slot < 0)
			free_slot = i;
	}
	if (n_open >= MAX_STREAMS || (slot >= 0 && h->sc[slot].n >= STREAMS_PER_CLIENT)) {
		slot = -1;
	} else {
		if (slot < 0 && (slot = free_slot) >= 0)
			memcpy(h->sc[slot].key, key, sizeof key);
		if (slot >= 0)
			h->sc[slot].n++;
	}
	pthread_mutex_unlock(&h->smu);
	return slot;
}

static void stream_give(struct web_http *h, int slot)
{
	pthread_mutex_lock(&h->smu);
	h->sc[slot].n--;
	pthread_mutex_unlock(&h->smu);
}

/* The response's end (the client gone, havweb stopping): its slot back. */
static void sse_free(void *cls)
{
	struct sse *s = cls;

	stream_give(s->h, s->slot);
	free(s);
}

static enum MHD_Result send_events(struct web_http *h, struct MHD_Connection *c, int head)
{
	struct MHD_Response *r;
	enum MHD_Result rc;
	struct sse *s;
	int slot;

	if (head)
		return send_buf(c, MHD_HTTP_OK, "text/event-stream", 1, (char *)"", 0, 0);
	if ((slot = stream_take(h, c)) < 0)
		return send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE, "too many event streams open (at "
				"most " STR(MAX_STREAMS) ", " STR(STREAMS_PER_CLIENT) " per client)");
	if (!(s = calloc(1, sizeof *s))) {
		stream_give(h, slot);
		return MHD_NO;
	}
	s->h = h;
	s->slot = slot;
	s->m = h->m;
	struct session who;
	if (h->read_login) { /* read_refused let only a session here; one that ended since is none */
		if (!session_of(h, c, &who)) {
			sse_free(s);
			return send_err(c, MHD_HTTP_UNAUTHORIZED, READ_REFUSED);
		}
		memcpy(s->token, who.token, sizeof s->token);
	}
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
	s->fd = ci ? ci->connect_fd : -1;
	r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_read, s, sse_free);
	if (!r) {
		sse_free(s);
		return MHD_NO;
	}
	headers(c, r, "text/event-stream", 1);
	rc = MHD_queue_response(c, MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return rc;
}

/* libmicrohttpd's messages as havweb's log lines; a browser that went away (a page closed
 * under its event stream) is normal, not worth a line. */
static void mhd_log(void *cls, const char *fmt, va_list ap)
{
	char msg[300];

	(void)cls;
	vsnprintf(msg, sizeof msg, fmt, ap);
	msg[strcspn(msg, "\n")] = 0;
	if (strstr(msg, "no longer available") || strstr(msg, "connection reset") ||
	    strstr(msg, "Connection reset"))
		return;
	web_log("http: %s", msg);
}

/* ---- sessions, logins and actions ------------------------------------------------------ */

static double mono_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void random_hex(char *out)
{
	unsigned char b[TOKEN_BYTES];

	randombytes_buf(b, sizeof b);
	sodium_bin2hex(out, 2 * TOKEN_BYTES + 1, b, sizeof b);
	sodium_memzero(b, sizeof b);
}

/* An address for a log line ("?" when none or of another family). */
static const char *addr_text(const struct sockaddr *sa, char *buf, size_t n)
{
	snprintf(buf, n, "?");
	if (sa && sa->sa_family == AF_INET6)
		inet_ntop(AF_INET6, &((const struct sockaddr_in6 *)(const void *)sa)->sin6_addr, buf,
			  (socklen_t)n);
	else if (sa && sa->sa_family == AF_INET)
		inet_ntop(AF_INET, &((const struct sockaddr_in *)(const void *)sa)->sin_addr, buf,
			  (socklen_t)n);
	return buf;
}

/* The peer's address for a log line. */
static const char *peer(struct MHD_Connection *c, char *buf, size_t n)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);

	return addr_text(ci ? ci->client_addr : NULL, buf, n);
}

/* A session past its idle time or its lifetime (under mu). */
static int session_over(const struct web_http *h, const struct session *s, double now)
{
	return now - s->last > h->idle_s || now - s->born > h->life_s;
}

/* The request's session (a copy), refreshed; 0 when none or expired (then forgotten). */
static int session_of(struct web_http *h, struct MHD_Connection *c, struct session *out)
{
	const char *tok = MHD_lookup_connection_value(c, MHD_COOKIE_KIND, COOKIE);
	double now = mono_s();
	int found = 0;

	memset(out, 0, sizeof *out);
	if (!tok || strlen(tok) != 2 * TOKEN_BYTES)
		return 0;
	pthread_mutex_lock(&h->mu);
	for (int i = 0; i < h->nsess; i++) {
		struct session *s = &h->s[i];
		if (!s->used)
			continue;
		if (session_over(h, s, now)) {
			sodium_memzero(s, sizeof *s);
			continue;
		}
		if (!found && sodium_memcmp(s->token, tok, 2 * TOKEN_BYTES) == 0) {
			s->last = now;
			*out = *s;
			found = 1;
		}
	}
	pthread_mutex_unlock(&h->mu);
	return found;
}

/* Whether the session of a token is still there (not refreshed: an event stream is not the
 * user's activity). */
static int session_alive(struct web_http *h, const char *token)
{
	double now = mono_s();
	int alive = 0;

	pthread_mutex_lock(&h->mu);
	for (int i = 0; i < h->nsess && !alive; i++)
		alive = h->s[i].used && !session_over(h, &h->s[i], now) &&
			sodium_memcmp(h->s[i].token, token, 2 * TOKEN_BYTES) == 0;
	pthread_mutex_unlock(&h->mu);
	return alive;
}

/* A new session for user: a free or expired slot; else, when the user already holds
 * SESSIONS_PER_USER, that user's oldest; else the oldest session of a role no higher than
 * the new one's (a viewer's logins never end a supervisor's session). 0, or -1: the table
 * is full of sessions this login may not end. */
static int session_new(struct web_http *h, const char *user, int role, struct session *out)
{
	double now = mono_s();
	int k = -1, mine = 0, oldest_mine = -1;

	pthread_mutex_lock(&h->mu);
	for (int i = 0; i < h->nsess && k < 0; i++)
		if (!h->s[i].used || session_over(h, &h->s[i], now))
			k = i;
	for (int i = 0; i < h->nsess && k < 0; i++)
		if (!strcmp(h->s[i].user, user)) {
			mine++;
			if (oldest_mine < 0 || h->s[i].last < h->s[oldest_mine].last)
				oldest_mine = i;
		}
	if (k < 0 && mine >= SESSIONS_PER_USER)
		k = oldest_mine;
	for (int i = 0; i < h->nsess && k < 0 && !(mine >= SESSIONS_PER_USER); i++)
		if (h->s[i].role <= role && (k < 0 || h->s[i].last < h->s[k].last))
			k = i;
	if (k < 0) {
		pthread_mutex_unlock(&h->mu);
		return -1;
	}
	struct session *s = &h->s[k];
	memset(s, 0, sizeof *s);
	s->used = 1;
	s->role = role;
	s->last = s->born = now;
	random_hex(s->token);
	random_hex(s->csrf);
	snprintf(s->user, sizeof s->user, "%.*s", WEB_USER_NAME_MAX, user);
	*out = *s;
	pthread_mutex_unlock(&h->mu);
	return 0;
}

static void session_end(struct web_http *h, const char *token)
{
	pthread_mutex_lock(&h->mu);
	for (int i = 0; i < h->nsess; i++)
		if (h->s[i].used && sodium_memcmp(h->s[i].token, token, 2 * TOKEN_BYTES) == 0)
			sodium_memzero(&h->s[i], sizeof h->s[i]);
	pthread_mutex_unlock(&h->mu);
}

static int hexval(int ch)
{
	return ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10
		: ch >= 'A' && ch <= 'F' ? ch - 'A' + 10 : -1;
}

/*
 * The field of an application/x-www-form-urlencoded body, decoded ('+' a space, %HH a byte).
 * @return 1 found and fits (no NUL in it), 0 absent, -1 malformed or too long
 */
static int form_get(const char *body, const char *key, char *out, size_t n)
{
	size_t kl = strlen(key);

	for (const char *p = body; p && *p; p = strchr(p, '&') ? strchr(p, '&') + 1 : NULL) {
		if (strncmp(p, key, kl) || p[kl] != '=')
			continue;
		size_t o = 0;
		for (const char *v = p + kl + 1; *v && *v != '&'; v++) {
			int ch = (unsigned char)*v;
			if (ch == '+') {
				ch = ' ';
			} else if (ch == '%') {
				int hi = hexval(v[1]), lo = hi < 0 ? -1 : hexval(v[2]);
				if (lo < 0)
					return -1;
				ch = hi * 16 + lo;
				v += 2;
			}
			if (!ch || o + 1 >= n)
				return -1;
			out[o++] = (char)ch;
		}
		out[o] = 0;
		return 1;
	}
	return 0;
}

/* {"error":"MSG"}: a fixed message of havweb's (quotes and backslashes escaped). */
static enum MHD_Result send_err(struct MHD_Connection *c, unsigned status, const char *msg)
{
	size_t n = strlen(msg), o = 0;
	char *b = malloc(2 * n + 16);

	if (!b)
		return MHD_NO;
	o += (size_t)sprintf(b, "{\"error\":\"");
	for (size_t i = 0; i < n; i++) {
		if (msg[i] == '"' || msg[i] == '\\')
			b[o++] = '\\';
		b[o++] = msg[i];
	}
	memcpy(b + o, "\"}\n", 4);
	return send_buf(c, status, "application/json", 1, b, o + 3, 1);
}

/* A response with a Set-Cookie header (a session, or its end). */
static enum MHD_Result send_cookie(struct web_http *h, struct MHD_Connection *c, char *body,
				   const char *token)
{
	struct MHD_Response *r = MHD_create_response_from_buffer(strlen(body), body,
								 MHD_RESPMEM_MUST_FREE);
	char ck[200];
	enum MHD_Result rc;

	if (!r) {
		free(body);
		return MHD_NO;
	}
	headers(c, r, "application/json", 1);
	snprintf(ck, sizeof ck, COOKIE "=%s; Path=/; HttpOnly; SameSite=Strict%s%s", token,
		 h->tls ? "; Secure" : "", *token ? "" : "; Max-Age=0");
	MHD_add_response_header(r, "Set-Cookie", ck);
	rc = MHD_queue_response(c, MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return rc;
}

static enum MHD_Result do_login(struct web_http *h, struct MHD_Connection *c, const char *body)
{
	char user[WEB_USER_NAME_MAX + 2], pw[WEB_PASSWORD_MAX + 2], ip[INET6_ADDRSTRLEN],
		q[HAV_DEVICE_ID_ESCAPED_SIZE], *b = NULL;
	struct session s;
	int role = 0;

	if (!h->users || !h->users->n)
		return send_err(c, MHD_HTTP_FORBIDDEN, "logins are off: no [http] users file");
	int fu = form_get(body, "user", user, sizeof user);
	int fp = form_get(body, "password", pw, sizeof pw);
	if (fu != 1 || fp != 1) {
		sodium_memzero(pw, sizeof pw);
		return send_err(c, MHD_HTTP_BAD_REQUEST, fu != 1 ? "user: expected a name"
							       : "password: expected one");
	}
	/* a name no user can have is no login (and not counted: a name longer than the table's
	 * would never be found again, its claim held for ever; "" marks a free entry) */
	if (!web_user_name_valid(user)) {
		sodium_memzero(pw, sizeof pw);
		return send_err(c, MHD_HTTP_BAD_REQUEST, "user: not a user name");
	}
	double wait;
	unsigned char who[WEB_CLIENT_KEY_SIZE];
	client_key(c, who);
	int claim = web_logins_begin(h->logins, user, who, mono_s(), &wait);
	if (claim < 0) {
		char why[160];
		sodium_memzero(pw, sizeof pw);
		snprintf(why, sizeof why, "too many failed logins of %s: try again in %.0f s",
			 claim == WEB_LOGIN_WAIT ? "this name"
			 : claim == WEB_LOGIN_CLIENT_FULL ? "other names from this client or its network"
							  : "other names", wait + 0.5);
		if (claim == WEB_LOGIN_TABLE_FULL && once_a_minute(&h->full_said))
			web_log("ALERT logins of new names refused: " STR(WEB_LOGIN_NAMES) " names "
				"failed within the hour (guessing from many networks?)");
		if (claim == WEB_LOGIN_CLIENT_FULL && once_a_minute(&h->client_said))
			web_log("logins of new names from %s refused: its client or network failed "
				"too many names within the hour", peer(c, ip, sizeof ip));
		return send_err(c, MHD_HTTP_TOO_MANY_REQUESTS, why);
	}
	role = web_users_check(h->users, user, pw);
	sodium_memzero(pw, sizeof pw);
	web_logins_end(h->logins, claim, role != 0, mono_s());
	if (!role) {
		(void)hav_device_id_escape(q, sizeof q, user, SIZE_MAX);
		web_log("login refused for \"%s\" from %s", q, peer(c, ip, sizeof ip));
		sleep(LOGIN_FAIL_DELAY_S); /* a guess costs a second (this connection's thread) */
		return send_err(c, MHD_HTTP_UNAUTHORIZED, "wrong user or password");
	}
	if (session_new(h, user, role, &s) < 0) {
		web_log("login %s refused: every session belongs to a higher role", user);
		return send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE,
				"too many sessions: try again when one has ended");
	}
	web_log("login %s (%s) from %s", s.user, web_role_name(role), peer(c, ip, sizeof ip));
	if (asprintf(&b, "{\"user\":\"%s\",\"role\":\"%s\",\"csrf\":\"%s\"}\n", s.user,
		     web_role_name(role), s.csrf) < 0)
		return MHD_NO;
	return send_cookie(h, c, b, s.token);
}

/* Whether the request carries the session's CSRF token (header or form field). */
static int csrf_ok(struct MHD_Connection *c, const struct session *s, const char *body)
{
	const char *t = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "X-CSRF-Token");
	char f[2 * TOKEN_BYTES + 2];

	if (!t && form_get(body, "csrf", f, sizeof f) == 1)
		t = f;
	return t && strlen(t) == 2 * TOKEN_BYTES &&
	       sodium_memcmp(t, s->csrf, 2 * TOKEN_BYTES) == 0;
}

static enum MHD_Result do_session(struct web_http *h, struct MHD_Connection *c)
{
	const char *read = h->read_login ? "logged_in" : "anyone";
	struct session s;
	char *b = NULL;
	int r;

	if (session_of(h, c, &s))
		r = asprintf(&b, "{\"user\":\"%s\",\"role\":\"%s\",\"csrf\":\"%s\","
			     "\"idle_expiry_s\":%.0f,\"ends_in_s\":%.0f,\"logins\":true,"
			     "\"read\":\"%s\"}\n", s.user, web_role_name(s.role), s.csrf, h->idle_s,
			     fmax(0, h->life_s - (mono_s() - s.born)), read);
	else
		r = asprintf(&b, "{\"user\":null,\"role\":\"anonymous\",\"logins\":%s,"
			     "\"read\":\"%s\"}\n", h->users && h->users->n ? "true" : "false", read);
	if (r < 0)
		return MHD_NO;
	return send_buf(c, MHD_HTTP_OK, "application/json", 1, b, strlen(b), 1);
}

static enum MHD_Result do_logout(struct web_http *h, struct MHD_Connection *c, const char *body)
{
	struct session s;
	char *b = strdup("{\"user\":null,\"role\":\"anonymous\"}\n");

	if (!b)
		return MHD_NO;
	if (!session_of(h, c, &s) || !csrf_ok(c, &s, body)) {
		free(b);
		return send_err(c, MHD_HTTP_FORBIDDEN, "not logged in, or no CSRF token");
	}
	session_end(h, s.token);
	web_log("logout %s", s.user);
	return send_cookie(h, c, b, "");
}

/* The supervisors' actions: each a Command kind and the form fields it takes. */
static const struct action {
	const char *path, *name;
	int kind;
	int device, op, alert, mode; /* the fields it takes */
} actions[] = {
	{"/api/ack", "ack", havtune_CMD_ACK_ALERT, 0, 0, 1, 0},
	{"/api/assign", "assign", havtune_CMD_ASSIGN, 1, 1, 0, 0},
	{"/api/release", "release", havtune_CMD_RELEASE, 1, 0, 0, 0},
	{"/api/reset", "reset", havtune_CMD_RESET_EXPOSURE, 1, 0, 0, 0},
	{"/api/mode", "mode", havtune_CMD_SET_MODE, 1, 0, 0, 1},
};

/* An alert id as havctl ack takes it: 1..127 printable ASCII characters, no blank. */
static int alert_id_ok(const char *s)
{
	size_t n = strlen(s);

	if (!n || n > 127)
		return 0;
	for (size_t i = 0; i < n; i++)
		if (s[i] <= 0x20 || s[i] >= 0x7f)
			return 0;
	return 1;
}

static int mode_ok(const char *s)
{
	return !strcmp(s, "off") || !strcmp(s, "passive") || !strcmp(s, "adaptive") ||
	       !strcmp(s, "manual");
}

/* 200 for an acknowledgement havfleet confirmed: who it records (its ack_by, escaped). */
static enum MHD_Result send_ack(struct MHD_Connection *c, const char *sender, const char *by)
{
	char *b = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&b, &len);
	hav_json j;

	if (!f)
		return MHD_NO;
	hav_json_init(&j, f);
	hav_json_obj(&j, NULL);
	hav_json_bool(&j, "ok", 1);
	hav_json_str(&j, "action", "ack");
	hav_json_str(&j, "sender", sender);
	hav_json_str(&j, "state", "acknowledged");
	hav_json_str(&j, "ack_by", by);
	hav_json_end(&j);
	if (fclose(f) != 0) {
		free(b);
		return MHD_NO;
	}
	return send_buf(c, MHD_HTTP_OK, "application/json", 1, b, len, 1);
}

static enum MHD_Result do_action(struct web_http *h, struct MHD_Connection *c,
				 const struct action *a, const char *body)
{
	havtune_Command cmd;
	char ip[INET6_ADDRSTRLEN], dev[sizeof cmd.device_id], op[sizeof cmd.operator_id],
		alert[sizeof cmd.alert_id], mode[sizeof cmd.mode], *b = NULL;
	char ack_by[4 * sizeof cmd.sender + 1] = "";
	struct session s;
	int rc, confirmed = 0;

	if (!session_of(h, c, &s))
		return send_err(c, MHD_HTTP_FORBIDDEN, "not logged in (POST /login)");
	if (s.role != WEB_ROLE_SUPERVISOR)
		return send_err(c, MHD_HTTP_FORBIDDEN, "a viewer may not act: supervisors only");
	if (!csrf_ok(c, &s, body))
		return send_err(c, MHD_HTTP_FORBIDDEN,
				"no CSRF token (X-CSRF-Token from /api/session)");
	memset(&cmd, 0, sizeof cmd);
	cmd.kind = (havtune_CommandKind)a->kind;
	cmd.seq = (uint64_t)time(NULL);
	snprintf(cmd.sender, sizeof cmd.sender, "%s", s.user);
	snprintf(cmd.device_id, sizeof cmd.device_id, "*");
	if (a->device) {
		if (form_get(body, "device", dev, sizeof dev) != 1 || !hav_device_id_valid(dev))
			return send_err(c, MHD_HTTP_BAD_REQUEST, "device: not " HAV_DEVICE_ID_RULE);
		snprintf(cmd.device_id, sizeof cmd.device_id, "%s", dev);
	}
	if (a->op) {
		if (form_get(body, "operator", op, sizeof op) != 1 || !hav_operator_id_valid(op))
			return send_err(c, MHD_HTTP_BAD_REQUEST,
					"operator: not " HAV_OPERATOR_ID_RULE);
		snprintf(cmd.operator_id, sizeof cmd.operator_id, "%s", op);
	}
	if (a->alert) {
		if (form_get(body, "alert_id", alert, sizeof alert) != 1 || !alert_id_ok(alert))
			return send_err(c, MHD_HTTP_BAD_REQUEST,
					"alert_id: not 1..127 printable characters");
		snprintf(cmd.alert_id, sizeof cmd.alert_id, "%s", alert);
	}
	if (a->mode) {
		if (form_get(body, "mode", mode, sizeof mode) != 1 || !mode_ok(mode))
			return send_err(c, MHD_HTTP_BAD_REQUEST,
					"mode: not off, passive, adaptive or manual");
		snprintf(cmd.mode, sizeof cmd.mode, "%s", mode);
	}
	double t0 = mono_s();
	rc = web_dds_command(h->m, &cmd);
	/* an ack is done when havfleet says so: its Alert sample turns "acknowledged" within
	 * ACK_CONFIRM_MS of the write; a reader that did not ack the sample (a havfleet killed,
	 * still matched until its lease ends) may not be the only one, so that is waited for too */
	int sent = rc == 0 || (a->alert && rc == -ETIMEDOUT);
	if (sent && a->alert) {
		int left = ACK_CONFIRM_MS - (int)((mono_s() - t0) * 1000.0);
		confirmed = web_model_alert_wait(h->m, cmd.alert_id, "acknowledged",
						 left > 0 ? left : 0, ack_by, sizeof ack_by);
	}
	web_log("%s %s%s%s%s%s by %s from %s: %s", a->name, a->alert ? cmd.alert_id : cmd.device_id,
		a->op ? " to " : "", a->op ? cmd.operator_id : "", a->mode ? " " : "",
		a->mode ? cmd.mode : "", s.user, peer(c, ip, sizeof ip),
		rc == -ENOTCONN ? "nobody listens" : !sent ? "not acknowledged"
		: !a->alert ? "sent" : confirmed > 0 ? "acknowledged by havfleet"
		: "sent, havfleet did not confirm within 3 s");
	if (sent && a->alert && confirmed <= 0)
		return send_err(c, MHD_HTTP_GATEWAY_TIMEOUT,
				"sent, but havfleet did not mark the alert acknowledged within 3 s "
				"(is havfleet running?)");
	if (sent && a->alert)
		return send_ack(c, s.user, ack_by);
	if (rc == -ENOTCONN)
		return send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE,
				a->alert ? "no havfleet takes commands" : "no havd takes commands");
	if (rc < 0)
		return send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE,
				"the command was not acknowledged");
	if (asprintf(&b, "{\"ok\":true,\"action\":\"%s\",\"sender\":\"%s\"}\n", a->name, s.user) <
	    0)
		return MHD_NO;
	return send_buf(c, MHD_HTTP_OK, "application/json", 1, b, strlen(b), 1);
}

/* A plain text answer with one header more (a 405's Allow, a 303's Location). */
static enum MHD_Result send_text_with(struct MHD_Connection *c, unsigned status,
				      const char *name, const char *value, const char *text)
{
	struct MHD_Response *r = MHD_create_response_from_buffer(strlen(text), (void *)text,
								 MHD_RESPMEM_PERSISTENT);
	enum MHD_Result rc;

	if (!r)
		return MHD_NO;
	headers(c, r, "text/plain; charset=utf-8", 0);
	MHD_add_response_header(r, name, value);
	rc = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return rc;
}

static enum MHD_Result send_405(struct MHD_Connection *c, const char *allow, const char *text)
{
	return send_text_with(c, MHD_HTTP_METHOD_NOT_ALLOWED, "Allow", allow, text);
}

/* [http] read = logged_in: a request of an anonymous client for the data: a page goes to
 * the login (303), the API is 401; the login page, its files and /api/session are served.
 * 0: it may read. */
static int read_refused(struct web_http *h, struct MHD_Connection *c, const char *url,
			enum MHD_Result *rc)
{
	struct session s;

	if (!h->read_login || !strncmp(url, "/static/", 8) || !strcmp(url, "/login") ||
	    session_of(h, c, &s))
		return 0;
	if (strncmp(url, "/api/", 5)) {
		*rc = send_text_with(c, MHD_HTTP_SEE_OTHER, "Location", "/login",
				     "log in to read: /login\n");
		return 1;
	}
	*rc = send_err(c, MHD_HTTP_UNAUTHORIZED, READ_REFUSED);
	return 1;
}

static void watch_set(struct web_http *h, struct MHD_Connection *c, int waiting);

static void req_done(void *cls, struct MHD_Connection *c, void **con_cls,
		     enum MHD_RequestTerminationCode toe)
{
	(void)toe;
	watch_set(cls, c, 1); /* a keep-alive connection waits for the next request */
	if (*con_cls) {
		sodium_memzero(*con_cls, sizeof(struct req));
		free(*con_cls);
	}
	*con_cls = NULL;
}

/* ---- history --------------------------------------------------------------------------- */

/* A day parameter: absent and empty (a form's blank date field) are no bound. */
static const char *day_arg(struct MHD_Connection *c, const char *name)
{
	const char *v = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, name);

	return v && *v ? v : NULL;
}

enum hist_kind { HIST_JSON, HIST_CSV, HIST_PDF };

/* Whether a line rate-limited by *said (the time it was last said, s) may be said now: at most
 * once a minute, whichever thread asks first */
static int once_a_minute(_Atomic long *said)
{
	long now = (long)time(NULL), was = atomic_load(said);

	return now - was >= 60 && atomic_compare_exchange_strong(said, &was, now);
}

/* A store that cannot be read: its path and SQLite's words go to the log (at most once a
 * minute: anyone may ask), the client gets a fixed line (an audit: they named the file). */
static enum MHD_Result history_unavailable(struct MHD_Connection *c, const char *err)
{
	static _Atomic long said = -60;

	if (once_a_minute(&said))
		web_log("history: %s", err);
	return send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE,
			"the record store cannot be read now (havweb's log says why)");
}

/* GET /api/history, /api/history.csv and /api/history.pdf ?operator=ID&from=DAY&to=DAY. */
static enum MHD_Result do_history(struct web_http *h, struct MHD_Connection *c,
				  enum hist_kind kind)
{
	const char *op = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "operator");
	const char *from = day_arg(c, "from"), *to = day_arg(c, "to");
	char err[400], *buf = NULL, cd[160];
	size_t len = 0;
	FILE *f;
	int rc;

	if (web_history_args(op, from, to, err, sizeof err) < 0)
		return send_err(c, MHD_HTTP_BAD_REQUEST, err);
	if (kind == HIST_PDF) {
		/* havfleet report's assessment of the days (common/report.h), one page a day */
		rc = web_history_pdf(h->hist, op, from, to, &buf, &len, err, sizeof err);
		if (rc < 0 && rc != -ENOENT && rc != -EINVAL && rc != -EBUSY)
			return history_unavailable(c, err);
		if (rc < 0)
			return send_err(c, rc == -ENOENT ? MHD_HTTP_NOT_FOUND
				       : rc == -EINVAL ? MHD_HTTP_BAD_REQUEST
				       : MHD_HTTP_SERVICE_UNAVAILABLE, err);
	} else {
		if (!(f = open_memstream(&buf, &len)))
			return MHD_NO;
		rc = kind == HIST_CSV ? web_history_csv(h->hist, op, from, to, f, err, sizeof err)
				      : web_history_json(h->hist, op, from, to, f, err, sizeof err);
		if (fclose(f) != 0 && rc == 0)
			rc = -ENOMEM;
		if (rc < 0) {
			free(buf);
			return rc == -ENOMEM ? MHD_NO
			       : rc == -EINVAL ? send_err(c, MHD_HTTP_BAD_REQUEST, err)
			       : rc == -ENOENT ? send_err(c, MHD_HTTP_SERVICE_UNAVAILABLE, err)
			       : history_unavailable(c, err);
		}
	}
	if (kind == HIST_JSON)
		return send_buf(c, MHD_HTTP_OK, "application/json", 1, buf, len, 1);
	struct MHD_Response *r = MHD_create_response_from_buffer(len, buf, MHD_RESPMEM_MUST_FREE);
	enum MHD_Result mr;
	if (!r) {
		free(buf);
		return MHD_NO;
	}
	headers(c, r, kind == HIST_PDF ? "application/pdf" : "text/csv; charset=utf-8", 1);
	/* the id and the days are of [A-Za-z0-9._-]: nothing to quote in the name */
	snprintf(cd, sizeof cd, "attachment; filename=\"havtune-%s-%s_%s_%s.%s\"",
		 kind == HIST_PDF ? "report" : "history", op, from ? from : "first",
		 to ? to : "last", kind == HIST_PDF ? "pdf" : "csv");
	MHD_add_response_header(r, "Content-Disposition", cd);
	mr = MHD_queue_response(c, MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return mr;
}

/* HEAD /api/history.pdf: what a GET would refuse as a bad request is refused (it said 200 to
 * any arguments); nothing is drawn. */
static enum MHD_Result head_history_pdf(struct MHD_Connection *c)
{
	const char *op = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "operator");
	char err[400];

	if (web_history_args(op, day_arg(c, "from"), day_arg(c, "to"), err, sizeof err) < 0)
		return send_err(c, MHD_HTTP_BAD_REQUEST, err);
	return send_text(c, MHD_HTTP_OK, "");
}

/* ---- routing --------------------------------------------------------------------------- */

/* A browser's POST carries its page's Origin: one of another site (a login forged from there,
 * before any session or CSRF token exists) is refused; a client without Origin is no browser
 * of another site. */
static int origin_ok(const struct web_http *h, struct MHD_Connection *c)
{
	const char *o = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
	const char *host = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Host");
	const char *scheme = h->tls ? "https://" : "http://";
	size_t sl = strlen(scheme);

	if (!o)
		return 1;
	return host && !strncmp(o, scheme, sl) && !strcmp(o + sl, host);
}

/* A POST: /login, /logout or an action; the body gathered first. */
static enum MHD_Result handle_post(struct web_http *h, struct MHD_Connection *c, const char *url,
				   const char *upload, size_t *upload_size, void **con_cls)
{
	const struct action *a = NULL;
	struct req *r = *con_cls;

	for (size_t i = 0; i < sizeof actions / sizeof *actions; i++)
		if (!strcmp(url, actions[i].path))
			a = &actions[i];
	if (!a && strcmp(url, "/login") && strcmp(url, "/logout"))
		return send_405(c, "GET, HEAD",
				"method not allowed: a page or a view is read-only\n");
	if (!r) {
		const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND,
							     MHD_HTTP_HEADER_CONTENT_LENGTH);
		/* a declared size over the limit: refused before its body is read */
		if (cl && strtoull(cl, NULL, 10) > MAX_BODY)
			return send_err(c, MHD_HTTP_CONTENT_TOO_LARGE, "the form is too large");
		if (!(r = calloc(1, sizeof *r)))
			return MHD_NO;
		*con_cls = r;
		return MHD_YES;
	}
	if (*upload_size) {
		/* a form over MAX_BODY is not read to its end (a client could send for ever):
		 * the connection is closed at once */
		if (r->len + *upload_size > MAX_BODY)
			return MHD_NO;
		memcpy(r->body + r->len, upload, *upload_size);
		r->len += *upload_size;
		*upload_size = 0;
		return MHD_YES;
	}
	r->body[r->len] = 0;
	watch_set(h, c, 0); /* the whole request, its body too: the deadline is met */
	if (!origin_ok(h, c))
		return send_err(c, MHD_HTTP_FORBIDDEN, "a request from another site's page");
	if (!strcmp(url, "/login"))
		return do_login(h, c, r->body);
	if (!strcmp(url, "/logout"))
		return do_logout(h, c, r->body);
	return do_action(h, c, a, r->body);
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url,
			      const char *method, const char *version, const char *upload,
			      size_t *upload_size, void **con_cls)
{
	struct web_http *h = cls;
	int head = !strcmp(method, MHD_HTTP_METHOD_HEAD);

	(void)version;
	/* DNS rebinding: a page of another site whose name now points here is refused before
	 * anything is read or done (no page, no data, no action) */
	if (!web_host_ok(MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Host"), h->names))
		return send_err(c, 421, "Host: not a name of this server (an address, localhost "
				"or [http] server_names)");
	if (!strcmp(method, MHD_HTTP_METHOD_POST))
		return handle_post(h, c, url, upload, upload_size, con_cls);
	watch_set(h, c, 0); /* a whole request (no body): the deadline is met */
	if (!head && strcmp(method, MHD_HTTP_METHOD_GET))
		return send_text(c, MHD_HTTP_METHOD_NOT_ALLOWED,
				 "method not allowed: GET and HEAD (POST for an action)\n");
	for (size_t i = 0; i < sizeof actions / sizeof *actions; i++)
		if (!strcmp(url, actions[i].path))
			return send_405(c, "POST", "method not allowed: an action is a POST\n");
	if (!strcmp(url, "/logout"))
		return send_405(c, "POST", "method not allowed: an action is a POST\n");
	if (!strcmp(url, "/api/session"))
		return do_session(h, c);
	enum MHD_Result rc;
	if (read_refused(h, c, url, &rc))
		return rc;
	for (size_t i = 0; i < sizeof pages / sizeof *pages; i++)
		if (!strcmp(url, pages[i].path))
			return send_file(h, c, pages[i].file, "text/html; charset=utf-8");
	if (!strncmp(url, "/static/", 8)) {
		for (size_t i = 0; i < sizeof statics / sizeof *statics; i++)
			if (!strcmp(url + 8, statics[i].name))
				return send_file(h, c, statics[i].name, statics[i].type);
		return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
	}
	if (!strcmp(url, "/api/devices"))
		return send_json(h, c, WEB_V_DEVICES, NULL);
	if (!strcmp(url, "/api/operators"))
		return send_json(h, c, WEB_V_OPERATORS, NULL);
	if (!strcmp(url, "/api/alerts"))
		return send_json(h, c, WEB_V_ALERTS, NULL);
	if (!strcmp(url, "/api/device")) {
		const char *id = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "id");
		if (!id || !*id) {
			static const char bad[] = "{\"error\":\"expected /api/device?id=ID\"}\n";
			return send_buf(c, MHD_HTTP_BAD_REQUEST, "application/json", 1, (char *)bad,
					sizeof bad - 1, 0);
		}
		return send_json(h, c, WEB_V_DEVICE, id);
	}
	if (!strcmp(url, "/api/events"))
		return send_events(h, c, head);
	if (!strcmp(url, "/api/history"))
		return do_history(h, c, HIST_JSON);
	if (!strcmp(url, "/api/history.csv"))
		return do_history(h, c, HIST_CSV);
	if (!strcmp(url, "/api/history.pdf"))
		/* a HEAD of the report draws nothing: its arguments checked as a GET's (400), then
		 * 200 without the report's own headers */
		return head ? head_history_pdf(c) : do_history(h, c, HIST_PDF);
	return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
}

/* ---- the header deadline ----------------------------------------------------------------- */

static struct conn_watch *watch_of(struct MHD_Connection *c)
{
	const union MHD_ConnectionInfo *ci =
		MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
	return ci ? ci->socket_context : NULL;
}

/* A request came whole (0), or its answer went (1: waiting for the next) */
static void watch_set(struct web_http *h, struct MHD_Connection *c, int waiting)
{
	struct conn_watch *w = watch_of(c);

	if (!w)
		return;
	pthread_mutex_lock(&h->cwmu);
	w->waiting = waiting ? mono_s() : 0;
	pthread_mutex_unlock(&h->cwmu);
}

/* libmicrohttpd calls CLOSED before it closes the socket: a slot's fd, under cwmu, is the
 * connection's own */
static void conn_notify(void *cls, struct MHD_Connection *c, void **socket_context,
			enum MHD_ConnectionNotificationCode toe)
{
	struct web_http *h = cls;
	const union MHD_ConnectionInfo *ci;

	pthread_mutex_lock(&h->cwmu);
	if (toe == MHD_CONNECTION_NOTIFY_STARTED) {
		ci = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
		for (int i = 0; ci && i < MAX_CONNECTIONS; i++)
			if (!h->cw[i].used) {
				h->cw[i] = (struct conn_watch){1, ci->connect_fd, 0, mono_s(), {0}};
				client_key(c, h->cw[i].key);
				*socket_context = &h->cw[i];
				break;
			}
	} else if (*socket_context) {
		((struct conn_watch *)*socket_context)->used = 0;
		*socket_context = NULL;
	}
	pthread_mutex_unlock(&h->cwmu);
}

/* libmicrohttpd's accept policy: a client (an IPv4 address, an IPv6 /64: libmicrohttpd's own
 * limit counts whole addresses, and an IPv6 host has a /64 of them) holding
 * MAX_CONNECTIONS_PER_CLIENT connections gets no more; one line a minute says how many. */
static enum MHD_Result conn_accept(void *cls, const struct sockaddr *addr, socklen_t len)
{
	struct web_http *h = cls;
	unsigned char key[WEB_CLIENT_KEY_SIZE];
	int n = 0;

	(void)len;
	addr_key(addr, key);
	pthread_mutex_lock(&h->cwmu);
	for (int i = 0; i < MAX_CONNECTIONS; i++)
		n += h->cw[i].used && !memcmp(h->cw[i].key, key, sizeof key);
	unsigned long total = n >= MAX_CONNECTIONS_PER_CLIENT ? ++h->refused_total : 0;
	pthread_mutex_unlock(&h->cwmu);
	if (!total)
		return MHD_YES;
	if (once_a_minute(&h->refused_said)) {
		char a[INET6_ADDRSTRLEN];
		web_log("refused a connection from %s: its client (%s) holds %d already (%lu "
			"refused so far)", addr_text(addr, a, sizeof a),
			key[0] == 6 ? "an IPv6 /64" : "an address", MAX_CONNECTIONS_PER_CLIENT, total);
	}
	return MHD_NO;
}

/* Twice a second: a connection waiting for a whole request past the deadline is shut down
 * (its thread then reads the end and closes it); one line a minute says how many. */
static void *sweep(void *arg)
{
	struct web_http *h = arg;
	struct timespec ts = {0, 500000000};

	for (;;) {
		nanosleep(&ts, NULL); /* EINTR: a shorter wait */
		pthread_mutex_lock(&h->cwmu);
		if (!h->sweeping) {
			pthread_mutex_unlock(&h->cwmu);
			return NULL;
		}
		double now = mono_s();
		unsigned long n = 0;
		for (int i = 0; i < MAX_CONNECTIONS; i++) {
			struct conn_watch *w = &h->cw[i];
			if (w->used && !w->cut && w->waiting > 0 &&
			    now - w->waiting > HEADER_DEADLINE_S) {
				(void)shutdown(w->fd, SHUT_RDWR); /* gone already: nothing to cut */
				w->cut = 1;
				n++;
			}
		}
		h->cut_total += n;
		unsigned long total = h->cut_total;
		pthread_mutex_unlock(&h->cwmu);
		if (n && once_a_minute(&h->cut_said))
			web_log("closed %lu connection%s that sent no whole request within %.0f s "
				"(%lu so far)", n, n > 1 ? "s" : "", HEADER_DEADLINE_S, total);
	}
}

/* What web_http_start made before the daemon, freed (the failures' way out and the stop's). */
static void http_free(web_http *h)
{
	pthread_mutex_destroy(&h->mu);
	pthread_mutex_destroy(&h->smu);
	pthread_mutex_destroy(&h->cwmu);
	web_logins_destroy(h->logins);
	free(h->s);
	free(h);
}

web_http *web_http_start(const struct sockaddr_storage *ss, web_model *m, const web_opts *o,
			 const web_users *users, const char *cert_pem, const char *key_pem,
			 web_history *hist)
{
	web_http *h = calloc(1, sizeof *h);
	unsigned flags = MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD |
			 MHD_USE_ERROR_LOG;
	uint16_t port;

	if (!h) {
		web_log("no memory");
		return NULL;
	}
	h->m = m;
	h->hist = hist;
	h->users = users;
	h->idle_s = o->session_minutes * 60.0;
	h->life_s = o->session_max_hours * 3600.0;
	h->read_login = o->read != WEB_READ_ANYONE; /* auto resolved by main: logged_in here */
	h->tls = cert_pem && key_pem;
	pthread_mutex_init(&h->mu, NULL);
	pthread_mutex_init(&h->smu, NULL);
	pthread_mutex_init(&h->cwmu, NULL);
	snprintf(h->assets, sizeof h->assets, "%s", o->assets);
	snprintf(h->names, sizeof h->names, "%s", o->server_names);
	h->nsess = o->max_sessions > 0 ? (int)o->max_sessions : WEB_SESSIONS_DEFAULT;
	if (!(h->s = calloc((size_t)h->nsess, sizeof *h->s)) ||
	    !(h->logins = web_logins_create())) {
		web_log("no memory for %d sessions", h->nsess);
		http_free(h);
		return NULL;
	}
	if (h->tls) {
		if (MHD_is_feature_supported(MHD_FEATURE_TLS) != MHD_YES) {
			web_log("this libmicrohttpd has no TLS (GnuTLS)");
			http_free(h);
			return NULL;
		}
		flags |= MHD_USE_TLS;
	}
	if (ss->ss_family == AF_INET6) {
		flags |= MHD_USE_IPv6;
		port = ntohs(((const struct sockaddr_in6 *)ss)->sin6_port);
	} else {
		port = ntohs(((const struct sockaddr_in *)ss)->sin_port);
	}
	/* the logger first: libmicrohttpd's own would print the messages of the options before */
	/* one client cannot take every connection: the others still get theirs (conn_accept;
	 * event streams are limited apart: MAX_STREAMS) */
	h->d = MHD_start_daemon(flags, port, conn_accept, h, handle, h, MHD_OPTION_EXTERNAL_LOGGER,
				mhd_log, NULL, MHD_OPTION_SOCK_ADDR, ss,
				MHD_OPTION_CONNECTION_LIMIT, (unsigned)MAX_CONNECTIONS,
				MHD_OPTION_CONNECTION_TIMEOUT, 60u, MHD_OPTION_NOTIFY_COMPLETED,
				req_done, h, MHD_OPTION_NOTIFY_CONNECTION, conn_notify, h,
				/* the last options: with no TLS, the list ends at the first */
				h->tls ? MHD_OPTION_HTTPS_MEM_CERT : MHD_OPTION_END, cert_pem,
				MHD_OPTION_HTTPS_MEM_KEY, key_pem, MHD_OPTION_HTTPS_PRIORITIES,
				TLS_PRIORITIES, MHD_OPTION_END);
	h->sweeping = 1;
	if (h->d && pthread_create(&h->sweeper, NULL, sweep, h) != 0) {
		web_log("cannot start the header deadline's thread");
		MHD_stop_daemon(h->d);
		h->d = NULL;
		errno = EAGAIN;
	}
	if (!h->d) {
		web_log("cannot listen on port %u: %s", port, errno ? strerror(errno) : "refused");
		http_free(h);
		return NULL;
	}
	const union MHD_DaemonInfo *di = MHD_get_daemon_info(h->d, MHD_DAEMON_INFO_BIND_PORT);
	h->port = di ? di->port : port;
	return h;
}

unsigned web_http_port(const web_http *h)
{
	return h->port;
}

void web_http_stop(web_http *h)
{
	if (!h)
		return;
	pthread_mutex_lock(&h->cwmu);
	h->sweeping = 0;
	pthread_mutex_unlock(&h->cwmu);
	pthread_join(h->sweeper, NULL);
	MHD_stop_daemon(h->d);
	sodium_memzero(h->s, (size_t)h->nsess * sizeof *h->s); /* the sessions' tokens */
	http_free(h);
}
