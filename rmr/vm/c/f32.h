/* f32.h: the binary32 shim of the C VM. The only floating-point code of the
 * core: bit casts, the finite test, and fmodf by integer operations (exact,
 * like C's fmodf and Python's math.fmod on binary32 operands), so the core
 * needs no libm. +, -, *, / are the compiler's float operations, correctly
 * rounded binary32 (the same results as Python's double-then-round, since
 * double rounding is innocuous for them). */
#ifndef RMR_F32_H
#define RMR_F32_H

#include <stdint.h>
#include <string.h>

static inline float rmr_f32_of(uint32_t w) { float f; memcpy(&f, &w, 4); return f; }

/* The word of a float; -0.0 becomes +0.0 (the two are one value in RMR,
 * as in the reference VM's facts and comparisons). */
static inline uint32_t rmr_f32_word(float f)
{
    uint32_t w;
    memcpy(&w, &f, 4);
    return w == 0x80000000u ? 0u : w;
}

static inline int rmr_f32_finite(float f)
{
    uint32_t w;
    memcpy(&w, &f, 4);
    return (w & 0x7F800000u) != 0x7F800000u;
}

/* fmodf(x, y) for finite x and y != 0: x - n*y with n = trunc(x/y), exact. */
static inline float rmr_f32_fmod(float x, float y)
{
    uint32_t ux, uy, sx, i;
    int ex, ey;
    memcpy(&ux, &x, 4);
    memcpy(&uy, &y, 4);
    ex = (int)(ux >> 23 & 0xff);
    ey = (int)(uy >> 23 & 0xff);
    sx = ux & 0x80000000u;
    uy &= 0x7fffffffu;
    if ((ux & 0x7fffffffu) <= uy) {
        if ((ux & 0x7fffffffu) == uy) return 0 * x;
        return x;
    }
    if (!ex) {
        for (i = ux << 9; i >> 31 == 0; ex--, i <<= 1) {}
        ux <<= -ex + 1;
    } else {
        ux &= 0xffffffffu >> 9;
        ux |= 1u << 23;
    }
    if (!ey) {
        for (i = uy << 9; i >> 31 == 0; ey--, i <<= 1) {}
        uy <<= -ey + 1;
    } else {
        uy &= 0xffffffffu >> 9;
        uy |= 1u << 23;
    }
    for (; ex > ey; ex--) {
        i = ux - uy;
        if (i >> 31 == 0) {
            if (i == 0) return 0 * x;
            ux = i;
        }
        ux <<= 1;
    }
    i = ux - uy;
    if (i >> 31 == 0) {
        if (i == 0) return 0 * x;
        ux = i;
    }
    for (; ux >> 23 == 0; ux <<= 1, ex--) {}
    if (ex > 0) {
        ux -= 1u << 23;
        ux |= (uint32_t)ex << 23;
    } else {
        ux >>= -ex + 1;
    }
    ux |= sx;
    memcpy(&x, &ux, 4);
    return x;
}

/* round(x * 1000) with ties to even, exactly as Python computes it for a
 * binary32 x (the double product is exact: 24 + 10 bits), clamped. */
static inline int64_t rmr_f32_ms(float x)
{
    uint32_t w;
    int e;
    uint64_t m, v, q, rem, half;
    int64_t r;
    memcpy(&w, &x, 4);
    e = (int)(w >> 23 & 0xff);
    m = w & 0x7fffffu;
    if (e == 0) e = 1; else m |= 1u << 23;
    e -= 150;                          /* x = m * 2^e */
    v = m * 1000u;
    if (e >= 0) {
        if (e > 20) q = (uint64_t)1 << 60; else q = v << e;
    } else if (-e >= 63) {
        q = 0;                         /* below 2^-63 * 2^34: rounds to 0 */
    } else {
        q = v >> -e;
        rem = v & (((uint64_t)1 << -e) - 1);
        half = (uint64_t)1 << (-e - 1);
        if (rem > half || (rem == half && (q & 1))) q++;
    }
    if (q > ((uint64_t)1 << 60)) q = (uint64_t)1 << 60;
    r = (int64_t)q;
    return (w & 0x80000000u) ? -r : r;
}

#endif /* RMR_F32_H */
