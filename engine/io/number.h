/* number: the readers' and writers' numbers. A locale-free decimal parser that gives the
 * correctly rounded double (Clinger 1990: exact fast paths, strtod_l in the "C" locale for
 * the rare rest), the shortest round-trip formatter the OBJ and JSON writers print with,
 * and the read limits every reader takes. */
#ifndef MESHD_NUMBER_H
#define MESHD_NUMBER_H

#include <stdbool.h>
#include <stddef.h>

/* Limits of a read (meshd_obj_read, meshd_ply_read, meshd_draco_read, meshd_io_read).
 * All zero (or a NULL pointer) means no limits beyond the readers' int32 indices. */
typedef struct meshd_read_limits {
    size_t max_vertices;   /* 0: no limit; over it -> MESHD_E_LIMIT naming the line */
    size_t max_faces;      /* 0: no limit (counted after triangulation) */
} meshd_read_limits;

/* What meshd_number_parse found. */
typedef enum meshd_number_status {
    MESHD_NUMBER_OK,          /* a finite number, in *out */
    MESHD_NUMBER_BAD,         /* not a number of the syntax below */
    MESHD_NUMBER_NONFINITE    /* nan, inf, infinity, nan(...) or out of the double range */
} meshd_number_status;

/* Whether c may follow a number (or an OBJ index): whitespace, '#' (a comment), '\\' (a
 * line continuation) or NUL. */
static inline bool meshd_number_ends(unsigned char c)
{
    return c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '\v' || c == '\f' ||
           c == '#' || c == '\\' || c == '\0';
}

/* Parse the decimal number [+-]digits[.digits][(e|E)[+-]digits] at p (at least one digit
 * before or after the point), which must end at a byte for which meshd_number_ends holds.
 * The result is the correctly rounded double, whatever the process locale is.
 * p:   the text; it must contain such an ending byte (a NUL-terminated string does).
 * out: the value; meaningful only when *ns is MESHD_NUMBER_OK.
 * ns:  MESHD_NUMBER_OK; MESHD_NUMBER_NONFINITE for nan, inf, infinity (any case, with a
 *      sign) and nan(...), and for numbers beyond the double range; else MESHD_NUMBER_BAD
 *      (hexadecimal, no digits, a bad exponent, trailing bytes).
 * Returns the position after the number (when not OK: where parsing stopped). */
const char *meshd_number_parse(const char *p, double *out, meshd_number_status *ns);

/* Room a formatted number needs, with its terminating NUL. */
#define MESHD_NUMBER_BUF 32

/* Format x as the shortest decimal that reads back as the same double (at most 17
 * significant digits; fixed notation for 1e-5 <= |x| < 1e17, else d.ddde[-]x), "-0" for
 * negative zero, "nan"/"inf"/"-inf" for non-finite x. Locale-free. The OBJ and JSON
 * writers print with it (through meshd_outbuf_number).
 * buf: room for MESHD_NUMBER_BUF bytes; receives the text and a NUL.
 * x:   any double.
 * Returns the length written (without the NUL). */
size_t meshd_number_format(char *buf, double x);

#endif
