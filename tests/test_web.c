// SPDX-License-Identifier: MIT
// Tests of havweb's pure parts: the listen address and its loopback rule, the configuration
// (keys, malformed input named by file and line), the user file (read like a state file,
// written by havweb passwd, passwords checked), and the model: hostile strings escaped,
// bounded tables, who holds a device, trends, the views' JSON and the coalesced events.
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <criterion/criterion.h>
#include <sodium.h>
#include <sys/stat.h>

#include "../clients/havweb/havweb.h"
#include "records.h"

/* every entry of the login table held: the victim and the names of one client, then decoys */
#define WEB_LOGINS_TEST_FILL (WEB_LOGIN_NAMES - WEB_LOGIN_PER_CLIENT + 1)

/* ---- the listen address ---------------------------------------------------------------- */

static int parse(const char *s, char *err, size_t n)
{
	struct sockaddr_storage ss;
	return web_listen_parse(s, "--listen", 0, &ss, err, n);
}

Test(web_listen, loopback_accepted)
{
	const char *ok[] = {"127.0.0.1:8470", "127.8.9.10:0", "[::1]:8470", "localhost:1",
			    "127.255.255.254:65535"};
	struct sockaddr_storage ss;
	char err[300];

	for (size_t i = 0; i < sizeof ok / sizeof *ok; i++) {
		cr_assert_eq(web_listen_parse(ok[i], "--listen", 0, &ss, err, sizeof err), 0,
			     "%s: %s", ok[i], err);
		cr_assert(web_addr_loopback(&ss), "%s is loopback", ok[i]);
	}
	/* another host (with TLS and users): not loopback, so [http] read = auto is logged_in */
	const char *remote[] = {"10.0.0.1:8470", "128.0.0.1:1", "[::2]:1", "[::ffff:127.0.0.1]:1"};
	for (size_t i = 0; i < sizeof remote / sizeof *remote; i++) {
		cr_assert_eq(web_listen_parse(remote[i], "--listen", 1, &ss, err, sizeof err), 0,
			     "%s: %s", remote[i], err);
		cr_assert(!web_addr_loopback(&ss), "%s is not loopback", remote[i]);
	}
	cr_assert_eq(web_listen_parse("127.0.0.2:8471", "x", 0, &ss, err, sizeof err), 0);
	cr_assert_eq(ss.ss_family, AF_INET);
	cr_assert_eq(ntohs(((struct sockaddr_in *)&ss)->sin_port), 8471);
	cr_assert_eq(ntohl(((struct sockaddr_in *)&ss)->sin_addr.s_addr), 0x7f000002u);
	cr_assert_eq(web_listen_parse("[::1]:9", "x", 0, &ss, err, sizeof err), 0);
	cr_assert_eq(ss.ss_family, AF_INET6);
	cr_assert_eq(ntohs(((struct sockaddr_in6 *)&ss)->sin6_port), 9);
}

Test(web_listen, other_hosts_refused)
{
	const char *no[] = {"0.0.0.0:8470", "10.0.0.1:80", "192.168.1.2:8470", "128.0.0.1:1",
			    "[::]:8470", "[fe80::1]:8470", "[::ffff:10.0.0.1]:80", "8.8.8.8:53"};
	struct sockaddr_storage ss;
	char err[300];

	for (size_t i = 0; i < sizeof no / sizeof *no; i++) {
		cr_assert_eq(parse(no[i], err, sizeof err), -EINVAL, "%s accepted", no[i]);
		cr_assert(strstr(err, "is not a loopback address: havweb serves other hosts only "
				      "with TLS and a user file "
				      "([http] tls_cert, tls_key and users)"),
			  "%s", err);
		/* accepted when TLS and users are configured */
		cr_assert_eq(web_listen_parse(no[i], "--listen", 1, &ss, err, sizeof err), 0,
			     "%s: %s", no[i], err);
		cr_assert(strstr(err, no[i]), "the message names the address: %s", err);
		cr_assert(!strchr(err, '\n'));
	}
}

Test(web_listen, malformed)
{
	char longs[200];
	const char *bad[] = {"", "127.0.0.1", "127.0.0.1:", ":8470", "host:80", "127.0.0.1:x",
			     "[::1]8470", "::1:8470", "127.0.0.1:65536", "127.0.0.1:-1", "[::1",
			     "127.0.0.1:80:80", "127.0.0.1 :80", longs};
	char err[300];

	memset(longs, '1', sizeof longs - 3);
	strcpy(longs + sizeof longs - 3, ":1");
	for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
		cr_assert_eq(parse(bad[i], err, sizeof err), -EINVAL, "\"%s\" accepted", bad[i]);
		cr_assert(!strncmp(err, "--listen", 8), "the message names the option: %s", err);
		cr_assert(!strstr(err, "loopback"), "\"%s\": %s", bad[i], err);
	}
	/* a control character in the address is quoted, not written raw into the line */
	cr_assert_eq(parse("127.0.0.1\n:80", err, sizeof err), -EINVAL);
	cr_assert(!strchr(err, '\n'), "%s", err);
}

/* ---- the user file ------------------------------------------------------------------- */

static char udir[64], ufile[128];

static void users_setup(void)
{
	cr_assert_geq(sodium_init(), 0);
	strcpy(udir, "/tmp/havweb-users.XXXXXX");
	cr_assert_not_null(mkdtemp(udir));
	snprintf(ufile, sizeof ufile, "%s/web.users", udir);
}

static void users_teardown(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", udir);
	cr_assert_eq(system(cmd), 0);
}

Test(web_users, passwd_writes_and_check_reads, .init = users_setup, .fini = users_teardown)
{
	web_users u;
	struct stat st;
	char err[400];

	cr_assert_eq(web_users_passwd(ufile, "ann", "supervisor", "first", err, sizeof err), 0,
		     "%s", err);
	cr_assert_eq(web_users_passwd(ufile, "bob", "viewer", "b-pass", err, sizeof err), 0);
	cr_assert_eq(web_users_passwd(ufile, "ann", "supervisor", "a-pass", err, sizeof err), 1,
		     "ann's line replaced");
	cr_assert_eq(stat(ufile, &st), 0);
	cr_assert_eq(st.st_mode & 07777, 0600);
	char tmp[160];
	snprintf(tmp, sizeof tmp, "%s.tmp", ufile);
	cr_assert_eq(access(tmp, F_OK), -1, "no temp file left");
	cr_assert_eq(web_users_load(ufile, &u, err, sizeof err), 0, "%s", err);
	cr_assert_eq(u.n, 2);
	cr_assert_str_eq(u.u[0].name, "ann");
	cr_assert_eq(strncmp(u.u[0].hash, "$argon2id$", 10), 0);
	cr_assert_eq(web_users_check(&u, "ann", "a-pass"), WEB_ROLE_SUPERVISOR);
	cr_assert_eq(web_users_check(&u, "ann", "first"), 0, "the replaced password is gone");
	cr_assert_eq(web_users_check(&u, "bob", "b-pass"), WEB_ROLE_VIEWER);
	cr_assert_eq(web_users_check(&u, "bob", "a-pass"), 0);
	cr_assert_eq(web_users_check(&u, "carl", "a-pass"), 0, "an unknown name");
	cr_assert_eq(web_users_check(&u, "", ""), 0);
	web_users_free(&u);
	/* refused before anything is written */
	cr_assert_eq(web_users_passwd(ufile, "x y", "viewer", "p", err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "NAME:"), "%s", err);
	cr_assert_eq(web_users_passwd(ufile, "cy", "root", "p", err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "ROLE: \"root\""), "%s", err);
	cr_assert_eq(web_users_passwd(ufile, "cy", "viewer", "", err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "password:"), "%s", err);
}

Test(web_users, refused_like_a_state_file, .init = users_setup, .fini = users_teardown)
{
	web_users u;
	char err[400], link[160], want[300];

	cr_assert_eq(web_users_passwd(ufile, "ann", "viewer", "p", err, sizeof err), 0);
	cr_assert_eq(chmod(ufile, 0620), 0);
	cr_assert_eq(web_users_load(ufile, &u, err, sizeof err), -EINVAL);
	snprintf(want, sizeof want, "%s: writable by its group (mode 0620)", ufile);
	cr_assert(!strncmp(err, want, strlen(want)), "%s", err);
	cr_assert_eq(chmod(ufile, 0602), 0);
	cr_assert_eq(web_users_load(ufile, &u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "writable by others"), "%s", err);
	cr_assert_eq(chmod(ufile, 0640), 0);
	cr_assert_eq(web_users_load(ufile, &u, err, sizeof err), 0, "readable by the group: %s",
		     err);
	web_users_free(&u);
	snprintf(link, sizeof link, "%s/link", udir);
	cr_assert_eq(symlink(ufile, link), 0);
	cr_assert_eq(web_users_load(link, &u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "a symbolic link, not a regular file"), "%s", err);
	snprintf(link, sizeof link, "%s/fifo", udir);
	cr_assert_eq(mkfifo(link, 0600), 0);
	cr_assert_eq(web_users_load(link, &u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "a FIFO"), "%s", err);
	cr_assert_eq(web_users_load(udir, &u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "a directory"), "%s", err);
	snprintf(link, sizeof link, "%s/none", udir);
	cr_assert_eq(web_users_load(link, &u, err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "No such file"), "%s", err);
	cr_assert_eq(u.n, 0);
}

Test(web_users, bad_lines_named_by_file_and_line, .init = users_setup, .fini = users_teardown)
{
	static const char good[] = "$argon2id$v=19$m=65536,t=2,p=1$c2FsdA$aGFzaA";
	const struct {
		const char *line, *want;
	} cases[] = {
		{"ann", ":3: expected NAME ROLE HASH"},
		{"ann viewer", ":3: expected NAME ROLE HASH"},
		{"ann viewer H extra", ":3: expected NAME ROLE HASH"},
		{"a/b viewer H", ":3: name: not 1..47"},
		{"ann admin H", ":3: role: \"admin\" is neither viewer nor supervisor"},
		{"ann viewer $2y$10$abc", ":3: hash: not an argon2id"},
		{"ok viewer H", ":3: name: ok is listed twice"},
	};
	web_users u;
	char err[400], want[300], line[400];

	for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
		FILE *f = fopen(ufile, "w");
		cr_assert_not_null(f);
		snprintf(line, sizeof line, "%s", cases[i].line);
		char *h = strstr(line, " H");
		if (h && (h[2] == 0 || h[2] == ' ')) {
			char rest[400];
			snprintf(rest, sizeof rest, "%s", h + 2);
			snprintf(h, sizeof line - (size_t)(h - line), " %s%s", good, rest);
		}
		fprintf(f, "# users\nok viewer %s\n%s\n", good, line);
		fclose(f);
		cr_assert_eq(chmod(ufile, 0600), 0);
		cr_assert_eq(web_users_load(ufile, &u, err, sizeof err), -EINVAL, "case %zu", i);
		snprintf(want, sizeof want, "%s%s", ufile, cases[i].want);
		cr_assert(!strncmp(err, want, strlen(want)), "case %zu: \"%s\", expected \"%s...\"",
			  i, err, want);
		cr_assert(!strchr(err, '\n'));
		cr_assert_eq(u.n, 0);
	}
}

/* ---- the configuration ----------------------------------------------------------------- */

static char dir[64], conf[128];

static void conf_setup(void)
{
	strcpy(dir, "/tmp/havweb-test.XXXXXX");
	cr_assert_not_null(mkdtemp(dir));
	snprintf(conf, sizeof conf, "%s/web.conf", dir);
}

static void conf_teardown(void)
{
	char cmd[128];
	snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
	cr_assert_eq(system(cmd), 0);
}

static void write_conf(const char *text)
{
	FILE *f = fopen(conf, "w");
	cr_assert_not_null(f);
	fputs(text, f);
	fclose(f);
}

/* A client as the login table counts it: the IPv4 address 10.N.N.host, N = net (a /24 of
 * its own for each net); net < 0: the IPv6 /64 2001:db8:0:sub::/64, sub = host (one /48). */
static const unsigned char *client_of(int net, int host)
{
	static unsigned char k[WEB_CLIENT_KEY_SIZE];

	memset(k, 0, sizeof k);
	if (net < 0) {
		static const unsigned char p[6] = {0x20, 0x01, 0x0d, 0xb8, 0, 0};
		k[0] = 6;
		memcpy(k + 1, p, sizeof p);
		k[7] = (unsigned char)(host >> 8);
		k[8] = (unsigned char)host;
		return k;
	}
	k[0] = 4;
	k[1] = 10;
	k[2] = (unsigned char)(net >> 8);
	k[3] = (unsigned char)net;
	k[4] = (unsigned char)host;
	return k;
}

/* Client i: an address of a /24 of its own. */
static const unsigned char *client(int i)
{
	return client_of(i, 1);
}

/* A failed login (claimed, then refused) of name from a client at now; the claim or < 0. */
static int fail_from(web_logins *l, const char *name, const unsigned char *who, double now)
{
	double wait;
	int k = web_logins_begin(l, name, who, now, &wait);

	if (k >= 0)
		web_logins_end(l, k, 0, now);
	return k;
}

static int fail_login(web_logins *l, const char *name, int cl, double now)
{
	return fail_from(l, name, client(cl), now);
}

Test(web_logins, waits_double_one_check_at_a_time_a_success_forgets)
{
	web_logins *l = web_logins_create();
	double wait, t = 1000;

	cr_assert_not_null(l);
	/* failures in a row: 1, 2, 4 ... s, at most WEB_LOGIN_MAX_WAIT_S */
	for (int i = 0; i < 12; i++) {
		cr_assert_geq(fail_login(l, "tim", 0, t), 0, "failure %d checked", i);
		double want = fmin(ldexp(1.0, i), WEB_LOGIN_MAX_WAIT_S);
		cr_assert_eq(web_logins_begin(l, "tim", client(1), t + want - 0.01, &wait),
			     WEB_LOGIN_WAIT, "from any client");
		cr_assert_float_eq(wait, 0.01, 1e-9, "failure %d: wait %g, not %g", i, wait, want);
		t += want;
	}
	/* one check at a time: a second claim of a claimed name waits */
	int k = web_logins_begin(l, "tim", client(0), t, &wait);
	cr_assert_geq(k, 0);
	cr_assert_eq(web_logins_begin(l, "tim", client(2), t, &wait), WEB_LOGIN_WAIT);
	cr_assert_float_eq(wait, 1.0, 1e-12);
	/* a success forgets the name */
	web_logins_end(l, k, 1, t);
	cr_assert_geq(fail_login(l, "tim", 0, t), 0, "checked at once after a success");
	cr_assert_eq(web_logins_begin(l, "tim", client(0), t + 0.5, &wait), WEB_LOGIN_WAIT,
		     "its first failure again: 1 s");
	/* a name quiet for an hour after its wait is forgotten */
	cr_assert_geq(fail_login(l, "sup", 0, 0), 0);
	cr_assert_geq(fail_login(l, "sup", 0, 1), 0);
	cr_assert_eq(web_logins_begin(l, "sup", client(0), 2.5, &wait), WEB_LOGIN_WAIT);
	k = web_logins_begin(l, "sup", client(0), 3 + WEB_LOGIN_FORGET_S + 1, &wait);
	cr_assert_geq(k, 0);
	web_logins_end(l, k, 0, 3605);
	cr_assert_eq(web_logins_begin(l, "sup", client(0), 3605.5, &wait), WEB_LOGIN_WAIT);
	cr_assert_float_eq(wait, 0.5, 1e-9, "counted from 0 again: a 1-s wait");
	web_logins_end(l, -1, 0, 0); /* no claim: nothing */
	web_logins_end(l, WEB_LOGIN_NAMES, 0, 0);
	web_logins_destroy(l);
}

Test(web_logins, no_name_is_pushed_out_and_each_client_fills_a_little)
{
	web_logins *l = web_logins_create();
	double wait, t = 100;
	char name[32];

	/* the victim fails twice: 2 s to wait */
	cr_assert_geq(fail_login(l, "sup", 0, t), 0);
	cr_assert_geq(fail_login(l, "sup", 0, t + 1), 0);
	/* a client may first fail WEB_LOGIN_PER_CLIENT names that are held, no more */
	for (int i = 1; i < WEB_LOGIN_PER_CLIENT; i++) {
		snprintf(name, sizeof name, "c0-%d", i);
		cr_assert_geq(fail_login(l, name, 0, t + 2), 0, "%s", name);
		cr_assert_geq(fail_login(l, name, 0, t + 4), 0, "%s again", name);
	}
	cr_assert_eq(fail_login(l, "c0-more", 0, t + 4), WEB_LOGIN_CLIENT_FULL);
	cr_assert_geq(fail_login(l, "c1-first", 1, t + 2), 0, "another client is not held back");
	cr_assert_geq(fail_login(l, "c1-first", 1, t + 4), 0);
	/* a review's attack: the table filled with names failing twice (from many clients), then
	 * the victim and one more name alternated, each to push the other out: the victim's
	 * count stays, and the other name is refused while the table is full */
	for (int i = 2; i < WEB_LOGINS_TEST_FILL; i++) {
		snprintf(name, sizeof name, "decoy-%d", i);
		int cl = 2 + i / WEB_LOGIN_PER_CLIENT;
		cr_assert_geq(fail_login(l, name, cl, t + 3), 0, "%s", name);
		cr_assert_geq(fail_login(l, name, cl, t + 5), 0, "%s again", name);
	}
	int refused = 0, checked = 0;
	for (int r = 0; r < 100; r++) {
		double now = t + 10 + r;
		int a = fail_login(l, "helper", 5000, now);
		refused += a == WEB_LOGIN_TABLE_FULL;
		checked += fail_login(l, "sup", 5000, now) >= 0;
	}
	/* (every other entry has failed twice, as the victim: a rule that evicted the fewest
	 * failures, or the least waiting, would have given the victim's entry to the helper
	 * and back, and checked it each time: 100) */
	cr_assert_eq(refused, 100, "the full table took the helper %d times", 100 - refused);
	/* waits of 4, 8, 16, 32 s from t + 10: checked at t + 10, 14, 22, 38, 70 */
	cr_assert_eq(checked, 5, "the victim's guesses checked: %d in 100 s (1, 2, 4, ... s waits)",
		     checked);
	cr_assert_eq(web_logins_begin(l, "new-name", client(5001), t + 200, &wait),
		     WEB_LOGIN_TABLE_FULL);
	/* the first entries to go: c0's and c1-first's, their 2-s waits from t + 4 ended at t + 6 */
	cr_assert_float_eq(wait, 6 + WEB_LOGIN_FORGET_S - 200, 1e-9,
			   "until the first entry is forgotten: %g", wait);
	/* an hour after their waits the entries go, and new names are taken again */
	cr_assert_geq(web_logins_begin(l, "new-name", client(5001), t + 2 * WEB_LOGIN_FORGET_S, &wait),
		      0);
	web_logins_destroy(l);
}

Test(web_logins, each_network_fills_a_little)
{
	web_logins *l = web_logins_create();
	char name[32];

	/* an IPv4 /24: 256 names over 4 addresses, then no more from a 5th of it */
	for (int h = 1; h <= 4; h++)
		for (int i = 0; i < WEB_LOGIN_PER_CLIENT; i++) {
			snprintf(name, sizeof name, "v4-%d-%d", h, i);
			cr_assert_geq(fail_from(l, name, client_of(7, h), 10), 0, "%s", name);
		}
	cr_assert_eq(fail_from(l, "v4-5", client_of(7, 5), 10), WEB_LOGIN_CLIENT_FULL);
	cr_assert_geq(fail_from(l, "v4-other", client_of(8, 5), 10), 0, "another /24");
	/* an IPv6 /48: 256 names over 4 of its /64s, then no more from a 5th (a review filled
	 * the table from the 64 /64s of one /58) */
	for (int sub = 0; sub < 4; sub++)
		for (int i = 0; i < WEB_LOGIN_PER_CLIENT; i++) {
			snprintf(name, sizeof name, "v6-%d-%d", sub, i);
			cr_assert_geq(fail_from(l, name, client_of(-1, sub), 10), 0, "%s", name);
		}
	cr_assert_eq(fail_from(l, "v6-more", client_of(-1, 0x3f), 10), WEB_LOGIN_CLIENT_FULL);
	cr_assert_eq(fail_from(l, "v6-more", client_of(-1, 0xff00), 10), WEB_LOGIN_CLIENT_FULL,
		     "a /64 anywhere in the /48");
	/* a name held already is checked from anywhere: the limits are for new names */
	cr_assert_geq(fail_from(l, "v6-0-0", client_of(-1, 9), 20), 0);
	web_logins_destroy(l);
}

Test(web_config, defaults_and_every_key, .init = conf_setup, .fini = conf_teardown)
{
	web_opts o;
	char err[400], *buf = NULL;
	size_t len = 0;

	unsetenv("HAV_TOPIC_PREFIX");
	cr_assert_eq(web_opts_default(&o, err, sizeof err), 0);
	cr_assert_str_eq(o.listen, "127.0.0.1:8470");
	cr_assert_eq(o.dds_domain, -1);
	cr_assert_str_eq(o.prefix, "havtune_");
	cr_assert_str_eq(o.store, "/var/lib/havfleet/records.db");
	write_conf("[http]\nlisten = [::1]:9000\nassets = /srv/web\n"
		   "server_names = havweb.site.example\n[dds]\ndomain = 12\n"
		   "topic_prefix = site2_\n[store]\npath = none\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(o.listen, "[::1]:9000");
	cr_assert_str_eq(o.assets, "/srv/web");
	cr_assert_eq(o.dds_domain, 12);
	cr_assert_str_eq(o.prefix, "site2_");
	FILE *f = open_memstream(&buf, &len);
	web_config_print(&o, f);
	fclose(f);
	cr_assert_str_eq(buf, "http.listen = [::1]:9000\nhttp.assets = /srv/web\n"
			      "http.users = none\nhttp.session_minutes = 30\nhttp.session_max_hours = 12\n"
			      "http.max_sessions = 128\n"
			      "http.tls_cert = none\nhttp.tls_key = none\n"
			      "http.server_names = havweb.site.example\nhttp.read = auto\n"
			      "dds.domain = 12\ndds.topic_prefix = site2_\nstore.path = none\n");
	cr_assert_str_eq(o.server_names, "havweb.site.example");
	free(buf);
	/* a key after another leaves it alone (domain = default once reset session_minutes) */
	write_conf("[http]\nsession_minutes = 5\n[dds]\ndomain = default\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_eq(o.dds_domain, -1);
	cr_assert_float_eq(o.session_minutes, 5.0, 1e-12);
	/* another host with TLS and users; the keys in any order */
	cr_assert_eq(web_opts_default(&o, err, sizeof err), 0);
	write_conf("[http]\nlisten = 10.0.0.1:8470\nusers = /etc/havtune/web.users\n"
		   "tls_cert = /c.pem\ntls_key = /k.pem\nsession_minutes = 0.5\n"
		   "session_max_hours = 0.25\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(o.users, "/etc/havtune/web.users");
	cr_assert_str_eq(o.tls_cert, "/c.pem");
	cr_assert_str_eq(o.tls_key, "/k.pem");
	cr_assert_float_eq(o.session_minutes, 0.5, 1e-12);
	cr_assert_float_eq(o.session_max_hours, 0.25, 1e-12);
	cr_assert(web_remote_ok(&o));
	cr_assert_eq(o.read, WEB_READ_AUTO);
	write_conf("[http]\nread = logged_in\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_eq(o.read, WEB_READ_LOGGED_IN);
	write_conf("[http]\nread = anyone\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_eq(o.read, WEB_READ_ANYONE);
	write_conf("[store]\npath = /srv/records.db\n");
	cr_assert_eq(web_config_load(&o, conf, err, sizeof err), 0, "%s", err);
	cr_assert_str_eq(o.store, "/srv/records.db");
}

Test(web_config, malformed_named_by_file_and_line, .init = conf_setup, .fini = conf_teardown)
{
	const struct {
		const char *text, *want;
	} cases[] = {
		{"[http]\nlisten = 10.0.0.1:8470\n",
		 ":2: listen: \"10.0.0.1:8470\" is not a loopback"},
		/* TLS without users (or users without TLS) is not enough for another host */
		{"[http]\nlisten = 10.0.0.1:8470\ntls_cert = /c.pem\ntls_key = /k.pem\n",
		 ":2: listen: \"10.0.0.1:8470\" is not a loopback"},
		{"[http]\nusers = /u\nlisten = 10.0.0.1:8470\n",
		 ":3: listen: \"10.0.0.1:8470\" is not a loopback"},
		{"[http]\nsession_minutes = 0\n", ":2: session_minutes: "},
		{"[http]\nsession_max_hours = 0\n", ":2: session_max_hours: "},
		{"[http]\nread = everyone\n", ":2: read: expected auto, anyone or logged_in"},
		{"[http]\nsession_max_hours = 169\n", ":2: session_max_hours: "},
		{"[http]\nusers =\n", ":2: users: expected a file"},
		{"[store]\npath =\n", ":2: path: expected a file or none"},
		{"[store]\nfile = /x\n", ":2: [store] file: unknown key"},
		{"[http]\n\nlisten = nope\n", ":3: listen: \"nope\" is not an address and port"},
		{"[http]\nport = 1\n", ":2: [http] port: unknown key"},
		{"[web]\nlisten = 127.0.0.1:1\n", ":2: [web] listen: unknown key"},
		{"[dds]\ndomain = 233\n", ":2: domain: "},
		{"[dds]\ndomain = two\n", ":2: domain: "},
		{"[dds]\ntopic_prefix = a-b\n", ":2: topic_prefix: \"a-b\" is not"},
		{"[http]\nassets =\n", ":2: assets: expected a folder"},
		{"junk\n", ":1: not an INI line"},
	};
	web_opts o;
	char err[400], want[300];

	for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
		cr_assert_eq(web_opts_default(&o, err, sizeof err), 0);
		write_conf(cases[i].text);
		cr_assert_eq(web_config_load(&o, conf, err, sizeof err), -EINVAL, "case %zu", i);
		snprintf(want, sizeof want, "%s%s", conf, cases[i].want);
		cr_assert(!strncmp(err, want, strlen(want)), "case %zu: \"%s\", expected \"%s...\"",
			  i, err, want);
	}
	cr_assert_eq(web_config_load(&o, "/nonexistent/web.conf", err, sizeof err), -EINVAL);
	cr_assert(strstr(err, "/nonexistent/web.conf: cannot open"), "%s", err);
}

Test(web_config, assets_must_hold_the_index, .init = conf_setup, .fini = conf_teardown)
{
	web_opts o;
	char err[400], p[200];

	cr_assert_eq(web_opts_default(&o, err, sizeof err), 0);
	snprintf(o.assets, sizeof o.assets, "%s", dir);
	cr_assert_eq(web_assets_check(&o, err, sizeof err), -ENOENT);
	cr_assert(strstr(err, "no index.html"), "%s", err);
	snprintf(p, sizeof p, "%s/index.html", dir);
	FILE *f = fopen(p, "w");
	cr_assert_not_null(f);
	fclose(f);
	cr_assert_eq(web_assets_check(&o, err, sizeof err), 0, "%s", err);
}

/* ---- the model ------------------------------------------------------------------------- */

static char *view(web_model *m, enum web_view v, const char *id, int *rc)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f = open_memstream(&buf, &len);

	cr_assert_not_null(f);
	*rc = web_model_json(m, v, id, f);
	fclose(f);
	return buf;
}

/* Every byte of a JSON text is printable ASCII (its final newline aside). */
static void assert_printable(const char *s)
{
	size_t n = strlen(s);
	for (size_t i = 0; i < n; i++)
		cr_assert((s[i] >= 0x20 && s[i] < 0x7f) || (i == n - 1 && s[i] == '\n'),
			  "byte %zu is 0x%02x", i, (unsigned char)s[i]);
}

static void exposure(web_model *m, const char *id, double a8)
{
	havtune_Exposure x;
	memset(&x, 0, sizeof x);
	snprintf(x.device_id, sizeof x.device_id, "%s", id);
	snprintf(x.day, sizeof x.day, "2026-12-24");
	x.a8 = a8;
	x.run_ahv = 10 * a8;
	x.time_to_eav_s = INFINITY;
	x.time_to_elv_s = INFINITY;
	x.flags = 2u; /* overload */
	web_model_put(m, HAV_T_EXPOSURE, &x);
}

Test(web_model, hostile_strings_are_escaped)
{
	web_model *m = web_model_create();
	havtune_Exposure x;
	havtune_Alert a;
	int rc;

	cr_assert_not_null(m);
	memset(&x, 0, sizeof x);
	/* a device id filling its field with no terminator, escape sequences, a quote, UTF-8 */
	memcpy(x.device_id, "a\"b\\c\x1b[2J\n\xc3\xa9<script>", 20);
	memset(x.device_id + 20, 'x', sizeof x.device_id - 20);
	memset(x.day, '\x07', sizeof x.day);
	x.a8 = 1.5;
	web_model_put(m, HAV_T_EXPOSURE, &x);
	memset(&a, 0, sizeof a);
	snprintf(a.alert_id, sizeof a.alert_id, "eav/\x01x/2026");
	snprintf(a.message, sizeof a.message, "one\ntwo\r\x7f\xff");
	web_model_put(m, HAV_T_ALERT, &a);

	char *j = view(m, WEB_V_DEVICES, NULL, &rc);
	cr_assert_eq(rc, 0);
	assert_printable(j);
	/* the escape, then JSON's escape of its backslashes and quote */
	cr_assert(strstr(j, "\"id\":\"a\\\\\\\"b\\\\\\\\c\\\\x1b[2J\\\\n\\\\xc3\\\\xa9<script>xxx"),
		  "%s", j);
	cr_assert(strstr(j, "\"day\":\"\\\\x07\\\\x07"), "%s", j);
	cr_assert(strstr(j, "\"flags\":[]"), "%s", j);
	free(j);
	j = view(m, WEB_V_ALERTS, NULL, &rc);
	assert_printable(j);
	cr_assert(strstr(j, "\"id\":\"eav/\\\\x01x/2026\""), "%s", j);
	cr_assert(strstr(j, "\"message\":\"one\\\\ntwo\\\\r\\\\x7f\\\\xff\""), "%s", j);
	free(j);
	web_model_destroy(m);
}

Test(web_model, tables_are_bounded)
{
	web_model *m = web_model_create();
	havtune_Alert a;
	havtune_Operator o;
	char id[32];
	int rc;

	for (int i = 0; i < WEB_MAX_DEVICES + 3; i++) {
		snprintf(id, sizeof id, "d%d", i);
		exposure(m, id, 0.1);
	}
	exposure(m, "d0", 0.2); /* a known one still updates */
	char *j = view(m, WEB_V_DEVICES, NULL, &rc);
	cr_assert(strstr(j, "\"not_shown\":3,\"max\":256"), "%s", j + strlen(j) - 60);
	cr_assert(strstr(j, "\"id\":\"d255\""));
	cr_assert(!strstr(j, "\"id\":\"d256\""));
	cr_assert(strstr(j, "{\"id\":\"d0\",\"source\":\"\",\"mode\":\"\",\"operator\":\"\","
			    "\"day\":\"2026-12-24\",\"a8\":0.2,"), "%.200s", j);
	free(j);
	for (int i = 0; i < WEB_MAX_ALERTS + 1; i++) {
		memset(&a, 0, sizeof a);
		snprintf(a.alert_id, sizeof a.alert_id, "a%d", i);
		web_model_put(m, HAV_T_ALERT, &a);
	}
	j = view(m, WEB_V_ALERTS, NULL, &rc);
	cr_assert(strstr(j, "\"not_shown\":1,\"max\":512"));
	free(j);
	for (int i = 0; i < WEB_MAX_OPERATORS + 2; i++) {
		memset(&o, 0, sizeof o);
		snprintf(o.operator_id, sizeof o.operator_id, "p%d", i);
		snprintf(o.day, sizeof o.day, "2026-12-24");
		web_model_put(m, HAV_T_OPERATOR, &o);
	}
	j = view(m, WEB_V_OPERATORS, NULL, &rc);
	cr_assert(strstr(j, "\"not_shown\":2,\"max\":256"));
	free(j);

	/* full tables keep taking what is current: a later day's person and alert take the
	 * oldest day's places, an earlier or the same day's do not; a device silent long enough
	 * gives its place to a new one (the silent time shortened here) */
	memset(&o, 0, sizeof o);
	snprintf(o.operator_id, sizeof o.operator_id, "tomorrow");
	snprintf(o.day, sizeof o.day, "2026-12-25");
	web_model_put(m, HAV_T_OPERATOR, &o);
	snprintf(o.operator_id, sizeof o.operator_id, "yesterday");
	snprintf(o.day, sizeof o.day, "2026-12-23");
	web_model_put(m, HAV_T_OPERATOR, &o);
	j = view(m, WEB_V_OPERATORS, NULL, &rc);
	cr_assert(strstr(j, "\"id\":\"tomorrow\""), "a later day is shown");
	cr_assert(!strstr(j, "\"id\":\"yesterday\""), "an earlier day is not");
	cr_assert(!strstr(j, "\"id\":\"p0\","), "the oldest entry gave its place");
	cr_assert(strstr(j, "\"id\":\"p1\","), "one entry, not more");
	free(j);
	memset(&a, 0, sizeof a);
	snprintf(a.alert_id, sizeof a.alert_id, "eav/x/2026-12-25");
	snprintf(a.day, sizeof a.day, "2026-12-25");
	web_model_put(m, HAV_T_ALERT, &a);
	j = view(m, WEB_V_ALERTS, NULL, &rc);
	cr_assert(strstr(j, "\"id\":\"eav/x/2026-12-25\""), "a later day's alert is shown");
	free(j);
	exposure(m, "d-new", 0.1);
	j = view(m, WEB_V_DEVICES, NULL, &rc);
	cr_assert(!strstr(j, "\"id\":\"d-new\""), "no device silent an hour: not shown");
	free(j);
	web_model_stale_after(m, 0.05);
	usleep(100000);
	exposure(m, "d0", 0.3);   /* d0 seen now: d1 is the one silent longest */
	exposure(m, "d-new", 0.1);
	j = view(m, WEB_V_DEVICES, NULL, &rc);
	cr_assert(strstr(j, "\"id\":\"d-new\"") && strstr(j, "\"id\":\"d0\"") &&
		  !strstr(j, "\"id\":\"d1\","), "d-new in d1's place");
	free(j);
	web_model_destroy(m);
}

Test(web_model, who_holds_a_device_and_where_it_comes_from)
{
	web_model *m = web_model_create();
	havtune_Partial p;
	havtune_Status st;
	int rc;

	memset(&p, 0, sizeof p);
	snprintf(p.device_id, sizeof p.device_id, "rig-1");
	snprintf(p.operator_id, sizeof p.operator_id, "alice");
	p.active = true;
	web_model_put(m, HAV_T_PARTIAL, &p); /* no such device yet: names none */
	char *j = view(m, WEB_V_DEVICES, NULL, &rc);
	cr_assert(strstr(j, "\"devices\":[]"), "%s", j);
	free(j);
	exposure(m, "rig-1", 0.3);
	exposure(m, "sim-0", 0.3);
	web_model_put(m, HAV_T_PARTIAL, &p);
	memset(&st, 0, sizeof st);
	snprintf(st.device_id, sizeof st.device_id, "sim-0");
	snprintf(st.source, sizeof st.source, "sim:twin");
	snprintf(st.devices, sizeof st.devices, "sim-0,rig-1");
	web_model_put(m, HAV_T_STATUS, &st);
	j = view(m, WEB_V_DEVICE, "rig-1", &rc);
	cr_assert_eq(rc, 0);
	cr_assert(strstr(j, "\"id\":\"rig-1\",\"source\":\"stream\",\"mode\":\"\","
			    "\"operator\":\"alice\""), "%s", j);
	free(j);
	j = view(m, WEB_V_DEVICE, "sim-0", &rc);
	cr_assert(strstr(j, "\"source\":\"sim:twin\""), "%s", j);
	free(j);
	/* the stream ends: its source is the last known; released: nobody holds it */
	snprintf(st.devices, sizeof st.devices, "sim-0,rig-10");
	web_model_put(m, HAV_T_STATUS, &st);
	p.active = false;
	web_model_put(m, HAV_T_PARTIAL, &p);
	j = view(m, WEB_V_DEVICE, "rig-1", &rc);
	cr_assert(strstr(j, "\"source\":\"stream\",\"mode\":\"\",\"operator\":\"\""), "%s", j);
	free(j);
	free(view(m, WEB_V_DEVICE, "nobody", &rc));
	cr_assert_eq(rc, -ENOENT);
	free(view(m, WEB_V_DEVICE, NULL, &rc));
	cr_assert_eq(rc, -ENOENT);
	web_model_destroy(m);
}

Test(web_model, trend_and_spectrum)
{
	web_model *m = web_model_create();
	havtune_Spectrum s;
	havtune_Band b[3] = {{6.3, 0.5, 0.4}, {8, 1, 0.9}, {10, NAN, 2}};
	havtune_Setpoint sp;
	int rc;

	for (int i = 0; i < 5; i++)
		exposure(m, "rig-1", 0.1 * (i + 1));
	memset(&s, 0, sizeof s);
	snprintf(s.device_id, sizeof s.device_id, "rig-1");
	s.bands._buffer = b;
	s.bands._length = s.bands._maximum = 3;
	s.f_op_hz = 31.5;
	web_model_put(m, HAV_T_SPECTRUM, &s);
	memset(&sp, 0, sizeof sp);
	snprintf(sp.device_id, sizeof sp.device_id, "rig-1");
	snprintf(sp.mode, sizeof sp.mode, "tracking");
	sp.pressure_pa = 300;
	sp.target_f_i_hz = 28;
	sp.f_op_hz = 32;
	sp.transmissibility = NAN;
	web_model_put(m, HAV_T_SETPOINT, &sp);
	char *j = view(m, WEB_V_DEVICE, "rig-1", &rc);
	cr_assert_eq(rc, 0);
	/* five samples within one 0.2 s step: one point, the newest value (10 A(8) = 5) */
	const char *t = strstr(j, "\"ahv_trend\":[[");
	cr_assert(t, "%s", j);
	cr_assert(strstr(t, ",5]],\"tuner_trend\":[["), "%s", t);
	cr_assert(strstr(j, "\"tuner_trend\":[[") && strstr(j, ",32,28,300]]"), "%s", j);
	cr_assert(strstr(j, "\"spectrum\":[[6.3,0.5,0.4],[8,1,0.9],[10,null,2]]"), "%s", j);
	/* the spectrum's f_op first, the set-point's mode and an unknown |T| as null */
	cr_assert(strstr(j, "\"f_op_hz\":31.5,\"target_f_i_hz\":28,\"pressure_pa\":300"), "%s", j);
	cr_assert(strstr(j, "\"transmissibility\":null"), "%s", j);
	cr_assert(strstr(j, "\"mode\":\"tracking\""), "%s", j);
	cr_assert(strstr(j, "\"flags\":[\"overload\"]"), "%s", j);
	cr_assert(strstr(j, "\"time_to_eav_s\":null"), "%s", j);
	free(j);
	web_model_destroy(m);
}

Test(web_model, events_are_coalesced)
{
	web_model *m = web_model_create();
	uint64_t seq;
	char ev[WEB_EVENT_MAX];
	const struct timespec step = {0, 120000000L};

	/* nothing yet: the wait times out */
	cr_assert_eq(seq = web_model_event_seq(m), 0);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 50), 0);
	struct timespec t0, t1;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	exposure(m, "rig-1", 0.1);
	web_model_flush(m);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 0), 1);
	cr_assert(!strncmp(ev, "{\"type\":\"device\",\"device\":{\"id\":\"rig-1\"", 38), "%s", ev);
	cr_assert(!strchr(ev, '\n'));
	/* more samples within 0.1 s: no event until it has passed, then one with the latest */
	exposure(m, "rig-1", 0.2);
	exposure(m, "rig-1", 0.3);
	web_model_flush(m);
	clock_gettime(CLOCK_MONOTONIC, &t1);
	int held = web_model_next_event(m, &seq, ev, sizeof ev, 0);
	/* (a machine that stalled this thread past 0.1 s has let the event go: not a failure) */
	if ((double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec) * 1e-9 < 0.09)
		cr_assert_eq(held, 0, "an event within 0.1 s of the last one");
	nanosleep(&step, NULL);
	web_model_flush(m);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 0), 1);
	cr_assert(strstr(ev, "\"a8\":0.3,"), "%s", ev);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 0), 0);
	/* another device is not held back by the first */
	exposure(m, "rig-2", 0.1);
	web_model_flush(m);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 0), 1);
	cr_assert(strstr(ev, "\"id\":\"rig-2\""), "%s", ev);
	/* a reader far behind skips to the oldest event still held */
	uint64_t old = seq;
	havtune_Alert a;
	for (int i = 0; i < 300; i++) {
		memset(&a, 0, sizeof a);
		snprintf(a.alert_id, sizeof a.alert_id, "n%d", i);
		web_model_put(m, HAV_T_ALERT, &a);
	}
	web_model_flush(m);
	cr_assert_eq(web_model_next_event(m, &old, ev, sizeof ev, 0), 1);
	cr_assert(strstr(ev, "\"id\":\"n44\""), "300 events, 256 held: %s", ev);
	/* stopping ends every waiter */
	web_dds_stop(m);
	cr_assert_eq(web_model_next_event(m, &seq, ev, sizeof ev, 1000), -1);
	web_model_destroy(m);
}

/* ---- acknowledgements confirmed (web_model_alert_wait) */

static void alert(web_model *m, const char *id, const char *state, const char *by)
{
	havtune_Alert a;

	memset(&a, 0, sizeof a);
	snprintf(a.alert_id, sizeof a.alert_id, "%s", id);
	snprintf(a.state, sizeof a.state, "%s", state);
	snprintf(a.ack_by, sizeof a.ack_by, "%s", by);
	web_model_put(m, HAV_T_ALERT, &a);
	web_model_flush(m); /* its event wakes the waiters, as the DDS thread's poll does */
}

struct later { web_model *m; const char *id; };

static void *ack_later(void *arg)
{
	const struct later *l = arg;

	usleep(150000);
	alert(l->m, "other", "acknowledged", "x"); /* another alert's event wakes, no more */
	usleep(50000);
	alert(l->m, l->id, "acknowledged", "sup");
	return NULL;
}

static double mono(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

Test(web_ack, waits_for_the_acknowledged_state)
{
	web_model *m = web_model_create();
	char by[64] = "";
	pthread_t th;
	struct later l = {m, "eav/alice/2026-12-24"};

	alert(m, l.id, "raised", "");
	double t0 = mono();
	cr_assert_eq(pthread_create(&th, NULL, ack_later, &l), 0);
	cr_assert_eq(web_model_alert_wait(m, l.id, "acknowledged", 3000, by, sizeof by), 1);
	double dt = mono() - t0;
	pthread_join(th, NULL);
	cr_assert(dt >= 0.19 && dt < 1.0, "confirmed after %.3f s (the ack came at 0.2 s)", dt);
	cr_assert_str_eq(by, "sup");
	/* already acknowledged: at once */
	t0 = mono();
	cr_assert_eq(web_model_alert_wait(m, l.id, "acknowledged", 3000, NULL, 0), 1);
	cr_assert(mono() - t0 < 0.05);
	web_model_destroy(m);
}

Test(web_ack, times_out_and_ends_with_the_model)
{
	web_model *m = web_model_create();

	alert(m, "eav/bob/2026-12-24", "raised", "");
	double t0 = mono();
	cr_assert_eq(web_model_alert_wait(m, "eav/bob/2026-12-24", "acknowledged", 300, NULL, 0), 0);
	double dt = mono() - t0;
	cr_assert(dt >= 0.29 && dt < 0.6, "timed out after %.3f s (300 ms)", dt);
	/* an unknown alert, and one whose id differs only by its escape, never match */
	cr_assert_eq(web_model_alert_wait(m, "nope", "acknowledged", 50, NULL, 0), 0);
	alert(m, "q\"x", "acknowledged", "sup");
	cr_assert_eq(web_model_alert_wait(m, "q\"x", "acknowledged", 50, NULL, 0), 1);
	cr_assert_eq(web_model_alert_wait(m, "q\\\"x", "acknowledged", 50, NULL, 0), 0);
	web_dds_stop(m);
	cr_assert_eq(web_model_alert_wait(m, "eav/bob/2026-12-24", "acknowledged", 3000, NULL, 0),
		     -1);
	web_model_destroy(m);
}

/* ---- history (history.c) */

Test(web_history, arguments_checked)
{
	char err[200];

	cr_assert_eq(web_history_args("alice", NULL, NULL, err, sizeof err), 0);
	cr_assert_eq(web_history_args("-x.y_z", "2026-12-01", "2026-12-01", err, sizeof err), 0);
	const struct {
		const char *op, *from, *to, *want;
	} bad[] = {
		{NULL, NULL, NULL, "operator: "},
		{"", NULL, NULL, "operator: "},
		{"unassigned", NULL, NULL, "operator: "},
		{"a b", NULL, NULL, "operator: "},
		{"alice", "2026-02-29", NULL, "from: not a day"},
		{"alice", NULL, "2026-12-24T00", "to: not a day"},
		{"alice", "1969-12-31", NULL, "from: not a day"},
		{"alice", "2026-12-02", "2026-12-01", "from: after to"},
	};
	for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
		err[0] = 0;
		cr_assert_eq(web_history_args(bad[i].op, bad[i].from, bad[i].to, err, sizeof err),
			     -EINVAL, "case %zu", i);
		cr_assert(!strncmp(err, bad[i].want, strlen(bad[i].want)), "case %zu: %s", i, err);
	}
}

static int part(hav_records *r, const char *dev, const char *op, const char *day, double ahv,
		double t)
{
	hav_records_partial p;

	memset(&p, 0, sizeof p);
	snprintf(p.device_id, sizeof p.device_id, "%s", dev);
	snprintf(p.operator_id, sizeof p.operator_id, "%s", op);
	snprintf(p.day, sizeof p.day, "%s", day);
	snprintf(p.trigger, sizeof p.trigger, "always");
	p.ahw[0] = p.ahw[1] = p.ahw[2] = ahv / sqrt(3.0);
	p.ahv = ahv;
	p.trigger_s = t;
	p.a8 = ahv * sqrt(t / 28800.0);
	p.points = 100.0 * (p.a8 / 2.5) * (p.a8 / 2.5);
	p.declared_ahv = p.declared_a8 = p.calib_deviation_pct = NAN;
	/* flag entries as havd sends them; drill-b's none: its sealed row holds an empty blob
	 * (which the seal's encoding once memcpy()ed from NULL: UBSan in make asan) */
	p.n_flags = strcmp(dev, "drill-b") ? 2 : 0;
	return hav_records_put(r, &p);
}

Test(web_history, json_and_csv_of_a_store, .init = conf_setup, .fini = conf_teardown)
{
	char db[160], err[400], *buf = NULL;
	size_t len = 0;
	FILE *f;

	snprintf(db, sizeof db, "%s/records.db", dir);
	/* no file yet; none configured */
	web_history *h = web_history_create(db);
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_json(h, "alice", NULL, NULL, f, err, sizeof err), -ENOENT);
	fclose(f);
	free(buf);
	web_history *none = web_history_create("");
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_csv(none, "alice", NULL, NULL, f, err, sizeof err), -ENOENT);
	cr_assert(strstr(err, "none"), "%s", err);
	fclose(f);
	free(buf);
	web_history_destroy(none);

	hav_records *r = hav_records_open(db, HAV_RECORDS_CREATE, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(part(r, "drill-a", "alice", "2026-12-17", 4.0, 3600), 0);
	cr_assert_eq(part(r, "drill-b", "alice", "2026-12-17", 6.0, 1800), 0);
	/* a formula is no id: the store refuses it (the CSV's guard is for "-x", an id) */
	cr_assert_eq(part(r, "=cmd", "alice", "2026-12-18", 3.0, 7200), -EINVAL);
	cr_assert_eq(part(r, "drill-a", "alice", "2026-12-18", 8.0, 7200), 0);
	cr_assert_eq(part(r, "drill-c", "bob", "2026-12-18", 5.0, 3600), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(part(r, "drill-b", "alice", "2026-12-17", 6.0, 2400), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);

	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_json(h, "alice", NULL, NULL, f, err, sizeof err), 0, "%s", err);
	fclose(f);
	/* A(8) 12-18: 8 sqrt(1/4) = 4 (above the EAV); 12-17: sqrt(2 + 3) (drill-b's amendment) */
	cr_assert(strstr(buf, "{\"operator\":\"alice\",\"from\":null,\"to\":null,\"eav\":2.5,"
			      "\"elv\":5,\"days\":[{\"day\":\"2026-12-18\",\"a8\":4,\"points\":256,"
			      "\"status\":\"above_eav\",\"amendment\":0,\"sealed\":false,"
			      "\"seal_seq\":null,\"tools_total\":1,\"tools\":[{\"device\":\"drill-a\","
			      "\"model\":\"\",\"sensor\":\"\","
			      "\"ahv\":8,\"trigger_time_s\":7200,\"a8\":4,\"points\":256,"
			      "\"amendment\":0,\"sealed\":false}]},{\"day\":\"2026-12-17\","
			      "\"a8\":2.23606798,"), "%s", buf);
	cr_assert(strstr(buf, "\"status\":\"below_eav\",\"amendment\":1,\"sealed\":false,"
			      "\"seal_seq\":null,\"tools_total\":2,\"tools\":[{\"device\":\"drill-a\","
			      "\"model\":\"\",\"sensor\":\"\","
			      "\"ahv\":4,\"trigger_time_s\":3600,\"a8\":1.41421356,\"points\":32,"
			      "\"amendment\":0,\"sealed\":true},{\"device\":\"drill-b\","
			      "\"model\":\"\",\"sensor\":\"\",\"ahv\":6,"
			      "\"trigger_time_s\":2400,"), "%s", buf);
	cr_assert(strstr(buf, "\"amendment\":1,\"sealed\":false}]}],\"not_shown\":0,\"max\":366}\n"),
		  "%s", buf);
	free(buf);
	/* a range; a person without days */
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_json(h, "alice", "2026-12-18", "2026-12-18", f, err, sizeof err),
		     0);
	fclose(f);
	cr_assert(strstr(buf, "\"days\":[{\"day\":\"2026-12-18\"") && !strstr(buf, "2026-12-17"),
		  "%s", buf);
	free(buf);
	/* the PDF report: alice's two days; a person of more days than a web report draws */
	char *pdf = NULL;
	size_t pdf_len = 0;
	cr_assert_eq(web_history_pdf(h, "alice", NULL, NULL, &pdf, &pdf_len, err, sizeof err), 0,
		     "%s", err);
	cr_assert(pdf_len > 1000 && !memcmp(pdf, "%PDF-", 5), "%zu bytes", pdf_len);
	free(pdf);
	for (unsigned k = 1; k <= WEB_REPORT_DAYS + 1; k++) {
		char day[32];
		if (k <= 31)
			snprintf(day, sizeof day, "2026-10-%02u", k);
		else
			snprintf(day, sizeof day, "2026-11-01");
		cr_assert_eq(part(r, "drill-a", "carl", day, 3.0, 600), 0);
	}
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(web_history_pdf(h, "carl", NULL, NULL, &pdf, &pdf_len, err, sizeof err),
		     -EINVAL);
	cr_assert(strstr(err, "at most 31 days (32 asked)"), "%s", err);
	cr_assert_null(pdf);
	cr_assert_eq(web_history_pdf(h, "carl", "2026-10-02", NULL, &pdf, &pdf_len, err,
				     sizeof err), 0, "31 days: %s", err);
	free(pdf);
	cr_assert_eq(web_history_pdf(h, "nobody", NULL, NULL, &pdf, &pdf_len, err, sizeof err),
		     -ENOENT);
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_json(h, "carol", NULL, NULL, f, err, sizeof err), 0);
	fclose(f);
	cr_assert(strstr(buf, "\"days\":[],"), "%s", buf);
	free(buf);
	/* the CSV: havfleet history's header, oldest first, every amendment */
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_csv(h, "alice", NULL, NULL, f, err, sizeof err), 0, "%s", err);
	fclose(f);
	cr_assert(!strncmp(buf, "day,operator_id,device_id,amendment,daemon_id,trigger,", 54), "%s",
		  buf);
	cr_assert(strstr(buf, "\n2026-12-17,alice,drill-b,1,,always,"), "%s", buf);
	cr_assert(strstr(buf, "\n2026-12-18,alice,drill-a,0,"), "%s", buf);
	int lines = 0;
	for (char *p = buf; *p; p++)
		lines += *p == '\n';
	cr_assert_eq(lines, 5, "a header and 4 rows: %s", buf);
	free(buf);
	/* bad arguments reach no SQL */
	cr_assert_eq(hav_records_days(r, "a b", NULL, NULL, NULL, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_records_days(r, "alice", "x", NULL, NULL, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_records_days(r, "alice", NULL, NULL, NULL, 1, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_records_days(NULL, "alice", NULL, NULL, NULL, 0, err, sizeof err), -EINVAL);
	cr_assert_eq(hav_records_days(r, "alice", NULL, NULL, NULL, 0, err, sizeof err), 2);
	/* a CSV of more days than the page shows: refused, the range to narrow named */
	for (unsigned k = 0; k <= WEB_HISTORY_DAYS; k++) {
		char day[32];
		time_t t = 1735689600 + (time_t)k * 86400; /* 2025-01-01 on */
		struct tm tm;
		gmtime_r(&t, &tm);
		strftime(day, sizeof day, "%Y-%m-%d", &tm);
		cr_assert_eq(part(r, "drill-d", "dora", day, 3.0, 600), 0);
	}
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_csv(h, "dora", NULL, NULL, f, err, sizeof err), -EINVAL);
	fclose(f);
	cr_assert(strstr(err, "a CSV here is at most 366 days (367 asked)"), "%s", err);
	cr_assert_eq(len, 0, "%s", buf);
	free(buf);
	f = open_memstream(&buf, &len);
	cr_assert_eq(web_history_csv(h, "dora", "2025-01-02", NULL, f, err, sizeof err), 0, "%s",
		     err);
	fclose(f);
	free(buf);
	hav_records_close(r);
	web_history_destroy(h);
}

/* One report at a time: another asked meanwhile is -EBUSY at once (a 503 with Retry-After),
 * and the history's JSON, on the history's own connection, is answered while reports are drawn
 * (that it does not wait for one is the code's structure, two mutexes: this test does not time
 * it). */
struct pdf_loop {
	web_history *h;
	volatile int stop;
	int drawn;
};

static void *pdf_loop(void *arg)
{
	struct pdf_loop *l = arg;
	char err[400];

	while (!l->stop) {
		char *pdf = NULL;
		size_t n = 0;
		if (web_history_pdf(l->h, "alice", NULL, NULL, &pdf, &n, err, sizeof err) == 0)
			l->drawn++;
		free(pdf);
	}
	return NULL;
}

Test(web_history, one_report_at_a_time, .init = conf_setup, .fini = conf_teardown)
{
	char db[160], err[400], *buf = NULL, *pdf = NULL;
	size_t len = 0, pdf_len = 0;
	int busy = 0, answered = 0;

	snprintf(db, sizeof db, "%s/records.db", dir);
	hav_records *r = hav_records_open(db, HAV_RECORDS_CREATE, err, sizeof err);
	cr_assert_not_null(r, "%s", err);
	cr_assert_eq(part(r, "drill-a", "alice", "2026-12-17", 4.0, 3600), 0);
	cr_assert_eq(hav_records_flush(r, NULL, err, sizeof err), 0, "%s", err);
	cr_assert_eq(hav_records_seal(r, "2026-12-17", NULL, NULL, err, sizeof err), 0, "%s", err);
	hav_records_close(r);
	struct pdf_loop l = {.h = web_history_create(db)};
	pthread_t th;
	cr_assert_eq(pthread_create(&th, NULL, pdf_loop, &l), 0);
	for (int i = 0; i < 100000 && !(busy && answered >= 3); i++) {
		int rc = web_history_pdf(l.h, "alice", NULL, NULL, &pdf, &pdf_len, err, sizeof err);
		free(pdf);
		pdf = NULL;
		if (rc == -EBUSY) {
			busy++;
			cr_assert(strstr(err, "a report is being drawn"), "%s", err);
			FILE *f = open_memstream(&buf, &len);
			cr_assert_eq(web_history_json(l.h, "alice", NULL, NULL, f, err, sizeof err), 0,
				     "%s", err);
			fclose(f);
			answered += strstr(buf, "\"day\":\"2026-12-17\"") != NULL;
			free(buf);
			buf = NULL;
		} else {
			cr_assert_eq(rc, 0, "%s", err);
		}
	}
	l.stop = 1;
	pthread_join(th, NULL);
	cr_assert(busy > 0 && answered >= 3, "busy %d, answered %d, drawn %d", busy, answered,
		  l.drawn);
	cr_assert_gt(l.drawn, 0);
	web_history_destroy(l.h);
}

/* ---- Host (DNS rebinding) */

Test(web_config, host_names_this_server_or_nothing)
{
	static const struct {
		const char *host;
		int ok;
	} cases[] = {
		{"127.0.0.1:8470", 1}, {"127.0.0.1", 1}, {"10.1.2.3:443", 1}, {"[::1]:8470", 1},
		{"[::1]", 1}, {"localhost:8470", 1}, {"LocalHost", 1},
		{"havweb.site.example:8470", 1}, {"HAVWEB.site.example", 1}, {"rig-2:80", 1},
		/* a page of another site rebinding its name to this address sends its own name */
		{"evil.example:8470", 0}, {"havweb.site.example.evil.example", 0},
		{"site.example", 0}, {"127.0.0.1.nip.io:8470", 0}, {"localhost.evil", 0},
		/* malformed */
		{"", 0}, {NULL, 0}, {"127.0.0.1:", 0}, {"127.0.0.1:84x", 0}, {"[::1", 0},
		{"[::1]x", 0}, {"[evil]:80", 0}, {"a:b:c", 0},
	};
	const char *names = "havweb.site.example, rig-2";

	for (size_t i = 0; i < sizeof cases / sizeof *cases; i++)
		cr_assert_eq(web_host_ok(cases[i].host, names), cases[i].ok, "%s",
			     cases[i].host ? cases[i].host : "(null)");
	cr_assert_eq(web_host_ok("havweb.site.example", ""), 0, "no names configured");
	cr_assert_eq(web_host_ok("havweb.site.example", NULL), 0);
}
