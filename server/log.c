#include "log.h"

#include <stdarg.h>
#include <stdio.h>
#include <time.h>

double log_wall_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void log_time_rfc3339(double t, char *buf)
{
    time_t secs = (time_t)t;
    int ms = (int)((t - (double)secs) * 1000);
    if (ms > 999) ms = 999;
    struct tm tm;
    gmtime_r(&secs, &tm);
    char full[96];
    snprintf(full, sizeof full, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
             tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
    snprintf(buf, 32, "%.31s", full);
}

void log_event(const char *level, const char *msg, const char *fmt, ...)
{
    char line[2048], ts[32];
    log_time_rfc3339(log_wall_now(), ts);
    int n = snprintf(line, sizeof line, "ts=%s level=%s msg=%s", ts, level, msg);
    if (n < 0 || (size_t)n >= sizeof line) return;
    if (fmt && fmt[0]) {
        line[n++] = ' ';
        va_list ap;
        va_start(ap, fmt);
        int m = vsnprintf(line + n, sizeof line - (size_t)n, fmt, ap);
        va_end(ap);
        if (m < 0) return;
        n += m;
        if ((size_t)n >= sizeof line - 1) n = (int)sizeof line - 2;
    }
    line[n++] = '\n';
    fwrite(line, 1, (size_t)n, stderr); /* one write per line: lines never interleave */
}
