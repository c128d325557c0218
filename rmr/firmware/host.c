/* host.c: a robot's firmware around the RMR VM, with a scripted world.
 *
 * The same host as one robot of the logical fleet (rmr/fleet/fleet.py):
 * an event queue on a virtual millisecond clock, ordered by (time, phase,
 * insertion); per event the VM runs to quiescence and its outputs are
 * routed: `moveto` completes after a fixed delay and inserts what it
 * ensures, other actions are recorded, sends to this robot arrive as local
 * facts, sends to other robots are dropped (there are none), and the next
 * assertion deadline is a timer event that runs after everything else of
 * its millisecond. On a real robot the clock, the action drivers, the radio
 * and the sensors take the place of the script (docs/firmware.md).
 *
 * It prints one line per event on the console (port.h), then the final
 * facts; rmr/firmware/run.py reads them back:
 *   M plan arena vm_fixed bytes_per_fact rule_bytes   memory, after loading
 *   L code offset [plan]                   the program was refused (E1xx, E201, E231)
 *   R t rule                               a firing (when tracing)
 *   A t pred w...                          an action handed to the host
 *   D t pred w...                          a hosted action completed
 *   W t pred w...                          a send to another robot, dropped
 *   E code where index detail value t pred w...   the VM faulted
 *   H what                                 a host limit was exceeded
 *   F pred copies w...                     a final fact
 *   S assertion met violated armed
 *   N firings events end_ms memory_used
 *   K stack_bytes                          the stack's high-water mark (where the port knows it)
 * Numbers are decimal, value words hexadecimal. No malloc: the program is
 * planned into, and the VM runs in, one static pool. */
#include <stdint.h>
#include <string.h>

#include "image.h"
#include "port.h"
#include "rmrb.h"
#include "vm.h"

#ifndef RMR_POOL_BYTES
#define RMR_POOL_BYTES (48u * 1024u)     /* plan + arena */
#endif
#ifndef RMR_HOST_EVENTS
#define RMR_HOST_EVENTS 32u              /* pending events at once */
#endif
#ifndef RMR_HOST_ARITY
#define RMR_HOST_ARITY 32u               /* words of a fact an event carries */
#endif

enum { EV_START = 1, EV_LOCAL = 2, EV_COMPLETE = 3, EV_TIMER = 4 };

typedef struct event {
    rmr_ms time;
    uint32_t seq;
    uint8_t phase, kind, live, arity;
    uint16_t pred;
    rmr_word args[RMR_HOST_ARITY];
} event;

static uint64_t pool[RMR_POOL_BYTES / 8];
static event queue[RMR_HOST_EVENTS];
static uint32_t next_seq, events_run;
static rmr_ms now;
static int timer_ev = -1;
static int faulted;
static rmr_vm *vm;
static const rmr_program *prog;

/* ---------------------------------------------------------------- console */

/* The console line being built; written out in pieces when it fills up, so
 * a line of any length arrives whole. */
static char line[64];
static uint32_t pos;

static void put_char(char c) {
    if (pos + 2 >= sizeof line) {
        line[pos] = 0;
        rmr_port_write(line);
        pos = 0;
    }
    line[pos++] = c;
}

static void put_str(const char *s) { while (*s) put_char(*s++); }

static void put_dec(int64_t v) {
    char buf[24];
    int n = 0;
    uint64_t u = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    put_char(' ');
    if (v < 0) put_char('-');
    do { buf[n++] = (char)('0' + (int)(u % 10u)); u /= 10u; } while (u);
    while (n) put_char(buf[--n]);
}

static void put_hex(uint32_t w) {
    static const char digits[] = "0123456789abcdef";
    int shift;
    put_char(' ');
    for (shift = 28; shift > 0 && !(w >> shift); shift -= 4) {}
    for (; shift >= 0; shift -= 4) put_char(digits[(w >> shift) & 15u]);
}

static void begin(char tag) { pos = 0; put_char(tag); }
static void end_line(void) { line[pos++] = '\n'; line[pos] = 0; rmr_port_write(line); }

static void put_fact(uint32_t pred, uint32_t arity, const rmr_word *args) {
    uint32_t j;
    put_dec(pred);
    for (j = 0; j < arity; j++) put_hex(args[j]);
}

static void fact_line(char tag, uint32_t pred, uint32_t arity, const rmr_word *args) {
    begin(tag);
    put_dec(now);
    put_fact(pred, arity, args);
    end_line();
}

static void host_limit(const char *what) {
    begin('H'); put_char(' '); put_str(what); end_line();
    rmr_port_exit(1);
}

/* ---------------------------------------------------------------- the program, in place */

static uint32_t rd32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int is_action(uint32_t pred) {
    const uint8_t *code = rmr_image_code;
    uint32_t off = rd32(code + 20 + 12 * RMRB_SECTION_PREDICATES);
    return (code[off + 8 * pred + 1] & RMRB_PRED_ACTION) != 0;
}

/* ---------------------------------------------------------------- the event queue */

static int schedule(rmr_ms at, uint8_t kind, uint8_t phase, uint32_t pred, uint32_t arity, const rmr_word *args) {
    uint32_t i;
    for (i = 0; i < RMR_HOST_EVENTS; i++) {
        if (!queue[i].live) {
            event *e = &queue[i];
            if (arity > RMR_HOST_ARITY) host_limit("arity");
            e->time = at < now ? now : at;
            e->seq = next_seq++;
            e->phase = phase;
            e->kind = kind;
            e->live = 1;
            e->pred = (uint16_t)pred;
            e->arity = (uint8_t)arity;
            if (arity) memcpy(e->args, args, 4u * arity);
            return (int)i;
        }
    }
    host_limit("events");
    return -1;
}

static int next_event(void) {
    int best = -1;
    uint32_t i;
    for (i = 0; i < RMR_HOST_EVENTS; i++) {
        const event *e = &queue[i], *b;
        if (!e->live) continue;
        if (best < 0) { best = (int)i; continue; }
        b = &queue[best];
        if (e->time < b->time || (e->time == b->time && (e->phase < b->phase
            || (e->phase == b->phase && e->seq < b->seq))))
            best = (int)i;
    }
    return best;
}

/* ---------------------------------------------------------------- routing (Fleet._activate) */

static void fault_line(void) {
    const rmr_fault *f = rmr_vm_fault(vm);
    begin('E');
    put_dec(f->code); put_dec(f->where); put_dec(f->index); put_dec(f->detail);
    put_dec(f->value); put_dec(f->time_ms);
    put_fact(f->pred, f->arity, f->args);
    end_line();
}

static void arm_timer(void) {
    rmr_ms deadline = 0;
    int has = !faulted && rmr_vm_next_deadline(vm, &deadline);
    if (timer_ev >= 0 && queue[timer_ev].live && has && queue[timer_ev].time == deadline) return;
    if (timer_ev >= 0) {
        queue[timer_ev].live = 0;
        timer_ev = -1;
    }
    if (has) timer_ev = schedule(deadline, EV_TIMER, 1, 0, 0, NULL);
}

static void start_action(uint32_t pred, uint32_t arity, const rmr_word *args) {
    fact_line('A', pred, arity, args);
    if (pred == rmr_image_cfg.moveto_pred)
        schedule(now + rmr_image_cfg.moveto_ms, EV_COMPLETE, 0, pred, arity, args);
}

static void route_outputs(void) {
    uint32_t i, n = rmr_vm_output_count(vm);
    for (i = 0; i < n; i++) {
        rmr_output o = rmr_vm_output(vm, i);
        if (o.kind == RMR_OUT_ACTION)
            start_action(o.fact.pred, o.fact.arity, o.fact.args);
        else if (o.to == rmr_image_cfg.robot)
            schedule(now, EV_LOCAL, 0, o.fact.pred, o.fact.arity, o.fact.args);
        else
            fact_line('W', o.fact.pred, o.fact.arity, o.fact.args);
    }
    rmr_vm_clear_outputs(vm);
}

/* One event for the robot: `rc` is what the host call returned; then quiescence. */
static void settle(int rc) {
    uint32_t fired;
    if (rc == 0) rc = rmr_vm_run(vm, &fired);
    if (rc) {
        faulted = 1;
        fault_line();
        if (timer_ev >= 0) { queue[timer_ev].live = 0; timer_ev = -1; }
        rmr_vm_clear_outputs(vm);
        return;
    }
    route_outputs();
    arm_timer();
}

static void trace(void *ctx, const rmr_event *ev) {
    (void)ctx;
    if (ev->kind == RMR_EV_FIRE) {
        begin('R'); put_dec(now); put_dec(ev->index); end_line();
    }
}

static void run_event(const event *e) {
    switch (e->kind) {
    case EV_START:
        if (!faulted) { rmr_vm_set_now(vm, now); settle(rmr_vm_start(vm, now)); }
        break;
    case EV_LOCAL:
        if (is_action(e->pred)) {
            start_action(e->pred, e->arity, e->args);
            arm_timer();
        } else if (!faulted) {
            rmr_vm_set_now(vm, now);
            settle(rmr_vm_insert_fact(vm, e->pred, e->args));
        }
        break;
    case EV_COMPLETE:
        fact_line('D', e->pred, e->arity, e->args);
        if (!faulted) { rmr_vm_set_now(vm, now); settle(rmr_vm_complete_action(vm, e->pred, e->args)); }
        break;
    default:
        timer_ev = -1;
        if (!faulted) { rmr_vm_set_now(vm, now); settle(rmr_vm_fire_timers(vm, now)); }
        break;
    }
}

/* ---------------------------------------------------------------- main */

static void final_report(rmr_ms end_ms, int hit_limit) {
    uint32_t p, a, g, npreds = rmr_program_npreds(prog);
    uint32_t na = rd32(rmr_image_code + 20 + 12 * RMRB_SECTION_ASSERTIONS + 4);
    uint32_t ng = rd32(rmr_image_code + 20 + 12 * RMRB_SECTION_GOALS + 4);
    for (p = 0; p < npreds; p++) {
        const void *cursor = NULL;
        rmr_fact_view f;
        uint32_t copies;
        while (rmr_vm_next_fact(vm, p, &cursor, &f, &copies)) {
            begin('F'); put_dec(p); put_dec(copies);
            { uint32_t j; for (j = 0; j < f.arity; j++) put_hex(f.args[j]); }
            end_line();
        }
    }
    for (a = 0; a < na; a++) {
        uint32_t met, violated, armed;
        rmr_vm_assertion_counts(vm, a, &met, &violated, &armed);
        begin('S'); put_dec(a); put_dec(met); put_dec(violated); put_dec(armed); end_line();
    }
    for (g = 0; g < ng; g++) {           /* G id open: the goals still open at the end */
        if (rmr_vm_goal_open(vm, g)) { begin('G'); put_dec(g); end_line(); }
    }
    begin('N'); put_dec((int64_t)rmr_vm_firings(vm)); put_dec(events_run); put_dec(end_ms);
    put_dec((int64_t)rmr_vm_memory_used(vm)); put_dec(hit_limit);
    end_line();
    if (rmr_port_stack_used()) { begin('K'); put_dec((int64_t)rmr_port_stack_used()); end_line(); }
}

int main(void) {
    /* static, not on the stack: the stack's high-water mark is then the VM's */
    static rmr_fault err;
    static rmr_vm_config cfg;
    static event e;
    rmr_program *loaded;
    size_t plan, vm_fixed;
    int rc, i;
    uint8_t *arena;

    /* plan into the whole pool; the VM's arena is what the plan leaves */
    rc = rmr_program_load(&loaded, rmr_image_code, rmr_image_len, pool, sizeof pool, &err);
    if (rc) {                                   /* L 231 0 pool: the plan alone needs more */
        begin('L'); put_dec(rc); put_dec(err.offset);
        if (rc == RMR_E_ARENA) put_dec((int64_t)sizeof pool);
        end_line();
        rmr_port_exit(1);
    }
    plan = (rmr_program_bytes(loaded) + 7u) & ~(size_t)7u;
    prog = loaded;
    vm_fixed = rmr_vm_min_size(prog);
    begin('M'); put_dec((int64_t)plan); put_dec((int64_t)(sizeof pool - plan)); put_dec((int64_t)vm_fixed);
    put_dec((int64_t)((rmr_vm_size(prog, 64) - rmr_vm_size(prog, 0)) / 64u));
    put_dec((int64_t)rmr_program_rule_bytes(prog)); end_line();

    memset(&cfg, 0, sizeof cfg);
    cfg.robot = rmr_image_cfg.robot;
    cfg.seed = rmr_image_cfg.seed;
    cfg.capacity = rmr_image_cfg.capacity;
    cfg.work_budget = rmr_image_cfg.work_budget;
    cfg.trace = rmr_image_cfg.trace ? trace : NULL;
    arena = (uint8_t *)pool + plan;
    rc = rmr_vm_init(&vm, prog, arena, sizeof pool - plan, &cfg);
    if (rc) {
        begin('L'); put_dec(rc); put_dec(0); put_dec((int64_t)plan); end_line();
        rmr_port_exit(1);
    }

    schedule(0, EV_START, 0, 0, 0, NULL);
    for (;;) {
        i = next_event();
        if (i < 0 || (rmr_image_cfg.until_ms >= 0 && queue[i].time > rmr_image_cfg.until_ms)) break;
        e = queue[i];
        queue[i].live = 0;
        if (i == timer_ev) timer_ev = -1;
        now = e.time;
        events_run++;
        run_event(&e);
    }
    i = next_event();
    /* as the fleet: stopped at --until with events still pending is hitting the limit */
    final_report(rmr_image_cfg.until_ms < 0 || i < 0 ? now : rmr_image_cfg.until_ms,
                 rmr_image_cfg.until_ms >= 0 && i >= 0);
    rmr_port_exit(0);
    return 0;
}
