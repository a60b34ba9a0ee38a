/* outbuf: the one buffered writer of the OBJ, PLY and JSON writers. Bytes collect in a
 * buffer the caller provides and go to the FILE when it is full. A failed write sets a
 * sticky error (the errno of the first failure) and everything after it is dropped, so a
 * writer writes without checking and asks once, at the end (meshd_outbuf_end). Text
 * (strings, integers, shortest round-trip numbers) and little-endian binary values (the
 * same bytes on any host). */
#ifndef MESHD_OUTBUF_H
#define MESHD_OUTBUF_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "io/number.h"

/* The mesh writers' buffer size (allocated, not on a worker thread's stack). */
#define MESHD_OUTBUF_SIZE ((size_t)1 << 15)

typedef struct meshd_outbuf {
    FILE *f;
    char *b;          /* the buffer, cap bytes */
    size_t cap, n;    /* n bytes of it wait to be written */
    int error;        /* 0, or the errno of the first failed write; sticky: later output is
                       * dropped */
} meshd_outbuf;

/* Start writing to f through mem.
 * o:   the writer to set up.
 * f:   the destination, borrowed; it is written to only by meshd_outbuf_flush/_end.
 * mem: the buffer, borrowed for the writer's life.
 * cap: its size: at least MESHD_NUMBER_BUF when numbers are written, and at least the
 *      largest `need` passed to meshd_outbuf_room. */
void meshd_outbuf_init(meshd_outbuf *o, FILE *f, char *mem, size_t cap);

/* Hand the buffered bytes to the FILE (fwrite; no fflush). A short write sets o->error;
 * once it is set the buffered bytes are dropped instead. */
void meshd_outbuf_flush(meshd_outbuf *o);

/* Finish: meshd_outbuf_flush, then (unless an error is already recorded) fflush the FILE
 * and check its error indicator, so an error of the FILE before or after counts too.
 * Returns 0, or the recorded errno (EIO when the C library left errno 0). */
int meshd_outbuf_end(meshd_outbuf *o);

/* The rest of meshd_outbuf_bytes when the data does not fit in the buffer's free space:
 * any length, in buffer-sized pieces. */
void meshd_outbuf_spill(meshd_outbuf *o, const void *p, size_t n);

/* Room for need bytes (need <= cap) at o->b + o->n, flushing first when the buffer has
 * less; the caller writes there and adds what it wrote to o->n. */
static inline char *meshd_outbuf_room(meshd_outbuf *o, size_t need)
{
    if (o->n + need > o->cap) meshd_outbuf_flush(o);
    return o->b + o->n;
}

/* n bytes from p (any length). */
static inline void meshd_outbuf_bytes(meshd_outbuf *o, const void *p, size_t n)
{
    if (n <= o->cap - o->n) {
        memcpy(o->b + o->n, p, n);
        o->n += n;
    } else {
        meshd_outbuf_spill(o, p, n);
    }
}

/* The NUL-terminated string s (without the NUL). */
static inline void meshd_outbuf_str(meshd_outbuf *o, const char *s)
{
    meshd_outbuf_bytes(o, s, strlen(s));
}

/* One byte. */
static inline void meshd_outbuf_char(meshd_outbuf *o, char c)
{
    *meshd_outbuf_room(o, 1) = c;
    o->n++;
}

/* u in decimal. */
void meshd_outbuf_uint(meshd_outbuf *o, uint64_t u);

/* v in decimal, with '-' when negative. */
void meshd_outbuf_int(meshd_outbuf *o, int64_t v);

/* x in the shortest form that reads back as x (meshd_number_format: also "nan", "inf",
 * "-inf", "-0"; a writer that cannot carry those checks first). */
void meshd_outbuf_number(meshd_outbuf *o, double x);

/* u as 4 bytes, least significant first. */
static inline void meshd_outbuf_u32le(meshd_outbuf *o, uint32_t u)
{
    unsigned char *p = (unsigned char *)meshd_outbuf_room(o, 4);
    p[0] = (unsigned char)u;
    p[1] = (unsigned char)(u >> 8);
    p[2] = (unsigned char)(u >> 16);
    p[3] = (unsigned char)(u >> 24);
    o->n += 4;
}

/* u as 8 bytes, least significant first. */
static inline void meshd_outbuf_u64le(meshd_outbuf *o, uint64_t u)
{
    unsigned char *p = (unsigned char *)meshd_outbuf_room(o, 8);
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(u >> (8 * i));
    o->n += 8;
}

/* x as an IEEE double, little-endian. */
static inline void meshd_outbuf_f64le(meshd_outbuf *o, double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    meshd_outbuf_u64le(o, u);
}

/* x rounded to an IEEE float, little-endian. */
static inline void meshd_outbuf_f32le(meshd_outbuf *o, double x)
{
    float f = (float)x;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    meshd_outbuf_u32le(o, u);
}

#endif
