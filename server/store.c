#include "store.h"

#include <dirent.h>
#include <malloc.h>
#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cache.h"
#include "alloc.h"
#include "config.h"
#include "db.h"
#include "io/draco.h"
#include "facts.h"
#include "files.h"
#include "log.h"
#include "topology.h"

#define BUCKETS 4096

struct store {
    pthread_mutex_t lock;
    struct stored *bucket[BUCKETS];
    size_t count, memory;
    size_t budget;             /* --max-stored-mb in bytes */
    size_t trimmed_at;         /* memory at the last malloc_trim (or its peak since) */
    double ttl;
    char dir[1100];            /* DIR/meshes, "" for memory only */
    struct db *db;             /* the cluster's meshes table (NULL: single mode) */
    meshd_cache *factors;      /* work kept per mesh, keys "ID|..." */
};

void store_new_id(char id[33])
{
    unsigned char r[16];
    size_t got = 0;
    while (got < sizeof r) {
        ssize_t n = getrandom(r + got, sizeof r - got, 0);
        if (n > 0) got += (size_t)n;
    }
    for (int i = 0; i < 16; i++) snprintf(id + 2 * i, 3, "%02x", r[i]);
}

bool store_is_id(const char *s, size_t n)
{
    if (n != 32) return false;
    for (size_t i = 0; i < n; i++)
        if (!((s[i] >= '0' && s[i] <= '9') || (s[i] >= 'a' && s[i] <= 'f'))) return false;
    return true;
}

static size_t hash(const char *id)
{
    return (size_t)strtoul((char[9]){id[0], id[1], id[2], id[3], id[4], id[5], id[6], id[7], 0},
                           NULL, 16) % BUCKETS;
}

static size_t mesh_memory(const meshd_mesh *m)
{
    size_t b = m->vertex_count * 24 + m->face_count * 12 + m->texcoord_count * 16;
    if (m->face_texcoords) b += m->face_count * 12;
    for (size_t i = 0; i < m->vertex_fields.count; i++)
        b += m->vertex_count * m->vertex_fields.items[i].dims * 8;
    for (size_t i = 0; i < m->face_fields.count; i++)
        b += m->face_count * m->face_fields.items[i].dims * 8;
    return b;
}

/* ---- the on-disk form: lossless, little-endian as in memory ---- */

static const char magic[8] = {'M', 'E', 'S', 'H', 'D', 1, 0, 0};

static int write_fields(FILE *f, const meshd_fields *fs, size_t elems)
{
    for (size_t i = 0; i < fs->count; i++) {
        uint32_t n = (uint32_t)strlen(fs->items[i].name), d = fs->items[i].dims;
        if (fwrite(&n, 4, 1, f) != 1 || fwrite(fs->items[i].name, 1, n, f) != n ||
            fwrite(&d, 4, 1, f) != 1 ||
            fwrite(fs->items[i].data, 8, elems * d, f) != elems * d)
            return -1;
    }
    return 0;
}

static int write_mesh_body(FILE *f, const void *arg)
{
    const meshd_mesh *m = arg;
    uint64_t h[8] = {m->vertex_count, m->face_count, m->texcoord_count, m->vertex_fields.count,
                     m->face_fields.count, m->unreferenced_vertices, m->polygons_triangulated,
                     m->dropped_faces};
    int bad = fwrite(magic, 8, 1, f) != 1 || fwrite(h, 8, 8, f) != 8 ||
              fwrite(m->positions, 8, 3 * m->vertex_count, f) != 3 * m->vertex_count ||
              fwrite(m->faces, 4, 3 * m->face_count, f) != 3 * m->face_count;
    if (!bad && m->texcoord_count)
        bad = fwrite(m->texcoords, 8, 2 * m->texcoord_count, f) != 2 * m->texcoord_count ||
              fwrite(m->face_texcoords, 4, 3 * m->face_count, f) != 3 * m->face_count;
    if (!bad) bad = write_fields(f, &m->vertex_fields, m->vertex_count) ||
                    write_fields(f, &m->face_fields, m->face_count);
    return bad ? -1 : 0;
}

static int read_fields(FILE *f, meshd_mesh *m, bool per_face, uint64_t count)
{
    size_t elems = per_face ? m->face_count : m->vertex_count;
    for (uint64_t i = 0; i < count; i++) {
        uint32_t n, d;
        char name[256];
        if (fread(&n, 4, 1, f) != 1 || n == 0 || n >= sizeof name || fread(name, 1, n, f) != n ||
            fread(&d, 4, 1, f) != 1 || d == 0 || d > 64)
            return -1;
        name[n] = 0;
        double *data = meshd_mesh_add_field(m, per_face, name, d, NULL);
        if (!data || fread(data, 8, elems * d, f) != elems * d) return -1;
    }
    return 0;
}

/* The mesh of the size bytes at f (closed here). */
static meshd_mesh *read_mesh(FILE *f, uint64_t size)
{
    char mg[8];
    uint64_t h[8];
    meshd_mesh *m = NULL;
    if (fread(mg, 8, 1, f) != 1 || memcmp(mg, magic, 8) || fread(h, 8, 8, f) != 1 * 8)
        goto bad;
    /* sizes must fit the file before anything is allocated */
    if (h[0] > size / 24 || h[1] > size / 12 || h[2] > size / 16 || h[3] > 1024 || h[4] > 1024)
        goto bad;
    if (!(m = meshd_mesh_create(h[0], h[1], NULL))) goto bad;
    m->unreferenced_vertices = h[5], m->polygons_triangulated = h[6], m->dropped_faces = h[7];
    if (fread(m->positions, 8, 3 * h[0], f) != 3 * h[0] || fread(m->faces, 4, 3 * h[1], f) != 3 * h[1])
        goto bad;
    if (h[2]) {
        m->texcoord_count = h[2];
        m->texcoords = meshd_malloc_array(h[2], 16);
        m->face_texcoords = meshd_malloc_array(h[1], 12);
        if (!m->texcoords || !m->face_texcoords || fread(m->texcoords, 8, 2 * h[2], f) != 2 * h[2] ||
            fread(m->face_texcoords, 4, 3 * h[1], f) != 3 * h[1])
            goto bad;
        for (size_t i = 0; i < 3 * h[1]; i++)
            if (m->face_texcoords[i] < 0 || (uint64_t)m->face_texcoords[i] >= h[2]) goto bad;
    }
    if (read_fields(f, m, false, h[3]) || read_fields(f, m, true, h[4])) goto bad;
    if (meshd_mesh_validate(m, NULL)) goto bad;
    fclose(f);
    return m;
bad:
    fclose(f);
    meshd_mesh_free(m);
    return NULL;
}

static meshd_mesh *read_mesh_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    struct stat sb;
    if (!f || fstat(fileno(f), &sb)) {
        if (f) fclose(f);
        return NULL;
    }
    return read_mesh(f, (uint64_t)sb.st_size);
}

static void path_of(const struct store *s, const char *id, const char *ext, char *buf, size_t n)
{
    snprintf(buf, n, "%s/%s%s", s->dir, id, ext);
}

static cJSON *meta_json(const struct stored *e)
{
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "id", e->id);
    cJSON_AddStringToObject(o, "format", meshd_format_name(e->format));
    cJSON_AddNumberToObject(o, "bytes", (double)e->bytes);
    cJSON_AddNumberToObject(o, "memory", (double)e->memory);
    cJSON_AddNumberToObject(o, "created", e->created);
    cJSON_AddNumberToObject(o, "expires", e->expires);
    cJSON_AddStringToObject(o, "source_job", e->source_job);
    cJSON_AddItemToObject(o, "facts", cJSON_Duplicate(e->facts, 1));
    return o;
}

static int write_meta(const struct store *s, const struct stored *e)
{
    char path[1200];
    path_of(s, e->id, ".json", path, sizeof path);
    cJSON *o = meta_json(e);
    int r = o ? files_write_json(path, o) : (errno = ENOMEM, -1);
    int err = errno;
    cJSON_Delete(o);
    errno = err;
    return r;
}

static void remove_files(const struct store *s, const char *id)
{
    char path[1200];
    path_of(s, id, ".json", path, sizeof path);
    unlink(path);
    path_of(s, id, ".mesh", path, sizeof path);
    unlink(path);
}

/* ---- the table ---- */

static void entry_free(struct stored *e)
{
    meshd_mesh_free(e->mesh);
    cJSON_Delete(e->facts);
    free(e);
}

static void insert(struct store *s, struct stored *e)
{
    size_t b = hash(e->id);
    e->next = s->bucket[b];
    s->bucket[b] = e;
    s->count++;
    s->memory += e->mesh ? e->memory : 0;
    if (s->memory > s->trimmed_at) s->trimmed_at = s->memory;
}

static struct stored *find(struct store *s, const char *id)
{
    for (struct stored *e = s->bucket[hash(id)]; e; e = e->next)
        if (strcmp(e->id, id) == 0 && !e->deleted) return e;
    return NULL;
}

/* Unlink e from its bucket (lock held). */
static void unlink_entry(struct store *s, struct stored *e)
{
    struct stored **p = &s->bucket[hash(e->id)];
    while (*p && *p != e) p = &(*p)->next;
    if (*p) *p = e->next;
    s->count--;
    s->memory -= e->mesh ? e->memory : 0;
}

/* An entry (no mesh yet) from its record, meta_json's object (taken over: deleted);
 * NULL when it is not one, or not the record of id. */
static struct stored *entry_from_meta(cJSON *o, const char *id)
{
    const cJSON *oid = cJSON_GetObjectItemCaseSensitive(o, "id");
    const cJSON *facts = cJSON_GetObjectItemCaseSensitive(o, "facts");
    struct stored *e = calloc(1, sizeof *e);
    if (!e || !cJSON_IsString(oid) || !store_is_id(oid->valuestring, strlen(oid->valuestring)) ||
        strncmp(oid->valuestring, id, 32) != 0 || !cJSON_IsObject(facts)) {
        free(e);
        cJSON_Delete(o);
        return NULL;
    }
    snprintf(e->id, sizeof e->id, "%s", oid->valuestring);
    e->format = meshd_format_from_name(cJSON_GetStringValue(cJSON_GetObjectItem(o, "format")));
    e->bytes = (size_t)cJSON_GetNumberValue(cJSON_GetObjectItem(o, "bytes"));
    e->memory = (size_t)cJSON_GetNumberValue(cJSON_GetObjectItem(o, "memory"));
    e->created = cJSON_GetNumberValue(cJSON_GetObjectItem(o, "created"));
    e->expires = cJSON_GetNumberValue(cJSON_GetObjectItem(o, "expires"));
    const char *src = cJSON_GetStringValue(cJSON_GetObjectItem(o, "source_job"));
    snprintf(e->source_job, sizeof e->source_job, "%s", src ? src : "");
    e->facts = cJSON_DetachItemFromObject(o, "facts");
    cJSON_Delete(o);
    return e;
}

static void load_dir(struct store *s)
{
    DIR *d = opendir(s->dir);
    if (!d) return;
    struct dirent *de;
    size_t loaded = 0;
    while ((de = readdir(d))) {
        size_t n = strlen(de->d_name);
        if (n != 37 || strcmp(de->d_name + 32, ".json") != 0) continue;
        char path[1200];
        snprintf(path, sizeof path, "%s/%s", s->dir, de->d_name);
        char *text = files_read(path);
        cJSON *o = text ? cJSON_Parse(text) : NULL;
        free(text);
        struct stored *e = o ? entry_from_meta(o, de->d_name) : NULL;
        if (!e) continue;
        /* a record without its mesh file is not a mesh: not loaded, not counted */
        char mesh_path[1200];
        struct stat sb;
        path_of(s, e->id, ".mesh", mesh_path, sizeof mesh_path);
        if (stat(mesh_path, &sb) || !S_ISREG(sb.st_mode) || sb.st_size == 0) {
            log_event("warn", "store record without its mesh", "id=%s path=%s", e->id, mesh_path);
            entry_free(e);
            continue;
        }
        insert(s, e);
        loaded++;
    }
    closedir(d);
    if (loaded) log_event("info", "store loaded", "meshes=%zu dir=%s", loaded, s->dir);
}

struct store *store_create(const struct config *cfg, struct db *db)
{
    struct store *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    pthread_mutex_init(&s->lock, NULL);
    s->ttl = cfg->result_ttl;
    s->budget = (size_t)cfg->max_stored_mb << 20;
    if (!(s->factors = meshd_cache_create((size_t)cfg->factor_cache_mb << 20))) {
        free(s);
        return NULL;
    }
    s->db = db;
    if (cfg->data_dir[0]) {
        snprintf(s->dir, sizeof s->dir, "%s/meshes", cfg->data_dir);
        mkdir(cfg->data_dir, 0700);
        if (mkdir(s->dir, 0700) && errno != EEXIST) {
            log_event("error", "data dir", "dir=%s detail=\"%s\"", s->dir, strerror(errno));
            meshd_cache_free(s->factors);
            free(s);
            return NULL;
        }
        /* in the cluster the database is the index of the shared directory */
        if (!db) load_dir(s);
    }
    return s;
}

void store_free(struct store *s)
{
    if (!s) return;
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct stored *e = s->bucket[b], *next; e; e = next) {
            next = e->next;
            entry_free(e);
        }
    meshd_cache_free(s->factors);
    pthread_mutex_destroy(&s->lock);
    free(s);
}

/* {"position": 0, ..., "vertex_id": N}: the Draco unique id of each attribute a format=drc
 * answer carries (engine/io/draco.h), for decoders that fetch attributes by id. */
static void add_draco_attributes(cJSON *facts, const meshd_mesh *mesh)
{
    cJSON *o = cJSON_AddObjectToObject(facts, "draco_attributes");
    size_t n = meshd_draco_layout(mesh, NULL, 0);
    meshd_draco_attribute *a = o && n ? calloc(n, sizeof *a) : NULL;
    if (a) n = meshd_draco_layout(mesh, a, n);
    for (size_t i = 0; a && i < n; i++) cJSON_AddNumberToObject(o, a[i].name, a[i].id);
    free(a);
}

/* ---- the cluster's meshes table (--database) ----
 * Every replica's uploads and results are rows of meshd_meshes: the record (meta_json)
 * and the mesh's lossless form (body), or, with a shared --data-dir, the record alone
 * beside the files. The table is the truth; what a replica holds in memory is a cache of
 * it, checked against the row on each use (a mesh deleted or expired through another
 * replica is gone here too). */

static void evict_cold(struct store *s, meshd_mesh **out, size_t cap, size_t *n);
static void free_evicted(meshd_mesh **m, size_t n);
static bool drop(struct store *s, struct stored *e, bool files);

/* PostgreSQL's bytea values end at 1 GB */
#define DB_BODY_MAX ((size_t)1 << 30)

static int db_put(struct store *s, const struct stored *e, meshd_run *run)
{
    cJSON *o = meta_json(e);
    char *meta = o ? cJSON_PrintUnformatted(o) : NULL;
    cJSON_Delete(o);
    char *body = NULL;
    size_t len = 0;
    int bad = !meta;
    if (!bad && !s->dir[0]) {
        FILE *f = open_memstream(&body, &len);
        bad = !f || write_mesh_body(f, e->mesh);
        if (f && fclose(f)) bad = 1;
    }
    if (bad) {
        free(meta);
        free(body);
        return meshd_fail(run, MESHD_E_NOMEM, "out of memory for the mesh's database record"), -1;
    }
    if (len > DB_BODY_MAX) {
        free(meta);
        free(body);
        return meshd_fail(run, MESHD_E_LIMIT, "the mesh takes %.0f MiB, over the database's 1 GiB "
                          "limit on one value: keep meshes in a shared --data-dir instead",
                          len / 1048576.0), -1;
    }
    char expires[32];
    snprintf(expires, sizeof expires, "%.6f", e->expires);
    const char *v[] = {e->id, meta, body, expires};
    const int lens[] = {0, 0, body ? (int)len : 0, 0};
    long k = db_command(s->db, "store mesh",
                        "INSERT INTO meshd_meshes (id, meta, body, expires) VALUES ($1, $2, $3, $4)", 4, v, lens);
    int err = errno; /* EAGAIN: the database was away, not the mesh's failure */
    free(meta);
    free(body);
    if (k < 0) {
        meshd_fail(run, MESHD_E_IO, "the database cannot store the mesh (%s)",
                   err == EAGAIN ? "it is unreachable" : "the statement failed");
        errno = err;
        return -1;
    }
    return 0;
}

/* Whether id's row is live (1), gone (0), or the database unreachable (-1); use pushes its
 * expiry back as a job's use does. */
static int db_live(struct store *s, const char *id, bool use, double now)
{
    char t_now[32], t_until[32];
    snprintf(t_now, sizeof t_now, "%.6f", now);
    snprintf(t_until, sizeof t_until, "%.6f", now + s->ttl);
    const char *v[] = {id, t_now, t_until};
    long k = use ? db_command(s->db, "use mesh",
                              "UPDATE meshd_meshes SET expires = greatest(expires, $3::float8) "
                              "WHERE id = $1 AND expires >= $2::float8", 3, v, NULL)
                 : db_command(s->db, "find mesh",
                              "SELECT 1 FROM meshd_meshes WHERE id = $1 AND expires >= $2::float8", 2, v, NULL);
    return k < 0 ? -1 : k > 0;
}

/* The entry of id read from its row, its mesh loaded (refs 0); NULL when gone or unreadable. */
static struct stored *db_fetch(struct store *s, const char *id, double now)
{
    char t_now[32];
    snprintf(t_now, sizeof t_now, "%.6f", now);
    const char *v[] = {id, t_now};
    PGresult *r = db_exec(s->db, "read mesh",
                          "SELECT meta, body FROM meshd_meshes WHERE id = $1 AND expires >= $2::float8",
                          2, v, NULL, true);
    if (!r || PQntuples(r) != 1) {
        PQclear(r);
        return NULL;
    }
    cJSON *o = cJSON_ParseWithLength(PQgetvalue(r, 0, 0), (size_t)PQgetlength(r, 0, 0));
    struct stored *e = o ? entry_from_meta(o, id) : NULL;
    if (e && PQgetisnull(r, 0, 1) && !s->dir[0]) { /* a replica started without the shared dir */
        log_event("error", "store read", "id=%s (its body is in the cluster's shared directory, and this "
                  "replica has no --data-dir: start every replica with the same one)", id);
    } else if (e && PQgetisnull(r, 0, 1)) { /* in the shared directory */
        char path[1200];
        path_of(s, id, ".mesh", path, sizeof path);
        e->mesh = read_mesh_file(path);
    } else if (e) {
        FILE *f = fmemopen(PQgetvalue(r, 0, 1), (size_t)PQgetlength(r, 0, 1), "rb");
        e->mesh = f ? read_mesh(f, (uint64_t)PQgetlength(r, 0, 1)) : NULL;
    }
    PQclear(r);
    if (e && !e->mesh) {
        log_event("error", "store read", "id=%s (its database row does not read as a mesh)", id);
        entry_free(e);
        return NULL;
    }
    return e;
}

static struct stored *db_get(struct store *s, const char *id, bool use)
{
    double now = log_wall_now();
    int live = db_live(s, id, use, now);
    struct stored *dead = NULL;
    pthread_mutex_lock(&s->lock);
    struct stored *e = find(s, id);
    /* deleted or expired through the table: the files go with whoever deleted the row */
    if (e && live == 0 && drop(s, e, false)) dead = e;
    if (live == 0) e = NULL;
    if (e && e->mesh) {
        e->refs++;
        e->used = meshd_now();
        if (use && e->expires < now + s->ttl) e->expires = now + s->ttl;
    }
    pthread_mutex_unlock(&s->lock);
    if (dead) entry_free(dead);
    errno = live < 0 ? EAGAIN : ENOENT;
    if (live == 0 || (e && e->mesh)) return e;
    if (live < 0) return NULL; /* unreachable, and not in memory here */
    struct stored *fresh = db_fetch(s, id, now);
    if (!fresh) {
        errno = db_up(s->db) ? ENOENT : EAGAIN;
        return NULL;
    }
    meshd_mesh *evicted[8];
    size_t nevicted = 0;
    pthread_mutex_lock(&s->lock);
    if ((e = find(s, id))) { /* held meanwhile (or only its record, evicted) */
        if (!e->mesh) {
            e->mesh = fresh->mesh;
            fresh->mesh = NULL;
            s->memory += e->memory;
        }
    } else {
        e = fresh;
        fresh = NULL;
        insert(s, e);
    }
    e->refs++;
    e->used = meshd_now();
    evict_cold(s, evicted, 8, &nevicted);
    pthread_mutex_unlock(&s->lock);
    if (fresh) entry_free(fresh);
    free_evicted(evicted, nevicted);
    return e;
}

/* Delete id's row (and, with a shared directory, its files): the rows deleted, or -1. */
static long db_delete(struct store *s, const char *id)
{
    const char *v[] = {id};
    long n = db_command(s->db, "delete mesh", "DELETE FROM meshd_meshes WHERE id = $1", 1, v, NULL);
    if (n > 0 && s->dir[0]) remove_files(s, id);
    return n;
}

/* Delete the rows past their expiry (any replica may; the first one does). */
static void db_expire(struct store *s, double now)
{
    char t_now[32];
    snprintf(t_now, sizeof t_now, "%.6f", now);
    const char *v[] = {t_now};
    PGresult *r = db_exec(s->db, "expire meshes", "DELETE FROM meshd_meshes WHERE expires < $1::float8 RETURNING id",
                          1, v, NULL, false);
    for (int i = 0; r && s->dir[0] && i < PQntuples(r); i++)
        if (store_is_id(PQgetvalue(r, i, 0), (size_t)PQgetlength(r, i, 0))) remove_files(s, PQgetvalue(r, i, 0));
    PQclear(r);
}

/* ---- memory: the budget, eviction to the data dir, giving memory back ---- */

/* Whether a mesh that leaves memory can be read back: from the data dir or the database. */
static bool backed(const struct store *s)
{
    return s->dir[0] || s->db;
}

/* With a data dir, meshes nobody uses leave memory, least recently used first, until the
 * store is within its budget (they are read back on use). Lock held; the meshes to free
 * are returned through *out (freed outside the lock). */
static void evict_cold(struct store *s, meshd_mesh **out, size_t cap, size_t *n)
{
    while (backed(s) && s->memory > s->budget && *n < cap) {
        struct stored *coldest = NULL;
        for (size_t b = 0; b < BUCKETS; b++)
            for (struct stored *e = s->bucket[b]; e; e = e->next)
                if (e->mesh && e->refs == 0 && (!coldest || e->used < coldest->used)) coldest = e;
        if (!coldest) break;
        out[(*n)++] = coldest->mesh;
        coldest->mesh = NULL;
        s->memory -= coldest->memory;
    }
}

/* glibc keeps freed memory in its arenas: after a large drop of what the store holds
 * (half of its peak since the last trim, and 16 MiB at least), or when it empties, give it
 * back to the system.
 * Lock held; returns whether to call malloc_trim (outside the lock). */
static bool should_trim(struct store *s)
{
    bool emptied = s->memory == 0 && s->trimmed_at > 0;
    if (!emptied && (s->trimmed_at - s->memory < (16u << 20) || s->memory > s->trimmed_at / 2))
        return false;
    s->trimmed_at = s->memory;
    return true;
}

static void free_evicted(meshd_mesh **m, size_t n)
{
    for (size_t i = 0; i < n; i++) meshd_mesh_free(m[i]);
}

struct stored *store_put(struct store *s, meshd_mesh *mesh, meshd_format format, size_t bytes,
                         const char *source_job, meshd_run *run)
{
    meshd_topology *t = NULL;
    cJSON *facts = meshd_topology_compute(mesh, &t, run) == MESHD_OK ? facts_json(mesh, t) : NULL;
    meshd_topology_free(t);
    cJSON *fields = facts ? cJSON_AddArrayToObject(facts, "fields") : NULL;
    for (size_t i = 0; fields && i < mesh->vertex_fields.count; i++)
        cJSON_AddItemToArray(fields, cJSON_CreateString(mesh->vertex_fields.items[i].name));
    if (fields) add_draco_attributes(facts, mesh);
    struct stored *e = facts ? calloc(1, sizeof *e) : NULL;
    if (!e) {
        if (t && !facts) meshd_fail(run, MESHD_E_NOMEM, "out of memory for the mesh facts");
        if (facts) meshd_fail(run, MESHD_E_NOMEM, "out of memory for the store");
        cJSON_Delete(facts);
        meshd_mesh_free(mesh);
        return NULL;
    }
    store_new_id(e->id);
    e->mesh = mesh;
    e->facts = facts;
    e->format = format;
    e->memory = mesh_memory(mesh);
    e->bytes = bytes ? bytes : e->memory; /* a result: its size in memory */
    e->created = log_wall_now();
    e->expires = e->created + s->ttl;
    snprintf(e->source_job, sizeof e->source_job, "%s", source_job ? source_job : "");
    e->refs = 1;
    /* with a data dir, stored means written: the mesh file, then its record (the record
     * is what a restart loads, so a mesh is there whole or not at all) */
    if (s->dir[0]) {
        char path[1200];
        path_of(s, e->id, ".mesh", path, sizeof path);
        if (files_write_atomic(path, write_mesh_body, mesh) || write_meta(s, e)) {
            int err = errno;
            log_event("error", "store write", "id=%s path=%s detail=\"%s\"", e->id, path,
                      strerror(err));
            meshd_fail(run, MESHD_E_IO, "the data directory cannot store the mesh: %s",
                       strerror(err));
            remove_files(s, e->id);
            entry_free(e);
            return NULL;
        }
    }
    if (s->db && db_put(s, e, run)) {
        int err = errno;
        if (s->dir[0]) remove_files(s, e->id);
        entry_free(e);
        errno = err;
        return NULL;
    }
    meshd_mesh *evicted[8];
    size_t nevicted = 0;
    pthread_mutex_lock(&s->lock);
    if (!backed(s) && s->memory + e->memory > s->budget) {
        size_t held = s->memory;
        pthread_mutex_unlock(&s->lock);
        meshd_fail(run, MESHD_E_IO,
                   "the store is full: %.1f MiB of meshes held, this one takes %.1f MiB, "
                   "--max-stored-mb is %zu (delete meshes or let them expire)",
                   held / 1048576.0, e->memory / 1048576.0, s->budget >> 20);
        entry_free(e);
        return NULL;
    }
    e->used = meshd_now();
    insert(s, e);
    evict_cold(s, evicted, 8, &nevicted);
    pthread_mutex_unlock(&s->lock);
    free_evicted(evicted, nevicted);
    return e;
}

struct stored *store_get(struct store *s, const char *id, bool use)
{
    if (s->db) return db_get(s, id, use);
    pthread_mutex_lock(&s->lock);
    struct stored *e = find(s, id);
    double now = log_wall_now();
    if (e && e->expires < now) e = NULL;
    if (e) {
        e->refs++;
        e->used = meshd_now();
        if (use && e->expires < now + s->ttl) e->expires = now + s->ttl;
    }
    pthread_mutex_unlock(&s->lock);
    if (!e || e->mesh || !s->dir[0]) return e;
    /* on disk only: load it (outside the lock; a concurrent load is resolved below) */
    char path[1200];
    path_of(s, id, ".mesh", path, sizeof path);
    meshd_mesh *m = read_mesh_file(path);
    pthread_mutex_lock(&s->lock);
    meshd_mesh *evicted[8];
    size_t nevicted = 0;
    if (!e->mesh && m && !e->deleted) { /* a deleted entry is no longer counted */
        e->mesh = m;
        s->memory += e->memory;
        m = NULL;
        evict_cold(s, evicted, 8, &nevicted);
    }
    bool ok = e->mesh != NULL;
    /* a record whose mesh file does not read is no mesh: it leaves the table (and the
     * counts), its files stay for whoever wants to look at them */
    if (!ok && !e->deleted) {
        unlink_entry(s, e);
        e->deleted = true;
    }
    pthread_mutex_unlock(&s->lock);
    meshd_mesh_free(m);
    free_evicted(evicted, nevicted);
    if (!ok) {
        log_event("error", "store read", "id=%s path=%s (dropped from the store)", id, path);
        store_release(s, e);
        return NULL;
    }
    return e;
}

void store_release(struct store *s, struct stored *e)
{
    if (!e) return;
    meshd_mesh *evicted[8];
    size_t nevicted = 0;
    pthread_mutex_lock(&s->lock);
    bool gone = --e->refs == 0 && e->deleted;
    if (!gone) evict_cold(s, evicted, 8, &nevicted);
    pthread_mutex_unlock(&s->lock);
    if (gone) entry_free(e);
    free_evicted(evicted, nevicted);
}

/* Remove e (lock held), and its files when files: freed now when unused, else when its last
 * user releases it. */
static bool drop(struct store *s, struct stored *e, bool files)
{
    unlink_entry(s, e);
    if (s->dir[0] && files) remove_files(s, e->id);
    char prefix[40];
    snprintf(prefix, sizeof prefix, "%s|", e->id);
    meshd_cache_drop_prefix(s->factors, prefix);
    e->deleted = true;
    return e->refs == 0;
}

int store_delete(struct store *s, const char *id)
{
    long gone = s->db ? db_delete(s, id) : 0;
    if (gone < 0) return -2;
    pthread_mutex_lock(&s->lock);
    struct stored *e = find(s, id);
    bool free_now = e && drop(s, e, true);
    bool trim = should_trim(s);
    pthread_mutex_unlock(&s->lock);
    if (free_now) entry_free(e);
    if (trim) malloc_trim(0);
    return e || gone > 0 ? 0 : -1;
}

void store_expire(struct store *s, double now)
{
    if (s->db) db_expire(s, now);
    struct stored *dead = NULL;
    pthread_mutex_lock(&s->lock);
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct stored *e = s->bucket[b], *next; e; e = next) {
            next = e->next;
            /* in the cluster a local copy's expiry may be behind the table's: the copy
             * goes, the files stay until the table's row expires */
            if (e->expires < now && e->refs == 0 && drop(s, e, !s->db)) {
                e->next = dead;
                dead = e;
            }
        }
    bool trim = should_trim(s);
    pthread_mutex_unlock(&s->lock);
    while (dead) {
        struct stored *next = dead->next;
        entry_free(dead);
        dead = next;
    }
    if (trim) malloc_trim(0);
}

meshd_cache *store_factor_cache(struct store *s)
{
    return s->factors;
}

void store_counts(struct store *s, size_t *meshes, size_t *bytes)
{
    pthread_mutex_lock(&s->lock);
    *meshes = s->count;
    *bytes = s->memory;
    pthread_mutex_unlock(&s->lock);
}

cJSON *store_describe(const struct stored *e)
{
    cJSON *o = cJSON_Duplicate(e->facts, 1);
    if (!o) return NULL;
    char t[32];
    cJSON_AddStringToObject(o, "id", e->id);
    cJSON_AddStringToObject(o, "format", meshd_format_name(e->format));
    cJSON_AddNumberToObject(o, "bytes", (double)e->bytes);
    log_time_rfc3339(e->created, t);
    cJSON_AddStringToObject(o, "created_at", t);
    log_time_rfc3339(e->expires, t);
    cJSON_AddStringToObject(o, "expires_at", t);
    if (e->source_job[0])
        cJSON_AddStringToObject(o, "source_job", e->source_job);
    else
        cJSON_AddNullToObject(o, "source_job");
    return o;
}

bool store_unreachable(struct store *s)
{
    return s->db && !db_up(s->db);
}

size_t store_budget(const struct store *s)
{
    return s->budget;
}

bool store_full(struct store *s)
{
    pthread_mutex_lock(&s->lock);
    bool full = !backed(s) && s->memory >= s->budget;
    pthread_mutex_unlock(&s->lock);
    return full;
}
