// SPDX-License-Identifier: MIT
// DDS topics of havtune: names, types (idl/havtune.idl) and QoS, for havd and every subscriber.
#ifndef HAV_TOPICS_H
#define HAV_TOPICS_H

/*
 * A topic is named prefix + its name (havtune/ids.h: HAV_TOPIC_PREFIX_DEFAULT "havtune_" unless
 * configured), has the type of idl/havtune.idl (generated into havtune/havtune.h) and the QoS of
 * hav_topic_qos. A subscriber that creates its topics with hav_topic_create and its readers with
 * the same QoS matches havd by construction.
 */

#include <stddef.h>

#include <dds/dds.h>

#include <havtune/api.h>
#include <havtune/havtune.h>

/** The topics; names are prefix + "exposure", "spectrum", ... (nothing machine-specific). */
enum hav_topic { HAV_T_EXPOSURE = 0, HAV_T_SPECTRUM, HAV_T_SETPOINT, HAV_T_STATUS, HAV_T_COMMAND,
		 HAV_T_PARTIAL, HAV_T_OPERATOR, HAV_T_ALERT, HAV_T_COUNT };

/** "exposure", "spectrum", "setpoint", "status", "command", "partial", "operator", "alert". */
HAV_API const char *hav_topic_name(enum hav_topic t);
/** Topic of a name (as above), or -1. */
HAV_API int hav_topic_from_name(const char *name);
/** The type descriptor of a topic. */
HAV_API const dds_topic_descriptor_t *hav_topic_desc(enum hav_topic t);
/**
 * QoS of a topic: state topics (exposure, setpoint, status, partial, operator, alert) reliable,
 * transient-local, keep-last 1 per instance (device; device, operator and day; ...); spectrum best-effort, volatile, keep-last 1;
 * command reliable, volatile, keep-last 16. The caller frees it with dds_delete_qos.
 * @return the QoS, or NULL for a bad t
 */
HAV_API dds_qos_t *hav_topic_qos(enum hav_topic t);
/**
 * Create the topic on a participant.
 * @param pp      a DDS participant
 * @param t       the topic
 * @param prefix  topic name prefix, HAV_TOPIC_PREFIX_RULE (havtune/ids.h)
 * @return topic entity, DDS_RETCODE_BAD_PARAMETER (bad t or prefix) or another negative DDS
 *         return code of dds_create_topic
 */
HAV_API dds_entity_t hav_topic_create(dds_entity_t pp, enum hav_topic t, const char *prefix);

#endif
