// SPDX-License-Identifier: MIT
// The roles of a havtune site (dds/secure/roles): which topics each publishes and reads.
#ifndef HAV_ROLES_H
#define HAV_ROLES_H

#include "havtune/topics.h"

/*
 * dds/secure/roles is the one table of the roles' grants: havpki signs it into each identity's
 * permissions, and the programs create their writers and readers from the same rows (compiled
 * in from build/gen/hav_roles.h), never for "every topic". A topic mask has bit (1u << t) set
 * for each enum hav_topic t.
 */

/** Which side of a role's grant. */
enum hav_role_side { HAV_ROLE_PUBLISH = 0, HAV_ROLE_SUBSCRIBE = 1 };

/**
 * The topics a role publishes or subscribes to.
 * @param role  a role of dds/secure/roles ("havd", "fleet", "viewer", "supervisor", "web")
 * @param side  HAV_ROLE_PUBLISH or HAV_ROLE_SUBSCRIBE
 * @param mask  receives the topic mask (0 when the role has none on that side)
 * @return 0, or -EINVAL for a NULL or unknown role, a bad side or a NULL mask
 */
int hav_role_topics(const char *role, enum hav_role_side side, unsigned *mask);

/** Number of roles in the table (>= 1). */
int hav_role_count(void);

/**
 * The name of the i-th role of the table, in its order.
 * @param i  0 .. hav_role_count() - 1
 * @return the name, or NULL for a bad i
 */
const char *hav_role_name(int i);

#endif
