#include "cache.h"

#include <pthread.h>
#include <stdbool.h>
#include <string.h>

#include "alloc.h"

/* A doubly linked list, most recently used first: a handful of large entries, so a lookup
 * by walking it costs nothing next to what an entry saves. */
typedef struct entry {
    struct entry *prev, *next;
    char *key;
    void *obj;
    size_t bytes;
    void (*free_fn)(void *);
} entry;

struct meshd_cache {
    pthread_mutex_t lock;
    entry *head, *tail;
    meshd_cache_stats st;
};

meshd_cache *meshd_cache_create(size_t budget)
{
    meshd_cache *c = meshd_calloc(1, sizeof *c);
    if (!c) return NULL;
    pthread_mutex_init(&c->lock, NULL);
    c->st.budget = budget;
    return c;
}

static void unlink_entry(meshd_cache *c, entry *e)
{
    if (e->prev) e->prev->next = e->next; else c->head = e->next;
    if (e->next) e->next->prev = e->prev; else c->tail = e->prev;
    e->prev = e->next = NULL;
    c->st.entries--;
    c->st.bytes -= e->bytes;
}

static void entry_free(entry *e)
{
    if (e->free_fn) e->free_fn(e->obj);
    meshd_free(e->key);
    meshd_free(e);
}

void meshd_cache_free(meshd_cache *c)
{
    if (!c) return;
    for (entry *e = c->head, *next; e; e = next) {
        next = e->next;
        entry_free(e);
    }
    pthread_mutex_destroy(&c->lock);
    meshd_free(c);
}

static entry *find(meshd_cache *c, const char *key)
{
    for (entry *e = c->head; e; e = e->next)
        if (strcmp(e->key, key) == 0) return e;
    return NULL;
}

void *meshd_cache_take(meshd_cache *c, const char *key)
{
    if (!c || !key) return NULL;
    pthread_mutex_lock(&c->lock);
    entry *e = find(c, key);
    if (e) {
        unlink_entry(c, e);
        c->st.hits++;
    } else {
        c->st.misses++;
    }
    pthread_mutex_unlock(&c->lock);
    if (!e) return NULL;
    void *obj = e->obj;
    e->free_fn = NULL;
    entry_free(e);
    return obj;
}

void meshd_cache_put(meshd_cache *c, const char *key, void *obj, size_t bytes,
                     void (*free_fn)(void *))
{
    if (!obj) return;
    entry *e = c && key && bytes <= c->st.budget ? meshd_calloc(1, sizeof *e) : NULL;
    size_t n = key ? strlen(key) + 1 : 0;
    if (e && !(e->key = meshd_malloc(n))) {
        meshd_free(e);
        e = NULL;
    }
    if (!e) {
        if (free_fn) free_fn(obj);
        return;
    }
    memcpy(e->key, key, n);
    e->obj = obj, e->bytes = bytes, e->free_fn = free_fn;
    entry *evicted = NULL;
    pthread_mutex_lock(&c->lock);
    entry *old = find(c, key);
    if (old) {
        unlink_entry(c, old);
        old->next = evicted, evicted = old;
    }
    while (c->tail && c->st.bytes + bytes > c->st.budget) {
        entry *t = c->tail;
        unlink_entry(c, t);
        t->next = evicted, evicted = t;
        c->st.evictions++;
    }
    e->next = c->head;
    if (c->head) c->head->prev = e; else c->tail = e;
    c->head = e;
    c->st.entries++;
    c->st.bytes += bytes;
    pthread_mutex_unlock(&c->lock);
    /* freed outside the lock: a factor's free takes a while */
    while (evicted) {
        entry *next = evicted->next;
        entry_free(evicted);
        evicted = next;
    }
}

void meshd_cache_drop_prefix(meshd_cache *c, const char *prefix)
{
    if (!c || !prefix) return;
    size_t n = strlen(prefix);
    entry *dropped = NULL;
    pthread_mutex_lock(&c->lock);
    for (entry *e = c->head, *next; e; e = next) {
        next = e->next;
        if (strncmp(e->key, prefix, n) == 0) {
            unlink_entry(c, e);
            e->next = dropped, dropped = e;
        }
    }
    pthread_mutex_unlock(&c->lock);
    while (dropped) {
        entry *next = dropped->next;
        entry_free(dropped);
        dropped = next;
    }
}

meshd_cache_stats meshd_cache_get_stats(meshd_cache *c)
{
    meshd_cache_stats s = {0};
    if (!c) return s;
    pthread_mutex_lock(&c->lock);
    s = c->st;
    pthread_mutex_unlock(&c->lock);
    return s;
}
