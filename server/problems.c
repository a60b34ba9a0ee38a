#include "problems.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "problems_json.h" /* generated from proto/problems.json: problems_json[] */

static const char *const slugs[PROBLEM_COUNT] = PROBLEM_SLUGS;
static struct problem table[PROBLEM_COUNT];
static bool loaded;
static char prefix[64];
static cJSON *doc;

int problems_init(void)
{
    if (loaded) return 0;
    doc = cJSON_Parse(problems_json);
    if (!doc) return -1;
    const cJSON *pre = cJSON_GetObjectItemCaseSensitive(doc, "type_prefix");
    const cJSON *list = cJSON_GetObjectItemCaseSensitive(doc, "problems");
    if (!cJSON_IsString(pre) || !cJSON_IsArray(list) || cJSON_GetArraySize(list) != PROBLEM_COUNT)
        goto fail;
    snprintf(prefix, sizeof prefix, "%s", pre->valuestring);
    size_t i = 0;
    const cJSON *p;
    cJSON_ArrayForEach(p, list) {
        const cJSON *slug = cJSON_GetObjectItemCaseSensitive(p, "slug");
        const cJSON *title = cJSON_GetObjectItemCaseSensitive(p, "title");
        const cJSON *status = cJSON_GetObjectItemCaseSensitive(p, "status");
        /* the enum was generated from the same list, in its order */
        if (!cJSON_IsString(slug) || !cJSON_IsString(title) || !cJSON_IsNumber(status) ||
            strcmp(slug->valuestring, slugs[i]) != 0)
            goto fail;
        table[i++] = (struct problem){slug->valuestring, title->valuestring, (unsigned)status->valueint};
    }
    loaded = true;
    return 0;
fail:
    problems_free();
    return -1;
}

void problems_free(void)
{
    memset(table, 0, sizeof table);
    loaded = false;
    cJSON_Delete(doc);
    doc = NULL;
}

const struct problem *problems_get(enum problem_type t)
{
    return &table[(unsigned)t < PROBLEM_COUNT ? t : PROBLEM_INTERNAL];
}

enum problem_type problems_find(const char *slug)
{
    for (int t = 0; slug && t < PROBLEM_COUNT; t++)
        if (strcmp(slugs[t], slug) == 0) return (enum problem_type)t;
    return PROBLEM_INTERNAL;
}

void problems_type(const struct problem *p, char *buf, size_t n)
{
    snprintf(buf, n, "%s%s", prefix, p->slug);
}

enum problem_type problems_for_status(meshd_status st)
{
    switch (st) {
    case MESHD_E_PARAM: return PROBLEM_INVALID_PARAMETER;
    case MESHD_E_INPUT: return PROBLEM_INVALID_MESH;
    case MESHD_E_LIMIT: return PROBLEM_MESH_TOO_LARGE;
    case MESHD_E_TOPOLOGY:
    case MESHD_E_SOLVER: return PROBLEM_UNPROCESSABLE_MESH;
    case MESHD_E_NOMEM: return PROBLEM_OUT_OF_MEMORY;
    case MESHD_E_CANCELED: return PROBLEM_JOB_CANCELED;
    case MESHD_E_TIMEOUT: return PROBLEM_JOB_TIMEOUT;
    case MESHD_E_IO: return PROBLEM_INSUFFICIENT_STORAGE; /* the daemon writes only its data dir */
    default: return PROBLEM_INTERNAL;
    }
}

cJSON *problems_object(enum problem_type t, const char *detail, const char *param, long line,
                       const char *instance)
{
    const struct problem *p = problems_get(t);
    char type[128];
    problems_type(p, type, sizeof type);
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddStringToObject(o, "type", type);
    cJSON_AddStringToObject(o, "title", p->title);
    cJSON_AddNumberToObject(o, "status", p->status);
    cJSON_AddStringToObject(o, "detail", detail && detail[0] ? detail : p->title);
    if (instance) cJSON_AddStringToObject(o, "instance", instance);
    if (param && param[0]) cJSON_AddStringToObject(o, "param", param);
    if (line > 0) cJSON_AddNumberToObject(o, "line", (double)line);
    return o;
}
