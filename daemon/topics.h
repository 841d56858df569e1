// SPDX-License-Identifier: MIT
// DDS topic names and QoS of havd, shared with havctl (one place to change them).
#ifndef HAV_TOPICS_H
#define HAV_TOPICS_H

#include <stddef.h>

#include <dds/dds.h>

#include "havtune.h"

/** The topics; names are prefix + "exposure", "spectrum", ... (nothing machine-specific). */
enum hav_topic { HAV_T_EXPOSURE = 0, HAV_T_SPECTRUM, HAV_T_SETPOINT, HAV_T_STATUS, HAV_T_COMMAND,
		 HAV_T_COUNT };

/** "exposure", "spectrum", "setpoint", "status", "command". */
const char *hav_topic_name(enum hav_topic t);
/** Topic of a name (as above), or -1. */
int hav_topic_from_name(const char *name);
/** The type descriptor of a topic. */
const dds_topic_descriptor_t *hav_topic_desc(enum hav_topic t);
/**
 * QoS of a topic (docs/daemon.md): state topics (exposure, setpoint, status) reliable,
 * transient-local, keep-last 1 per device; spectrum best-effort, volatile, keep-last 1;
 * command reliable, volatile, keep-last 16. The caller frees it with dds_delete_qos.
 */
dds_qos_t *hav_topic_qos(enum hav_topic t);
/**
 * Create the topic on a participant.
 * @param prefix  topic name prefix, e.g. "havtune_" ([A-Za-z0-9_], < 32 chars)
 * @return topic entity or a negative DDS return code
 */
dds_entity_t hav_topic_create(dds_entity_t pp, enum hav_topic t, const char *prefix);

#endif
