/* verify.h: the .rmrb verifier in C99, reading the file in place.
 *
 * rmr_verify() makes exactly the checks of rmr/codegen/verify.py and the
 * structural checks of rmr/codegen/decode.py, in the same order, so the
 * first failure has the same E1xx code and byte offset as in Python.
 * No malloc, no recursion beyond RMRB_MAX_COMP_DEPTH, nothing beyond
 * <stdint.h> and <string.h>; time is linear in the file size except the
 * duplicate-string check (quadratic in the number of strings of one length).
 * Any bytes are safe input: every read is bounds-checked first. */
#ifndef RMR_VERIFY_H
#define RMR_VERIFY_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rmr_verify_error {
    uint32_t offset;        /* byte offset in the file the check is about (0 if none) */
    const char *section;    /* static text: "HEADER", "RULES", "CODE", ... */
    const char *message;    /* static text, one line ("" when built with RMR_VERIFY_NO_MESSAGES) */
} rmr_verify_error;

/* 0: the file is valid and may be run in place. Otherwise the code number of
 * the first failed check (100 for E100 ... 116 for E116) and, if err is not
 * NULL, where and why. */
int rmr_verify(const uint8_t *buf, uint32_t len, rmr_verify_error *err);

/* CRC32 (zlib polynomial) of buf with the 4 bytes at skip (if skip + 4 <= len)
 * read as zero: the checksum the header stores at RMRB_CRC_OFFSET. */
uint32_t rmr_crc32(const uint8_t *buf, uint32_t len, uint32_t skip);

#ifdef __cplusplus
}
#endif

#endif /* RMR_VERIFY_H */
