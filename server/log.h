/* log: one structured line per event on stderr, key=value (logfmt):
 *   ts=2026-12-12T20:05:00.123Z level=info msg=request method=GET route=/v1/health ... */
#ifndef MESHD_SERVER_LOG_H
#define MESHD_SERVER_LOG_H

/* Write one line: level, msg, then the printf-formatted key=value pairs (may be ""). */
void log_event(const char *level, const char *msg, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Format the wall clock as RFC 3339 UTC with milliseconds into buf (>= 32 bytes). */
void log_time_rfc3339(double unix_seconds, char *buf);

/* Wall clock, seconds since the epoch. */
double log_wall_now(void);

#endif
