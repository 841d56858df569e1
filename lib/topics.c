// SPDX-License-Identifier: MIT
// DDS topic names and QoS (see topics.h).
#include <stdio.h>
#include <string.h>

#include <havtune/ids.h>
#include <havtune/topics.h>

static const char *const topic_names[HAV_T_COUNT] = {"exposure", "spectrum", "setpoint", "status",
						    "command"};

const char *hav_topic_name(enum hav_topic t)
{
	return (unsigned)t < HAV_T_COUNT ? topic_names[t] : "?";
}

int hav_topic_from_name(const char *name)
{
	for (int i = 0; name && i < HAV_T_COUNT; i++)
		if (!strcmp(name, topic_names[i]))
			return i;
	return -1;
}

const dds_topic_descriptor_t *hav_topic_desc(enum hav_topic t)
{
	switch (t) {
	case HAV_T_EXPOSURE: return &havtune_Exposure_desc;
	case HAV_T_SPECTRUM: return &havtune_Spectrum_desc;
	case HAV_T_SETPOINT: return &havtune_Setpoint_desc;
	case HAV_T_STATUS: return &havtune_Status_desc;
	case HAV_T_COMMAND: return &havtune_Command_desc;
	case HAV_T_COUNT: break;
	}
	return NULL;
}

dds_qos_t *hav_topic_qos(enum hav_topic t)
{
	dds_qos_t *q;

	if ((unsigned)t >= HAV_T_COUNT)
		return NULL;
	q = dds_create_qos();

	switch (t) {
	case HAV_T_EXPOSURE:
	case HAV_T_SETPOINT:
	case HAV_T_STATUS:
		/* Latest value per device: a dashboard that joins late gets it at once. */
		dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
		dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
		dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
		break;
	case HAV_T_SPECTRUM:
		/* A stream: a lost spectrum is replaced by the next one. */
		dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
		dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
		dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
		break;
	case HAV_T_COMMAND:
		/* Delivered, never replayed to a daemon that starts later (a stale reset). */
		dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
		dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
		dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 16);
		break;
	case HAV_T_COUNT:
		break;
	}
	return q;
}

dds_entity_t hav_topic_create(dds_entity_t pp, enum hav_topic t, const char *prefix)
{
	char name[64];
	dds_qos_t *q;
	dds_entity_t tp;

	if ((unsigned)t >= HAV_T_COUNT || !hav_topic_prefix_valid(prefix))
		return DDS_RETCODE_BAD_PARAMETER;
	snprintf(name, sizeof name, "%s%s", prefix, topic_names[t]);
	q = hav_topic_qos(t);
	tp = dds_create_topic(pp, hav_topic_desc(t), name, q, NULL);
	dds_delete_qos(q);
	return tp;
}
