#include "stats.h"

#include <string.h>

#include "alloc.h"

meshd_stats *meshd_stats_create(meshd_run *run)
{
    meshd_stats *s = meshd_calloc(1, sizeof *s);
    if (!s) meshd_fail(run, MESHD_E_NOMEM, "out of memory for stats");
    return s;
}

void meshd_stats_free(meshd_stats *s)
{
    if (!s) return;
    for (size_t i = 0; i < s->count; i++) {
        meshd_free(s->items[i].key);
        meshd_free(s->items[i].text);
    }
    meshd_free(s->items);
    meshd_free(s);
}

static char *dup_str(const char *t)
{
    size_t n = strlen(t) + 1;
    char *c = meshd_malloc(n);
    if (c) memcpy(c, t, n);
    return c;
}

/* The entry for key, created (with no value) when missing; NULL on allocation failure. */
static meshd_stat *slot(meshd_stats *s, const char *key)
{
    for (size_t i = 0; i < s->count; i++)
        if (strcmp(s->items[i].key, key) == 0) return &s->items[i];
    if (s->count == s->cap) {
        size_t cap = s->cap ? 2 * s->cap : 16;
        meshd_stat *items = meshd_realloc(s->items, cap * sizeof *items);
        if (!items) return NULL;
        s->items = items;
        s->cap = cap;
    }
    char *k = dup_str(key);
    if (!k) return NULL;
    s->items[s->count] = (meshd_stat){.key = k};
    return &s->items[s->count++];
}

meshd_status meshd_stats_set_num(meshd_stats *s, const char *key, double value)
{
    if (!s) return MESHD_OK;
    meshd_stat *e = slot(s, key);
    if (!e) {
        s->failed = true;
        return MESHD_E_NOMEM;
    }
    meshd_free(e->text);
    e->text = NULL;
    e->number = value;
    return MESHD_OK;
}

meshd_status meshd_stats_set_str(meshd_stats *s, const char *key, const char *text)
{
    if (!s) return MESHD_OK;
    char *t = dup_str(text);
    meshd_stat *e = t ? slot(s, key) : NULL;
    if (!e) {
        meshd_free(t);
        s->failed = true;
        return MESHD_E_NOMEM;
    }
    meshd_free(e->text);
    e->text = t;
    e->number = 0;
    return MESHD_OK;
}

const meshd_stat *meshd_stats_get(const meshd_stats *s, const char *key)
{
    for (size_t i = 0; i < s->count; i++)
        if (strcmp(s->items[i].key, key) == 0) return &s->items[i];
    return NULL;
}

meshd_status meshd_stats_status(const meshd_stats *s, meshd_run *run)
{
    if (s && s->failed) return meshd_fail(run, MESHD_E_NOMEM, "out of memory for stats");
    return MESHD_OK;
}
