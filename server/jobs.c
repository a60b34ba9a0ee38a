#include "jobs.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "alloc.h"
#include "db.h"
#include "files.h"
#include "jobs_db.h"
#include "log.h"
#include "metrics.h"
#include "problems.h"
#include "server.h"
#include "stats.h"
#include "store.h"

#define BUCKETS 4096
/* the cluster: the pulse's period, the finish's retries while the database is away */
#define PULSE_S 0.25
#define RECOVER_EVERY_S 1.0

/* Why a job's cancel flag is set (the engine stops on any nonzero value) */
enum {
    CANCEL_REQUESTED = 1,     /* a DELETE, or (single mode) the daemon shutting down */
    CANCEL_DRAIN = 2,         /* the cluster: this replica shuts down, the job goes back to the queue */
    CANCEL_LEASE_LOST = 3     /* the cluster: another replica may run it now */
};

struct jobs {
    struct server *srv;
    pthread_mutex_t lock;
    pthread_cond_t work, idle;
    struct job *bucket[BUCKETS];
    size_t count;
    struct job **queue;           /* ring buffer of queued jobs (each holds a reference) */
    size_t qcap, qhead, qlen;
    size_t running;
    double mean_duration;         /* of recent jobs, for Retry-After */
    pthread_t *threads;
    size_t nthreads;
    bool stopping;
    bool draining;                /* set under the lock by jobs_drain: no new job after it */
    pthread_mutex_t persist_lock; /* records are written in the order of their snapshots */
    char dir[1100];               /* DIR/jobs, "" without a data dir */
    /* the cluster (--database) */
    struct db *db;
    char owner[64];               /* this replica in the leases: host name and a random id */
    struct job **slots;           /* the job each worker runs (nthreads), NULL when idle */
    size_t slots_taken;
    size_t poll_cursor;           /* poll_followed's next bucket */
    pthread_t pulse;
    bool pulsing;
};

const char *jobs_status_name(enum job_status s)
{
    static const char *names[] = {"queued", "running", "succeeded", "failed", "canceled"};
    return names[s];
}

static bool is_final(enum job_status s)
{
    return s == JOB_SUCCEEDED || s == JOB_FAILED || s == JOB_CANCELED;
}

static size_t hash(const char *id)
{
    size_t h = 0;
    for (int i = 0; i < 8; i++) h = h * 16 + (size_t)(id[i] <= '9' ? id[i] - '0' : id[i] - 'a' + 10);
    return h % BUCKETS;
}

static struct job *find(struct jobs *js, const char *id)
{
    for (struct job *j = js->bucket[hash(id)]; j; j = j->next)
        if (strcmp(j->id, id) == 0) return j;
    return NULL;
}

static void insert(struct jobs *js, struct job *j)
{
    size_t b = hash(j->id);
    j->next = js->bucket[b];
    js->bucket[b] = j;
    js->count++;
    j->in_table = true;
}

/* Take j out of the table (lock held); the table's reference becomes the caller's. */
static void unlink_job(struct jobs *js, struct job *j)
{
    for (struct job **p = &js->bucket[hash(j->id)]; *p; p = &(*p)->next)
        if (*p == j) {
            *p = j->next;
            js->count--;
            j->in_table = false;
            return;
        }
}

static void job_free(struct jobs *js, struct job *j)
{
    if (j->input) store_release(js->srv->store, j->input);
    cJSON_Delete(j->result_fields);
    cJSON_Delete(j->result_draco);
    cJSON_Delete(j->stats);
    cJSON_Delete(j->step_stats);
    meshd_free(j->picture);
    free(j->more);
    free(j);
}

/* Drop a reference (lock held); returns true when the job must be freed by the caller. */
static bool unref(struct job *j)
{
    return --j->refs == 0;
}

static void set_error(struct job *j, enum problem_type type, const char *detail,
                      const char *param, long line)
{
    j->failed = true;
    j->error_type = type;
    snprintf(j->error_detail, sizeof j->error_detail, "%s", detail);
    snprintf(j->error_param, sizeof j->error_param, "%s", param ? param : "");
    j->error_line = line;
}

/* Something a follower shows changed (lock held): wake j's followers. */
static void notify_followers(struct job *j)
{
    for (struct job_watch *w = j->watchers; w; w = w->next) w->resume(w->ctx);
}

/* j has reached a final state (lock held): wake whoever waits for it, once, and its
 * followers. */
static void wake_waiter(struct job *j)
{
    struct job_waiter w = j->waiter;
    j->waiter = (struct job_waiter){0};
    if (w.ctx) w.resume(w.ctx);
    notify_followers(j);
}

static void add_time(cJSON *o, const char *key, double t)
{
    if (t <= 0) {
        cJSON_AddNullToObject(o, key);
        return;
    }
    char buf[32];
    log_time_rfc3339(t, buf);
    cJSON_AddStringToObject(o, key, buf);
}

static cJSON *params_json(const meshd_params *p)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    if (!f) return NULL;
    meshd_status st = meshd_params_write_json(f, p, NULL);
    if (fclose(f) || st) {
        free(text);
        return NULL;
    }
    cJSON *o = cJSON_Parse(text);
    free(text);
    return o;
}

/* Step k of j (0: op/params; a pipeline's later ones in more). */
static const meshd_op *step_op(const struct job *j, size_t k)
{
    return k ? j->more[k - 1].op : j->op;
}

static const meshd_params *step_params(const struct job *j, size_t k)
{
    return k ? &j->more[k - 1].params : &j->params;
}

/* What j's picture is: the picture_name of its last step that makes one (the picture a
 * pipeline keeps is the last one made). */
static const char *picture_name_of(const struct job *j)
{
    const char *name = NULL;
    for (size_t k = 0; k <= j->nmore; k++)
        if (step_op(j, k)->picture_name) name = step_op(j, k)->picture_name;
    return name ? name : "picture";
}

/* The job object (lock held). */
static cJSON *describe(const struct job *j)
{
    cJSON *o = cJSON_CreateObject();
    if (!o) return NULL;
    cJSON_AddStringToObject(o, "id", j->id);
    cJSON_AddStringToObject(o, "status", jobs_status_name(j->status));
    cJSON_AddStringToObject(o, "operation", j->name);
    cJSON_AddStringToObject(o, "mesh", j->mesh_id);
    cJSON_AddItemToObject(o, "params", j->nmore ? cJSON_CreateObject() : params_json(&j->params));
    if (j->nmore) { /* a pipeline: each step with its resolved parameters */
        cJSON *steps = cJSON_AddArrayToObject(o, "steps");
        for (size_t k = 0; k <= j->nmore; k++) {
            cJSON *st = cJSON_CreateObject();
            cJSON_AddStringToObject(st, "operation", step_op(j, k)->name);
            cJSON_AddItemToObject(st, "params", params_json(step_params(j, k)));
            cJSON_AddItemToArray(steps, st);
        }
    }
    cJSON_AddNumberToObject(o, "progress", j->progress);
    cJSON_AddStringToObject(o, "stage", j->stage ? j->stage : "");
    add_time(o, "created_at", j->created);
    add_time(o, "started_at", j->started);
    add_time(o, "finished_at", j->finished);
    if (j->failed) {
        char instance[64];
        snprintf(instance, sizeof instance, "/v1/jobs/%s", j->id);
        cJSON_AddItemToObject(o, "error", problems_object(j->error_type, j->error_detail,
                                                          j->error_param, j->error_line, instance));
    } else {
        cJSON_AddNullToObject(o, "error");
    }
    if (j->status == JOB_SUCCEEDED) {
        cJSON *r = cJSON_AddObjectToObject(o, "result");
        cJSON_AddStringToObject(r, "mesh", j->result_id);
        cJSON_AddItemToObject(r, "fields", cJSON_Duplicate(j->result_fields, 1));
        if (j->result_draco)
            cJSON_AddItemToObject(r, "draco_attributes", cJSON_Duplicate(j->result_draco, 1));
        cJSON_AddItemToObject(r, "stats", cJSON_Duplicate(j->stats, 1));
        if (j->step_stats) cJSON_AddItemToObject(r, "steps", cJSON_Duplicate(j->step_stats, 1));
        if (j->has_picture) {
            cJSON *pic = cJSON_AddObjectToObject(r, "picture");
            char href[64];
            snprintf(href, sizeof href, "/v1/jobs/%s/picture", j->id);
            cJSON_AddStringToObject(pic, "href", href);
            cJSON_AddStringToObject(pic, "name", picture_name_of(j));
            cJSON_AddStringToObject(pic, "type", "image/png");
        }
    } else {
        cJSON_AddNullToObject(o, "result");
    }
    return o;
}

/* Give j its steps (the first in op/params, the rest copied to more) and its name. 0, or
 * -1 out of memory. */
static int set_steps(struct job *j, const struct job_step *steps, size_t n)
{
    j->op = steps[0].op;
    j->params = steps[0].params;
    if (n > 1) {
        if (!(j->more = malloc((n - 1) * sizeof *j->more))) return -1;
        memcpy(j->more, steps + 1, (n - 1) * sizeof *j->more);
    }
    j->nmore = n - 1;
    size_t len = 0;
    for (size_t k = 0; k < n && len < sizeof j->name; k++)
        len += (size_t)snprintf(j->name + len, sizeof j->name - len, "%s%s", k ? "," : "", steps[k].op->name);
    return 0;
}

/* ---- persistence (data dir) ---- */

/* DIR/jobs/ID.EXT: a job's record (.json) and picture (.png). */
static void job_file(const struct jobs *js, const char *id, const char *ext, char *path, size_t n)
{
    snprintf(path, n, "%s/%s.%s", js->dir, id, ext);
}

/* j's record (lock held): the job object and its times as numbers (load_job reads it). */
static cJSON *record(const struct job *j)
{
    cJSON *o = describe(j);
    if (o) {
        cJSON_AddNumberToObject(o, "_created", j->created);
        cJSON_AddNumberToObject(o, "_started", j->started);
        cJSON_AddNumberToObject(o, "_finished", j->finished);
        cJSON_AddNumberToObject(o, "_expires", j->expires);
    }
    return o;
}

/* Write j's record to the data dir (in the cluster its row is written by jobs_db): 0, or
 * -1 with errno saying why (logged). */
static int persist(struct jobs *js, struct job *j)
{
    if (!js->dir[0] || js->db) return 0;
    pthread_mutex_lock(&js->persist_lock);
    pthread_mutex_lock(&js->lock);
    cJSON *o = record(j);
    pthread_mutex_unlock(&js->lock);
    char path[1200];
    job_file(js, j->id, "json", path, sizeof path);
    int r = o ? files_write_json(path, o) : (errno = ENOMEM, -1);
    int err = errno;
    if (r) log_event("error", "job write", "id=%s path=%s detail=\"%s\"", j->id, path, strerror(err));
    pthread_mutex_unlock(&js->persist_lock);
    cJSON_Delete(o);
    errno = err;
    return r;
}

static void unpersist(struct jobs *js, const char *id)
{
    if (!js->dir[0]) return;
    char path[1200];
    job_file(js, id, "json", path, sizeof path);
    unlink(path);
    job_file(js, id, "png", path, sizeof path);
    unlink(path);
}

struct bytes {
    const unsigned char *data;
    size_t size;
};

static int write_bytes(FILE *f, const void *arg)
{
    const struct bytes *b = arg;
    return fwrite(b->data, 1, b->size, f) == b->size ? 0 : -1;
}

/* With a data dir, a job's picture is kept beside its record (DIR/jobs/ID.png). */
static int write_picture(struct jobs *js, const struct job *j, const unsigned char *png, size_t size)
{
    if (!js->dir[0] || js->db) return 0; /* in the cluster it goes with the job's row */
    char path[1200];
    job_file(js, j->id, "png", path, sizeof path);
    struct bytes b = {png, size};
    return files_write_atomic(path, write_bytes, &b);
}

int jobs_picture(struct jobs *js, struct job *j, unsigned char **png, size_t *size)
{
    pthread_mutex_lock(&js->lock);
    bool has = j->has_picture && j->status == JOB_SUCCEEDED;
    unsigned char *copy = has && j->picture ? malloc(j->picture_size) : NULL;
    if (copy) memcpy(copy, j->picture, j->picture_size), *size = j->picture_size;
    pthread_mutex_unlock(&js->lock);
    if (!has) return -1;
    if (copy) {
        *png = copy;
        return 0;
    }
    if (js->db) return jobs_db_picture(js->db, j->id, png, size) == 1 ? 0 : -1;
    if (!js->dir[0]) return -1;
    char path[1200];
    job_file(js, j->id, "png", path, sizeof path);
    *png = (unsigned char *)files_read_bytes(path, size);
    return *png ? 0 : -1;
}

static double num(const cJSON *o, const char *key)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsNumber(v) ? v->valuedouble : 0;
}

/* Numbers of a JSON array into v (at most cap), nested arrays flattened ([[x, y, z], ...]):
 * the count, or -1 when an element is not a number or there are more than cap. */
static long json_numbers(const cJSON *a, double *v, size_t cap, size_t n)
{
    const cJSON *e;
    cJSON_ArrayForEach(e, a) {
        if (cJSON_IsArray(e)) {
            long k = json_numbers(e, v, cap, n);
            if (k < 0) return -1;
            n = (size_t)k;
        } else if (cJSON_IsNumber(e) && n < cap) {
            v[n++] = e->valuedouble;
        } else {
            return -1;
        }
    }
    return (long)n;
}

int jobs_params_from_json(meshd_params *p, const cJSON *obj, meshd_run *run)
{
    const cJSON *v;
    cJSON_ArrayForEach(v, obj) {
        meshd_status st;
        if (cJSON_IsNumber(v)) {
            st = meshd_params_set_number(p, v->string, v->valuedouble, run);
        } else if (cJSON_IsBool(v)) {
            st = meshd_params_set_bool(p, v->string, cJSON_IsTrue(v), run);
        } else if (cJSON_IsString(v)) {
            st = meshd_params_set_string(p, v->string, v->valuestring, run);
        } else if (cJSON_IsArray(v)) {
            static _Thread_local double numbers[MESHD_MAX_LIST_VALUES];
            long n = json_numbers(v, numbers, MESHD_MAX_LIST_VALUES, 0);
            st = n >= 0 ? meshd_params_set_list(p, v->string, numbers, (size_t)n, run)
                 : cJSON_GetArraySize(v) > MESHD_MAX_LIST_VALUES
                     ? meshd_fail_param(run, MESHD_E_PARAM, v->string,
                                        "parameter %s: more than %d numbers", v->string,
                                        MESHD_MAX_LIST_VALUES)
                     : meshd_fail_param(run, MESHD_E_PARAM, v->string,
                                        "parameter %s: an array must hold only numbers (or arrays "
                                        "of numbers), at most %d",
                                        v->string, MESHD_MAX_LIST_VALUES);
        } else {
            st = meshd_fail_param(run, MESHD_E_PARAM, v->string,
                                  "parameter %s must be a number, boolean, string or array",
                                  v->string);
        }
        if (st) return -1;
    }
    return 0;
}

/* The status a record or a row names (jobs_status_name's), into j; unchanged when none. */
static void set_status_named(struct job *j, const char *name)
{
    for (int s = JOB_QUEUED; s <= JOB_CANCELED; s++)
        if (strcmp(name, jobs_status_name(s)) == 0) j->status = s;
}

/* The error of a record or a row (a problem object) into j. */
static void parse_error(struct job *j, const cJSON *err)
{
    const char *type = cJSON_GetStringValue(cJSON_GetObjectItem(err, "type"));
    const char *slug = type && strrchr(type, ':') ? strrchr(type, ':') + 1 : NULL;
    const char *detail = cJSON_GetStringValue(cJSON_GetObjectItem(err, "detail"));
    set_error(j, problems_find(slug), detail ? detail : "", cJSON_GetStringValue(cJSON_GetObjectItem(err, "param")),
              (long)num(err, "line"));
}

/* The job of a record (record()'s object), as it was written. */
static struct job *parse_record(const cJSON *o)
{
    const char *id = cJSON_GetStringValue(cJSON_GetObjectItem(o, "id"));
    const char *opname = cJSON_GetStringValue(cJSON_GetObjectItem(o, "operation"));
    const char *mesh = cJSON_GetStringValue(cJSON_GetObjectItem(o, "mesh"));
    const char *status = cJSON_GetStringValue(cJSON_GetObjectItem(o, "status"));
    /* one operation (operation, params), or a pipeline (steps: [{operation, params}]) */
    const cJSON *list = cJSON_GetObjectItem(o, "steps");
    size_t n = cJSON_IsArray(list) ? (size_t)cJSON_GetArraySize(list) : 1;
    if (!id || !store_is_id(id, strlen(id)) || !mesh || !store_is_id(mesh, strlen(mesh)) || !status ||
        n == 0 || n > MESHD_MAX_STEPS)
        return NULL;
    struct job_step *steps = calloc(n, sizeof *steps);
    if (!steps) return NULL;
    for (size_t k = 0; k < n; k++) {
        const cJSON *st = cJSON_IsArray(list) ? cJSON_GetArrayItem(list, (int)k) : o;
        const meshd_op *op = meshd_ops_find(cJSON_IsArray(list) ? cJSON_GetStringValue(cJSON_GetObjectItem(st, "operation"))
                                                                  : opname);
        if (!op) {
            free(steps);
            return NULL;
        }
        steps[k].op = op;
        meshd_params_init(&steps[k].params, op);
        const cJSON *params = cJSON_GetObjectItem(st, "params");
        /* the record was written from checked values; one that no longer fits the table (a
         * parameter renamed by an upgrade, a hand-edited file) keeps its default, and says so */
        meshd_run prun;
        meshd_run_init(&prun);
        if (cJSON_IsObject(params) && jobs_params_from_json(&steps[k].params, params, &prun))
            log_event("warn", "job record param ignored", "id=%s param=%s", id, prun.param);
    }
    struct job *j = calloc(1, sizeof *j);
    if (!j || set_steps(j, steps, n)) {
        free(j);
        free(steps);
        return NULL;
    }
    free(steps);
    snprintf(j->id, sizeof j->id, "%s", id);
    snprintf(j->mesh_id, sizeof j->mesh_id, "%s", mesh);
    j->created = num(o, "_created");
    j->started = num(o, "_started");
    j->finished = num(o, "_finished");
    j->expires = num(o, "_expires");
    j->progress = num(o, "progress");
    snprintf(j->stage_buf, sizeof j->stage_buf, "%s",
             cJSON_GetStringValue(cJSON_GetObjectItem(o, "stage")) ? cJSON_GetStringValue(cJSON_GetObjectItem(o, "stage")) : "");
    j->stage = j->stage_buf;
    j->refs = 1;
    set_status_named(j, status);
    const cJSON *err = cJSON_GetObjectItem(o, "error");
    if (cJSON_IsObject(err)) parse_error(j, err);
    const cJSON *res = cJSON_GetObjectItem(o, "result");
    if (j->status == JOB_SUCCEEDED && cJSON_IsObject(res)) {
        const char *rid = cJSON_GetStringValue(cJSON_GetObjectItem(res, "mesh"));
        snprintf(j->result_id, sizeof j->result_id, "%s", rid ? rid : "");
        j->result_fields = cJSON_Duplicate(cJSON_GetObjectItem(res, "fields"), 1);
        j->result_draco = cJSON_Duplicate(cJSON_GetObjectItem(res, "draco_attributes"), 1);
        j->stats = cJSON_Duplicate(cJSON_GetObjectItem(res, "stats"), 1);
        j->has_picture = cJSON_IsObject(cJSON_GetObjectItem(res, "picture"));
        if (cJSON_IsArray(cJSON_GetObjectItem(res, "steps")))
            j->step_stats = cJSON_Duplicate(cJSON_GetObjectItem(res, "steps"), 1);
    }
    return j;
}

/* A job record from disk; a job that was queued or running is failed as interrupted. */
static struct job *load_job(struct jobs *js, const cJSON *o, bool *interrupted)
{
    struct job *j = parse_record(o);
    if (!j) return NULL;
    *interrupted = !is_final(j->status);
    if (*interrupted) {
        j->status = JOB_FAILED;
        j->finished = log_wall_now();
        j->expires = j->finished + js->srv->cfg.result_ttl;
        set_error(j, PROBLEM_JOB_INTERRUPTED, "the daemon stopped while this job was queued or running; "
                  "submit it again", NULL, 0);
    }
    return j;
}

static void load_dir(struct jobs *js)
{
    DIR *d = opendir(js->dir);
    if (!d) return;
    struct dirent *de;
    size_t loaded = 0, interrupted = 0;
    while ((de = readdir(d))) {
        if (strlen(de->d_name) != 37 || strcmp(de->d_name + 32, ".json") != 0) continue;
        char path[1200];
        snprintf(path, sizeof path, "%s/%s", js->dir, de->d_name);
        char *text = files_read(path);
        cJSON *o = text ? cJSON_Parse(text) : NULL;
        free(text);
        bool was_running = false;
        struct job *j = o ? load_job(js, o, &was_running) : NULL;
        cJSON_Delete(o);
        if (!j || strncmp(j->id, de->d_name, 32) != 0 || find(js, j->id)) {
            if (j) job_free(js, j);
            continue;
        }
        insert(js, j);
        loaded++;
        if (was_running) {
            interrupted++;
            persist(js, j);
            log_event("info", "job", "id=%s op=%s status=failed reason=interrupted", j->id, j->name);
        }
    }
    closedir(d);
    if (loaded) log_event("info", "jobs loaded", "jobs=%zu interrupted=%zu", loaded, interrupted);
}

/* ---- workers ---- */

struct progress_ctx {
    struct jobs *js;
    struct job *job;
};

static void on_progress(void *user, double fraction, const char *stage)
{
    struct progress_ctx *c = user;
    struct job *j = c->job;
    pthread_mutex_lock(&c->js->lock);
    int before = (int)(100 * j->progress);
    bool moved = j->stage != stage && (!j->stage || !stage || strcmp(j->stage, stage) != 0);
    if (fraction > j->progress) j->progress = fraction;
    j->stage = stage;
    if (j->watchers && (moved || (int)(100 * j->progress) != before)) notify_followers(j);
    pthread_mutex_unlock(&c->js->lock);
}

static cJSON *stats_json(const meshd_stats *s)
{
    cJSON *o = cJSON_CreateObject();
    for (size_t i = 0; o && i < s->count; i++) {
        const meshd_stat *e = &s->items[i];
        if (e->text)
            cJSON_AddStringToObject(o, e->key, e->text);
        else if (isfinite(e->number))
            cJSON_AddNumberToObject(o, e->key, e->number);
        else
            cJSON_AddNullToObject(o, e->key);
    }
    return o;
}

/* A run's outcome off j (lock held): before the next, or when it was not committed. */
static void clear_outcome(struct job *j)
{
    cJSON_Delete(j->result_fields), j->result_fields = NULL;
    cJSON_Delete(j->result_draco), j->result_draco = NULL;
    cJSON_Delete(j->stats), j->stats = NULL;
    cJSON_Delete(j->step_stats), j->step_stats = NULL;
    meshd_free(j->picture), j->picture = NULL, j->picture_size = 0;
    j->has_picture = false;
    j->failed = false;
    j->result_id[0] = 0;
}

/* The end of j's run into j (lock held): its result (res; sj, per_step and *png taken
 * over) or its problem (from run), and its times. */
static void set_outcome(struct jobs *js, struct job *j, meshd_status st, const meshd_run *run,
                        const struct stored *res, cJSON *sj, cJSON *per_step, unsigned char **png,
                        size_t png_size)
{
    clear_outcome(j);
    if (st == MESHD_OK) {
        j->status = JOB_SUCCEEDED;
        j->progress = 1;
        snprintf(j->result_id, sizeof j->result_id, "%s", res->id);
        j->result_fields = cJSON_Duplicate(cJSON_GetObjectItem(res->facts, "fields"), 1);
        j->result_draco = cJSON_Duplicate(cJSON_GetObjectItem(res->facts, "draco_attributes"), 1);
        j->stats = sj;
        j->step_stats = per_step;
        j->has_picture = *png != NULL;
        j->picture = *png, j->picture_size = png_size;
        *png = NULL;
    } else {
        j->status = st == MESHD_E_CANCELED ? JOB_CANCELED : JOB_FAILED;
        /* inside a job, a mesh or parameter the operation refuses is "unprocessable" */
        enum problem_type type = problems_for_status(st);
        if (st == MESHD_E_INPUT || st == MESHD_E_PARAM || st == MESHD_E_LIMIT)
            type = PROBLEM_UNPROCESSABLE_MESH;
        set_error(j, type, run->message, run->param, run->line);
        cJSON_Delete(sj);
        cJSON_Delete(per_step);
    }
    j->finished = log_wall_now();
    j->expires = j->finished + js->srv->cfg.result_ttl;
}

/* A job has ended: count and log it. */
static void ended(struct jobs *js, struct job *j, double duration)
{
    metrics_job(js->srv->metrics, j->name, jobs_status_name(j->status), duration);
    log_event("info", "job", "id=%s op=%s status=%s dur_ms=%.2f%s%s", j->id, j->name,
              jobs_status_name(j->status), 1e3 * duration, j->failed ? " error=" : "",
              j->failed ? problems_get(j->error_type)->slug : "");
}

static void conclude_db(struct jobs *js, struct job *j, meshd_status st, bool unstored,
                        const meshd_run *run, struct stored *res, cJSON *sj, cJSON *per_step,
                        unsigned char *png, size_t png_size, double duration);

static void run_job(struct jobs *js, struct job *j)
{
    struct server *srv = js->srv;
    struct progress_ctx ctx = {js, j};
    meshd_run run;
    meshd_run_init(&run);
    run.progress = on_progress;
    run.progress_user = &ctx;
    run.cancel = &j->cancel;
    run.deadline = meshd_now() + srv->cfg.job_timeout;
    run.cache = store_factor_cache(srv->store);
    run.cache_key = j->mesh_id;
    double t0 = meshd_now();
    size_t n = 1 + j->nmore;
    meshd_step steps[MESHD_MAX_STEPS];
    meshd_stats *stats[MESHD_MAX_STEPS] = {0};
    bool have_stats = true;
    for (size_t k = 0; k < n; k++) {
        steps[k] = (meshd_step){step_op(j, k), step_params(j, k)};
        have_stats &= (stats[k] = meshd_stats_create(&run)) != NULL;
    }
    meshd_mesh *out = NULL;
    unsigned char *png = NULL;
    size_t png_size = 0;
    meshd_status st = !have_stats ? MESHD_E_NOMEM
                      /* the cluster: deleted or expired through another replica before it started */
                      : !j->input ? meshd_fail(&run, MESHD_E_INPUT, "the input mesh %s is gone (deleted or "
                                               "expired before the job started)", j->mesh_id)
                      : meshd_steps_run(steps, n, j->input->mesh, &out, stats, &png, &png_size, &run);
    if (st == MESHD_OK && png && write_picture(js, j, png, png_size)) {
        st = meshd_fail(&run, MESHD_E_IO, "the data directory cannot store the %s: %s", picture_name_of(j),
                        strerror(errno));
        meshd_mesh_free(out);
        out = NULL;
    }
    struct stored *res = NULL;
    bool unstored = false;
    if (st == MESHD_OK) {
        run.progress = NULL; /* the result's facts are no stage of the operation */
        errno = 0;
        res = store_put(srv->store, out, j->input->format, 0, j->id, &run);
        if (!res) st = run.status ? run.status : MESHD_E_NOMEM;
        if (!res && errno == EAGAIN) st = MESHD_E_IO, unstored = true; /* the database was away */
    }
    /* the last step's stats are the result's; a pipeline also lists every step's */
    cJSON *sj = st == MESHD_OK ? stats_json(stats[n - 1]) : NULL;
    cJSON *per_step = st == MESHD_OK && n > 1 ? cJSON_CreateArray() : NULL;
    for (size_t k = 0; per_step && k < n; k++) {
        cJSON *e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "operation", steps[k].op->name);
        cJSON_AddItemToObject(e, "stats", stats_json(stats[k]));
        cJSON_AddItemToArray(per_step, e);
    }
    for (size_t k = 0; k < n; k++) meshd_stats_free(stats[k]);
    double duration = meshd_now() - t0;

    if (js->db) {
        conclude_db(js, j, st, unstored, &run, res, sj, per_step, png, png_size, duration);
        return;
    }
    pthread_mutex_lock(&js->lock);
    set_outcome(js, j, st, &run, res, sj, per_step, &png, png_size);
    struct stored *input = j->input;
    j->input = NULL;
    js->mean_duration = js->mean_duration > 0 ? 0.8 * js->mean_duration + 0.2 * duration : duration;
    wake_waiter(j);
    pthread_mutex_unlock(&js->lock);

    store_release(srv->store, input);
    store_release(srv->store, res);
    meshd_free(png); /* a picture of a job that did not succeed */
    persist(js, j);
    ended(js, j, duration);
}


/* ---- the cluster (--database) ---- */

/* The job of a row: its record, with the row's state machine over it. */
static struct job *from_row(const struct jobs_db_row *row)
{
    cJSON *o = cJSON_Parse(row->doc);
    struct job *j = o ? parse_record(o) : NULL;
    cJSON_Delete(o);
    if (!j || strcmp(j->id, row->id) != 0) {
        if (j) job_free(NULL, j); /* holds no input */
        return NULL;
    }
    set_status_named(j, row->status);
    j->progress = row->progress;
    snprintf(j->stage_buf, sizeof j->stage_buf, "%s", row->stage);
    j->stage = j->stage_buf;
    if (row->started > 0) j->started = row->started;
    if (row->finished > 0) j->finished = row->finished;
    if (row->expires > 0) j->expires = row->expires;
    cJSON *err = row->error ? cJSON_Parse(row->error) : NULL;
    if (cJSON_IsObject(err)) parse_error(j, err);
    cJSON_Delete(err);
    j->attempt = row->attempts;
    j->refs = 1;
    return j;
}

/* The state of src, a fresh copy of dst's row, into dst (lock held): a final state is
 * final, the rest follows the row; whoever waits or follows is woken. */
static void adopt(struct job *dst, struct job *src)
{
    if (is_final(dst->status) || dst->here) return;
    bool changed = dst->status != src->status || dst->progress != src->progress ||
                   strcmp(dst->stage ? dst->stage : "", src->stage_buf) != 0;
    dst->status = src->status;
    dst->progress = src->progress;
    memcpy(dst->stage_buf, src->stage_buf, sizeof dst->stage_buf);
    dst->stage = dst->stage_buf;
    dst->started = src->started, dst->finished = src->finished, dst->expires = src->expires;
    dst->failed = src->failed;
    dst->error_type = src->error_type;
    memcpy(dst->error_detail, src->error_detail, sizeof dst->error_detail);
    memcpy(dst->error_param, src->error_param, sizeof dst->error_param);
    dst->error_line = src->error_line;
    memcpy(dst->result_id, src->result_id, sizeof dst->result_id);
#define SWAP(f) do { cJSON *t = dst->f; dst->f = src->f; src->f = t; } while (0)
    SWAP(result_fields);
    SWAP(result_draco);
    SWAP(stats);
    SWAP(step_stats);
#undef SWAP
    dst->has_picture = src->has_picture;
    dst->attempt = src->attempt;
    if (is_final(dst->status))
        wake_waiter(dst);
    else if (changed)
        notify_followers(dst);
}

/* Read j's row again into j (j referenced by the caller). */
static void refresh(struct jobs *js, struct job *j)
{
    struct jobs_db_row row;
    if (jobs_db_fetch(js->db, j->id, &row) != 1) return;
    struct job *fresh = from_row(&row);
    jobs_db_row_free(&row);
    if (!fresh) return;
    pthread_mutex_lock(&js->lock);
    adopt(j, fresh);
    pthread_mutex_unlock(&js->lock);
    job_free(js, fresh);
}

/* The job of a row this replica has just claimed, as the table's entry, referenced for
 * the worker (lock held); NULL when its record does not read. */
static struct job *claimed(struct jobs *js, const struct jobs_db_row *row)
{
    struct job *j = find(js, row->id);
    if (j && j->here) {
        /* a worker here still runs an earlier claim whose lease expired (a stall): that
         * run keeps its own struct (fenced out at its end); this claim gets a new one */
        unlink_job(js, j);
        if (unref(j)) job_free(js, j); /* cannot be: its worker holds it */
        j = NULL;
    }
    if (!j) {
        if (!(j = from_row(row))) return NULL;
        insert(js, j);
    }
    j->refs++;
    j->status = JOB_RUNNING;
    j->started = row->started;
    j->progress = 0;
    j->stage = "starting";
    j->attempt = row->attempts;
    j->here = true;
    j->ending = false;
    j->renewed_at = meshd_now();
    j->renewed_progress = 0;
    j->renewed_stage = j->stage;
    atomic_store(&j->cancel, row->cancel ? CANCEL_REQUESTED : 0);
    notify_followers(j);
    return j;
}

/* The end of a job run here, committed only while its lease is still ours (fenced). A
 * job canceled by the shutdown goes back to the queue; one whose lease was lost is the
 * other replica's; one whose result the database could not store goes back to the queue
 * (or, the database away, stays running in its row until its lease expires and it is run
 * again: at least once). While
 * the database is unreachable the commit is retried for up to FINISH_RETRY_S. */
#define FINISH_RETRY_S 60.0

/* Whether a finish that the fence refused after a retry had in fact been committed by the
 * attempt whose answer was lost: the row has this run's end (its result mesh, or its
 * final status without one). */
static bool committed_before(struct jobs *js, const struct job *j, enum job_status final,
                             const struct stored *res)
{
    struct jobs_db_row row;
    if (jobs_db_fetch(js->db, j->id, &row) != 1) return false;
    bool ours = strcmp(row.status, jobs_status_name(final)) == 0 &&
                (res ? strstr(row.doc, res->id) != NULL : row.attempts == j->attempt);
    jobs_db_row_free(&row);
    return ours;
}
static void conclude_db(struct jobs *js, struct job *j, meshd_status st, bool unstored,
                        const meshd_run *run, struct stored *res, cJSON *sj, cJSON *per_step,
                        unsigned char *png, size_t png_size, double duration)
{
    struct server *srv = js->srv;
    pthread_mutex_lock(&js->lock);
    j->ending = true; /* the pulse lets it be: a renewal now would race with the end's commit */
    pthread_mutex_unlock(&js->lock);
    int why = atomic_load(&j->cancel);
    store_release(srv->store, j->input);
    j->input = NULL;
    bool give_back = (st == MESHD_E_CANCELED && why == CANCEL_DRAIN) || unstored;
    bool lost = st == MESHD_E_CANCELED && why == CANCEL_LEASE_LOST;
    int committed = 0;
    if (!give_back && !lost) {
        pthread_mutex_lock(&js->lock);
        set_outcome(js, j, st, run, res, sj, per_step, &png, png_size);
        sj = per_step = NULL;
        enum job_status final = j->status;
        bool failed = j->failed;
        cJSON *doc = record(j);
        cJSON *err = failed ? problems_object(j->error_type, j->error_detail, j->error_param, j->error_line, NULL) : NULL;
        j->status = JOB_RUNNING; /* not the job's state until committed */
        j->failed = false;
        pthread_mutex_unlock(&js->lock);
        char *doc_text = doc ? cJSON_PrintUnformatted(doc) : NULL;
        char *err_text = err ? cJSON_PrintUnformatted(err) : NULL;
        cJSON_Delete(doc);
        cJSON_Delete(err);
        double backoff = 0.1, give_up = meshd_now() + FINISH_RETRY_S;
        committed = -1;
        bool retried = false;
        while (doc_text && (!failed || err_text)) {
            committed = jobs_db_finish(js->db, j->id, js->owner, j->attempt, jobs_status_name(final), doc_text,
                                       j->finished, j->expires, err_text, j->picture, j->picture_size);
            if (committed >= 0 || meshd_now() + backoff > give_up) break;
            retried = true;
            usleep((useconds_t)(backoff * 1e6));
            backoff = backoff * 2 > 2 ? 2 : backoff * 2;
        }
        if (committed == 0 && retried && committed_before(js, j, final, res)) committed = 1;
        free(doc_text);
        free(err_text);
        pthread_mutex_lock(&js->lock);
        if (committed == 1) {
            j->status = final;
            j->failed = failed;
            js->mean_duration = js->mean_duration > 0 ? 0.8 * js->mean_duration + 0.2 * duration : duration;
            wake_waiter(j);
        } else {
            clear_outcome(j); /* what the row says comes with the refresh after the run */
        }
        pthread_mutex_unlock(&js->lock);
    }
    cJSON_Delete(sj);
    cJSON_Delete(per_step);
    meshd_free(png);
    if (committed != 1 && res && store_delete(srv->store, res->id)) { /* a result nobody will name */ }
    store_release(srv->store, res);
    if (give_back) jobs_db_release(js->db, j->id, js->owner, j->attempt);
    if (committed == 1) {
        ended(js, j, duration);
        return;
    }
    const char *reason = give_back ? (why == CANCEL_DRAIN ? "returned to the queue (shutting down)"
                                                          : "not committed (the database is unreachable)")
                         : lost ? "stopped (its lease was lost: another replica runs it)"
                         : committed == 0 ? "not committed (its lease was lost: another replica runs it)"
                                          : "not committed (the database stayed unreachable)";
    log_event("warn", "job", "id=%s op=%s attempt=%d %s", j->id, j->name, j->attempt, reason);
}

static void *worker_db(struct jobs *js)
{
    pthread_mutex_lock(&js->lock);
    size_t me = js->slots_taken++;
    while (!js->stopping && !js->draining) {
        js->running++; /* a claim in flight: jobs_drain waits for it */
        pthread_mutex_unlock(&js->lock);
        struct jobs_db_row row;
        int got = jobs_db_claim(js->db, js->owner, js->srv->cfg.lease, log_wall_now(), &row);
        if (got == 1 && (js->draining || js->stopping)) { /* claimed as the drain began: not ours to run */
            jobs_db_release(js->db, row.id, js->owner, row.attempts);
            jobs_db_row_free(&row);
            got = 0;
        }
        pthread_mutex_lock(&js->lock);
        js->running--;
        struct job *j = got == 1 ? claimed(js, &row) : NULL;
        if (got == 1) jobs_db_row_free(&row);
        if (!j) {
            if (js->running == 0 && js->draining) pthread_cond_broadcast(&js->idle);
            /* nothing queued (or the database is away): sleep until a NOTIFY or a submit
             * here wakes us, or a second has passed (the fallback poll) */
            struct timespec until;
            clock_gettime(CLOCK_REALTIME, &until);
            until.tv_sec += 1;
            if (!js->stopping && !js->draining) pthread_cond_timedwait(&js->work, &js->lock, &until);
            continue;
        }
        js->slots[me] = j;
        js->running++;
        pthread_mutex_unlock(&js->lock);
        log_event("info", "job", "id=%s op=%s status=running attempt=%d", j->id, j->name, j->attempt);
        j->input = store_get(js->srv->store, j->mesh_id, true);
        if (j->input || errno != EAGAIN) {
            run_job(js, j);
        } else { /* the mesh may be there: not this job's failure; back to the queue (or, the
                  * database away, its lease expires and it is requeued) */
            int back = jobs_db_release(js->db, j->id, js->owner, j->attempt);
            log_event("warn", "job", "id=%s op=%s attempt=%d %s", j->id, j->name, j->attempt,
                      back == 1 ? "returned to the queue (its mesh could not be read: the database is unreachable)"
                                : "left to its lease (its mesh could not be read: the database is unreachable)");
        }
        pthread_mutex_lock(&js->lock);
        js->slots[me] = NULL;
        js->running--;
        j->here = false;
        bool final = is_final(j->status);
        pthread_mutex_unlock(&js->lock);
        if (!final) refresh(js, j); /* what the table says now (requeued, another replica's) */
        pthread_mutex_lock(&js->lock);
        bool gone = unref(j); /* the worker's reference */
        if (gone) {
            pthread_mutex_unlock(&js->lock);
            job_free(js, j);
            pthread_mutex_lock(&js->lock);
        }
    }
    if (js->running == 0) pthread_cond_broadcast(&js->idle);
    pthread_mutex_unlock(&js->lock);
    return NULL;
}

/* Renew the leases of the jobs running here that are due (lock held, let go around the
 * statements): at least every third of the lease, and whenever the progress moved by a
 * hundredth or the stage changed (announced, for the followers on other replicas). */
static void renew_leases(struct jobs *js)
{
    double lease = js->srv->cfg.lease;
    for (size_t k = 0; k < js->nthreads; k++) {
        struct job *j = js->slots[k];
        if (!j || !j->here || j->ending) continue;
        double now = meshd_now();
        const char *stage = j->stage ? j->stage : "";
        bool moved = j->progress - j->renewed_progress >= 0.01 ||
                     strcmp(stage, j->renewed_stage ? j->renewed_stage : "") != 0;
        if (!moved && now - j->renewed_at < lease / 3) continue;
        char id[33], stage_copy[32];
        snprintf(id, sizeof id, "%s", j->id);
        snprintf(stage_copy, sizeof stage_copy, "%s", stage);
        int attempt = j->attempt;
        double progress = j->progress;
        j->refs++;
        pthread_mutex_unlock(&js->lock);
        bool cancel = false;
        int r = jobs_db_renew(js->db, id, js->owner, attempt, lease, progress, stage_copy, moved, &cancel);
        pthread_mutex_lock(&js->lock);
        if (r == 1 && j->here) {
            j->renewed_at = now;
            j->renewed_progress = progress;
            j->renewed_stage = stage;
            if (cancel) atomic_store(&j->cancel, CANCEL_REQUESTED);
        } else if (j->here && (r == 0 || now - j->renewed_at > lease) && atomic_load(&j->cancel) != CANCEL_LEASE_LOST) {
            /* the row is no longer ours, or cannot have been renewed within the lease:
             * another replica may run it now, so this one stops */
            atomic_store(&j->cancel, CANCEL_LEASE_LOST);
            log_event("warn", "lease lost", "id=%s attempt=%d detail=\"%s\"", id, attempt,
                      r == 0 ? "the job's row is no longer ours" : "the database was unreachable for a whole lease");
        }
        if (unref(j)) {
            pthread_mutex_unlock(&js->lock);
            job_free(js, j);
            pthread_mutex_lock(&js->lock);
        }
    }
}

/* The jobs followed or waited for here that run elsewhere: their rows, read again (the
 * fallback of the NOTIFYs, which a lost connection misses). */
static void poll_followed(struct jobs *js)
{
    struct job *list[64];
    size_t n = 0;
    pthread_mutex_lock(&js->lock);
    /* 64 at a time, from where the last poll stopped: each is read every few seconds */
    size_t b = js->poll_cursor, seen = 0;
    for (; seen < BUCKETS && n < 64; seen++, b = (b + 1) % BUCKETS)
        for (struct job *j = js->bucket[b]; j; j = j->next)
            if (!j->here && !is_final(j->status) && (j->waiter.ctx || j->watchers) && n < 64) {
                j->refs++;
                list[n++] = j;
            }
    js->poll_cursor = b;
    pthread_mutex_unlock(&js->lock);
    for (size_t i = 0; i < n; i++) {
        refresh(js, list[i]);
        jobs_release(js, list[i]);
    }
}

/* The pulse: leases and progress every PULSE_S; recovery of expired leases anywhere, the
 * expiry of old rows and the poll of followed jobs every RECOVER_EVERY_S. */
static void *pulse(void *arg)
{
    struct jobs *js = arg;
    double last = 0;
    cJSON *problem = problems_object(PROBLEM_JOB_LOST, NULL, NULL, 0, NULL);
    char detail[200];
    snprintf(detail, sizeof detail, "the replica running it stopped renewing its lease on each of its %ld "
             "attempts (killed, its host lost, or cut off from the database)", js->srv->cfg.max_attempts);
    cJSON_ReplaceItemInObject(problem, "detail", cJSON_CreateString(detail));
    char *lost_error = cJSON_PrintUnformatted(problem);
    cJSON_Delete(problem);
    pthread_mutex_lock(&js->lock);
    while (!js->stopping) {
        pthread_mutex_unlock(&js->lock);
        usleep((useconds_t)(PULSE_S * 1e6));
        pthread_mutex_lock(&js->lock);
        renew_leases(js);
        if (meshd_now() - last < RECOVER_EVERY_S || js->stopping) continue;
        last = meshd_now();
        pthread_mutex_unlock(&js->lock);
        double now = log_wall_now();
        long requeued = lost_error ? jobs_db_recover(js->db, now, now + js->srv->cfg.result_ttl, lost_error) : 0;
        if (requeued > 0) log_event("warn", "jobs recovered", "jobs=%ld (their leases expired)", requeued);
        if (jobs_db_expire(js->db, now)) { /* unreachable: logged, tried again in a second */ }
        poll_followed(js);
        pthread_mutex_lock(&js->lock);
    }
    pthread_mutex_unlock(&js->lock);
    free(lost_error);
    return NULL;
}

/* A NOTIFY (db.c's listener thread): a job was queued (wake the workers) or a job changed
 * (read it again when it is followed here and runs elsewhere). */
static void on_notify(void *user, const char *channel, const char *payload)
{
    struct jobs *js = user;
    if (!channel || strcmp(channel, JOBS_DB_QUEUE_CHANNEL) == 0) {
        pthread_mutex_lock(&js->lock);
        pthread_cond_broadcast(&js->work);
        pthread_mutex_unlock(&js->lock);
        return;
    }
    if (strcmp(channel, JOBS_DB_JOB_CHANNEL) != 0 || !store_is_id(payload, strlen(payload))) return;
    pthread_mutex_lock(&js->lock);
    struct job *j = find(js, payload);
    bool wanted = j && !j->here && !is_final(j->status) && (j->waiter.ctx || j->watchers);
    if (wanted) j->refs++;
    pthread_mutex_unlock(&js->lock);
    if (wanted) {
        refresh(js, j);
        jobs_release(js, j);
    }
}

/* jobs_get in the cluster: the row, into the table's entry (made when there is none). A
 * job running here, or finished, is as this table has it. */
static struct job *get_db(struct jobs *js, const char *id)
{
    pthread_mutex_lock(&js->lock);
    struct job *j = find(js, id);
    if (j && (j->here || is_final(j->status))) {
        if (is_final(j->status) && j->expires < log_wall_now()) j = NULL;
        if (j) j->refs++;
        pthread_mutex_unlock(&js->lock);
        return j;
    }
    pthread_mutex_unlock(&js->lock);
    struct jobs_db_row row;
    int got = jobs_db_fetch(js->db, id, &row);
    struct job *fresh = got == 1 ? from_row(&row) : NULL;
    if (got == 1) jobs_db_row_free(&row);
    if (!fresh) return NULL; /* unknown, or unreachable (jobs_unreachable says which) */
    pthread_mutex_lock(&js->lock);
    if ((j = find(js, id))) {
        adopt(j, fresh);
    } else {
        insert(js, fresh);
        j = fresh;
        fresh = NULL;
    }
    j->refs++;
    pthread_mutex_unlock(&js->lock);
    if (fresh) job_free(js, fresh);
    return j;
}

bool jobs_unreachable(struct jobs *js)
{
    return js->db && !db_up(js->db);
}

static void *worker(void *arg)
{
    struct jobs *js = arg;
    if (js->db) return worker_db(js);
    pthread_mutex_lock(&js->lock);
    for (;;) {
        while (!js->stopping && js->qlen == 0) pthread_cond_wait(&js->work, &js->lock);
        if (js->qlen == 0) break;
        struct job *j = js->queue[js->qhead];
        js->qhead = (js->qhead + 1) % js->qcap;
        js->qlen--;
        if (j->status == JOB_QUEUED) {
            j->status = JOB_RUNNING;
            j->started = log_wall_now();
            js->running++;
            notify_followers(j);
            pthread_mutex_unlock(&js->lock);
            persist(js, j);
            log_event("info", "job", "id=%s op=%s status=running", j->id, j->name);
            run_job(js, j);
            pthread_mutex_lock(&js->lock);
            js->running--;
        }
        bool gone = unref(j); /* the queue's reference */
        if (js->running == 0 && js->qlen == 0) pthread_cond_broadcast(&js->idle);
        if (gone) job_free(js, j);
    }
    pthread_mutex_unlock(&js->lock);
    return NULL;
}

struct jobs *jobs_create(struct server *srv)
{
    struct jobs *js = calloc(1, sizeof *js);
    if (!js) return NULL;
    js->srv = srv;
    pthread_mutex_init(&js->lock, NULL);
    pthread_mutex_init(&js->persist_lock, NULL);
    pthread_cond_init(&js->work, NULL);
    pthread_cond_init(&js->idle, NULL);
    js->qcap = (size_t)srv->cfg.queue;
    js->queue = calloc(js->qcap, sizeof *js->queue);
    js->nthreads = (size_t)srv->cfg.workers;
    js->threads = calloc(js->nthreads, sizeof *js->threads);
    js->slots = calloc(js->nthreads, sizeof *js->slots);
    if (!js->queue || !js->threads || !js->slots) goto fail;
    js->db = srv->db;
    if (js->db) { /* the jobs are the database's; a shared data dir holds meshes only */
        char host[40] = "", rnd[33];
        gethostname(host, sizeof host - 1);
        store_new_id(rnd);
        snprintf(js->owner, sizeof js->owner, "%.39s-%.8s", host[0] ? host : "meshd", rnd);
    } else if (srv->cfg.data_dir[0]) {
        snprintf(js->dir, sizeof js->dir, "%s/jobs", srv->cfg.data_dir);
        mkdir(srv->cfg.data_dir, 0700);
        if (mkdir(js->dir, 0700) && errno != EEXIST) {
            log_event("error", "data dir", "dir=%s detail=\"%s\"", js->dir, strerror(errno));
            goto fail;
        }
        load_dir(js);
    }
    for (size_t i = 0; i < js->nthreads; i++)
        if (pthread_create(&js->threads[i], NULL, worker, js)) {
            js->nthreads = i;
            jobs_free(js);
            return NULL;
        }
    static const char *const channels[] = {JOBS_DB_QUEUE_CHANNEL, JOBS_DB_JOB_CHANNEL, NULL};
    if (js->db && (!(js->pulsing = pthread_create(&js->pulse, NULL, pulse, js) == 0) ||
                   db_listen(js->db, channels, on_notify, js))) {
        jobs_free(js);
        return NULL;
    }
    return js;
fail:
    free(js->queue);
    free(js->threads);
    free(js->slots);
    free(js);
    return NULL;
}

void jobs_free(struct jobs *js)
{
    if (!js) return;
    pthread_mutex_lock(&js->lock);
    js->stopping = true;
    pthread_cond_broadcast(&js->work);
    pthread_mutex_unlock(&js->lock);
    for (size_t i = 0; i < js->nthreads; i++) pthread_join(js->threads[i], NULL);
    if (js->pulsing) pthread_join(js->pulse, NULL);
    if (js->db) db_unlisten(js->db); /* no NOTIFY reaches the table once it is gone */
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct job *j = js->bucket[b], *next; j; j = next) {
            next = j->next;
            job_free(js, j);
        }
    free(js->queue);
    free(js->threads);
    free(js->slots);
    pthread_cond_destroy(&js->work);
    pthread_cond_destroy(&js->idle);
    pthread_mutex_destroy(&js->lock);
    pthread_mutex_destroy(&js->persist_lock);
    free(js);
}

/* jobs_submit in the cluster: accepted means the row is committed. The input is read
 * from the store by whichever replica claims the job. */
static enum submit_result submit_db(struct jobs *js, struct job *j, struct job **out)
{
    store_release(js->srv->store, j->input);
    j->input = NULL;
    j->refs = 2; /* the table, the caller */
    cJSON *o = record(j);
    char *doc = o ? cJSON_PrintUnformatted(o) : NULL;
    cJSON_Delete(o);
    /* in the table first: a worker here that claims the row finds this entry (and its
     * waiter) rather than making another */
    pthread_mutex_lock(&js->lock);
    insert(js, j);
    pthread_mutex_unlock(&js->lock);
    int r = doc ? jobs_db_insert(js->db, j->id, doc, j->mesh_id, j->created, js->srv->cfg.max_attempts,
                                 js->srv->cfg.queue) : -1;
    free(doc);
    pthread_mutex_lock(&js->lock);
    if (r != 0) unlink_job(js, j); /* nobody knows its id: nobody else holds it */
    else pthread_cond_signal(&js->work); /* a worker here may take it at once */
    pthread_mutex_unlock(&js->lock);
    if (r != 0) {
        job_free(js, j);
        return r == 1 ? SUBMIT_QUEUE_FULL : SUBMIT_NO_DATABASE;
    }
    log_event("info", "job", "id=%s op=%s mesh=%s status=queued", j->id, j->name, j->mesh_id);
    *out = j;
    return SUBMIT_OK;
}

enum submit_result jobs_submit(struct jobs *js, struct stored *input, const struct job_step *steps,
                               size_t nsteps, struct job **out)
{
    if (atomic_load(&js->srv->draining)) {
        store_release(js->srv->store, input);
        return SUBMIT_DRAINING;
    }
    if (store_full(js->srv->store)) {
        store_release(js->srv->store, input);
        return SUBMIT_STORE_FULL;
    }
    struct job *j = calloc(1, sizeof *j);
    if (!j || set_steps(j, steps, nsteps)) {
        free(j);
        store_release(js->srv->store, input);
        return SUBMIT_QUEUE_FULL;
    }
    store_new_id(j->id);
    snprintf(j->mesh_id, sizeof j->mesh_id, "%s", input->id);
    j->input = input;
    j->status = JOB_QUEUED;
    j->stage = "queued";
    j->created = log_wall_now();
    if (js->db) return submit_db(js, j, out);
    j->refs = 3; /* the table, the queue, the caller */
    /* accepted means written: the record goes to the data dir before the job is in the
     * queue (where a worker could take it); the queue is checked before and after */
    pthread_mutex_lock(&js->lock);
    enum submit_result why = js->draining ? SUBMIT_DRAINING
                             : js->qlen == js->qcap ? SUBMIT_QUEUE_FULL : SUBMIT_OK;
    pthread_mutex_unlock(&js->lock);
    if (why == SUBMIT_OK && persist(js, j)) why = SUBMIT_NO_STORAGE;
    int err = errno;
    pthread_mutex_lock(&js->lock);
    if (why == SUBMIT_OK && (js->qlen == js->qcap || js->draining)) {
        why = js->draining ? SUBMIT_DRAINING : SUBMIT_QUEUE_FULL;
        unpersist(js, j->id);
    }
    if (why != SUBMIT_OK) {
        pthread_mutex_unlock(&js->lock);
        j->input = NULL;
        store_release(js->srv->store, input);
        job_free(js, j);
        errno = err;
        return why;
    }
    insert(js, j);
    js->queue[(js->qhead + js->qlen) % js->qcap] = j;
    js->qlen++;
    pthread_cond_signal(&js->work);
    pthread_mutex_unlock(&js->lock);
    log_event("info", "job", "id=%s op=%s mesh=%s status=queued", j->id, j->name, j->mesh_id);
    *out = j;
    return SUBMIT_OK;
}

struct job *jobs_get(struct jobs *js, const char *id)
{
    if (js->db) return get_db(js, id);
    pthread_mutex_lock(&js->lock);
    struct job *j = find(js, id);
    if (j && is_final(j->status) && j->expires < log_wall_now()) j = NULL;
    if (j) j->refs++;
    pthread_mutex_unlock(&js->lock);
    return j;
}

void jobs_release(struct jobs *js, struct job *j)
{
    if (!j) return;
    pthread_mutex_lock(&js->lock);
    bool gone = unref(j);
    pthread_mutex_unlock(&js->lock);
    if (gone) job_free(js, j);
}

/* Take j out of the queue (lock held), so that its slot is free at once; drops the
 * queue's reference (the caller holds another). */
static void dequeue(struct jobs *js, struct job *j)
{
    size_t at = 0;
    while (at < js->qlen && js->queue[(js->qhead + at) % js->qcap] != j) at++;
    if (at == js->qlen) return;
    for (size_t i = at; i + 1 < js->qlen; i++)
        js->queue[(js->qhead + i) % js->qcap] = js->queue[(js->qhead + i + 1) % js->qcap];
    js->qlen--;
    j->refs--;
}

/* Cancel a queued job now (lock held). */
static void cancel_queued(struct jobs *js, struct job *j, const char *why)
{
    j->status = JOB_CANCELED;
    j->finished = log_wall_now();
    j->expires = j->finished + js->srv->cfg.result_ttl;
    set_error(j, PROBLEM_JOB_CANCELED, why, NULL, 0);
    wake_waiter(j);
}

/* jobs_cancel in the cluster: on the row (a running job's replica sees the request at
 * its next renewal, a quarter second later; this one's own jobs stop at once). */
static int cancel_db(struct jobs *js, const char *id)
{
    double now = log_wall_now();
    cJSON *p = problems_object(PROBLEM_JOB_CANCELED, "canceled by a DELETE before it started", NULL, 0, NULL);
    char *err = p ? cJSON_PrintUnformatted(p) : NULL;
    cJSON_Delete(p);
    int r = err ? jobs_db_cancel(js->db, id, now, now + js->srv->cfg.result_ttl, err) : -1;
    free(err);
    pthread_mutex_lock(&js->lock);
    struct job *j = find(js, id);
    if (j && r == 1 && j->here) atomic_store(&j->cancel, CANCEL_REQUESTED);
    if (j) j->refs++;
    pthread_mutex_unlock(&js->lock);
    if (j && r == 0) refresh(js, j);
    char name[160] = "unknown";
    if (j) snprintf(name, sizeof name, "%s", j->name);
    jobs_release(js, j);
    if (r == 0) {
        metrics_job(js->srv->metrics, name, "canceled", 0);
        log_event("info", "job", "id=%s op=%s status=canceled", id, name);
    }
    return r < 0 ? -3 : r == 0 ? 0 : r == 1 ? 1 : r == 2 ? -1 : -2;
}

int jobs_cancel(struct jobs *js, const char *id)
{
    if (js->db) return cancel_db(js, id);
    pthread_mutex_lock(&js->lock);
    struct job *j = find(js, id);
    int r = -1;
    struct stored *input = NULL;
    if (j && j->status == JOB_QUEUED) {
        cancel_queued(js, j, "canceled by a DELETE before it started");
        dequeue(js, j);
        input = j->input;
        j->input = NULL;
        r = 0;
    } else if (j && j->status == JOB_RUNNING) {
        atomic_store(&j->cancel, CANCEL_REQUESTED);
        r = 1;
    } else if (j) {
        r = -2;
    }
    if (input) j->refs++; /* held while it is written and logged below */
    pthread_mutex_unlock(&js->lock);
    if (input) {
        store_release(js->srv->store, input);
        persist(js, j);
        metrics_job(js->srv->metrics, j->name, "canceled", 0);
        log_event("info", "job", "id=%s op=%s status=canceled", j->id, j->name);
        jobs_release(js, j);
    }
    return r;
}

cJSON *jobs_describe(struct jobs *js, struct job *j)
{
    pthread_mutex_lock(&js->lock);
    cJSON *o = describe(j);
    pthread_mutex_unlock(&js->lock);
    return o;
}

bool jobs_finished(struct jobs *js, struct job *j)
{
    pthread_mutex_lock(&js->lock);
    bool f = is_final(j->status);
    pthread_mutex_unlock(&js->lock);
    return f;
}

bool jobs_wait(struct jobs *js, struct job *j, const struct job_waiter *w)
{
    pthread_mutex_lock(&js->lock);
    bool wait = !is_final(j->status);
    if (wait) {
        j->waiter = *w;
        w->suspend(w->ctx);
    }
    pthread_mutex_unlock(&js->lock);
    return wait;
}

void jobs_detach(struct jobs *js, struct job *j, const void *waiter_ctx)
{
    pthread_mutex_lock(&js->lock);
    if (j->waiter.ctx == waiter_ctx) j->waiter = (struct job_waiter){0};
    bool gone = unref(j);
    pthread_mutex_unlock(&js->lock);
    if (gone) job_free(js, j);
}

bool jobs_follow(struct jobs *js, struct job *j, struct job_watch *w, struct job_seen *seen, bool *final)
{
    pthread_mutex_lock(&js->lock);
    struct job_seen now = {(int)j->status, "", (int)(100 * j->progress)};
    snprintf(now.stage, sizeof now.stage, "%s", j->stage ? j->stage : "");
    bool changed = now.status != seen->status || now.percent != seen->percent ||
                   strcmp(now.stage, seen->stage) != 0;
    *final = is_final(j->status);
    if (changed) {
        *seen = now;
    } else {
        if (!w->linked) {
            w->next = j->watchers;
            j->watchers = w;
            w->linked = true;
        }
        w->suspend(w->ctx);
    }
    pthread_mutex_unlock(&js->lock);
    return changed;
}

void jobs_unfollow(struct jobs *js, struct job *j, struct job_watch *w)
{
    pthread_mutex_lock(&js->lock);
    for (struct job_watch **p = &j->watchers; w->linked && *p; p = &(*p)->next)
        if (*p == w) {
            *p = w->next;
            w->linked = false;
            break;
        }
    pthread_mutex_unlock(&js->lock);
}

void jobs_heartbeat(struct jobs *js)
{
    pthread_mutex_lock(&js->lock);
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct job *j = js->bucket[b]; j; j = j->next) notify_followers(j);
    pthread_mutex_unlock(&js->lock);
}

void jobs_expire(struct jobs *js, double now)
{
    struct job *dead = NULL;
    pthread_mutex_lock(&js->lock);
    for (size_t b = 0; b < BUCKETS; b++)
        for (struct job **p = &js->bucket[b]; *p;) {
            struct job *j = *p;
            /* in the cluster a copy of a job running elsewhere that nobody holds goes too
             * (jobs_get reads it again) */
            bool stale = js->db && !is_final(j->status) && !j->here;
            if ((stale || (is_final(j->status) && j->expires < now)) && j->refs == 1) {
                *p = j->next;
                js->count--;
                j->next = dead;
                dead = j;
            } else {
                p = &j->next;
            }
        }
    pthread_mutex_unlock(&js->lock);
    while (dead) {
        struct job *next = dead->next;
        if (!js->db) unpersist(js, dead->id);
        job_free(js, dead);
        dead = next;
    }
}

void jobs_drain(struct jobs *js, double grace)
{
    pthread_mutex_lock(&js->lock);
    js->draining = true;
    pthread_cond_broadcast(&js->work); /* the cluster's idle workers stop claiming */
    struct stored *inputs[1024];
    struct job *gone[1024]; /* held, to be written as canceled once the lock is let go */
    size_t ninputs = 0, canceled = 0, ngone = 0;
    char op[160] = ""; /* the last canceled job's name, for those past the 1024 held */
    for (size_t i = 0; i < js->qlen; i++) {
        struct job *j = js->queue[(js->qhead + i) % js->qcap];
        if (j->status != JOB_QUEUED) continue;
        cancel_queued(js, j, "the daemon is shutting down");
        canceled++;
        snprintf(op, sizeof op, "%s", j->name);
        if (ninputs < 1024) inputs[ninputs++] = j->input, j->input = NULL;
        if (ngone < 1024) j->refs++, gone[ngone++] = j;
    }
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += (time_t)grace;
    while (js->running > 0)
        if (pthread_cond_timedwait(&js->idle, &js->lock, &until) == ETIMEDOUT) break;
    if (js->running > 0) {
        for (size_t b = 0; b < BUCKETS; b++)
            for (struct job *j = js->bucket[b]; j; j = j->next)
                /* in the cluster the job is not canceled: it goes back to the queue */
                if (j->status == JOB_RUNNING && (!js->db || j->here))
                    atomic_store(&j->cancel, js->db ? CANCEL_DRAIN : CANCEL_REQUESTED);
        while (js->running > 0) pthread_cond_wait(&js->idle, &js->lock);
    }
    /* the cluster: jobs that go on elsewhere end nothing here; whoever waits for or
     * follows one is answered now (a 503 with the job's Location, the stream's end) */
    for (size_t b = 0; js->db && b < BUCKETS; b++)
        for (struct job *j = js->bucket[b]; j; j = j->next) {
            struct job_waiter w = j->waiter;
            j->waiter = (struct job_waiter){0};
            if (w.ctx) w.resume(w.ctx);
            notify_followers(j);
        }
    pthread_mutex_unlock(&js->lock);
    /* a restart finds them canceled, as they were, not interrupted */
    for (size_t i = 0; i < ngone; i++) {
        persist(js, gone[i]);
        metrics_job(js->srv->metrics, gone[i]->name, "canceled", 0);
        jobs_release(js, gone[i]);
    }
    for (size_t i = 0; i < ninputs; i++) store_release(js->srv->store, inputs[i]);
    for (size_t i = ngone; i < canceled; i++) metrics_job(js->srv->metrics, op, "canceled", 0);
}

void jobs_counts(struct jobs *js, size_t *queued, size_t *capacity, size_t *running,
                 size_t *held)
{
    if (js->db && jobs_db_counts(js->db, queued, running) == 0) {
        pthread_mutex_lock(&js->lock);
        *capacity = js->qcap;
        *held = js->count;
        pthread_mutex_unlock(&js->lock);
        return;
    }
    pthread_mutex_lock(&js->lock);
    size_t q = 0;
    for (size_t i = 0; i < js->qlen; i++)
        q += js->queue[(js->qhead + i) % js->qcap]->status == JOB_QUEUED;
    *queued = q;
    *capacity = js->qcap;
    *running = js->running;
    *held = js->count;
    pthread_mutex_unlock(&js->lock);
}

double jobs_retry_after(struct jobs *js)
{
    pthread_mutex_lock(&js->lock);
    /* a job's duration: the recent mean, but at least how long the running ones have run
     * so far (before any job has ended the mean says nothing); the new job would wait for
     * the queue ahead of it, a worker's share each */
    double d = js->mean_duration, now = log_wall_now();
    for (size_t b = 0; b < BUCKETS && js->running; b++)
        for (const struct job *j = js->bucket[b]; j; j = j->next)
            if (j->status == JOB_RUNNING && now - j->started > d) d = now - j->started;
    double t = d * (double)(js->qlen + 1) / (double)(js->nthreads ? js->nthreads : 1);
    pthread_mutex_unlock(&js->lock);
    return t < 1 ? 1 : ceil(t);
}
