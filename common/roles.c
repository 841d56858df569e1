// SPDX-License-Identifier: MIT
// The roles of a havtune site, compiled in from dds/secure/roles (scripts/roles-h.awk).
#include <errno.h>
#include <string.h>

#include "hav_roles.h"
#include "roles.h"

struct role_row {
	const char *name;
	unsigned publish, subscribe;
};

static const struct role_row roles[] = { HAV_ROLES_TABLE };
#define HAV_NROLES ((int)(sizeof roles / sizeof roles[0]))

int hav_role_topics(const char *role, enum hav_role_side side, unsigned *mask)
{
	if (!role || !mask || (side != HAV_ROLE_PUBLISH && side != HAV_ROLE_SUBSCRIBE))
		return -EINVAL;
	for (int i = 0; i < HAV_NROLES; i++)
		if (!strcmp(roles[i].name, role)) {
			*mask = side == HAV_ROLE_PUBLISH ? roles[i].publish : roles[i].subscribe;
			return 0;
		}
	return -EINVAL;
}

int hav_role_count(void)
{
	return HAV_NROLES;
}

const char *hav_role_name(int i)
{
	return i >= 0 && i < HAV_NROLES ? roles[i].name : NULL;
}
