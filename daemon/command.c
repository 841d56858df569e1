// SPDX-License-Identifier: MIT
// havd's rule for a DDS command sample (command.h).
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <havtune/ids.h>

#include "command.h"
#include "config.h"

/* A field of the sample as a message may quote it: the contract's escaper of ids (havtune/ids.h:
 * control bytes as \n, \r, \t or \xHH, non-ASCII as \xHH), the one the rest of havd uses. */
static const char *esc(const char *field, char *buf, size_t n)
{
	(void)hav_device_id_escape(buf, n, field, SIZE_MAX); /* a length; a cut one ends in "..." */
	return buf;
}

int hav_command_check(const havtune_Command *c, char *err, size_t errlen)
{
	char q[HAV_DEVICE_ID_ESCAPED_SIZE];

	/* Cyclone bounds string<63> on receipt; the check does not rely on it */
	if (!memchr(c->device_id, 0, sizeof c->device_id) || !memchr(c->mode, 0, sizeof c->mode) ||
	    !memchr(c->operator_id, 0, sizeof c->operator_id) ||
	    !memchr(c->alert_id, 0, sizeof c->alert_id) || !memchr(c->sender, 0, sizeof c->sender)) {
		snprintf(err, errlen, "command: a string field is not terminated (ignored)");
		return -EINVAL;
	}
	if (strcmp(c->device_id, "*") && !hav_device_id_valid(c->device_id)) {
		snprintf(err, errlen, "command: device_id \"%s\" is neither * nor "
			 HAV_DEVICE_ID_RULE " (ignored)", esc(c->device_id, q, sizeof q));
		return -EINVAL;
	}
	switch (c->kind) {
	case havtune_CMD_RESET_EXPOSURE:
		return 0;
	case havtune_CMD_SET_MODE:
		if (hav_config_mode_ok(c->mode))
			return 0;
		snprintf(err, errlen, "command: mode \"%s\" is unknown (expected off, passive, "
			 "adaptive or manual; ignored)", esc(c->mode, q, sizeof q));
		return -EINVAL;
	case havtune_CMD_SET_PRESSURE:
		if (c->pressure_pa >= 0.0 && c->pressure_pa <= HAV_COMMAND_PRESSURE_MAX)
			return 0;
		snprintf(err, errlen, "command: pressure %g Pa out of range 0..%g (ignored)",
			 c->pressure_pa, HAV_COMMAND_PRESSURE_MAX);
		return -EINVAL;
	case havtune_CMD_ASSIGN:
	case havtune_CMD_RELEASE:
		/* who holds a tool is said of one tool: no pattern */
		if (!strcmp(c->device_id, "*")) {
			snprintf(err, errlen, "command: %s of device \"*\": an assignment names one "
				 "device (ignored)", c->kind == havtune_CMD_ASSIGN ? "assign" : "release");
			return -EINVAL;
		}
		if (c->kind == havtune_CMD_RELEASE || hav_operator_id_valid(c->operator_id))
			return 0;
		snprintf(err, errlen, "command: assign of %s to operator \"%s\": not "
			 HAV_OPERATOR_ID_RULE " (ignored)", c->device_id,
			 esc(c->operator_id, q, sizeof q));
		return -EINVAL;
	case havtune_CMD_ACK_ALERT:
		return 0; /* havfleet's: havd does not act on it */
	}
	snprintf(err, errlen, "command: kind %d is unknown (ignored)", (int)c->kind);
	return -EINVAL;
}
