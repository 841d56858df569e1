// SPDX-License-Identifier: MIT
// Visibility of libhavtune's public functions (the library is built -fvisibility=hidden).
#ifndef HAVTUNE_API_H
#define HAVTUNE_API_H

/** Marks a function of libhavtune's public API; everything else in the library is hidden. */
#if defined(__GNUC__)
#define HAV_API __attribute__((visibility("default")))
#else
#define HAV_API
#endif

#endif
