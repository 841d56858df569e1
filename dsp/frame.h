// SPDX-License-Identifier: MIT
// The frame every stage consumes: six channels, handle x,y,z then drill body x,y,z, in m/s^2.
#ifndef HAV_FRAME_H
#define HAV_FRAME_H

/** Channel slots of a frame, in this order: handle x,y,z then drill body x,y,z. */
enum hav_channel {
	HAV_CH_X = 0, HAV_CH_Y, HAV_CH_Z, HAV_CH_BODY_X, HAV_CH_BODY_Y, HAV_CH_BODY_Z,
	HAV_CH_COUNT
};
/** Mask of the three handle channels. */
#define HAV_MASK_HANDLE 0x07u
/** Mask of the three body channels. */
#define HAV_MASK_BODY   0x38u

#endif
