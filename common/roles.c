// SPDX-License-Identifier: MIT
// The roles of a havtune site, compiled in from dds/secure/roles (scripts/roles-h.awk).
#include <errno.h>
#include <string.h>

#include "hav_roles.h"
#include "roles.h"

struct hav_role_row {
	const char *name;
	unsigned publish, subscribe;
};

static const struct hav_role_row hav_roles[] = { HAV_ROLES_TABLE };
#define HAV_NROLES ((int)(sizeof hav_roles / sizeof hav_roles[0]))

int hav_role_topics(const char *role, enum hav_role_side side, unsigned *mask)
{
	if (!role || !mask || (side != HAV_ROLE_PUBLISH && side != HAV_ROLE_SUBSCRIBE))
		return -EINVAL;
	for (int i = 0; i < HAV_NROLES; i++)
		if (!strcmp(hav_roles[i].name, role)) {
			*mask = side == HAV_ROLE_PUBLISH ? hav_roles[i].publish : hav_roles[i].subscribe;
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
	return i >= 0 && i < HAV_NROLES ? hav_roles[i].name : NULL;
}
