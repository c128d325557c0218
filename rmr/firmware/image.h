/* image.h: what a firmware image carries besides the VM: the program and
 * the host's settings. rmr/firmware/build.py generates image.c from a
 * compiled program and the options of `rmr firmware run`. */
#ifndef RMR_IMAGE_H
#define RMR_IMAGE_H

#include <stdint.h>

typedef struct rmr_image_config {
    uint64_t seed;              /* this robot's PRNG seed: robot_seed(seed, 0) */
    int64_t until_ms;           /* stop at this virtual time; -1: run until nothing is pending */
    uint32_t capacity;          /* fact copies (E202) */
    uint32_t work_budget;       /* steps per event (E203) */
    uint32_t robot;             /* this robot's word: the id of its name in STRINGS, or nstrings */
    uint32_t moveto_ms;         /* how long a hosted moveto takes (the default world: 1000) */
    uint16_t moveto_pred;       /* the hosted action `moveto`; 0xFFFF: the program has none */
    uint8_t trace;              /* 1: print every firing */
    uint8_t _pad;
} rmr_image_config;

extern const uint8_t rmr_image_code[];
extern const uint32_t rmr_image_len;
extern const rmr_image_config rmr_image_cfg;

#endif /* RMR_IMAGE_H */
