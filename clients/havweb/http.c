// SPDX-License-Identifier: MIT
// havweb's HTTP side (libmicrohttpd, a thread per connection): the pages, their static files
// (a fixed list, nothing else of the folder), the JSON API and the Server-Sent Events stream.
// Read-only: GET and HEAD, anything else 405.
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

#include <microhttpd.h>

#include "havweb.h"

#define SSE_KEEPALIVE_MS 10000
#define MAX_CONNECTIONS 64

struct web_http {
	struct MHD_Daemon *d;
	web_model *m;
	char assets[PATH_MAX];
	unsigned port;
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
	{"favicon.svg", "image/svg+xml"},
};

static const struct {
	const char *path, *file;
} pages[] = {
	{"/", "index.html"},
	{"/operators", "operators.html"},
	{"/alerts", "alerts.html"},
	{"/device", "device.html"},
};

/* The headers of every response; an API response is never cached. */
static void headers(struct MHD_Response *r, const char *type, int api)
{
	MHD_add_response_header(r, "Content-Security-Policy",
				"default-src 'self'; script-src 'self'; style-src 'self'; "
				"img-src 'self' data:; object-src 'none'; frame-ancestors 'none'");
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	MHD_add_response_header(r, "Content-Type", type);
	if (api)
		MHD_add_response_header(r, "Cache-Control", "no-store");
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
	headers(r, type, api);
	if (status == MHD_HTTP_METHOD_NOT_ALLOWED)
		MHD_add_response_header(r, "Allow", "GET, HEAD");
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
	headers(r, type, 0);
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

struct sse {
	web_model *m;
	uint64_t seq;
	int hello;
	size_t len, off;
	char ev[WEB_EVENT_MAX];
	char out[WEB_EVENT_MAX + 64];
};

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
		} else if ((rc = web_model_next_event(s->m, &s->seq, s->ev, sizeof s->ev,
						      SSE_KEEPALIVE_MS)) < 0) {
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

static enum MHD_Result send_events(struct web_http *h, struct MHD_Connection *c, int head)
{
	struct MHD_Response *r;
	enum MHD_Result rc;
	struct sse *s;

	if (head)
		return send_buf(c, MHD_HTTP_OK, "text/event-stream", 1, (char *)"", 0, 0);
	if (!(s = calloc(1, sizeof *s)))
		return MHD_NO;
	s->m = h->m;
	r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, 4096, sse_read, s, free);
	if (!r) {
		free(s);
		return MHD_NO;
	}
	headers(r, "text/event-stream", 1);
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

/* ---- routing --------------------------------------------------------------------------- */

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url,
			      const char *method, const char *version, const char *upload,
			      size_t *upload_size, void **con_cls)
{
	struct web_http *h = cls;
	int head = !strcmp(method, MHD_HTTP_METHOD_HEAD);

	(void)version, (void)upload, (void)upload_size, (void)con_cls;
	if (!head && strcmp(method, MHD_HTTP_METHOD_GET))
		return send_text(c, MHD_HTTP_METHOD_NOT_ALLOWED,
				 "method not allowed: havweb is read-only\n");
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
	return send_text(c, MHD_HTTP_NOT_FOUND, "not found\n");
}

web_http *web_http_start(const struct sockaddr_storage *ss, const char *assets, web_model *m)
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
	snprintf(h->assets, sizeof h->assets, "%s", assets);
	if (ss->ss_family == AF_INET6) {
		flags |= MHD_USE_IPv6;
		port = ntohs(((const struct sockaddr_in6 *)ss)->sin6_port);
	} else {
		port = ntohs(((const struct sockaddr_in *)ss)->sin_port);
	}
	/* the logger first: libmicrohttpd's own would print the messages of the options before */
	h->d = MHD_start_daemon(flags, port, NULL, NULL, handle, h, MHD_OPTION_EXTERNAL_LOGGER,
				mhd_log, NULL, MHD_OPTION_SOCK_ADDR, ss,
				MHD_OPTION_CONNECTION_LIMIT, (unsigned)MAX_CONNECTIONS,
				MHD_OPTION_CONNECTION_TIMEOUT, 60u, MHD_OPTION_END);
	if (!h->d) {
		web_log("cannot listen on port %u: %s", port, errno ? strerror(errno) : "refused");
		free(h);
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
	MHD_stop_daemon(h->d);
	free(h);
}
