#include "run.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

void meshd_run_init(meshd_run *run)
{
    memset(run, 0, sizeof *run);
    run->stage_hi = 1.0;
    run->stage = "";
}

static meshd_status vfail(meshd_run *run, meshd_status code, long line, const char *param,
                          const char *fmt, va_list ap)
{
    if (!run || run->status != MESHD_OK) return code;
    run->status = code;
    run->line = line;
    snprintf(run->param, sizeof run->param, "%s", param ? param : "");
    vsnprintf(run->message, sizeof run->message, fmt, ap);
    return code;
}

meshd_status meshd_fail(meshd_run *run, meshd_status code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(run, code, 0, NULL, fmt, ap);
    va_end(ap);
    return code;
}

meshd_status meshd_fail_line(meshd_run *run, meshd_status code, long line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(run, code, line, NULL, fmt, ap);
    va_end(ap);
    return code;
}

meshd_status meshd_fail_param(meshd_run *run, meshd_status code, const char *param,
                              const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfail(run, code, 0, param, fmt, ap);
    va_end(ap);
    return code;
}

void meshd_run_prefix(meshd_run *run, const char *fmt, ...)
{
    if (!run || run->status == MESHD_OK) return;
    char head[256], msg[sizeof run->message];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(head, sizeof head, fmt, ap);
    va_end(ap);
    size_t n = strlen(head);
    memcpy(msg, head, n);
    msg[n] = ':', msg[n + 1] = ' ';
    size_t room = sizeof msg - n - 3, len = strnlen(run->message, room); /* the tail may be cut */
    memcpy(msg + n + 2, run->message, len);
    msg[n + 2 + len] = 0;
    memcpy(run->message, msg, sizeof msg);
}

void meshd_run_clear(meshd_run *run)
{
    if (!run) return;
    run->status = MESHD_OK;
    run->message[0] = 0;
    run->param[0] = 0;
    run->line = 0;
}

/* Report fraction f, or the highest one reported before when f is lower. */
static void report(meshd_run *run, double f, const char *stage)
{
    if (f < run->reported) f = run->reported;
    run->reported = f;
    run->progress(run->progress_user, f, stage);
}

void meshd_run_stage(meshd_run *run, const char *name, double lo, double hi)
{
    if (!run) return;
    run->stage = name;
    run->stage_lo = lo;
    run->stage_hi = hi;
    if (run->progress) report(run, lo, name);
}

double meshd_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

meshd_status meshd_run_poll(meshd_run *run, size_t done, size_t total)
{
    if (!run) return MESHD_OK;
    /* real work every 256 calls, at the start and at the end of a loop: cheap enough for a
     * per-element call, and a loop that polls every few dozen elements still sees a cancel
     * within milliseconds */
    if ((++run->polls & 255) != 0 && done != 0 && done != total) return MESHD_OK;
    if (run->cancel && atomic_load_explicit(run->cancel, memory_order_relaxed))
        return meshd_fail(run, MESHD_E_CANCELED, "canceled during %s", run->stage);
    if (run->deadline > 0 && meshd_now() > run->deadline)
        return meshd_fail(run, MESHD_E_TIMEOUT, "deadline passed during %s", run->stage);
    if (run->progress) {
        double local = total ? (double)done / (double)total : 1.0;
        if (local > 1) local = 1;
        report(run, run->stage_lo + (run->stage_hi - run->stage_lo) * local, run->stage);
    }
    return MESHD_OK;
}

const char *meshd_status_name(meshd_status st)
{
    switch (st) {
    case MESHD_OK: return "ok";
    case MESHD_E_PARAM: return "bad parameter";
    case MESHD_E_INPUT: return "bad input";
    case MESHD_E_TOPOLOGY: return "unsupported topology";
    case MESHD_E_SOLVER: return "solver failed";
    case MESHD_E_NOMEM: return "out of memory";
    case MESHD_E_IO: return "i/o error";
    case MESHD_E_CANCELED: return "canceled";
    case MESHD_E_TIMEOUT: return "timed out";
    case MESHD_E_LIMIT: return "over limit";
    case MESHD_E_INTERNAL: return "internal error";
    }
    return "unknown";
}

meshd_run_scope meshd_run_enter(meshd_run *run)
{
    if (!run) return (meshd_run_scope){NULL, "", 0, 1};
    return (meshd_run_scope){run, run->stage, run->stage_lo, run->stage_hi};
}

void meshd_run_substage(const meshd_run_scope *scope, const char *name, double a, double b)
{
    double w = scope->hi - scope->lo;
    meshd_run_stage(scope->run, name, scope->lo + a * w, scope->lo + b * w);
}

void meshd_run_leave(const meshd_run_scope *scope)
{
    if (!scope->run) return;
    scope->run->stage = scope->stage;
    scope->run->stage_lo = scope->lo;
    scope->run->stage_hi = scope->hi;
}
