// SPDX-License-Identifier: MIT
// Tests of common/roles: the roles' grants compiled in from dds/secure/roles, against the file
// itself and against issue #14's rules; the generator's refusal of a malformed row.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "roles.h"

#define BIT(t) (1u << (t))
#define STATE (BIT(HAV_T_EXPOSURE) | BIT(HAV_T_SPECTRUM) | BIT(HAV_T_SETPOINT) | BIT(HAV_T_STATUS))
#define FLEET (BIT(HAV_T_PARTIAL) | BIT(HAV_T_OPERATOR) | BIT(HAV_T_ALERT))

static unsigned topics_of(const char *role, enum hav_role_side side)
{
	unsigned m = 0xdeadu;

	cr_assert_eq(hav_role_topics(role, side, &m), 0, "role %s", role);
	return m;
}

Test(roles, bad_arguments)
{
	unsigned m = 7;

	cr_assert_eq(hav_role_topics(NULL, HAV_ROLE_PUBLISH, &m), -EINVAL);
	cr_assert_eq(hav_role_topics("admin", HAV_ROLE_PUBLISH, &m), -EINVAL);
	cr_assert_eq(hav_role_topics("", HAV_ROLE_SUBSCRIBE, &m), -EINVAL);
	cr_assert_eq(hav_role_topics("havd", (enum hav_role_side)2, &m), -EINVAL);
	cr_assert_eq(hav_role_topics("havd", HAV_ROLE_PUBLISH, NULL), -EINVAL);
	cr_assert_eq(m, 7, "untouched on error");
	cr_assert_null(hav_role_name(-1));
	cr_assert_null(hav_role_name(hav_role_count()));
}

/* Issue #14: havd publishes its state topics and reads commands; viewers only read; only
 * supervisors (and web, for its supervisor users) command; fleet reads everything and alone
 * publishes people's days and alerts (issue #13). */
Test(roles, the_grants_of_issue_14)
{
	cr_assert_eq(topics_of("havd", HAV_ROLE_PUBLISH), STATE | BIT(HAV_T_PARTIAL));
	cr_assert_eq(topics_of("havd", HAV_ROLE_SUBSCRIBE), BIT(HAV_T_COMMAND));
	cr_assert_eq(topics_of("viewer", HAV_ROLE_PUBLISH), 0u);
	cr_assert_eq(topics_of("viewer", HAV_ROLE_SUBSCRIBE), STATE | FLEET);
	cr_assert_eq(topics_of("supervisor", HAV_ROLE_PUBLISH), BIT(HAV_T_COMMAND));
	cr_assert_eq(topics_of("supervisor", HAV_ROLE_SUBSCRIBE), STATE | FLEET);
	cr_assert_eq(topics_of("web", HAV_ROLE_PUBLISH), BIT(HAV_T_COMMAND));
	cr_assert_eq(topics_of("fleet", HAV_ROLE_PUBLISH), BIT(HAV_T_OPERATOR) | BIT(HAV_T_ALERT));
	/* havvalve (issue #18) follows one device's set-point and nothing else */
	cr_assert_eq(topics_of("valve", HAV_ROLE_PUBLISH), 0u);
	cr_assert_eq(topics_of("valve", HAV_ROLE_SUBSCRIBE), BIT(HAV_T_SETPOINT));
	cr_assert_eq(topics_of("fleet", HAV_ROLE_SUBSCRIBE),
		     STATE | BIT(HAV_T_COMMAND) | BIT(HAV_T_PARTIAL) | BIT(HAV_T_ALERT));
	for (int i = 0; i < hav_role_count(); i++) {
		const char *r = hav_role_name(i);
		if (strcmp(r, "supervisor") && strcmp(r, "web"))
			cr_assert_eq(topics_of(r, HAV_ROLE_PUBLISH) & BIT(HAV_T_COMMAND), 0u,
				     "%s may command", r);
	}
}

/* A topic added to the project must be added to the roles deliberately: until it is, no
 * program has a writer or reader for it, and this test fails. */
Test(roles, every_topic_is_published_and_read_by_some_role)
{
	for (int t = 0; t < HAV_T_COUNT; t++) {
		unsigned pub = 0, sub = 0;
		for (int i = 0; i < hav_role_count(); i++) {
			pub |= topics_of(hav_role_name(i), HAV_ROLE_PUBLISH);
			sub |= topics_of(hav_role_name(i), HAV_ROLE_SUBSCRIBE);
		}
		cr_expect(pub & BIT(t), "topic %s: no role of dds/secure/roles publishes it",
			  hav_topic_name((enum hav_topic)t));
		cr_expect(sub & BIT(t), "topic %s: no role of dds/secure/roles reads it",
			  hav_topic_name((enum hav_topic)t));
	}
}

static unsigned mask_of_field(char *f)
{
	unsigned m = 0;

	if (!strcmp(f, "-"))
		return 0;
	for (char *sv, *w = strtok_r(f, ",", &sv); w; w = strtok_r(NULL, ",", &sv)) {
		int t = hav_topic_from_name(w);
		cr_assert_geq(t, 0, "dds/secure/roles: \"%s\" is not a topic", w);
		m |= BIT(t);
	}
	return m;
}

/* The compiled table is the file's, row for row, in its order (what havpki reads). */
Test(roles, compiled_table_is_the_file)
{
	FILE *f = fopen("dds/secure/roles", "r");
	char line[512], role[64], pub[256], sub[256];
	int n = 0;

	cr_assert_not_null(f, "run from the top of the tree");
	while (fgets(line, sizeof line, f)) {
		if (line[strspn(line, " \t")] == '#' || line[strspn(line, " \t\n")] == 0)
			continue;
		cr_assert_eq(sscanf(line, "%63s %255s %255s", role, pub, sub), 3, "row: %s", line);
		cr_assert_str_eq(hav_role_name(n), role, "row %d", n);
		cr_assert_eq(topics_of(role, HAV_ROLE_PUBLISH), mask_of_field(pub), "%s", role);
		cr_assert_eq(topics_of(role, HAV_ROLE_SUBSCRIBE), mask_of_field(sub), "%s", role);
		n++;
	}
	fclose(f);
	cr_assert_eq(n, hav_role_count());
}

/* A malformed row stops the build with FILE:LINE and exit 2, and a name that is no topic makes
 * a table that does not compile (HAV_T_<NAME> undeclared), never a silent hole. */
Test(roles, generator_refuses_a_malformed_row)
{
	static const char *const bad[][2] = {
		{ "havd exposure\n", ".roles:2: expected 3 fields" },
		{ "havd Exposure command\n", ".roles:2: topic \"Exposure\"" },
		{ "ha-vd - command\n", ".roles:2: role \"ha-vd\"" },
	};
	char cmd[512], out[256], name[64], path[96], top[256];

	snprintf(name, sizeof name, "hav-test-roles-%ld", (long)getpid());
	snprintf(path, sizeof path, "/tmp/%s.roles", name);
	cr_assert_not_null(getcwd(top, sizeof top), "the top of the tree");

	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		FILE *f = fopen(path, "w"), *p;
		cr_assert_not_null(f);
		fprintf(f, "# a comment\n%s", bad[i][0]);
		fclose(f);
		snprintf(cmd, sizeof cmd, "cd /tmp && awk -f '%s/scripts/roles-h.awk' "
			 "%s.roles 2>&1 >/dev/null; echo rc=$?", top, name);
		p = popen(cmd, "r");
		cr_assert_not_null(p);
		memset(out, 0, sizeof out);
		size_t got = fread(out, 1, sizeof out - 1, p);
		pclose(p);
		cr_assert_gt(got, 0);
		cr_expect(!strncmp(out, name, strlen(name)) && strstr(out, bad[i][1]), "%s: %s",
			  bad[i][0], out);
		cr_expect_not_null(strstr(out, "rc=2"), "%s: %s", bad[i][0], out);
	}
	remove(path);
}
