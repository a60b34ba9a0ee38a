#include "problems.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "problems_json.h" /* generated from proto/problems.json: problems_json[] */

static struct problem *table;
static size_t count;
static char prefix[64];
static cJSON *doc;

int problems_init(void)
{
    if (table) return 0;
    doc = cJSON_Parse(problems_json);
    if (!doc) return -1;
    const cJSON *pre = cJSON_GetObjectItemCaseSensitive(doc, "type_prefix");
    const cJSON *list = cJSON_GetObjectItemCaseSensitive(doc, "problems");
    if (!cJSON_IsString(pre) || !cJSON_IsArray(list)) return -1;
    snprintf(prefix, sizeof prefix, "%s", pre->valuestring);
    count = (size_t)cJSON_GetArraySize(list);
    table = calloc(count, sizeof *table);
    if (!table) return -1;
    size_t i = 0;
    const cJSON *p;
    cJSON_ArrayForEach(p, list) {
        const cJSON *slug = cJSON_GetObjectItemCaseSensitive(p, "slug");
        const cJSON *title = cJSON_GetObjectItemCaseSensitive(p, "title");
        const cJSON *status = cJSON_GetObjectItemCaseSensitive(p, "status");
        if (!cJSON_IsString(slug) || !cJSON_IsString(title) || !cJSON_IsNumber(status)) return -1;
        table[i++] = (struct problem){slug->valuestring, title->valuestring, (unsigned)status->valueint};
    }
    return problems_get("internal") && strcmp(problems_get("internal")->slug, "internal") == 0 ? 0 : -1;
}

void problems_free(void)
{
    free(table);
    table = NULL;
    cJSON_Delete(doc);
    doc = NULL;
}

const struct problem *problems_get(const char *slug)
{
    const struct problem *internal = NULL;
    for (size_t i = 0; i < count; i++) {
        if (strcmp(table[i].slug, slug) == 0) return &table[i];
        if (strcmp(table[i].slug, "internal") == 0) internal = &table[i];
    }
    return internal;
}

void problems_type(const struct problem *p, char *buf, size_t n)
{
    snprintf(buf, n, "%s%s", prefix, p->slug);
}

const char *problems_for_status(meshd_status st)
{
    switch (st) {
    case MESHD_E_PARAM: return "invalid-parameter";
    case MESHD_E_INPUT: return "invalid-mesh";
    case MESHD_E_LIMIT: return "mesh-too-large";
    case MESHD_E_TOPOLOGY:
    case MESHD_E_SOLVER: return "unprocessable-mesh";
    case MESHD_E_NOMEM: return "out-of-memory";
    case MESHD_E_CANCELED: return "job-canceled";
    case MESHD_E_TIMEOUT: return "job-timeout";
    default: return "internal";
    }
}
