/* number: the locale-free number parser and the shortest round-trip formatter (see
 * number.h).
 *
 * Parsing, without the C library (locale-free and fast): decimal digits are accumulated
 * into a 64-bit mantissa m and scaled by a power of ten. When m < 2^53 and |e| <= 22 both
 * m and 10^|e| are exact doubles and one correctly rounded multiplication or division
 * gives the correctly rounded result (Clinger 1990). Otherwise, on x86, the same is done
 * in 80-bit extended precision (m < 2^64 and 10^|e| for |e| <= 27 are exact there) and the
 * result is rounded to double unless it sits exactly on a halfway point between two
 * doubles, where double rounding could be wrong (and only when long double really is
 * extended: not under valgrind, which emulates it with doubles). The remaining cases (more
 * than 19 significant digits, |e| > 27, halfway points) are rare in mesh files and go to
 * strtod_l with the "C" locale, so the result is always the correctly rounded double.
 *
 * Formatting uses the same exact operations the other way round (x * 10^k rounded to an
 * integer of 15, 16 or 17 digits, accepted when it reads back as x), with
 * snprintf("%.16e") as the exact fallback. */
#include "io/number.h"

#include <float.h>
#include <locale.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- parsing */

static const double pow10_d[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                   1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                   1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

#if (defined(__x86_64__) || defined(__i386__)) && LDBL_MANT_DIG == 64
#define HAVE_X87 1
static const long double pow10_ld[28] = {
    1e0L,  1e1L,  1e2L,  1e3L,  1e4L,  1e5L,  1e6L,  1e7L,  1e8L,  1e9L,
    1e10L, 1e11L, 1e12L, 1e13L, 1e14L, 1e15L, 1e16L, 1e17L, 1e18L, 1e19L,
    1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L};

/* Whether long double arithmetic really has a 64-bit significand right now: valgrind, for
 * one, emulates x87 with doubles, which would make the extended paths silently inexact.
 * Two operations, paid only on the rare paths that use extended precision. */
static bool x87_extended(void)
{
    volatile long double one = 1.0L, tiny = 0x1p-63L;
    return one + tiny != one;
}
#else
#define HAVE_X87 0
#endif

static inline bool is_digit(unsigned char c)
{
    return (unsigned)(c - '0') < 10u;
}

/* strtod in the "C" locale whatever the process locale is. glibc returns its static C
 * locale object for newlocale(..., "C", 0) without allocating. */
static double strtod_c(const char *s, char **end)
{
    locale_t c = newlocale(LC_ALL_MASK, "C", (locale_t)0);
    double v = c ? strtod_l(s, end, c) : strtod(s, end);
    if (c) freelocale(c);
    return v;
}

/* Whether the token at p (up to meshd_number_ends) spells nan, inf or infinity. */
static bool spells_nonfinite(const char *p)
{
    static const char *const words[] = {"nan", "inf", "infinity"};
    if (*p == '-' || *p == '+') p++;
    size_t n = 0;
    while (!meshd_number_ends((unsigned char)p[n]) && n < 9) n++;
    if ((n >= 4 && (p[0] | 0x20) == 'n' && (p[1] | 0x20) == 'a' && (p[2] | 0x20) == 'n' &&
         p[3] == '('))
        return true;
    for (size_t w = 0; w < 3; w++) {
        if (strlen(words[w]) != n) continue;
        size_t i = 0;
        while (i < n && (p[i] | 0x20) == words[w][i]) i++;
        if (i == n) return true;
    }
    return false;
}

const char *meshd_number_parse(const char *p, double *out, meshd_number_status *ns)
{
    const char *start = p;
    bool neg = false;
    if (*p == '-') {
        neg = true;
        p++;
    } else if (*p == '+') {
        p++;
    }
    uint64_t m = 0;
    int nd = 0;       /* significant digits in m */
    long e10 = 0;     /* value = m * 10^e10 */
    bool digits = false, inexact = false;
    for (; *p == '0'; p++) digits = true;
    for (; is_digit((unsigned char)*p); p++) {
        digits = true;
        if (nd < 19) {
            m = 10 * m + (uint64_t)(*p - '0');
            nd++;
        } else {
            e10++;
            if (*p != '0') inexact = true;
        }
    }
    if (*p == '.') {
        p++;
        if (nd == 0)
            for (; *p == '0'; p++) {
                digits = true;
                e10--;
            }
        for (; is_digit((unsigned char)*p); p++) {
            digits = true;
            if (nd < 19) {
                m = 10 * m + (uint64_t)(*p - '0');
                nd++;
                e10--;
            } else if (*p != '0') {
                inexact = true;
            }
        }
    }
    if (!digits) {
        *ns = spells_nonfinite(start) ? MESHD_NUMBER_NONFINITE : MESHD_NUMBER_BAD;
        return p;
    }
    if (*p == 'e' || *p == 'E') {
        p++;
        bool eneg = false;
        if (*p == '-') {
            eneg = true;
            p++;
        } else if (*p == '+') {
            p++;
        }
        if (!is_digit((unsigned char)*p)) {
            *ns = MESHD_NUMBER_BAD;
            return p;
        }
        long x = 0;
        for (; is_digit((unsigned char)*p); p++)
            if (x < 100000) x = 10 * x + (*p - '0');
        e10 += eneg ? -x : x;
    }
    if (!meshd_number_ends((unsigned char)*p)) {
        *ns = MESHD_NUMBER_BAD;
        return p;
    }

    double v = 0;
    bool done = false;
    if (m == 0) {
        done = true;
    } else if (!inexact && m <= (UINT64_C(1) << 53) && e10 >= -22 && e10 <= 22) {
        v = e10 < 0 ? (double)m / pow10_d[-e10] : (double)m * pow10_d[e10];
        done = true;
    }
#if HAVE_X87
    else if (!inexact && e10 >= -27 && e10 <= 27 && x87_extended()) {
        long double r = e10 < 0 ? (long double)m / pow10_ld[-e10] : (long double)m * pow10_ld[e10];
        uint64_t sig;
        memcpy(&sig, &r, sizeof sig);   /* x87 layout: the 64-bit significand comes first */
        if ((sig & 0x7ff) != 0x400) {   /* not on a halfway point between two doubles */
            v = (double)r;
            done = true;
        }
    }
#endif
    if (!done) {
        char *end;
        v = strtod_c(start, &end);      /* sign included */
        if (end != p) {
            *ns = MESHD_NUMBER_BAD;
            return p;
        }
    } else if (neg) {
        v = -v;
    }
    *ns = isfinite(v) ? MESHD_NUMBER_OK : MESHD_NUMBER_NONFINITE;
    *out = v;
    return p;
}

/* ---------------------------------------------------------------- formatting */

/* value = 0.d[0]d[1]... * 10^(e+1), i.e. d[0] is the digit of 10^e; nd digits. */
static size_t emit_digits(char *o, const char *d, int nd, int e)
{
    char *p = o;
    while (nd > 1 && d[nd - 1] == '0') nd--;
    if (e >= -5 && e < 17) {
        if (e < 0) {
            *p++ = '0';
            *p++ = '.';
            for (int i = -1; i > e; i--) *p++ = '0';
            memcpy(p, d, (size_t)nd);
            p += nd;
        } else {
            for (int i = 0; i <= e; i++) *p++ = i < nd ? d[i] : '0';
            if (nd > e + 1) {
                *p++ = '.';
                memcpy(p, d + e + 1, (size_t)(nd - e - 1));
                p += nd - e - 1;
            }
        }
    } else {
        *p++ = d[0];
        if (nd > 1) {
            *p++ = '.';
            memcpy(p, d + 1, (size_t)(nd - 1));
            p += nd - 1;
        }
        *p++ = 'e';
        unsigned ue = (unsigned)(e < 0 ? -e : e);
        if (e < 0) *p++ = '-';
        char t[8];
        int n = 0;
        do t[n++] = (char)('0' + ue % 10); while ((ue /= 10) != 0);
        while (n) *p++ = t[--n];
    }
    *p = 0;
    return (size_t)(p - o);
}

/* 10^-5 .. 10^17, for the decimal exponent of numbers in the fast paths */
static const double dec_pow[23] = {1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1e0,  1e1,  1e2,
                                   1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10,
                                   1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17};

/* floor(log10(x)) for x in [1e-5, 1e17): an estimate from the binary exponent, corrected. */
static int decimal_exponent(double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int b2 = (int)(bits >> 52) - 1023;          /* x is positive and normal here */
    int e = (b2 * 1233 - (b2 < 0 ? 4095 : 0)) / 4096;   /* ~ floor(b2 * log10(2)) */
    if (e < -5) e = -5;
    if (e > 16) e = 16;
    while (e < 16 && x >= dec_pow[e + 6]) e++;
    while (e > -5 && x < dec_pow[e + 5]) e--;
    return e;
}

/* The decimal digits of n into d; returns their count. */
static int utoa_digits(char *d, uint64_t n)
{
    char t[24];
    int nd = 0;
    do t[nd++] = (char)('0' + n % 10); while ((n /= 10) != 0);
    for (int i = 0; i < nd; i++) d[i] = t[nd - 1 - i];
    return nd;
}

#if HAVE_X87
/* n = round(x * 10^k) in extended precision (exact operands, one rounding; k may be
 * negative). 1 when the decimal n * 10^-k reads back as x by the reader's rule (exact for
 * |k| <= 27), 0 when it does not, -1 when it lies on a halfway point between two doubles,
 * where only an exact conversion can tell. */
static int x87_digits(double x, int k, uint64_t *n)
{
    long double s = k >= 0 ? (long double)x * pow10_ld[k] : (long double)x / pow10_ld[-k];
    if (!(s < 1.8e19L)) return 0;
    uint64_t u = (uint64_t)(s + 0.5L);
    long double back = k >= 0 ? (long double)u / pow10_ld[k] : (long double)u * pow10_ld[-k];
    uint64_t sig;
    memcpy(&sig, &back, sizeof sig);
    if ((sig & 0x7ff) == 0x400) return -1;
    if ((double)back != x) return 0;
    *n = u;
    return 1;
}
#endif

size_t meshd_number_format(char *buf, double x)
{
    char *p = buf;
    if (isnan(x)) {
        memcpy(buf, "nan", 4);
        return 3;
    }
    if (signbit(x)) {
        *p++ = '-';
        x = -x;
    }
    if (isinf(x)) {
        memcpy(p, "inf", 4);
        return (size_t)(p - buf) + 3;
    }
    if (x == 0) {
        memcpy(p, "0", 2);
        return (size_t)(p - buf) + 1;
    }
    char d[24];
    if (x >= 1e-5 && x < 1e17) {
        int e = decimal_exponent(x);
        if (e <= 14) {
            /* 15 significant digits as an integer n = round(x * 10^k); when n / 10^k (exact
             * operands, one rounding) gives x back, the decimal n * 10^-k is the short form
             * (any shorter one shows up as trailing zeros of n) */
            int k = 14 - e;
            double n = floor(x * pow10_d[k] + 0.5);
            if (n / pow10_d[k] == x) {
                int nd = utoa_digits(d, (uint64_t)n);
                return (size_t)(p - buf) + emit_digits(p, d, nd, nd - 1 - k);
            }
        }
#if HAVE_X87
        for (int want = e <= 14 ? 16 : 15; want <= 17 && x87_extended(); want++) {
            int k = want - 1 - e;
            uint64_t n;
            int r = k >= -27 && k <= 27 ? x87_digits(x, k, &n) : -1;
            if (r < 0) break;   /* to the exact path below */
            if (r > 0) {
                int nd = utoa_digits(d, n);
                return (size_t)(p - buf) + emit_digits(p, d, nd, nd - 1 - k);
            }
        }
#endif
    }
    /* 17 correctly rounded digits from the C library, then the fewest digits that read
     * back as x (checked with the reader's own parser): 15 or 16 for normal numbers (a
     * shorter form shows up as trailing zeros), any count for subnormals */
    char t[48];
    snprintf(t, sizeof t, "%.16e", x);
    int nd = 0;
    const char *q = t;
    for (; *q && *q != 'e' && *q != 'E'; q++)
        if (is_digit((unsigned char)*q) && nd < 17) d[nd++] = *q;
    int e = *q ? atoi(q + 1) : 0;
    for (int want = x < DBL_MIN ? 1 : 15; want < nd; want++) {
        /* round half up on the 17-digit string; when the dropped digits are exactly
         * 5000.., x itself may lie below the half, so rounding down is tried too */
        bool tie = d[want] == '5';
        for (int i = want + 1; i < nd && tie; i++) tie = d[i] == '0';
        for (int down = 0; down <= (tie ? 1 : 0); down++) {
            char c[24];
            int ce = e;
            memcpy(c, d, (size_t)want);
            if (d[want] >= '5' && !down) {
                int i = want - 1;
                while (i >= 0 && c[i] == '9') c[i--] = '0';
                if (i >= 0) {
                    c[i]++;
                } else {
                    c[0] = '1';
                    ce++;
                }
            }
            char s[48];
            int n = 0;
            s[n++] = c[0];
            s[n++] = '.';
            memcpy(s + n, c + 1, (size_t)(want - 1));
            n += want - 1;
            snprintf(s + n, sizeof s - (size_t)n, "e%d", ce);
            double y;
            meshd_number_status ns;
            meshd_number_parse(s, &y, &ns);
            if (ns == MESHD_NUMBER_OK && y == x)
                return (size_t)(p - buf) + emit_digits(p, c, want, ce);
        }
    }
    return (size_t)(p - buf) + emit_digits(p, d, nd, e);
}
