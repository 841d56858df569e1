// SPDX-License-Identifier: MIT
// havd publisher thread: results -> DDS topics and the dose journal; DDS commands -> engine.
#ifndef HAV_PUBLISH_H
#define HAV_PUBLISH_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

#include "config.h"
#include "engine.h"
#include "journal.h"

/** What the main thread tells the publisher for the status topic (under lock). */
typedef struct hav_status_in {
	pthread_mutex_t lock;
	unsigned producers;       /**< attached now */
	uint64_t drops;           /**< producers' dropped frames (current + detached) */
	uint64_t rejected;        /**< refused hellos + protocol violations */
	char source[32];          /**< "stream", "sim:builtin", "stream+sim:builtin" */
	char devices[256];        /**< comma-separated */
	hav_config cfg;           /**< reloadable settings as now in force */
	int changed;              /**< source, producers or devices changed: publish now */
} hav_status_in;

/** The status's state_alerts bit of a tuner state that cannot be saved (the journal's are
 * enum hav_journal_alert). */
#define HAV_STATUS_ALERT_TUNER (1u << 4)

typedef struct hav_publisher hav_publisher;

/**
 * Create the DDS participant, topics, writers and the command reader.
 * @param e    engine whose results are published
 * @param j    journal the dose goes to
 * @param in   status inputs (owned by the caller, outlives the publisher)
 * @param c    settings (domain, topic prefix, device id, initial mode/pressure, ...)
 * @param err  one-line reason on failure
 * @return publisher or NULL
 */
hav_publisher *hav_publisher_create(hav_engine *e, hav_journal *j, hav_status_in *in,
				    const hav_config *c, char *err, size_t errlen);

/**
 * The command range of the devices' actuators: every set-point published (a tuner's, a manual
 * or the configured pressure) is clamped into it. Call before hav_publisher_start; until then
 * both are hav_actuator_params_default's.
 * @param sim       0: stream devices ([absorber] plant's actuator), 1: the simulation's
 * @param p_min_pa  lowest command, Pa, >= 0
 * @param p_max_pa  highest command, Pa, finite, > p_min_pa
 * @return 0 or -EINVAL
 */
int hav_publisher_set_limits(hav_publisher *p, int sim, double p_min_pa, double p_max_pa);

/** Start the publisher thread. 0 or -errno. */
int hav_publisher_start(hav_publisher *p);

/** 1 once the thread has published its first status (DDS is up). */
int hav_publisher_ready(hav_publisher *p);

/**
 * Stop the thread after it has drained every result, write the journal, join.
 */
void hav_publisher_stop(hav_publisher *p);

/** Delete the DDS entities and free (NULL-safe). */
void hav_publisher_destroy(hav_publisher *p);

/**
 * A device's newest learned tuner state handed to the store thread and not yet in its file
 * (hav_store_tuner_peek): 0 with the blob, -ENOENT when the file is the newest.
 */
int hav_publisher_tuner_state(hav_publisher *p, const char *device_id, void *blob, size_t cap,
			      size_t *len);

/** Results taken from the engine so far (to wait for a slot's last results). */
uint64_t hav_publisher_consumed(const hav_publisher *p);

#endif
