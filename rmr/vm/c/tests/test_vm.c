/* C unit tests of the VM core's memory discipline, built with ASan/UBSan by
 * tests/codegen/test_c_units.py. Arguments: valid .rmrb files. For each:
 * the plan fits rmr_program_size bytes and a smaller buffer is refused with
 * E231 or gives a program that runs the same; a VM run (start, quiescence, then every action it
 * hands out completed, twice over) in an arena of any size from
 * rmr_vm_min_size up either faults with E231 or ends exactly as the run in
 * a large arena (firings, facts held, PRNG state); an arena below the
 * minimum is refused. Buffers are exact-size heap blocks, so ASan sees any
 * access outside them. Exit 0 when every check passed. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "vm.h"

static int failures;
static long arena_faults, runs;

#define CHECK(cond, ...) do { if (!(cond)) { failures++; fprintf(stderr, __VA_ARGS__); fputc('\n', stderr); } } while (0)

typedef struct outcome { int code; uint64_t firings, prng; uint32_t facts, outputs; } outcome;

static outcome run(const rmr_program *p, size_t arena_size, uint64_t seed) {
    outcome o;
    rmr_vm *vm;
    rmr_vm_config cfg;
    void *arena = malloc(arena_size ? arena_size : 1);
    uint32_t round, i, n, fired;
    memset(&o, 0, sizeof o);
    memset(&cfg, 0, sizeof cfg);
    cfg.robot = rmr_program_nstrings(p);
    cfg.seed = seed;
    cfg.capacity = 4096;
    cfg.work_budget = 100000;
    o.code = rmr_vm_init(&vm, p, arena, arena_size, &cfg);
    if (o.code == 0) o.code = rmr_vm_start(vm, 0);
    if (o.code == 0) o.code = rmr_vm_run(vm, &fired);
    for (round = 0; round < 2 && o.code == 0; round++) {
        rmr_output pending[16];
        rmr_word args[16][32];
        n = rmr_vm_output_count(vm);
        if (n > 16) n = 16;
        for (i = 0; i < n; i++) {
            pending[i] = rmr_vm_output(vm, i);
            memcpy(args[i], pending[i].fact.args, 4u * pending[i].fact.arity);
        }
        o.outputs += rmr_vm_output_count(vm);
        rmr_vm_clear_outputs(vm);
        for (i = 0; i < n && o.code == 0; i++) {
            rmr_vm_set_now(vm, 1000 * (rmr_ms)(round + 1));
            if (pending[i].kind == RMR_OUT_ACTION)
                o.code = rmr_vm_complete_action(vm, pending[i].fact.pred, args[i]);
            else
                o.code = rmr_vm_insert_fact(vm, pending[i].fact.pred, args[i]);
            if (o.code == 0) o.code = rmr_vm_run(vm, &fired);
        }
    }
    if (vm && o.code != 231) {
        o.firings = rmr_vm_firings(vm);
        o.prng = rmr_vm_prng_state(vm);
        o.facts = rmr_vm_size_facts(vm);
        CHECK(rmr_vm_memory_used(vm) <= arena_size, "memory used beyond the arena");
    }
    free(arena);
    return o;
}

static void check_file(const char *path, const uint8_t *code, uint32_t len) {
    rmr_fault f;
    rmr_program *p;
    size_t need = rmr_program_size(code, len, &f), size, small, big;
    void *mem;
    outcome ref, o;
    CHECK(need > 0, "%s: rmr_program_size refused a valid file (E%d)", path, f.code);
    if (!need) return;
    mem = malloc(need);
    CHECK(rmr_program_load(&p, code, len, mem, need, &f) == 0, "%s: plan does not fit its own size", path);
    big = rmr_vm_size(p, 512);
    ref = run(p, big, 42);
    for (small = 0; small < need; small += (need - small > 64 ? (need - small) / 3 : 8)) {
        void *m2 = malloc(small ? small : 1);
        rmr_program *p2;
        int rc = rmr_program_load(&p2, code, len, m2, small, &f);
        CHECK(rc == 231 || rc == 0, "%s: plan in %zu of %zu bytes: E%d", path, small, need, rc);
        if (rc == 0) {                  /* rmr_program_size may be an upper bound: then it runs the same */
            o = run(p2, big, 42);
            CHECK(o.code == ref.code && o.firings == ref.firings && o.prng == ref.prng,
                  "%s: plan in %zu bytes runs differently", path, small);
        }
        free(m2);
    }
    CHECK(ref.code == 0 || ref.code == 200 || ref.code == 202 || ref.code == 203, "%s: reference run E%d", path, ref.code);
    o = run(p, big, 42);
    CHECK(o.code == ref.code && o.firings == ref.firings && o.prng == ref.prng && o.facts == ref.facts,
          "%s: two runs with one seed differ", path);
    if (rmr_vm_min_size(p) > 16) {
        o = run(p, rmr_vm_min_size(p) - 16, 42);
        CHECK(o.code == 231, "%s: arena below the minimum gives E%d", path, o.code);
    }
    for (size = rmr_vm_min_size(p); size < rmr_vm_min_size(p) + 6000; size += 40) {
        o = run(p, size, 42);
        runs++;
        arena_faults += o.code == 231;
        CHECK(o.code == 231 || (o.code == ref.code && o.firings == ref.firings && o.prng == ref.prng
                                && o.facts == ref.facts && o.outputs == ref.outputs),
              "%s: arena of %zu bytes: E%d, %llu firings (reference: E%d, %llu)", path, size, o.code,
              (unsigned long long)o.firings, ref.code, (unsigned long long)ref.firings);
    }
    free(mem);
}

int main(int argc, char **argv) {
    int i, nfiles = 0;
    for (i = 1; i < argc; i++) {
        FILE *fp = fopen(argv[i], "rb");
        uint8_t *buf;
        long n;
        if (!fp) { CHECK(0, "%s: cannot open", argv[i]); continue; }
        fseek(fp, 0, SEEK_END);
        n = ftell(fp);
        fseek(fp, 0, SEEK_SET);
        buf = (uint8_t *)malloc((size_t)n);
        if (fread(buf, 1, (size_t)n, fp) != (size_t)n) CHECK(0, "%s: short read", argv[i]);
        fclose(fp);
        check_file(argv[i], buf, (uint32_t)n);
        free(buf);
        nfiles++;
    }
    printf("%d files, %ld runs, %ld ended in E231, %d failures\n", nfiles, runs, arena_faults, failures);
    return failures != 0;
}
