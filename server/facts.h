/* facts: the mesh facts of DESIGN.md §3 as a JSON object, shared by `meshd info` and the
 * HTTP API (which adds id, format and bytes). */
#ifndef MESHD_SERVER_FACTS_H
#define MESHD_SERVER_FACTS_H

#include <cjson/cJSON.h>

#include "mesh.h"
#include "topology.h"

/* A new cJSON object with the facts of m (t computed from m); NULL when out of memory. */
cJSON *facts_json(const meshd_mesh *m, const meshd_topology *t)
    __attribute__((warn_unused_result));

#endif
