#include "io/png.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "alloc.h"

static uint32_t crc32_update(uint32_t c, const unsigned char *b, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        c ^= b[i];
        for (int k = 0; k < 8; k++) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
    }
    return c;
}

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v;
}

/* a colour ramp (dark blue - red - yellow - white) at t in [0, 1] */
static void ramp(double t, unsigned char *rgb)
{
    static const double k[5][3] = {{20, 20, 90}, {60, 80, 200}, {220, 50, 40}, {250, 200, 40}, {255, 255, 230}};
    t = fmin(fmax(t, 0), 1) * 4;
    int i = (int)t;
    if (i > 3) i = 3;
    double f = t - i;
    for (int c = 0; c < 3; c++) rgb[c] = (unsigned char)(k[i][c] + f * (k[i + 1][c] - k[i][c]) + 0.5);
}

meshd_status meshd_png_map(const double *map, unsigned w, unsigned h, unsigned char **png,
                           size_t *size, meshd_run *run)
{
    size_t row = 1 + 3 * (size_t)w, raw = row * h;
    size_t nblocks = raw / 65535 + 1;
    size_t zlen = 2 + raw + 5 * nblocks + 4;
    size_t total = 8 + 25 + 12 + zlen + 12;
    unsigned char *buf = meshd_malloc(total), *rawbuf = meshd_malloc(raw ? raw : 1);
    if (!buf || !rawbuf) {
        meshd_free(buf), meshd_free(rawbuf);
        return meshd_fail(run, MESHD_E_NOMEM, "PNG of %ux%u", w, h);
    }
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < (size_t)w * h; i++)
        if (map[i] > 0) lo = fmin(lo, log(map[i])), hi = fmax(hi, log(map[i]));
    if (!(hi > lo)) hi = lo + 1;
    for (unsigned y = 0; y < h; y++) {
        unsigned char *p = rawbuf + (size_t)(h - 1 - y) * row;
        p[0] = 0;
        for (unsigned x = 0; x < w; x++) {
            double v = map[(size_t)y * w + x];
            unsigned char *c = p + 1 + 3 * x;
            if (v > 0) ramp((log(v) - lo) / (hi - lo), c);
            else c[0] = c[1] = c[2] = 0;
        }
    }
    unsigned char *q = buf;
    memcpy(q, "\x89PNG\r\n\x1a\n", 8);
    q += 8;
    put32(q, 13);
    memcpy(q + 4, "IHDR", 4);
    put32(q + 8, w), put32(q + 12, h);
    q[16] = 8, q[17] = 2, q[18] = 0, q[19] = 0, q[20] = 0;
    put32(q + 21, crc32_update(0xffffffffu, q + 4, 17) ^ 0xffffffffu);
    q += 25;
    put32(q, (uint32_t)zlen);
    memcpy(q + 4, "IDAT", 4);
    unsigned char *z = q + 8;
    z[0] = 0x78, z[1] = 0x01;
    size_t o = 2, done = 0;
    uint32_t s1 = 1, s2 = 0;
    for (size_t b = 0; b < nblocks; b++) {
        size_t len = raw - done < 65535 ? raw - done : 65535;
        z[o] = b + 1 == nblocks ? 1 : 0;
        z[o + 1] = (unsigned char)len, z[o + 2] = (unsigned char)(len >> 8);
        z[o + 3] = (unsigned char)~len, z[o + 4] = (unsigned char)(~len >> 8);
        memcpy(z + o + 5, rawbuf + done, len);
        for (size_t i = 0; i < len; i++) {
            s1 = (s1 + rawbuf[done + i]) % 65521;
            s2 = (s2 + s1) % 65521;
        }
        o += 5 + len, done += len;
    }
    put32(z + o, s2 << 16 | s1);
    o += 4;
    put32(z + o, crc32_update(0xffffffffu, q + 4, 4 + zlen) ^ 0xffffffffu);
    q = z + o + 4;
    put32(q, 0);
    memcpy(q + 4, "IEND", 4);
    put32(q + 8, crc32_update(0xffffffffu, q + 4, 4) ^ 0xffffffffu);
    meshd_free(rawbuf);
    *png = buf;
    *size = total;
    return MESHD_OK;
}
