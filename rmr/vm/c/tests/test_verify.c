/* C unit tests of the verifier, built with -fsanitize=address,undefined by
 * tests/codegen/test_c_units.py. Arguments: valid .rmrb files (compiled
 * samples). For each: it verifies; every truncation, every single-bit flip
 * (with and without a fixed CRC) is handled without a sanitizer report and
 * the same answer twice; specific damage gets its specific code. Exit 0 when
 * every check passed, else 1 with one line per failed check on stderr. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rmrb.h"
#include "verify.h"

static int failures;

#define CHECK(cond, ...) do { if (!(cond)) { failures++; fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); } } while (0)

static void put32(uint8_t *p, uint32_t v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24); }
static uint32_t get32(const uint8_t *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24; }
static void fix_crc(uint8_t *b, uint32_t n) { if (n >= 20) put32(b + RMRB_CRC_OFFSET, rmr_crc32(b, n, RMRB_CRC_OFFSET)); }

/* A verdict in an exactly-sized heap copy, so ASan sees any read past the end. */
static int verdict(const uint8_t *b, uint32_t n, rmr_verify_error *e) {
    uint8_t *copy = (uint8_t *)malloc(n ? n : 1);
    int code;
    memcpy(copy, b, n);
    code = rmr_verify(copy, n, e);
    free(copy);
    return code;
}

static void check_file(const char *path, const uint8_t *good, uint32_t n) {
    uint8_t *b = (uint8_t *)malloc(n);
    rmr_verify_error e, e2;
    uint32_t i, bit, k;
    int code = verdict(good, n, &e);
    CHECK(code == 0, "%s: valid file refused: E%d at %u: %s", path, code, e.offset, e.message);
    CHECK(rmr_verify(good, n, NULL) == 0, "%s: NULL err pointer", path);
    for (i = 0; i < n; i++) {               /* truncations */
        code = verdict(good, i, &e);
        CHECK(code == (i < 4 ? 100 : 102), "%s: truncated to %u: E%d", path, i, code);
    }
    for (i = 0; i < n; i++) {               /* bit flips */
        for (bit = 0; bit < 8; bit++) {
            memcpy(b, good, n);
            b[i] ^= (uint8_t)(1u << bit);
            code = verdict(b, n, &e);
            CHECK(code != 0 && code >= 100 && code <= 116, "%s: flip %u.%u accepted without CRC fix (E%d)", path, i, bit, code);
            CHECK(e.message != NULL && e.section != NULL, "%s: flip %u.%u: no message", path, i, bit);
            fix_crc(b, n);
            code = verdict(b, n, &e);
            CHECK(code == verdict(b, n, &e2) && e.offset == e2.offset, "%s: flip %u.%u: not deterministic", path, i, bit);
            CHECK(code == 0 || (code >= 100 && code <= 116 && e.offset <= n), "%s: flip %u.%u: E%d offset %u", path, i, bit, code, e.offset);
        }
    }
    /* the CRC itself */
    memcpy(b, good, n);
    b[RMRB_CRC_OFFSET] ^= 1;
    code = verdict(b, n, &e);
    CHECK(code == 103 && e.offset == RMRB_CRC_OFFSET, "%s: bad CRC gives E%d", path, code);
    /* version, flags */
    memcpy(b, good, n); b[4] ^= 0x40; fix_crc(b, n);
    CHECK(verdict(b, n, &e) == 101, "%s: version", path);
    memcpy(b, good, n); b[6] |= 0x80; fix_crc(b, n);
    CHECK(verdict(b, n, &e) == 102 && e.offset == 6, "%s: header flags", path);
    /* every float constant made NaN, +Inf, -Inf: E116 at its row */
    {
        uint32_t coff = get32(good + 20 + 12 * RMRB_SECTION_CONSTANTS), ccount = get32(good + 20 + 12 * RMRB_SECTION_CONSTANTS + 4);
        static const uint32_t bad[3] = {0x7FC00000u, 0x7F800000u, 0xFF800000u};
        for (k = 0; k < ccount; k++) {
            uint32_t at = coff + 8 * k, j;
            if (good[at] != RMRB_TYPE_FLOAT) continue;
            for (j = 0; j < 3; j++) {
                memcpy(b, good, n);
                put32(b + at + 4, bad[j]);
                fix_crc(b, n);
                code = verdict(b, n, &e);
                CHECK(code == 116 && e.offset == at, "%s: constant %u = 0x%08x gives E%d at %u", path, k, bad[j], code, e.offset);
            }
        }
    }
    /* an unknown opcode at every CODE word: refused, E107 (or an earlier table check) */
    {
        uint32_t off = get32(good + 20 + 12 * RMRB_SECTION_CODE), words = get32(good + 20 + 12 * RMRB_SECTION_CODE + 4);
        for (k = 0; k < words; k++) {
            memcpy(b, good, n);
            b[off + 4 * k] = 0xEE;
            fix_crc(b, n);
            code = verdict(b, n, &e);
            CHECK(code == 107 && e.offset == off + 4 * k, "%s: opcode 0xEE at word %u gives E%d at %u", path, k, code, e.offset);
        }
    }
    free(b);
}

int main(int argc, char **argv) {
    int i, nfiles = 0;
    CHECK(rmr_verify(NULL, 0, NULL) == 100, "NULL buffer");
    CHECK(rmr_crc32((const uint8_t *)"123456789", 9, 99) == 0xCBF43926u, "CRC32 check value");
    for (i = 1; i < argc; i++) {
        FILE *f = fopen(argv[i], "rb");
        uint8_t *buf;
        long n;
        if (!f) { CHECK(0, "%s: cannot open", argv[i]); continue; }
        fseek(f, 0, SEEK_END);
        n = ftell(f);
        fseek(f, 0, SEEK_SET);
        buf = (uint8_t *)malloc((size_t)n);
        if (fread(buf, 1, (size_t)n, f) != (size_t)n) CHECK(0, "%s: short read", argv[i]);
        fclose(f);
        check_file(argv[i], buf, (uint32_t)n);
        free(buf);
        nfiles++;
    }
    printf("%d files, %d failures\n", nfiles, failures);
    return failures != 0;
}
