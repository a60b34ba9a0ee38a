/* Tests of engine/io/outbuf: what goes in comes out byte for byte, across buffer
 * boundaries and in every form (strings, long byte runs, integers, numbers, little-endian
 * values); a failed write is recorded once, sticks, and is what meshd_outbuf_end returns,
 * whether it happens while the buffer spills or only at the final fflush. */
#include <errno.h>
#include <stdint.h>
#include <string.h>

#include "testutil.h"

#include "io/outbuf.h"
#include "shapes.h"

/* A FILE that collects into memory (open_memstream). */
typedef struct sink {
    FILE *f;
    char *data;
    size_t size;
} sink;

static void sink_open(sink *s)
{
    s->data = NULL;
    s->size = 0;
    s->f = open_memstream(&s->data, &s->size);
    assert_non_null(s->f);
}

static void sink_close(sink *s)
{
    fclose(s->f);
    free(s->data);
}

/* Everything the writer can put, once through a buffer of cap bytes; the expected bytes
 * are built by hand in want. */
static void write_everything(meshd_outbuf *o, char *want, size_t *wn)
{
    size_t n = 0;
#define WANT(p, k) (memcpy(want + n, (p), (k)), n += (k))
    meshd_outbuf_str(o, "ply\n");
    WANT("ply\n", 4);
    char run[300];
    for (size_t i = 0; i < sizeof run; i++) run[i] = (char)('a' + i % 26);
    meshd_outbuf_bytes(o, run, sizeof run);   /* longer than the buffer */
    WANT(run, sizeof run);
    meshd_outbuf_char(o, '\0');
    WANT("", 1);
    meshd_outbuf_uint(o, 0);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_uint(o, UINT64_MAX);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_int(o, INT64_MIN);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_int(o, -7);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_number(o, 0.1);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_number(o, -0.0);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_number(o, 1.7976931348623157e308);
    meshd_outbuf_char(o, ' ');
    meshd_outbuf_number(o, NAN);
    static const char text[] =
        "0 18446744073709551615 -9223372036854775808 -7 0.1 -0 1.7976931348623157e308 nan";
    WANT(text, sizeof text - 1);
    meshd_outbuf_u32le(o, 0x04030201u);
    WANT("\x01\x02\x03\x04", 4);
    meshd_outbuf_f64le(o, 1.0);   /* 0x3ff0000000000000 */
    WANT("\x00\x00\x00\x00\x00\x00\xf0\x3f", 8);
    meshd_outbuf_f32le(o, -2.0);  /* 0xc0000000 */
    WANT("\x00\x00\x00\xc0", 4);
    for (int i = 0; i < 1000; i++) {
        meshd_outbuf_number(o, i * 0.25);
        char t[40];
        int k = snprintf(t, sizeof t, "%g", i * 0.25);
        WANT(t, (size_t)k);
    }
#undef WANT
    *wn = n;
}

static void test_bytes_come_out_as_written_for_any_buffer_size(void **state)
{
    (void)state;
    static const size_t caps[] = {MESHD_NUMBER_BUF, 33, 64, 100, 4096, MESHD_OUTBUF_SIZE};
    char *want = malloc(20000);
    assert_non_null(want);
    for (size_t c = 0; c < sizeof caps / sizeof *caps; c++) {
        char *mem = malloc(caps[c]);
        assert_non_null(mem);
        sink s;
        sink_open(&s);
        meshd_outbuf o;
        meshd_outbuf_init(&o, s.f, mem, caps[c]);
        size_t wn;
        write_everything(&o, want, &wn);
        assert_int_equal(meshd_outbuf_end(&o), 0);
        assert_int_equal(o.error, 0);
        if (s.size != wn || memcmp(s.data, want, wn) != 0)
            fail_msg("buffer of %zu bytes: %zu bytes out, %zu expected", caps[c], s.size, wn);
        sink_close(&s);
        free(mem);
    }
    free(want);
}

static void test_nothing_reaches_the_file_before_a_flush(void **state)
{
    (void)state;
    char mem[64];
    sink s;
    sink_open(&s);
    meshd_outbuf o;
    meshd_outbuf_init(&o, s.f, mem, sizeof mem);
    meshd_outbuf_str(&o, "hello");
    fflush(s.f);
    assert_int_equal(s.size, 0);
    meshd_outbuf_flush(&o);
    fflush(s.f);
    assert_int_equal(s.size, 5);
    assert_memory_equal(s.data, "hello", 5);
    sink_close(&s);
}

static FILE *open_full(void)
{
    FILE *f = fopen("/dev/full", "w");
    if (!f) print_message("skipping: /dev/full not available\n");
    return f;
}

/* More than the buffer holds: the failure happens while writing and is kept. */
static void test_write_failure_while_spilling_is_reported(void **state)
{
    (void)state;
    FILE *f = open_full();
    if (!f) return;
    setvbuf(f, NULL, _IONBF, 0);   /* every fwrite reaches the device */
    char mem[64];
    meshd_outbuf o;
    meshd_outbuf_init(&o, f, mem, sizeof mem);
    for (int i = 0; i < 100; i++) meshd_outbuf_str(&o, "0123456789");
    assert_int_equal(o.error, ENOSPC);
    /* sticky: later output is dropped, the first error stays */
    for (int i = 0; i < 100; i++) meshd_outbuf_number(&o, i);
    assert_true(o.n <= sizeof mem);
    assert_int_equal(o.error, ENOSPC);
    assert_int_equal(meshd_outbuf_end(&o), ENOSPC);
    fclose(f);
}

/* Less than the FILE's own buffer: nothing fails until the final fflush, which end checks. */
static void test_write_failure_at_the_end_is_reported(void **state)
{
    (void)state;
    FILE *f = open_full();
    if (!f) return;
    char mem[64];
    meshd_outbuf o;
    meshd_outbuf_init(&o, f, mem, sizeof mem);
    meshd_outbuf_str(&o, "v 0 0 0\n");
    meshd_outbuf_flush(&o);
    assert_int_equal(o.error, 0);   /* stdio took it into its buffer */
    assert_int_equal(meshd_outbuf_end(&o), ENOSPC);
    fclose(f);
}

/* The three mesh writers go through it and turn its error into MESHD_E_IO with the cause. */
static void test_mesh_writers_report_the_cause(void **state)
{
    (void)state;
    meshd_run run;
    meshd_run_init(&run);
    meshd_mesh *m = meshd_shape_grid(40, &run);   /* more than one 32 KiB buffer of text */
    assert_non_null(m);
    static const meshd_format formats[] = {MESHD_FORMAT_OBJ, MESHD_FORMAT_PLY, MESHD_FORMAT_JSON};
    static const char *names[] = {"error writing OBJ: ", "error writing PLY: ",
                                  "error writing JSON: "};
    for (size_t i = 0; i < 3; i++) {
        FILE *f = open_full();
        if (!f) break;
        meshd_run_init(&run);
        assert_int_equal(meshd_io_write(f, formats[i], m, NULL, &run), MESHD_E_IO);
        char want[200];
        snprintf(want, sizeof want, "%s%s", names[i], strerror(ENOSPC));
        assert_string_equal(run.message, want);
        fclose(f);
    }
    meshd_mesh_free(m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bytes_come_out_as_written_for_any_buffer_size),
        cmocka_unit_test(test_nothing_reaches_the_file_before_a_flush),
        cmocka_unit_test(test_write_failure_while_spilling_is_reported),
        cmocka_unit_test(test_write_failure_at_the_end_is_reported),
        cmocka_unit_test(test_mesh_writers_report_the_cause),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
