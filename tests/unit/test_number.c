/* Tests of engine/io/number: the parser gives the double strtod gives (the correctly
 * rounded one) on hand-picked and random numbers, stops where its syntax says and tells
 * bad from non-finite; the formatter writes the shortest text that reads back as the same
 * double, through the C library and through the parser itself. */
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "io/number.h"


/* s parses as a finite number that ends at s + strlen(s); its value. */
static double parse_ok(const char *s)
{
    double x = -12345;
    meshd_number_status ns;
    const char *end = meshd_number_parse(s, &x, &ns);
    if (ns != MESHD_NUMBER_OK) fail_msg("'%s' did not parse (status %d)", s, (int)ns);
    if (end != s + strlen(s)) fail_msg("'%s' parsed up to offset %td", s, end - s);
    return x;
}

static void test_parse_gives_the_nearest_double(void **state)
{
    (void)state;
    static const char *nums[] = {
        "0.348799", "-1.5e-3", "1E+2", "+3", ".5", "5.", "-0.0", "0", "1e-30", "123456789012",
        "0.1", "0.2", "0.3", "2.2250738585072014e-308", "1.7976931348623157e308",
        "4.9406564584124654e-324", "9007199254740993", "12345678901234567890123",
        "0.1234567890123456789", "3.141592653589793238462643383279", "1e22", "1e23",
        "8.98846567431158e307", "-2.5e-5", "0.000001", "1.00000000000000000000000001",
        "7.0000000000000000000000000000000000000000001", "1e-400", "6.02214076e23",
        "0.9999999999999999", "0.99999999999999995", "2.675", "1.0000000000000002",
        "123456.78901234567", "00000.5000", "1e0000000000000000000001",
    };
    for (size_t i = 0; i < sizeof nums / sizeof *nums; i++)
        assert_same_double(parse_ok(nums[i]), strtod(nums[i], NULL));
}

/* Random doubles printed with 17, 15, 9 and 6 digits (and as %e) read back exactly as
 * strtod reads them: the fast path, the extended-precision path and the fallback agree. */
static void test_parse_random_numbers_match_strtod(void **state)
{
    (void)state;
    uint64_t seed = 0x9e3779b97f4a7c15u;
    for (int i = 0; i < 60000; i++) {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        double x;
        if (i % 3 == 0) {
            uint64_t bits = seed & ~(UINT64_C(0x7ff) << 52);
            bits |= (uint64_t)(1023 - 40 + (int)(seed >> 56) % 80) << 52;  /* 1e-12 .. 1e12 */
            memcpy(&x, &bits, 8);
        } else {
            uint64_t bits = seed;
            memcpy(&x, &bits, 8);
            if (!isfinite(x)) x = 1.0 / (double)(seed | 1);
        }
        static const char *fmts[] = {"%.17g", "%.15g", "%.9g", "%.6f", "%.16e", "%.3g"};
        char s[400];
        snprintf(s, sizeof s, fmts[i % 6], x);
        assert_same_double(parse_ok(s), strtod(s, NULL));
    }
}

/* A number ends at whitespace, '#', '\\' or NUL (meshd_number_ends); anything else right
 * after it makes it bad, and the position returned is where the number stopped. */
static void test_parse_stops_at_a_token_end(void **state)
{
    (void)state;
    static const struct { const char *s; size_t len; } ok[] = {
        {"1.5 2", 3}, {"1.5\n", 3}, {"1.5\t", 3}, {"1.5\r\n", 3}, {"-2#comment", 2},
        {"7\\\n", 1}, {"1e5\v", 3}, {"0.25\f", 4},
    };
    for (size_t i = 0; i < sizeof ok / sizeof *ok; i++) {
        double x;
        meshd_number_status ns;
        const char *end = meshd_number_parse(ok[i].s, &x, &ns);
        assert_int_equal(ns, MESHD_NUMBER_OK);
        assert_int_equal(end - ok[i].s, ok[i].len);
    }
    for (int c = 0; c < 256; c++)
        assert_int_equal(meshd_number_ends((unsigned char)c),
                         c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '\v' ||
                             c == '\f' || c == '#' || c == '\\' || c == 0);
}

static void test_parse_tells_bad_from_nonfinite(void **state)
{
    (void)state;
    static const char *bad[] = {
        "", "-", "+", ".", "-.", "e5", "1.5e", "1e+", "1e-", "0x10", "0x1p3", "1,5", "1.5x",
        "--1", "+-1", "1..2", "abc", "nanx", "in", "infinit", "1f", "١",
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        double x;
        meshd_number_status ns;
        meshd_number_parse(bad[i], &x, &ns);
        if (ns != MESHD_NUMBER_BAD) fail_msg("'%s': status %d, expected bad", bad[i], (int)ns);
    }
    static const char *nonfinite[] = {
        "nan", "NaN", "-nan", "+NAN", "inf", "-inf", "Inf", "INFINITY", "-Infinity",
        "nan(0x8000)", "1e400", "-1e309", "1.7976931348623159e308",
    };
    for (size_t i = 0; i < sizeof nonfinite / sizeof *nonfinite; i++) {
        double x;
        meshd_number_status ns;
        meshd_number_parse(nonfinite[i], &x, &ns);
        if (ns != MESHD_NUMBER_NONFINITE)
            fail_msg("'%s': status %d, expected non-finite", nonfinite[i], (int)ns);
    }
    /* underflow is a finite number: zero of the right sign */
    assert_same_double(parse_ok("1e-400"), 0.0);
    assert_same_double(parse_ok("-1e-400"), -0.0);
}

static size_t significant_digits(const char *s)
{
    size_t n = 0, at_last = 0;
    bool first = false;
    for (; *s && *s != 'e'; s++) {
        if (*s < '0' || *s > '9') continue;
        if (*s != '0') first = true;
        if (first) n++;
        if (*s != '0') at_last = n;
    }
    return at_last;
}

static void test_format_is_the_shortest_round_trip(void **state)
{
    (void)state;
    static const struct { double x; const char *s; } known[] = {
        {0, "0"}, {-0.0, "-0"}, {1, "1"}, {-1.5, "-1.5"}, {0.1, "0.1"}, {0.348799, "0.348799"},
        {1e-5, "0.00001"}, {1.5e-7, "1.5e-7"}, {123456789, "123456789"}, {1e21, "1e21"},
        {1e16, "10000000000000000"}, {1e17, "1e17"}, {0.30000000000000004, "0.30000000000000004"},
        {4.9406564584124654e-324, "5e-324"}, {1.7976931348623157e308, "1.7976931348623157e308"},
        {NAN, "nan"}, {INFINITY, "inf"}, {-INFINITY, "-inf"}, {-37.83, "-37.83"},
        {2.5e-5, "0.000025"}, {1e15, "1000000000000000"}, {123.456, "123.456"},
    };
    for (size_t i = 0; i < sizeof known / sizeof *known; i++) {
        char buf[MESHD_NUMBER_BUF];
        size_t n = meshd_number_format(buf, known[i].x);
        assert_int_equal(n, strlen(buf));
        if (strcmp(buf, known[i].s) != 0)
            fail_msg("%.17g formatted as '%s', expected '%s'", known[i].x, buf, known[i].s);
    }
    uint64_t seed = 777;
    for (int i = 0; i < 200000; i++) {
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        double x;
        uint64_t bits = seed;
        if (i % 4 == 1) bits = (bits & ~(UINT64_C(0x7ff) << 52)) | (UINT64_C(1000) << 52);
        memcpy(&x, &bits, 8);
        if (i % 4 == 2) x = (double)(int64_t)(seed >> 30) / 1e6;
        if (i % 4 == 3) x = (double)(seed >> 11) * 0x1p-53;
        if (!isfinite(x)) continue;
        char buf[MESHD_NUMBER_BUF], ref[40];
        size_t n = meshd_number_format(buf, x);
        assert_true(n < MESHD_NUMBER_BUF);
        assert_same_double(strtod(buf, NULL), x);
        /* no longer than the shortest %.{15,16,17}g that round-trips */
        for (int p = 15; p <= 17; p++) {
            snprintf(ref, sizeof ref, "%.*g", p, x);
            if (strtod(ref, NULL) == x) break;
        }
        /* significant digits: from the first to the last nonzero digit of the mantissa
         * (fixed notation adds zeros on either side: "0.00001", "71998378712076830") */
        size_t sig = significant_digits(buf), rsig = significant_digits(ref);
        if (sig > rsig) fail_msg("%.17g formatted as '%s', longer than '%s'", x, buf, ref);
    }
}

/* What the writers print, the readers read back bit for bit: subnormals, the extremes,
 * negative zero and random bit patterns. */
static void test_format_reads_back_through_the_parser(void **state)
{
    (void)state;
    static const double edge[] = {
        -0.0, 5e-324, -5e-324, 2.2250738585072009e-308, 2.2250738585072014e-308,
        1.7976931348623157e308, -1.7976931348623157e308, 1e-5, 9.999999999999999e-6, 1e17,
        99999999999999984.0, 0.1, 1.0 / 3.0,
    };
    for (size_t i = 0; i < sizeof edge / sizeof *edge; i++) {
        char buf[MESHD_NUMBER_BUF];
        meshd_number_format(buf, edge[i]);
        assert_same_double(parse_ok(buf), edge[i]);
    }
    uint64_t seed = 12345;
    for (int i = 0; i < 100000; i++) {
        seed = seed * 6364136223846793005u + 1442695040888963407u;
        double x;
        memcpy(&x, &seed, 8);
        if (!isfinite(x)) continue;
        char buf[MESHD_NUMBER_BUF];
        meshd_number_format(buf, x);
        assert_same_double(parse_ok(buf), x);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_gives_the_nearest_double),
        cmocka_unit_test(test_parse_random_numbers_match_strtod),
        cmocka_unit_test(test_parse_stops_at_a_token_end),
        cmocka_unit_test(test_parse_tells_bad_from_nonfinite),
        cmocka_unit_test(test_format_is_the_shortest_round_trip),
        cmocka_unit_test(test_format_reads_back_through_the_parser),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
