// SPDX-License-Identifier: MIT
// havd's rule for a DDS command sample: what a command must be before the publisher acts on it.
#ifndef HAV_COMMAND_H
#define HAV_COMMAND_H

#include <stddef.h>

#include "havtune/havtune.h"

/** Highest set-point a command may ask for, Pa (the tuner clamps further to the actuator's). */
#define HAV_COMMAND_PRESSURE_MAX 1e7

/**
 * Check a command taken from the DDS reader, from any participant of the domain, before it is
 * acted on: the device id is terminated and is "*" or a valid device id (havtune/ids.h), the
 * kind is one of havtune_CommandKind, a CMD_SET_MODE names a mode hav_config_mode_ok accepts,
 * a CMD_SET_PRESSURE asks for 0..HAV_COMMAND_PRESSURE_MAX Pa, a CMD_ASSIGN or CMD_RELEASE
 * names one device (not "*") and a CMD_ASSIGN a valid operator (hav_operator_id_valid);
 * CMD_ACK_ALERT is havfleet's and passes. Every string field is terminated. Fields a kind does
 * not use are not looked at otherwise.
 * @param c    the sample as taken (not modified)
 * @param err  on refusal one line saying why, the sender's text quoted escaped
 *             (hav_device_id_escape): it goes to the log as it is
 * @return 0 (act on it), -EINVAL (ignore it, log err)
 */
int hav_command_check(const havtune_Command *c, char *err, size_t errlen);

#endif
