// SPDX-License-Identifier: MIT
// havreplay: run the havd measurement pipeline over a recording and report ISO 5349-1 exposure.
#include "havreplay.h"

int main(int argc, char **argv)
{
	struct rp_options o;
	int rc = rp_parse(argc, argv, &o);

	if (rc >= 0)
		return rc;
	return o.to_daemon ? rp_run_to_daemon(&o) : rp_run_offline(&o);
}
