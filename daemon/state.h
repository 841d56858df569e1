// SPDX-License-Identifier: MIT
// Writer of the latest-state block (havtune/state_abi.h); publisher thread only.
#ifndef HAV_STATE_H
#define HAV_STATE_H

#include <stddef.h>

#include "havtune/state_abi.h"

typedef struct hav_state hav_state;

/**
 * Create $dir/state.shm (replacing an old one) and map it.
 * @param dir  runtime directory
 * @return the writer, or NULL with errno and err set
 */
hav_state *hav_state_open(const char *dir, char *err, size_t errlen);

/** The mapping (tests). */
const hav_state_shm *hav_state_map(const hav_state *s);

/**
 * Publish a device's values (claims an entry for a new device).
 * @return 0, -ENOSPC (all HAV_STATE_DEVICES entries taken), -EINVAL
 */
int hav_state_update(hav_state *s, const hav_state_values *v);

/** Unmap and remove the file (NULL-safe). */
void hav_state_close(hav_state *s);

#endif
