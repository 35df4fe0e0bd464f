/* Rows of float64 as CSV text, every number exactly as C's and Python's "%.17g" writes it
 * (quadcosim/orchestrator/results.py; tests/orchestrator/test_results.py holds both to numpy.savetxt).
 *
 * "%.17g" is the value correctly rounded to 17 significant digits (ties to even), in fixed
 * notation when its decimal exponent X is in -4..16, else as d.ddde+XX, trailing zeros dropped.
 * For 1e-39 <= |x| < 1e17 the 17 digits are computed exactly here: x = m 2^q, and
 * x 10^(16 - X) = m 5^k 2^(q + k) with k = 16 - X in 0..55, so that 5^k fits in 128 bits and
 * m 5^k in 192; its integer part is the digits, the bits below decide the rounding. Anything
 * else (subnormals, |x| < 1e-39, |x| >= 1e17) goes to snprintf, which is also correctly rounded.
 * A NaN is "nan" whatever its sign bit, as Python writes it.
 */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

typedef unsigned __int128 u128;

static u128 POW5[56];
static uint64_t POW10[18];

static void init(void) {
    if (POW10[0])
        return;
    POW5[0] = 1;
    for (int k = 1; k < 56; k++)
        POW5[k] = POW5[k - 1] * 5;
    POW10[0] = 1;
    for (int k = 1; k < 18; k++)
        POW10[k] = POW10[k - 1] * 10;
}

static const char PAIRS[] = "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
                            "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
                            "8081828384858687888990919293949596979899";

/* The 8 decimal digits of v < 10^8 at s. */
static void eight(uint32_t v, char *s) {
    uint32_t a = v / 10000, b = v % 10000;
    memcpy(s, PAIRS + 2 * (a / 100), 2);
    memcpy(s + 2, PAIRS + 2 * (a % 100), 2);
    memcpy(s + 4, PAIRS + 2 * (b / 100), 2);
    memcpy(s + 6, PAIRS + 2 * (b % 100), 2);
}

/* Bit i of the 192-bit number w (least significant word first). */
static int bit(const uint64_t w[3], int i) { return (int)((w[i / 64] >> (i % 64)) & 1); }

/* Whether any bit below bit i of w is set. */
static int any_below(const uint64_t w[3], int i) {
    for (int j = 0; j < i / 64; j++)
        if (w[j])
            return 1;
    return i % 64 && (w[i / 64] & ((UINT64_C(1) << (i % 64)) - 1));
}

/* The 17 digits of |x| = m 2^q at decimal exponent X (k = 16 - X), rounded to nearest, ties to
 * even (10^17 when the rounding carries); 0 when the integer part is outside 10^16..10^17 (X is
 * then off by one). */
static uint64_t digits(uint64_t m, int q, int X) {
    int k = 16 - X, e2 = q + k;
    u128 p = POW5[k], a = (u128)m * (uint64_t)p, b = (u128)m * (uint64_t)(p >> 64);
    u128 t = (a >> 64) + (uint64_t)b;
    uint64_t w[3] = {(uint64_t)a, (uint64_t)t, (uint64_t)(b >> 64) + (uint64_t)(t >> 64)};
    uint64_t d;
    if (e2 >= 0) {
        if (w[1] || w[2] || e2 >= 64 || w[0] >> (64 - e2))
            return 0;
        d = w[0] << e2;
    } else {
        int s = -e2, j = s / 64, r = s % 64;
        if (s >= 192)
            return 0;
        uint64_t upper = j + 1 < 3 ? w[j + 1] : 0;
        if ((r ? upper >> r : upper) || (j + 2 < 3 && w[j + 2]))
            return 0; /* more than 64 bits */
        d = (w[j] >> r) | (r ? upper << (64 - r) : 0);
        if (d < POW10[16] || d >= POW10[17])
            return 0;
        if (bit(w, s - 1) && (any_below(w, s - 1) || (d & 1)))
            d++; /* above half, or exactly half and odd: ties to even */
        return d;
    }
    return d < POW10[16] || d >= POW10[17] ? 0 : d;
}

/* x as "%.17g" at out; returns the number of characters. */
static int format17(double x, char *out) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int exponent = (int)((bits >> 52) & 0x7ff);
    uint64_t fraction = bits & ((UINT64_C(1) << 52) - 1);
    char *p = out;
    if (exponent == 0x7ff && fraction) {
        memcpy(p, "nan", 3);
        return 3;
    }
    if (bits >> 63)
        *p++ = '-';
    if (exponent == 0x7ff) {
        memcpy(p, "inf", 3);
        return (int)(p - out) + 3;
    }
    if (exponent == 0 && fraction == 0) {
        *p++ = '0';
        return (int)(p - out);
    }
    uint64_t m = fraction | (UINT64_C(1) << 52), d = 0;
    int q = exponent - 1075;
    /* X from the binary exponent: floor(log10(2) (q + 52)) is X or X - 1. */
    int X = (int)(((int64_t)(q + 52) * 78913) >> 18);
    if (exponent == 0 || X < -40 || X > 16)
        return snprintf(out, 32, "%.17g", x);
    if (X >= -39)
        d = digits(m, q, X);
    if (!d && X + 1 <= 16 && X + 1 >= -39) {
        X += 1;
        d = digits(m, q, X);
    }
    if (!d)
        return snprintf(out, 32, "%.17g", x);
    if (d == POW10[17]) {
        d = POW10[16];
        X += 1;
    }
    char s[17];
    uint64_t high = d / 100000000;
    s[0] = (char)('0' + high / 100000000);
    eight((uint32_t)(high % 100000000), s + 1);
    eight((uint32_t)(d % 100000000), s + 9);
    int last = 16;
    while (last > 0 && s[last] == '0')
        last--;
    if (X >= -4 && X < 17) {
        if (X >= 0) {
            memcpy(p, s, (size_t)X + 1);
            p += X + 1;
            if (last > X) {
                *p++ = '.';
                memcpy(p, s + X + 1, (size_t)(last - X));
                p += last - X;
            }
        } else {
            *p++ = '0';
            *p++ = '.';
            for (int i = 0; i < -X - 1; i++)
                *p++ = '0';
            memcpy(p, s, (size_t)last + 1);
            p += last + 1;
        }
        return (int)(p - out);
    }
    *p++ = s[0];
    if (last > 0) {
        *p++ = '.';
        memcpy(p, s + 1, (size_t)last);
        p += last;
    }
    *p++ = 'e';
    *p++ = X < 0 ? '-' : '+';
    int e = X < 0 ? -X : X;
    if (e >= 100)
        *p++ = (char)('0' + e / 100);
    *p++ = (char)('0' + e / 10 % 10);
    *p++ = (char)('0' + e % 10);
    return (int)(p - out);
}

/* `rows` rows of `columns` values (row by row) as CSV lines at out, which holds at least
 * 25 rows columns characters; returns the number written. */
int64_t qc_csv_rows(const double *values, int64_t rows, int64_t columns, char *out) {
    init();
    char *p = out;
    for (int64_t i = 0; i < rows; i++) {
        for (int64_t j = 0; j < columns; j++) {
            p += format17(values[i * columns + j], p);
            *p++ = j + 1 < columns ? ',' : '\n';
        }
    }
    return p - out;
}
