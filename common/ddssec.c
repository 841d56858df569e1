// SPDX-License-Identifier: MIT
// DDS Security pre-flight checks, the identity in USER_DATA, the sender of a sample (ddssec.h).
#include <ctype.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/sha.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include "ddssec.h"

/* The USER_DATA of a secured havtune participant: this tag, then its subject's DER. */
#define SEC_TAG "havtune-subject-der:"
#define SEC_MAX_FILE (1L << 20)
#define SEC_MAX_DER 1024

/* What the check found, for the participant and the sender lookups. */
static struct {
	int secured;
	char subject[512];
	unsigned char der[SEC_MAX_DER];
	size_t der_len;
} sec_self;

/* The files of the Security section, by their element names. */
enum { F_IDCA, F_CERT, F_KEY, F_PWD, F_PCA, F_GOV, F_PERM, F_COUNT };
static const char *const sec_elem[F_COUNT] = {
	"IdentityCA", "IdentityCertificate", "PrivateKey", "Password",
	"PermissionsCA", "Governance", "Permissions"
};

struct sec_ctx {
	const char *prog;
	char val[F_COUNT][1024];  /* element text, environment expanded */
	const char *path[F_COUNT]; /* the file of a file: URI (into val) */
	X509 *idca, *cert, *pca;
	EVP_PKEY *key;
};

static int sec_fail(const struct sec_ctx *x, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));

static int sec_fail(const struct sec_ctx *x, const char *fmt, ...)
{
	va_list ap;
	char msg[1024];

	va_start(ap, fmt);
	vsnprintf(msg, sizeof msg, fmt, ap);
	va_end(ap);
	fprintf(stderr, "%s: %s\n", x->prog, msg);
	ERR_clear_error();
	return -EINVAL;
}

/* Read a whole file (at most SEC_MAX_FILE bytes), NUL-terminated; NULL with errno. */
static char *sec_slurp(const char *path, size_t *len)
{
	FILE *f = fopen(path, "rb");
	char *buf;
	size_t n;

	if (!f)
		return NULL;
	buf = malloc((size_t)SEC_MAX_FILE + 1);
	/* the fcloses: read only */
	if (!buf) {
		fclose(f);
		errno = ENOMEM;
		return NULL;
	}
	n = fread(buf, 1, (size_t)SEC_MAX_FILE + 1, f);
	fclose(f);
	if (n > (size_t)SEC_MAX_FILE) {
		free(buf);
		errno = EFBIG;
		return NULL;
	}
	buf[n] = 0;
	if (len)
		*len = n;
	return buf;
}

/* Expand ${NAME} and ${NAME:-default} as Cyclone does in its configuration; -1 on a form it
 * does not know or a result too long. */
static int sec_expand(const char *in, char *out, size_t n)
{
	size_t o = 0;

	while (*in) {
		const char *val = NULL, *def = NULL, *end;
		char name[128];
		size_t len, dlen = 0;

		if (in[0] != '$') {
			if (o + 1 >= n)
				return -1;
			out[o++] = *in++;
			continue;
		}
		if (in[1] != '{' || !(end = strchr(in, '}')))
			return -1;
		len = strcspn(in + 2, ":}");
		if (len == 0 || len >= sizeof name)
			return -1;
		memcpy(name, in + 2, len);
		name[len] = 0;
		if (in[2 + len] == ':') {
			if (in[3 + len] != '-')
				return -1;
			def = in + 4 + len;
			dlen = (size_t)(end - def);
		}
		val = getenv(name);
		if ((!val || !*val) && def) {
			if (o + dlen >= n)
				return -1;
			memcpy(out + o, def, dlen);
			o += dlen;
		} else if (val) {
			if (o + strlen(val) >= n)
				return -1;
			memcpy(out + o, val, strlen(val));
			o += strlen(val);
		}
		in = end + 1;
	}
	out[o] = 0;
	return 0;
}

/* Take the text of every security element of one configuration (a later one wins). */
static int sec_scan(struct sec_ctx *x, const char *xml, const char *what)
{
	for (int i = 0; i < F_COUNT; i++) {
		char open[40], close[40];
		const char *p = xml, *s, *e, *last = NULL;
		size_t len;

		snprintf(open, sizeof open, "<%s>", sec_elem[i]);
		snprintf(close, sizeof close, "</%s>", sec_elem[i]);
		while ((s = strstr(p, open)))
			p = last = s + strlen(open);
		if (!last)
			continue;
		if (!(e = strstr(last, close)))
			return sec_fail(x, "%s: <%s> is not closed", what, sec_elem[i]);
		while (last < e && isspace((unsigned char)*last))
			last++;
		len = (size_t)(e - last);
		while (len && isspace((unsigned char)last[len - 1]))
			len--;
		char raw[1024];
		if (len >= sizeof raw)
			return sec_fail(x, "%s: <%s> is too long", what, sec_elem[i]);
		memcpy(raw, last, len);
		raw[len] = 0;
		if (sec_expand(raw, x->val[i], sizeof x->val[i]) < 0)
			return sec_fail(x, "%s: <%s>%s</%s>: cannot expand it (only ${NAME} and "
					"${NAME:-default})", what, sec_elem[i], raw, sec_elem[i]);
	}
	return 0;
}

/* The configurations of CYCLONEDDS_URI: inline XML, or a comma-separated list of files. */
static int sec_read_config(struct sec_ctx *x, const char *uri)
{
	const char *p = uri;

	while (isspace((unsigned char)*p))
		p++;
	if (*p == '<')
		return sec_scan(x, p, "CYCLONEDDS_URI");
	while (*p) {
		char item[1024], path[1024];
		size_t len = strcspn(p, ",");
		const char *f = item;
		char *text;
		int rc;

		if (len >= sizeof item)
			return sec_fail(x, "CYCLONEDDS_URI: an entry is too long");
		memcpy(item, p, len);
		item[len] = 0;
		p += len + (p[len] == ',');
		if (!*item)
			continue;
		if (!strncmp(f, "file://", 7))
			f += 7;
		else if (!strncmp(f, "file:", 5))
			f += 5;
		if (sec_expand(f, path, sizeof path) < 0)
			return sec_fail(x, "CYCLONEDDS_URI: %s: cannot expand it", item);
		if (!(text = sec_slurp(path, NULL)))
			return sec_fail(x, "%s: cannot read the DDS configuration: %s", path,
					strerror(errno));
		rc = sec_scan(x, text, path);
		free(text);
		if (rc < 0)
			return rc;
	}
	return 0;
}

/* "2026-12-17T17:03:47Z" of an ASN.1 time. */
static void sec_time_str(const ASN1_TIME *t, char *buf, size_t n)
{
	struct tm tm;

	if (!t || ASN1_TIME_to_tm(t, &tm) != 1)
		snprintf(buf, n, "?");
	else
		strftime(buf, n, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

static int sec_load_cert(struct sec_ctx *x, int f, X509 **out, const char *what)
{
	BIO *b = BIO_new_file(x->path[f], "r");

	if (!b)
		return sec_fail(x, "%s: cannot read the %s: %s", x->path[f], what, strerror(errno));
	*out = PEM_read_bio_X509(b, NULL, NULL, NULL);
	BIO_free(b);
	if (!*out)
		return sec_fail(x, "%s: not a PEM X.509 certificate (the %s)", x->path[f], what);
	return 0;
}

/* The validity period of a certificate (now within notBefore..notAfter). */
static int sec_check_period(const struct sec_ctx *x, int f, X509 *c, const char *what)
{
	char t[40];

	if (X509_cmp_current_time(X509_get0_notBefore(c)) >= 0) {
		sec_time_str(X509_get0_notBefore(c), t, sizeof t);
		return sec_fail(x, "%s: the %s is not valid yet (not before %s)", x->path[f], what,
				t);
	}
	if (X509_cmp_current_time(X509_get0_notAfter(c)) <= 0) {
		sec_time_str(X509_get0_notAfter(c), t, sizeof t);
		return sec_fail(x, "%s: the %s expired at %s (re-issue it: havpki reissue)",
				x->path[f], what, t);
	}
	return 0;
}

/* "CN=havd,O=site" from a name, as Cyclone compares them (ac_check_subjects_are_equal splits
 * on ',', '/' and '|'); -1 when a value holds one of those. */
static int sec_subject(const X509_NAME *nm, char *buf, size_t n)
{
	char *one = X509_NAME_oneline(nm, NULL, 0), *tok, *save = NULL;
	size_t o = 0;

	if (!one)
		return -1;
	buf[0] = 0;
	for (tok = strtok_r(one, "/", &save); tok; tok = strtok_r(NULL, "/", &save)) {
		if (!strchr(tok, '=') || strpbrk(tok, ",|") || o + strlen(tok) + 2 > n) {
			OPENSSL_free(one);
			return -1;
		}
		o += (size_t)snprintf(buf + o, n - o, "%s%s", o ? "," : "", tok);
	}
	OPENSSL_free(one);
	return o ? 0 : -1;
}

static int sec_check_identity(struct sec_ctx *x)
{
	X509_STORE *st;
	X509_STORE_CTX *ctx;
	int ok;

	if (sec_load_cert(x, F_IDCA, &x->idca, "identity CA") < 0 ||
	    sec_check_period(x, F_IDCA, x->idca, "identity CA") < 0 ||
	    sec_load_cert(x, F_CERT, &x->cert, "identity certificate") < 0 ||
	    sec_check_period(x, F_CERT, x->cert, "identity certificate") < 0)
		return -EINVAL;
	st = X509_STORE_new();
	ctx = X509_STORE_CTX_new();
	if (!st || !ctx || X509_STORE_add_cert(st, x->idca) != 1 ||
	    X509_STORE_CTX_init(ctx, st, x->cert, NULL) != 1) {
		X509_STORE_CTX_free(ctx);
		X509_STORE_free(st);
		return sec_fail(x, "%s: cannot set up the certificate check", x->path[F_CERT]);
	}
	ok = X509_verify_cert(ctx) == 1;
	int why = X509_STORE_CTX_get_error(ctx);
	X509_STORE_CTX_free(ctx);
	X509_STORE_free(st);
	if (!ok)
		return sec_fail(x, "%s: not issued by the identity CA %s (%s; a certificate of "
				"another site?)", x->path[F_CERT], x->path[F_IDCA],
				X509_verify_cert_error_string(why));
	if (sec_subject(X509_get_subject_name(x->cert), sec_self.subject,
			sizeof sec_self.subject) < 0)
		return sec_fail(x, "%s: the subject has a ',', '/' or '|' in a value, or none: DDS "
				"Security's subject matching cannot take it", x->path[F_CERT]);
	return 0;
}

static int sec_check_key(struct sec_ctx *x)
{
	struct stat sb;
	BIO *b;

	if (stat(x->path[F_KEY], &sb) < 0)
		return sec_fail(x, "%s: the private key: %s", x->path[F_KEY], strerror(errno));
	if (sb.st_mode & 077)
		return sec_fail(x, "%s: the private key is readable by others (mode %04o; chmod 600 "
				"it, or give it through systemd's LoadCredential=)",
				x->path[F_KEY], (unsigned)(sb.st_mode & 07777));
	if (!(b = BIO_new_file(x->path[F_KEY], "r")))
		return sec_fail(x, "%s: cannot read the private key: %s", x->path[F_KEY],
				strerror(errno));
	x->key = PEM_read_bio_PrivateKey(b, NULL, NULL, x->val[F_PWD][0] ? x->val[F_PWD] : NULL);
	BIO_free(b);
	if (!x->key)
		return sec_fail(x, "%s: not a PEM private key (or a wrong <Password>)",
				x->path[F_KEY]);
	if (X509_check_private_key(x->cert, x->key) != 1)
		return sec_fail(x, "%s: the private key does not belong to the certificate %s",
				x->path[F_KEY], x->path[F_CERT]);
	return 0;
}

/* The text of an S/MIME document signed by the permissions CA (malloc'd), or NULL. */
static char *sec_signed_text(struct sec_ctx *x, int f, const char *what)
{
	size_t len;
	char *raw = sec_slurp(x->path[f], &len), *text = NULL;
	BIO *in, *cont = NULL, *out;
	PKCS7 *p7;
	X509_STORE *st;

	if (!raw) {
		sec_fail(x, "%s: cannot read the %s: %s", x->path[f], what, strerror(errno));
		return NULL;
	}
	in = BIO_new_mem_buf(raw, (int)len);
	p7 = in ? SMIME_read_PKCS7(in, &cont) : NULL;
	if (!p7 || !PKCS7_type_is_signed(p7)) {
		sec_fail(x, "%s: the %s is not an S/MIME signed document (unsigned? sign it with "
			 "havpki)", x->path[f], what);
		goto out;
	}
	st = X509_STORE_new();
	out = BIO_new(BIO_s_mem());
	if (st && out && X509_STORE_add_cert(st, x->pca) == 1 &&
	    PKCS7_verify(p7, NULL, st, cont, out, PKCS7_TEXT) == 1) {
		char *mem;
		long n = BIO_get_mem_data(out, &mem);
		if (n >= 0 && (text = malloc((size_t)n + 1))) {
			memcpy(text, mem, (size_t)n);
			text[n] = 0;
		}
	} else {
		sec_fail(x, "%s: the %s signature does not verify against the permissions CA %s "
			 "(tampered with, or signed by another CA)", x->path[f], what, x->path[F_PCA]);
	}
	BIO_free(out);
	X509_STORE_free(st);
out:
	PKCS7_free(p7);
	BIO_free(cont);
	BIO_free(in);
	free(raw);
	return text;
}

/* The text between <tag> and </tag> from p on, into buf; the end of the element or NULL. */
static const char *sec_elem_text(const char *p, const char *end, const char *tag, char *buf,
				 size_t n)
{
	char open[40], close[40];
	const char *s, *e;
	size_t len;

	snprintf(open, sizeof open, "<%s>", tag);
	snprintf(close, sizeof close, "</%s>", tag);
	if (!(s = strstr(p, open)) || (end && s >= end) || !(e = strstr(s, close)) ||
	    (end && e >= end))
		return NULL;
	s += strlen(open);
	while (s < e && isspace((unsigned char)*s))
		s++;
	len = (size_t)(e - s);
	while (len && isspace((unsigned char)s[len - 1]))
		len--;
	if (len >= n)
		len = n - 1;
	memcpy(buf, s, len);
	buf[len] = 0;
	return e + strlen(close);
}

/* Cyclone's rule (ac_check_subjects_are_equal): every NAME=value of the certificate's subject
 * appears with the same value in the grant's subject_name, split on ',', '/' and '|'. */
static int sec_subject_match(const char *grant, const char *cert)
{
	char c[512];
	char *tok, *save = NULL;

	snprintf(c, sizeof c, "%s", cert);
	for (tok = strtok_r(c, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		size_t tl = strlen(tok);
		const char *p = grant;
		int found = 0;
		while (*p && !found) {
			size_t l = strcspn(p, ",/|");
			found = l == tl && !memcmp(p, tok, tl);
			p += l + (p[l] != 0);
		}
		if (!found)
			return 0;
	}
	return 1;
}

/* An xs:dateTime of a permissions grant: UTC unless it has an offset. */
static int sec_parse_date(const char *s, time_t *out)
{
	struct tm tm;
	int off = 0, consumed = 0, hh, mm;

	memset(&tm, 0, sizeof tm);
	if (sscanf(s, "%4d-%2d-%2dT%2d:%2d:%2d%n", &tm.tm_year, &tm.tm_mon, &tm.tm_mday,
		   &tm.tm_hour, &tm.tm_min, &tm.tm_sec, &consumed) != 6)
		return -1;
	s += consumed;
	if (*s == '.')
		s += 1 + strspn(s + 1, "0123456789");
	if ((*s == '+' || *s == '-') && sscanf(s + 1, "%2d:%2d", &hh, &mm) == 2)
		off = (*s == '-' ? -1 : 1) * (hh * 3600 + mm * 60);
	else if (*s && strcmp(s, "Z"))
		return -1;
	tm.tm_year -= 1900;
	tm.tm_mon -= 1;
	*out = timegm(&tm) - off;
	return 0;
}

static int sec_check_grant(struct sec_ctx *x, const char *doc)
{
	const char *p = doc, *g;
	char first[256] = "";
	int grants = 0;

	while ((g = strstr(p, "<grant"))) {
		const char *end = strstr(g, "</grant>");
		char sn[256], nb[64], na[64];
		time_t tb, ta, now = time(NULL);

		if (!end)
			break;
		p = end + 8;
		if (!sec_elem_text(g, end, "subject_name", sn, sizeof sn))
			continue;
		if (!grants++)
			snprintf(first, sizeof first, "%s", sn);
		if (!sec_subject_match(sn, sec_self.subject))
			continue;
		if (!sec_elem_text(g, end, "not_before", nb, sizeof nb) ||
		    !sec_elem_text(g, end, "not_after", na, sizeof na) ||
		    sec_parse_date(nb, &tb) < 0 || sec_parse_date(na, &ta) < 0)
			return sec_fail(x, "%s: the grant for \"%s\" has no readable validity "
					"(not_before, not_after as 2026-01-31T00:00:00)",
					x->path[F_PERM], sn);
		if (now < tb)
			return sec_fail(x, "%s: the grant for \"%s\" is not valid yet (not before %s)",
					x->path[F_PERM], sn, nb);
		if (now >= ta)
			return sec_fail(x, "%s: the grant for \"%s\" expired at %s (re-issue it: "
					"havpki reissue)", x->path[F_PERM], sn, na);
		return 0;
	}
	if (!grants)
		return sec_fail(x, "%s: the permissions hold no grant with a subject_name",
				x->path[F_PERM]);
	return sec_fail(x, "%s: no grant for the certificate's subject \"%s\" (%s); the grant is "
			"for \"%s\" (write it CN=...,O=... without spaces, with every attribute of "
			"the certificate)", x->path[F_PERM], sec_self.subject, x->path[F_CERT], first);
}

static int sec_check_access(struct sec_ctx *x)
{
	char *gov, *perm;
	int rc;

	if (sec_load_cert(x, F_PCA, &x->pca, "permissions CA") < 0 ||
	    sec_check_period(x, F_PCA, x->pca, "permissions CA") < 0)
		return -EINVAL;
	if (!(gov = sec_signed_text(x, F_GOV, "governance")))
		return -EINVAL;
	rc = strstr(gov, "<domain_access_rules>") ? 0
		: sec_fail(x, "%s: the governance has no <domain_access_rules>", x->path[F_GOV]);
	free(gov);
	if (rc < 0)
		return rc;
	if (!(perm = sec_signed_text(x, F_PERM, "permissions")))
		return -EINVAL;
	rc = sec_check_grant(x, perm);
	free(perm);
	return rc;
}

/* Every file element must be a file: URI; a missing one is Cyclone's to refuse, but say so. */
static int sec_paths(struct sec_ctx *x, const char *uri)
{
	for (int i = 0; i < F_COUNT; i++) {
		if (i == F_PWD)
			continue;
		if (!x->val[i][0])
			return sec_fail(x, "%s: the Security section has no <%s>", uri, sec_elem[i]);
		if (strncmp(x->val[i], "file:", 5))
			return sec_fail(x, "%s: <%s>%s</%s>: havtune takes file: URIs only", uri,
					sec_elem[i], x->val[i], sec_elem[i]);
		x->path[i] = x->val[i] + 5;
	}
	return 0;
}

static void sec_free(struct sec_ctx *x)
{
	X509_free(x->idca);
	X509_free(x->cert);
	X509_free(x->pca);
	EVP_PKEY_free(x->key);
}

int hav_dds_security_check(const char *prog)
{
	static struct sec_ctx x;
	const char *uri = getenv("CYCLONEDDS_URI");
	int rc, any = 0;
	unsigned char *der = NULL;

	memset(&x, 0, sizeof x);
	memset(&sec_self, 0, sizeof sec_self);
	x.prog = prog ? prog : "havtune";
	if (!uri || !*uri)
		return 0;
	if ((rc = sec_read_config(&x, uri)) < 0)
		return rc;
	for (int i = 0; i < F_COUNT; i++)
		any |= x.val[i][0] != 0;
	if (!any)
		return 0;
	if ((rc = sec_paths(&x, uri)) < 0 || (rc = sec_check_identity(&x)) < 0 ||
	    (rc = sec_check_key(&x)) < 0 || (rc = sec_check_access(&x)) < 0)
		goto out;
	int len = i2d_X509_NAME(X509_get_subject_name(x.cert), &der);
	if (len <= 0 || (size_t)len > sizeof sec_self.der) {
		rc = sec_fail(&x, "%s: the subject is too long", x.path[F_CERT]);
		goto out;
	}
	memcpy(sec_self.der, der, (size_t)len);
	sec_self.der_len = (size_t)len;
	sec_self.secured = 1;
	rc = 1;
out:
	OPENSSL_free(der);
	sec_free(&x);
	if (rc < 0)
		memset(&sec_self, 0, sizeof sec_self);
	return rc;
}

const char *hav_dds_security_subject(void)
{
	return sec_self.secured ? sec_self.subject : "";
}

dds_entity_t hav_dds_participant(long domain)
{
	dds_domainid_t d = domain < 0 ? DDS_DOMAIN_DEFAULT : (dds_domainid_t)domain;
	unsigned char ud[sizeof SEC_TAG + SEC_MAX_DER];
	dds_qos_t *q;
	dds_entity_t pp;

	if (!sec_self.secured)
		return dds_create_participant(d, NULL, NULL);
	memcpy(ud, SEC_TAG, sizeof SEC_TAG - 1);
	memcpy(ud + sizeof SEC_TAG - 1, sec_self.der, sec_self.der_len);
	q = dds_create_qos();
	dds_qset_userdata(q, ud, sizeof SEC_TAG - 1 + sec_self.der_len);
	pp = dds_create_participant(d, q, NULL);
	dds_delete_qos(q);
	return pp;
}

/* The GUID prefix DDS Security's PKI-DH authentication derives from a subject: a 1 bit, then
 * the first 47 bits of SHA-256(subject DER) (DDS Security 1.1, 9.3.3). */
static int sec_guid_matches(const unsigned char *der, size_t len, const uint8_t *guid)
{
	unsigned char h[SHA256_DIGEST_LENGTH];
	unsigned char hb = 0x80;

	SHA256(der, len, h);
	for (int i = 0; i < 6; i++) {
		if (guid[i] != (unsigned char)(hb | h[i] >> 1))
			return 0;
		hb = (unsigned char)(h[i] << 7);
	}
	return 1;
}

/* The claimed subject of a participant's USER_DATA, printable; 1 when the GUID agrees. */
static int sec_claim(const dds_qos_t *q, const uint8_t *guid, char *subj, size_t n)
{
	void *ud = NULL;
	size_t sz = 0, tl = sizeof SEC_TAG - 1;
	int ok = 0;

	subj[0] = 0;
	if (!q || !dds_qget_userdata(q, &ud, &sz) || sz <= tl || memcmp(ud, SEC_TAG, tl)) {
		dds_free(ud);
		return 0;
	}
	const unsigned char *p = (const unsigned char *)ud + tl;
	X509_NAME *nm = d2i_X509_NAME(NULL, &p, (long)(sz - tl));
	if (nm && sec_subject(nm, subj, n) == 0)
		ok = sec_guid_matches((const unsigned char *)ud + tl, sz - tl, guid);
	else
		snprintf(subj, n, "(unreadable subject)");
	X509_NAME_free(nm);
	dds_free(ud);
	return ok;
}

/* The USER_DATA claim of the participant with this GUID, from the built-in topic. */
static int sec_participant_claim(dds_entity_t rd, const dds_guid_t *key, char *subj, size_t n)
{
	dds_entity_t pp = dds_get_participant(rd), br;
	void *buf[64] = {NULL};
	dds_sample_info_t si[64];
	int got, ok = 0;

	subj[0] = 0;
	if (pp < 0 || (br = dds_create_reader(pp, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, NULL,
					       NULL)) < 0)
		return 0;
	got = dds_read(br, buf, si, 64, 64);
	for (int i = 0; i < got; i++) {
		const dds_builtintopic_participant_t *s = buf[i];
		if (si[i].valid_data && !memcmp(s->key.v, key->v, sizeof key->v)) {
			ok = sec_claim(s->qos, key->v, subj, n);
			break;
		}
	}
	/* unchecked: br's own loan, and br is this call's reader (a failed delete leaves only
	 * what the participant's delete takes) */
	if (got > 0)
		dds_return_loan(br, buf, got);
	dds_delete(br);
	return ok;
}

int hav_dds_sender(dds_entity_t rd, dds_instance_handle_t ph, char *buf, size_t n)
{
	dds_builtintopic_endpoint_t *ep;
	char guid[40], subj[300];
	int ok;

	if (!buf || !n)
		return 0;
	if (!(ep = dds_get_matched_publication_data(rd, ph))) {
		snprintf(buf, n, "an unknown writer (no longer matched)");
		return 0;
	}
	for (int i = 0; i < 16; i++)
		snprintf(guid + 2 * i, 3, "%02x", ep->participant_key.v[i]);
	ok = sec_participant_claim(rd, &ep->participant_key, subj, sizeof subj) &&
	     sec_self.secured;
	if (ok)
		snprintf(buf, n, "%s (authenticated, participant %s)", subj, guid);
	else if (subj[0])
		snprintf(buf, n, "participant %s claiming \"%s\" (not authenticated)", guid, subj);
	else
		snprintf(buf, n, "participant %s (no identity)", guid);
	for (char *c = buf; *c; c++)
		if ((unsigned char)*c < 0x20 || (unsigned char)*c > 0x7e)
			*c = '?';
	dds_builtintopic_free_endpoint(ep);
	return ok;
}
