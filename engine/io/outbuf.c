/* outbuf: the buffered writer (see outbuf.h); the small writes are inline there, the
 * flushes, the decimal integers and the numbers are here. */
#include "io/outbuf.h"

#include <errno.h>

void meshd_outbuf_init(meshd_outbuf *o, FILE *f, char *mem, size_t cap)
{
    o->f = f;
    o->b = mem;
    o->cap = cap;
    o->n = 0;
    o->error = 0;
}

void meshd_outbuf_flush(meshd_outbuf *o)
{
    if (o->n && !o->error && fwrite(o->b, 1, o->n, o->f) != o->n) o->error = errno ? errno : EIO;
    o->n = 0;
}

int meshd_outbuf_end(meshd_outbuf *o)
{
    meshd_outbuf_flush(o);
    if (!o->error && (fflush(o->f) != 0 || ferror(o->f))) o->error = errno ? errno : EIO;
    return o->error;
}

void meshd_outbuf_spill(meshd_outbuf *o, const void *p, size_t n)
{
    while (n > 0) {
        if (o->n == o->cap) meshd_outbuf_flush(o);
        size_t k = o->cap - o->n;
        if (k > n) k = n;
        memcpy(o->b + o->n, p, k);
        o->n += k;
        p = (const char *)p + k;
        n -= k;
    }
}

void meshd_outbuf_uint(meshd_outbuf *o, uint64_t u)
{
    char t[24];
    int n = 0;
    do t[n++] = (char)('0' + u % 10); while ((u /= 10) != 0);
    char *p = meshd_outbuf_room(o, (size_t)n);
    for (int i = 0; i < n; i++) p[i] = t[n - 1 - i];
    o->n += (size_t)n;
}

void meshd_outbuf_int(meshd_outbuf *o, int64_t v)
{
    if (v < 0) meshd_outbuf_char(o, '-');
    meshd_outbuf_uint(o, v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v);
}

void meshd_outbuf_number(meshd_outbuf *o, double x)
{
    o->n += meshd_number_format(meshd_outbuf_room(o, MESHD_NUMBER_BUF), x);
}
