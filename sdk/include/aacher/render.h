/* AACHER render extension "aacher.render/1": an env draws its current state as an RGB picture.
 *
 * An env that can be watched returns an aacher_render table from get_extension(AACHER_RENDER_EXTENSION);
 * one that cannot returns NULL, and `aacher render` says so. Drawing is offscreen: no window, no display, no GPU.
 */
#ifndef AACHER_RENDER_H
#define AACHER_RENDER_H

#include "aacher/env.h"

#ifdef __cplusplus
extern "C" {
#endif

#define AACHER_RENDER_EXTENSION "aacher.render/1"

/* The largest width and height a render call must accept. */
#define AACHER_RENDER_MAX_SIZE 4096

/* The table an env returns for AACHER_RENDER_EXTENSION. Valid for the instance's lifetime. */
typedef struct aacher_render {
  /* [thread-safe] Simulated seconds between two steps (e.g. 0.04), so one frame per step plays in real time; 0
   * if unknown. */
  double step_seconds;
  /* [instance] Draws the state after the last reset or step from the env's fixed camera into `rgb`: width x
   * height pixels of 3 bytes (red, green, blue), row by row from the top-left, so width * height * 3 bytes.
   * Every size from 1 x 1 to AACHER_RENDER_MAX_SIZE on each side is accepted; another is
   * AACHER_INVALID_ARGUMENT. The same state gives the same picture, byte for byte. Before the first reset it
   * fails (last_error says why). */
  aacher_status (*render)(const aacher_env *self, uint32_t width, uint32_t height, uint8_t *rgb);
} aacher_render;

#ifdef __cplusplus
}
#endif

#endif /* AACHER_RENDER_H */
