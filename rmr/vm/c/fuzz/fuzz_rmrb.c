/* libFuzzer target: loader + verifier + the VM (with RMR_FUZZ_VM).
 *
 *   clang -fsanitize=fuzzer,address,undefined -DRMR_FUZZ_VM -Irmr/vm/c rmr/vm/c/fuzz/fuzz_rmrb.c rmr/vm/c/[!_]*.c
 *
 * Each input is checked twice: as given (so the header and CRC checks are
 * exercised) and with its CRC fixed up (so mutations reach every later
 * check). A file the verifier accepts is loaded and, with RMR_FUZZ_VM, run to
 * quiescence in a small arena with a small work budget: start, then a few
 * host events derived from the input's last bytes. Any crash, leak, hang or
 * sanitizer report is a bug; refusals are the expected outcome. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "rmrb.h"
#include "verify.h"
#ifdef RMR_FUZZ_VM
#include "vm.h"
#endif

#define MAX_INPUT (256u * 1024u)

static void put32(uint8_t *p, uint32_t v) {
    p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); p[2] = (uint8_t)(v >> 16); p[3] = (uint8_t)(v >> 24);
}

#ifdef RMR_FUZZ_VM
static uint64_t plan_mem[64 * 1024];            /* 512 KB, 8-aligned */
static uint64_t arena_mem[8 * 1024];            /* 64 KB: small on purpose (E231 paths) */

static void run_vm(const uint8_t *code, uint32_t len, const uint8_t *script, uint32_t nscript) {
    rmr_program *prog;
    rmr_vm *vm;
    rmr_vm_config cfg;
    rmr_fault f;
    size_t need = rmr_program_size(code, len, &f);
    uint32_t i, fired;
    if (need == 0 || need > sizeof plan_mem) return;
    if (rmr_program_load(&prog, code, len, plan_mem, sizeof plan_mem, &f) != 0) return;
    memset(&cfg, 0, sizeof cfg);
    cfg.robot = rmr_program_nstrings(prog);     /* a robot the program never names */
    cfg.seed = 0x9E3779B97F4A7C15u ^ len;
    cfg.capacity = 256;
    cfg.work_budget = 20000;
    if (rmr_vm_init(&vm, prog, arena_mem, sizeof arena_mem, &cfg) != 0) return;
    if (rmr_vm_start(vm, 0) != 0) return;
    if (rmr_vm_run(vm, &fired) != 0) return;
    /* host events: complete each pending action, insert facts of the script's predicates */
    for (i = 0; i + 2 < nscript && i < 48; i += 3) {
        uint32_t npreds = rmr_program_npreds(prog), pred, j, n, k;
        rmr_word args[32];
        rmr_ms deadline;
        if (npreds == 0) break;
        pred = script[i] % npreds;
        for (j = 0; j < rmr_program_arity(prog, pred); j++)
            args[j] = j == 0 ? cfg.robot : (rmr_word)(script[i + 1] * 31u + j * script[i + 2]);
        rmr_vm_set_now(vm, (rmr_ms)(i * 100));
        switch (script[i + 2] & 3) {
        case 0: if (rmr_vm_insert_fact(vm, pred, args)) return; break;
        case 1: { int removed; if (!rmr_program_persistent(prog, pred) && rmr_vm_retract_fact(vm, pred, args, &removed)) return; } break;
        case 2:
            n = rmr_vm_output_count(vm);
            for (k = 0; k < n; k++) {
                rmr_output o = rmr_vm_output(vm, k);
                if (o.kind == RMR_OUT_ACTION && rmr_vm_complete_action(vm, o.fact.pred, o.fact.args)) return;
            }
            rmr_vm_clear_outputs(vm);
            break;
        default:
            if (rmr_vm_next_deadline(vm, &deadline) && rmr_vm_fire_timers(vm, deadline)) return;
        }
        if (rmr_vm_run(vm, &fired) != 0) return;
    }
}
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static uint8_t fixed[MAX_INPUT];
    rmr_verify_error err;
    uint32_t n;
    int code;
    if (size > MAX_INPUT) return 0;
    n = (uint32_t)size;
    code = rmr_verify(data, n, &err);
    if (code != 0 && (code < 100 || code > 129 || err.message == NULL || err.offset > n)) abort();
    memcpy(fixed, data, n);
    if (n >= 20) put32(fixed + RMRB_CRC_OFFSET, rmr_crc32(fixed, n, RMRB_CRC_OFFSET));
    code = rmr_verify(fixed, n, &err);
    if (code != 0 && (code < 100 || code > 129 || err.message == NULL || err.offset > n)) abort();
#ifdef RMR_FUZZ_VM
    if (code == 0) {
        /* an exact-size heap copy, so ASan catches any read past the program */
        uint8_t *copy = (uint8_t *)malloc(n);
        memcpy(copy, fixed, n);
        run_vm(copy, n, data + (n > 48 ? n - 48 : 0), n > 48 ? 48 : n);
        free(copy);
    }
#endif
    return 0;
}
