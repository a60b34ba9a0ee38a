/* png: a scalar map as a PNG picture (log colour scale), written without a library: stored
 * (uncompressed) deflate blocks, CRC-32 and Adler-32 computed here. The remesh operation's
 * importance map goes out through it (CLI --importance-png). */
#ifndef MESHD_PNG_H
#define MESHD_PNG_H

#include <stddef.h>

#include "run.h"

/* Encode a map (w x h doubles, row 0 at the bottom, >= 0) as a PNG in a log colour scale
 * (black outside, i.e. where the value is 0), uncompressed deflate blocks. *png receives a
 * new buffer (meshd_malloc) of *size bytes. MESHD_E_NOMEM on failure. */
meshd_status meshd_png_map(const double *map, unsigned w, unsigned h, unsigned char **png,
                           size_t *size, meshd_run *run) __attribute__((warn_unused_result));

#endif
