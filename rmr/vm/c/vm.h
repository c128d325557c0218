/* vm.h: one robot's RMR virtual machine in C99, the host API.
 *
 * The same semantics as the reference VM (rmr/vm/machine.py) and the
 * incremental matching of docs/runtime.md: for the same bytecode, seed and
 * host events both give the same firings, draws, outputs, faults and work
 * counts.
 *
 * Memory: no malloc. A program is planned once into a caller buffer
 * (rmr_program_load) and shared read-only by any number of VMs; the
 * `.rmrb` bytes are read in place and must outlive the program. Each VM
 * lives in one caller arena (rmr_vm_init). When the arena runs out the VM
 * calls the optional `more` hook of its config for another block (a desktop
 * host mallocs one; firmware leaves it NULL and the VM faults with E231).
 *
 * Values are 32-bit words typed by their predicate's argument types: int32
 * bits, binary32 bits, bool 0/1, and for robot/area/atom/string the id of an
 * interned STRINGS row; a robot the program never names gets a word of the
 * host's own (>= the program's string count). Time is in milliseconds.
 *
 * Every call that can fault returns 0 or the E2xx code number (200 for
 * E200 ...); the fault's details stay readable with rmr_vm_fault(). A VM
 * that faulted stops: later calls return its fault and change nothing.
 * Only <stdint.h> and <string.h> are used (binary32 helpers in f32.h). */
#ifndef RMR_VM_H
#define RMR_VM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef uint32_t rmr_word;
typedef int64_t rmr_ms;

typedef struct rmr_program rmr_program;
typedef struct rmr_vm rmr_vm;

/* ------------------------------------------------------------ faults */

enum {
    RMR_OK = 0,
    RMR_E_ARITH = 200,        /* E200 arithmetic error */
    RMR_E_LOAD = 201,         /* E201 the program cannot run (a rule matches no fact) */
    RMR_E_FULL = 202,         /* E202 fact store full (capacity) */
    RMR_E_BUDGET = 203,       /* E203 work budget per event exceeded */
    RMR_E_PERSISTENT = 205,   /* E205 the host retracted a persistent fact */
    RMR_E_ARENA = 231         /* E231 the program or the VM does not fit its memory */
};

/* Where a fault happened. */
enum { RMR_WHERE_HOST = 0, RMR_WHERE_RULE = 1, RMR_WHERE_ASSERTION = 2 };

/* E200 details, one per message of rmr/vm/values.py. */
enum {
    RMR_ARITH_INT_OVERFLOW = 1,   /* value: the exact result */
    RMR_ARITH_INT_DIV_ZERO = 2,
    RMR_ARITH_INT_MOD_ZERO = 3,
    RMR_ARITH_FLOAT_OVERFLOW = 4,
    RMR_ARITH_FLOAT_DIV_ZERO = 5,
    RMR_ARITH_FLOAT_MOD_ZERO = 6
};

typedef struct rmr_fault {
    int code;                  /* 0: none; else E2xx number (or E1xx from loading) */
    int where;                 /* RMR_WHERE_* */
    uint32_t index;            /* the rule or assertion id */
    int detail;                /* E200: RMR_ARITH_*; E231: which limit */
    int64_t value;             /* E200 integer overflow: the exact result */
    rmr_ms time_ms;            /* the VM's clock when it happened */
    uint16_t pred;             /* E202/E205: the fact */
    uint8_t arity;
    rmr_word args[32];
    uint32_t offset;           /* load: verifier byte offset */
    const char *message;       /* load: static text (verifier or limit), else "" */
} rmr_fault;

/* ------------------------------------------------------------ the program */

/* Bytes of planning memory rmr_program_load needs for this file, 0 when the
 * verifier refuses it (then err says why; err may be NULL). */
size_t rmr_program_size(const uint8_t *code, uint32_t len, rmr_fault *err);

/* Verify (rmr_verify) and plan the program into mem (8-aligned, `size`
 * bytes). 0, or the E1xx code of the verifier, 201 (E201), 231 (E231:
 * mem too small). The code bytes must stay valid and unchanged. */
int rmr_program_load(rmr_program **out, const uint8_t *code, uint32_t len,
                     void *mem, size_t size, rmr_fault *err);

/* Bytes of mem the loaded plan takes (at most rmr_program_size's figure):
 * a caller that loaded into a larger buffer may use the rest. */
size_t rmr_program_bytes(const rmr_program *p);
/* Of those, the bytes of the rules' plans (their rows, bodies and heads; not the
 * per-predicate tables): a program's plan per rule is this / its rules. */
size_t rmr_program_rule_bytes(const rmr_program *p);

uint32_t rmr_program_npreds(const rmr_program *p);
uint32_t rmr_program_nstrings(const rmr_program *p);
uint8_t rmr_program_arity(const rmr_program *p, uint32_t pred);
/* The argument types (RMRB_TYPE_*) of a predicate, in place. */
const uint8_t *rmr_program_types(const rmr_program *p, uint32_t pred);
int rmr_program_persistent(const rmr_program *p, uint32_t pred);

/* ------------------------------------------------------------ one robot's VM */

/* The host's hook for more memory: a block of at least `size` bytes,
 * 8-aligned, or NULL. The VM never returns blocks; the host frees them
 * after the VM (rmr_vm_init's arena too). */
typedef void *(*rmr_more_fn)(void *ctx, size_t size);

/* Trace events (the reference VM's `observe` callbacks). */
enum {
    RMR_EV_FIRE = 1,            /* rule `index` fired; facts[0..nfacts) its match */
    RMR_EV_ACTION = 2,          /* action fact handed to the host (pred, args) */
    RMR_EV_INSERT = 3,          /* fact entered the store */
    RMR_EV_REMOVE = 4,          /* one copy of a fact left the store */
    RMR_EV_GOAL_REACHED = 5,    /* the fact closed open goal(s) */
    RMR_EV_TIMER = 6,           /* assertion `index` armed by (pred, args), deadline */
    RMR_EV_ASSERT_MET = 7,      /* assertion `index` met by (pred, args) */
    RMR_EV_ASSERT_VIOLATED = 8  /* assertion `index` violated; deadline */
};

typedef struct rmr_fact_view {
    uint16_t pred;
    uint8_t arity;
    const rmr_word *args;
} rmr_fact_view;

typedef struct rmr_event {
    int kind;                   /* RMR_EV_* */
    uint32_t index;             /* rule or assertion id */
    rmr_fact_view fact;         /* the fact or action concerned */
    uint32_t nfacts;            /* FIRE: the matched facts, one per body pattern */
    const rmr_fact_view *facts;
    rmr_ms deadline;            /* TIMER, ASSERT_VIOLATED */
} rmr_event;

typedef void (*rmr_trace_fn)(void *ctx, const rmr_event *ev);

typedef struct rmr_vm_config {
    rmr_word robot;             /* this robot's word */
    uint64_t seed;              /* SplitMix64 seed (rmr.vm.values.robot_seed) */
    uint32_t capacity;          /* fact copies held, at most (E202) */
    uint32_t work_budget;       /* matching + firing steps per event (E203) */
    rmr_trace_fn trace;         /* NULL: no events */
    void *trace_ctx;
    rmr_more_fn more;           /* NULL: the arena is all there is */
    void *more_ctx;
} rmr_vm_config;

/* Arena bytes for a VM of this program that holds `facts` distinct facts
 * without asking `more` (an estimate from the program's layout; matches and
 * armed assertions take more when a program has many). */
size_t rmr_vm_size(const rmr_program *p, uint32_t facts);

/* The smallest arena rmr_vm_init accepts (its fixed part). */
size_t rmr_vm_min_size(const rmr_program *p);

/* Set up a VM in arena (8-aligned). 0, or 231 (E231) when the arena cannot
 * hold the fixed part. Nothing runs until rmr_vm_start. */
int rmr_vm_init(rmr_vm **out, const rmr_program *p, void *arena, size_t size,
                const rmr_vm_config *cfg);

/* VM.startVM: open this robot's goals, insert its initial facts (counts
 * toward the first event's work). */
int rmr_vm_start(rmr_vm *vm, rmr_ms now);

/* The host's clock; the fleet sets it before each event. */
void rmr_vm_set_now(rmr_vm *vm, rmr_ms now);
rmr_ms rmr_vm_now(const rmr_vm *vm);

/* Sensing, messages: insert one copy of a fact (args: arity words). */
int rmr_vm_insert_fact(rmr_vm *vm, uint32_t pred, const rmr_word *args);

/* Sensing: one copy of a temporary fact is gone. *removed = 1 if it was
 * there. 205 (E205) for a persistent predicate (the VM does not stop). */
int rmr_vm_retract_fact(rmr_vm *vm, uint32_t pred, const rmr_word *args, int *removed);

/* An action finished: insert what its declaration ensures. */
int rmr_vm_complete_action(rmr_vm *vm, uint32_t pred, const rmr_word *args);

/* VM.computePredicate: fire until quiescence; *fired = firings (may be
 * NULL). The work counter restarts at 0 when it returns 0. */
int rmr_vm_run(rmr_vm *vm, uint32_t *fired);

/* Outputs since the last rmr_vm_clear_outputs: actions for this robot's
 * host (kind RMR_OUT_ACTION) and facts/actions for other robots
 * (RMR_OUT_SEND, `to` = args[0]). Views stay valid until the clear. */
enum { RMR_OUT_ACTION = 1, RMR_OUT_SEND = 2 };
typedef struct rmr_output {
    int kind;
    rmr_fact_view fact;
    rmr_word to;
} rmr_output;
uint32_t rmr_vm_output_count(const rmr_vm *vm);
rmr_output rmr_vm_output(const rmr_vm *vm, uint32_t i);
void rmr_vm_clear_outputs(rmr_vm *vm);

/* Time assertions: 1 and *deadline when a timer is armed, else 0. */
int rmr_vm_next_deadline(rmr_vm *vm, rmr_ms *deadline);
/* Violate every armed assertion whose deadline is <= now. */
int rmr_vm_fire_timers(rmr_vm *vm, rmr_ms now);
/* Grows each time an assertion arms or re-arms. */
uint32_t rmr_vm_arming_seq(const rmr_vm *vm);
/* Per assertion: instances met, violated, armed now. */
void rmr_vm_assertion_counts(const rmr_vm *vm, uint32_t assertion, uint32_t *met,
                             uint32_t *violated, uint32_t *armed);
/* The armed instances of one assertion in arming order; call with i = 0, 1, ...
 * until it returns 0. regs/bound: the instance's registers and which are
 * bound (bit r of bound[r / 8]); nregs of the assertion. */
int rmr_vm_armed(const rmr_vm *vm, uint32_t assertion, uint32_t i, const rmr_word **regs,
                 const uint8_t **bound, uint32_t *generation, rmr_ms *deadline);

/* The fact store: the distinct facts of a predicate in arrival order.
 * Start with cursor = NULL; returns the next fact's view and copies, or 0. */
int rmr_vm_next_fact(const rmr_vm *vm, uint32_t pred, const void **cursor,
                     rmr_fact_view *fact, uint32_t *copies);
/* Copies of a fact held now. */
uint32_t rmr_vm_count(const rmr_vm *vm, uint32_t pred, const rmr_word *args);
uint32_t rmr_vm_size_facts(const rmr_vm *vm);       /* copies held, all predicates */
/* Goal ids open at this robot: 1 if goal `id` is open. */
int rmr_vm_goal_open(const rmr_vm *vm, uint32_t id);

uint64_t rmr_vm_firings(const rmr_vm *vm);
uint64_t rmr_vm_prng_state(const rmr_vm *vm);
/* The fault that stopped the VM (code 0: none). */
const rmr_fault *rmr_vm_fault(const rmr_vm *vm);
/* Bytes taken from the arena and `more` blocks so far. */
size_t rmr_vm_memory_used(const rmr_vm *vm);

#ifdef __cplusplus
}
#endif

#endif /* RMR_VM_H */
