/* exec.c: one robot's VM: expressions, firing, the host API, time
 * assertions. The main loop is the thesis' (Fig. 3.6), as in
 * rmr/vm/machine.py:
 *
 *   run():  while (rule, match) := select(): fire it
 *
 * Facts owned by this robot are inserted (their matches updated at once,
 * match.c), actions for this robot and facts for others become outputs. */
#include <string.h>

#include "f32.h"
#include "vm_impl.h"

#define BIT(m, r) (((m)[(r) >> 3] >> ((r) & 7)) & 1u)
#define SETBIT(m, r) ((m)[(r) >> 3] |= (uint8_t)(1u << ((r) & 7)))
#define INT32_LO (-2147483647LL - 1)
#define INT32_HI 2147483647LL

/* ------------------------------------------------------------ expressions */

static int32_t I(rmr_word w) { return (int32_t)w; }

/* Run stack code; 0, or an RMR_ARITH_* detail (*value: an overflowing result). */
int rmr_eval(const rmr_program *p, const uint32_t *code, uint32_t n, const rmr_word *frame,
             rmr_word *st, uint32_t *spp, int64_t *value)
{
    uint32_t i, sp = *spp;
    for (i = 0; i < n; i++) {
        uint32_t ins = code[i];
        uint8_t op = RMRB_INSTR_OP(ins);
        rmr_word a, b;
        int64_t r;
        float x, y, z;
        switch (op) {
        case RMRB_OP_PUSH_VAR: st[sp++] = frame[RMRB_INSTR_A(ins)]; continue;
        case RMRB_OP_PUSH_CONST: st[sp++] = rmr_const_word(p, RMRB_INSTR_B(ins)); continue;
        case RMRB_OP_NEG_I:
            r = -(int64_t)I(st[sp - 1]);
            if (r > INT32_HI) { *value = r; *spp = sp; return RMR_ARITH_INT_OVERFLOW; }
            st[sp - 1] = (rmr_word)(int32_t)r;
            continue;
        case RMRB_OP_NEG_F: st[sp - 1] = rmr_f32_word(-rmr_f32_of(st[sp - 1])); continue;
        case RMRB_OP_NOT: st[sp - 1] = !st[sp - 1]; continue;
        default: break;
        }
        b = st[--sp];
        a = st[sp - 1];
        switch (op) {
        case RMRB_OP_ADD_I: r = (int64_t)I(a) + I(b); goto int_result;
        case RMRB_OP_SUB_I: r = (int64_t)I(a) - I(b); goto int_result;
        case RMRB_OP_MUL_I: r = (int64_t)I(a) * I(b); goto int_result;
        case RMRB_OP_DIV_I: {
            int64_t q, na = I(a), nb = I(b);
            if (nb == 0) { *spp = sp; return RMR_ARITH_INT_DIV_ZERO; }
            q = (na < 0 ? -na : na) / (nb < 0 ? -nb : nb);
            r = ((na < 0) == (nb < 0)) ? q : -q;
            goto int_result;
        }
        case RMRB_OP_MOD_I: {
            int64_t na = I(a), nb = I(b);
            if (nb == 0) { *spp = sp; return RMR_ARITH_INT_MOD_ZERO; }
            r = (na == INT32_LO && nb == -1) ? 0 : na % nb;
            goto int_result;
        }
        case RMRB_OP_ADD_F: x = rmr_f32_of(a); y = rmr_f32_of(b); z = x + y; goto float_result;
        case RMRB_OP_SUB_F: x = rmr_f32_of(a); y = rmr_f32_of(b); z = x - y; goto float_result;
        case RMRB_OP_MUL_F: x = rmr_f32_of(a); y = rmr_f32_of(b); z = x * y; goto float_result;
        case RMRB_OP_DIV_F:
            x = rmr_f32_of(a); y = rmr_f32_of(b);
            if (y == 0.0f) { *spp = sp; return RMR_ARITH_FLOAT_DIV_ZERO; }
            z = x / y;
            goto float_result;
        case RMRB_OP_MOD_F:
            x = rmr_f32_of(a); y = rmr_f32_of(b);
            if (y == 0.0f) { *spp = sp; return RMR_ARITH_FLOAT_MOD_ZERO; }
            z = rmr_f32_fmod(x, y);
            goto float_result;
        case RMRB_OP_EQ: st[sp - 1] = a == b; continue;
        case RMRB_OP_NE: st[sp - 1] = a != b; continue;
        case RMRB_OP_LT_I: st[sp - 1] = I(a) < I(b); continue;
        case RMRB_OP_LE_I: st[sp - 1] = I(a) <= I(b); continue;
        case RMRB_OP_GT_I: st[sp - 1] = I(a) > I(b); continue;
        case RMRB_OP_GE_I: st[sp - 1] = I(a) >= I(b); continue;
        case RMRB_OP_EQ_F: st[sp - 1] = rmr_f32_of(a) == rmr_f32_of(b); continue;
        case RMRB_OP_NE_F: st[sp - 1] = rmr_f32_of(a) != rmr_f32_of(b); continue;
        case RMRB_OP_LT_F: st[sp - 1] = rmr_f32_of(a) < rmr_f32_of(b); continue;
        case RMRB_OP_LE_F: st[sp - 1] = rmr_f32_of(a) <= rmr_f32_of(b); continue;
        case RMRB_OP_GT_F: st[sp - 1] = rmr_f32_of(a) > rmr_f32_of(b); continue;
        case RMRB_OP_GE_F: st[sp - 1] = rmr_f32_of(a) >= rmr_f32_of(b); continue;
        case RMRB_OP_AND: st[sp - 1] = a && b; continue;
        case RMRB_OP_OR: st[sp - 1] = a || b; continue;
        default: st[sp - 1] = 0; continue;     /* the verifier admits no other opcode */
        }
    int_result:
        if (r < INT32_LO || r > INT32_HI) { *value = r; *spp = sp; return RMR_ARITH_INT_OVERFLOW; }
        st[sp - 1] = (rmr_word)(int32_t)r;
        continue;
    float_result:
        if (!rmr_f32_finite(z)) { *spp = sp; return RMR_ARITH_FLOAT_OVERFLOW; }
        st[sp - 1] = rmr_f32_word(z);
    }
    *spp = sp;
    return 0;
}

int rmr_raise(rmr_vm *vm, int code, int where, uint32_t index, int detail, int64_t value)
{
    if (!vm->fault.code) {
        vm->fault.code = code;
        vm->fault.where = where;
        vm->fault.index = index;
        vm->fault.detail = detail;
        vm->fault.value = value;
        vm->fault.time_ms = vm->now;
        vm->fault.message = "";
    }
    return code;
}

/* ------------------------------------------------------------ events */

static void event(rmr_vm *vm, int kind, uint32_t index, const fact *f, rmr_ms deadline)
{
    rmr_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = kind;
    ev.index = index;
    if (f) { ev.fact.pred = f->pred; ev.fact.arity = f->arity; ev.fact.args = f->args; }
    ev.deadline = deadline;
    vm->cfg.trace(vm->cfg.trace_ctx, &ev);
}

static void event_args(rmr_vm *vm, int kind, uint32_t index, uint32_t pred, const rmr_word *args)
{
    rmr_event ev;
    memset(&ev, 0, sizeof ev);
    ev.kind = kind;
    ev.index = index;
    ev.fact.pred = (uint16_t)pred;
    ev.fact.arity = vm->p->preds[pred].arity;
    ev.fact.args = args;
    vm->cfg.trace(vm->cfg.trace_ctx, &ev);
}

/* ------------------------------------------------------------ assertions */

static size_t key_bytes(uint32_t nregs) { return 4u * nregs + 32u; }

static int unify(const rmr_program *p, const uint32_t *m, const rmr_word *args, rmr_word *regs,
                 uint8_t *bound)
{
    uint32_t arity = p->preds[RMRB_INSTR_B(m[0])].arity, a;
    for (a = 0; a < arity; a++) {
        uint32_t w = m[1 + a];
        uint8_t op = RMRB_INSTR_OP(w), r = RMRB_INSTR_A(w);
        if (op == RMRB_OP_P_BIND) {
            if (!BIT(bound, r)) { regs[r] = args[a]; SETBIT(bound, r); }
            else if (regs[r] != args[a]) return 0;
        } else if (op == RMRB_OP_P_EQ) {
            if (!BIT(bound, r) || regs[r] != args[a]) return 0;
        } else if (op == RMRB_OP_P_CONST) {
            if (rmr_const_word(p, RMRB_INSTR_B(w)) != args[a]) return 0;
        }
    }
    return 1;
}

/* Registers outside `bound` are zero, so a key compares with memcmp. */
static armed *find_armed(rmr_vm *vm, uint32_t aid, const rmr_word *key)
{
    size_t kb = key_bytes(vm->p->assertions[aid].nregs);
    armed *x;
    for (x = vm->as[aid].first; x; x = x->next)
        if (memcmp(x->regs, key, kb) == 0) return x;
    return NULL;
}

static void unlink_armed(rmr_vm *vm, uint32_t aid, armed *x)
{
    assertion_state *s = &vm->as[aid];
    if (x->prev) x->prev->next = x->next; else s->first = x->next;
    if (x->next) x->next->prev = x->prev; else s->last = x->prev;
}

static int heap_less(const timer *a, const timer *b)
{
    return a->deadline < b->deadline || (a->deadline == b->deadline && a->seq < b->seq);
}

static int heap_push(rmr_vm *vm, timer *t)
{
    uint32_t i;
    if (vm->nheap == vm->heap_cap) {
        uint32_t cap = vm->heap_cap ? vm->heap_cap * 2 : 16;
        timer **h = rmr_alloc(vm, sizeof(timer *) * cap);
        if (!h) return rmr_arena_fault(vm);
        if (vm->nheap) memcpy(h, vm->heap, sizeof(timer *) * vm->nheap);
        rmr_free(vm, vm->heap, sizeof(timer *) * vm->heap_cap);
        vm->heap = h;
        vm->heap_cap = cap;
    }
    i = vm->nheap++;
    while (i && heap_less(t, vm->heap[(i - 1) / 2])) { vm->heap[i] = vm->heap[(i - 1) / 2]; i = (i - 1) / 2; }
    vm->heap[i] = t;
    return 0;
}

static void heap_pop(rmr_vm *vm)
{
    timer *last = vm->heap[--vm->nheap];
    uint32_t i = 0, n = vm->nheap;
    if (!n) return;
    for (;;) {
        uint32_t c = 2 * i + 1;
        if (c >= n) break;
        if (c + 1 < n && heap_less(vm->heap[c + 1], vm->heap[c])) c++;
        if (!heap_less(vm->heap[c], last)) break;
        vm->heap[i] = vm->heap[c];
        i = c;
    }
    vm->heap[i] = last;
}

static int start_assertions(rmr_vm *vm, const fact *f)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[f->pred];
    uint32_t i;
    for (i = 0; i < pp->nstart; i++) {
        uint32_t aid = pp->starts[i];
        const assertion_plan *a = &p->assertions[aid];
        size_t kb = key_bytes(a->nregs);
        rmr_word *key = vm->akey;
        uint8_t *bound = (uint8_t *)(key + a->nregs);
        rmr_ms deadline;
        armed *prev;
        timer *t;
        uint32_t gen;
        memset(key, 0, kb);
        if (!unify(p, a->start, f->args, key, bound)) continue;
        if (a->deadline_reg == 0xFF) deadline = vm->now + (rmr_ms)a->deadline_ms;
        else {
            rmr_word w = key[a->deadline_reg];
            rmr_ms d = a->deadline_float ? rmr_f32_ms(rmr_f32_of(w)) : (rmr_ms)(int32_t)w * 1000;
            deadline = vm->now + (d > 0 ? d : 0);
        }
        prev = find_armed(vm, aid, key);
        gen = prev ? prev->generation + 1 : 0;
        if (!prev) {
            prev = rmr_alloc(vm, sizeof(armed) + kb);
            if (!prev) return rmr_arena_fault(vm);
            memcpy(prev->regs, key, kb);
            prev->next = NULL;
            prev->prev = vm->as[aid].last;
            if (vm->as[aid].last) vm->as[aid].last->next = prev; else vm->as[aid].first = prev;
            vm->as[aid].last = prev;
            vm->as[aid].narmed++;
        }
        prev->deadline = deadline;
        prev->generation = gen;
        vm->timer_seq++;
        t = rmr_alloc(vm, sizeof(timer) + kb);
        if (!t) return rmr_arena_fault(vm);
        t->deadline = deadline;
        t->seq = vm->timer_seq;
        t->generation = gen;
        t->assertion = (uint16_t)aid;
        memcpy(t->regs, key, kb);
        if (heap_push(vm, t)) return RMR_E_ARENA;
        if (vm->cfg.trace) event(vm, RMR_EV_TIMER, aid, f, deadline);
    }
    return 0;
}

static void finish_assertions(rmr_vm *vm, const fact *f)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[f->pred];
    uint32_t i;
    for (i = 0; i < pp->nfinish; i++) {
        uint32_t aid = pp->finishes[i];
        const assertion_plan *a = &p->assertions[aid];
        size_t kb = key_bytes(a->nregs);
        armed *x = vm->as[aid].first, *nx;
        for (; x; x = nx) {
            rmr_word *key = vm->akey;
            nx = x->next;
            if (x->deadline < vm->now) continue;     /* overdue: its violation is about to fire */
            memcpy(key, x->regs, kb);
            if (!unify(p, a->finish, f->args, key, (uint8_t *)(key + a->nregs))) continue;
            unlink_armed(vm, aid, x);
            rmr_free(vm, x, sizeof(armed) + kb);
            vm->as[aid].met++;
            vm->as[aid].narmed--;
            if (vm->cfg.trace) event(vm, RMR_EV_ASSERT_MET, aid, f, 0);
        }
    }
}

/* ------------------------------------------------------------ the store, with its consequences */

static int insert(rmr_vm *vm, uint32_t pred, const rmr_word *args, int where, uint32_t index)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[pred];
    fact *f;
    int fresh, rc;
    uint32_t i, closed = 0;
    if (vm->size >= vm->cfg.capacity &&
        !((pp->flags & RMRB_PRED_PERSISTENT) && rmr_store_find(vm, pred, args))) {
        rmr_raise(vm, RMR_E_FULL, where, index, 0, 0);
        vm->fault.pred = (uint16_t)pred;
        vm->fault.arity = pp->arity;
        memcpy(vm->fault.args, args, 4u * pp->arity);
        return RMR_E_FULL;
    }
    rc = rmr_store_add(vm, pred, args, &f, &fresh);
    if (rc == 1) return 0;                     /* a persistent fact already known */
    if (rc < 0) return -rc;
    if (vm->cfg.trace) event(vm, RMR_EV_INSERT, 0, f, 0);
    for (i = 0; i < pp->ngoal; i++) {
        uint32_t g = pp->goal_ids[i], a;
        const uint8_t *ga;
        if (!vm->goal_open[g] || f->args[0] != vm->cfg.robot) continue;
        ga = p->data + p->goal_rows[g].args;
        for (a = 1; a < pp->arity; a++)
            if (f->args[a] != rmr_const_word(p, (uint16_t)(ga[2 * (a - 1)] | ga[2 * (a - 1) + 1] << 8))) break;
        if (a < pp->arity) continue;
        vm->goal_open[g] = 0;
        closed = 1;
        for (a = 0; a < p->nrules; a++) {
            const rule_plan *r = &p->rules[a];
            uint32_t j;
            for (j = 0; j < r->ngoals; j++)
                if ((uint16_t)(r->goals[2 * j] | r->goals[2 * j + 1] << 8) == g) vm->goal_mark[a] = 1;
        }
    }
    if (closed) {
        if (vm->cfg.trace) event(vm, RMR_EV_GOAL_REACHED, 0, f, 0);
        rmr_goals_closed(vm);
    }
    rc = rmr_on_insert(vm, f, fresh);
    if (rc) return rc;
    if (pp->nfinish) finish_assertions(vm, f);
    if (pp->nstart) { rc = start_assertions(vm, f); if (rc) return rc; }
    return 0;
}

static int remove_fact(rmr_vm *vm, fact *f)
{
    int last;
    if (f->dead) {                             /* consumed already (by an earlier comprehension match) */
        if (vm->cfg.trace) event(vm, RMR_EV_REMOVE, 0, f, 0);
        return 0;
    }
    last = f->count == 1;
    rmr_store_remove(vm, f);
    if (vm->cfg.trace) event(vm, RMR_EV_REMOVE, 0, f, 0);
    return rmr_on_remove(vm, f, last);
}

/* ------------------------------------------------------------ heads */

static uint32_t out_stride(const rmr_program *p) { return 3u + p->max_arity; }
static uint32_t der_stride(const rmr_program *p) { return 2u + p->max_arity; }

static int output(rmr_vm *vm, int kind, uint32_t pred, const rmr_word *args)
{
    uint32_t st = out_stride(vm->p), ar = vm->p->preds[pred].arity;
    rmr_word *w;
    int rc = rmr_vec_reserve(vm, &vm->outputs, vm->outputs.n + 1, 4u * st);
    if (rc) return rc;
    w = (rmr_word *)vm->outputs.data + (size_t)vm->outputs.n * st;
    w[0] = (rmr_word)kind;
    w[1] = pred;
    w[2] = args[0];
    memcpy(w + 3, args, 4u * ar);
    vm->outputs.n++;
    return 0;
}

static int emit(rmr_vm *vm, uint32_t op, uint32_t pred, const rmr_word *args, int where, uint32_t index)
{
    const pred_plan *pp = &vm->p->preds[pred];
    rmr_word owner = args[0];
    if (op == RMRB_OP_ACTION || (pp->flags & RMRB_PRED_ACTION)) {
        if (owner == vm->cfg.robot) {
            int rc = output(vm, RMR_OUT_ACTION, pred, args);
            if (rc) return rc;
            if (vm->cfg.trace) event_args(vm, RMR_EV_ACTION, 0, pred, args);
            return 0;
        }
        return output(vm, RMR_OUT_SEND, pred, args);
    }
    if (owner == vm->cfg.robot) return insert(vm, pred, args, where, index);
    return output(vm, RMR_OUT_SEND, pred, args);
}

/* Run a head: its emits go to vm->derived; comprehensions consume as they go. */
static int derive(rmr_vm *vm, const head *h, rmr_word *frame, int where, uint32_t index)
{
    const rmr_program *p = vm->p;
    uint32_t i, st = der_stride(p);
    int rc;
    for (i = 0; i < h->n; i++) {
        const head_item *it = &h->items[i];
        if (it->kind == H_EMIT) {
            rmr_word *w, *stack = vm->estack;
            uint32_t sp = 0;
            int64_t value = 0;
            rc = rmr_eval(p, it->code, it->ncode, frame, stack, &sp, &value);
            if (rc) return rmr_raise(vm, RMR_E_ARITH, where, index, rc, value);
            rc = rmr_vec_reserve(vm, &vm->derived, vm->derived.n + 1, 4u * st);
            if (rc) return rc;
            w = (rmr_word *)vm->derived.data + (size_t)vm->derived.n * st;
            memcpy(w + 2, stack, 4u * p->preds[it->pred].arity);
            w[0] = it->op;
            w[1] = it->pred;
            vm->derived.n++;
        } else {
            const body *b = it->cbody;
            uint32_t base = vm->found.n, end, j, k = b->npat;
            rc = rmr_enumerate_comp(vm, b, frame, where, index);
            if (rc) return rc;
            end = vm->found.n;
            for (j = base; j < end; j += k) {
                /* in place: only the nested derive below may move found.data
                 * (it appends past `end`), and it is re-read each match */
                fact **facts = (fact **)vm->found.data + j;
                uint32_t q;
                /* an earlier match consumed a copy this one needs: skip it */
                for (q = 0; q < k; q++) {
                    uint32_t r, uses = 0;
                    if (!b->consumes[q]) continue;
                    if (facts[q]->dead) break;
                    for (r = 0; r < k; r++) uses += b->consumes[r] && facts[r] == facts[q];
                    if (facts[q]->count < uses) break;
                }
                if (q < k) continue;
                for (q = 0; q < k; q++)
                    if (b->consumes[q]) { rc = remove_fact(vm, facts[q]); if (rc) return rc; }
                rmr_rebuild_frame(vm, b, facts, frame);
                rc = derive(vm, it->chead, frame, where, index);
                if (rc) return rc;
            }
            vm->found.n = base;
        }
    }
    return 0;
}

static int emit_derived(rmr_vm *vm, int where, uint32_t index)
{
    uint32_t st = der_stride(vm->p), i, n = vm->derived.n;
    int rc;
    for (i = 0; i < n; i++) {
        /* in place: emitting inserts, matches and outputs, never derives */
        const rmr_word *w = (const rmr_word *)vm->derived.data + (size_t)i * st;
        rc = emit(vm, w[0], w[1], w + 2, where, index);
        if (rc) return rc;
    }
    vm->derived.n = 0;
    return 0;
}

static int fire(rmr_vm *vm, uint32_t r, match *m)
{
    const rmr_program *p = vm->p;
    const rule_plan *rp = &p->rules[r];
    uint32_t k = rp->body.npat, i;
    int rc;
    vm->firings++;
    vm->work++;
    if (vm->work > vm->cfg.work_budget) return rmr_raise(vm, RMR_E_BUDGET, RMR_WHERE_RULE, r, 0, 0);
    memcpy(vm->xmatched, m->facts, sizeof(fact *) * k);
    rmr_rebuild_frame(vm, &rp->body, vm->xmatched, vm->xframe);
    if (vm->cfg.trace) {
        rmr_event ev;
        for (i = 0; i < k; i++) {
            vm->views[i].pred = vm->xmatched[i]->pred;
            vm->views[i].arity = vm->xmatched[i]->arity;
            vm->views[i].args = vm->xmatched[i]->args;
        }
        memset(&ev, 0, sizeof ev);
        ev.kind = RMR_EV_FIRE;
        ev.index = r;
        ev.nfacts = k;
        ev.facts = vm->views;
        vm->cfg.trace(vm->cfg.trace_ctx, &ev);
    }
    for (i = 0; i < k; i++)
        if (rp->body.consumes[i]) { rc = remove_fact(vm, vm->xmatched[i]); if (rc) return rc; }
    if (!rp->linear) { rc = rmr_drop_fired(vm, r, m); if (rc) return rc; }
    vm->derived.n = 0;
    rc = derive(vm, &rp->head, vm->xframe, RMR_WHERE_RULE, r);
    if (rc) return rc;
    rc = emit_derived(vm, RMR_WHERE_RULE, r);
    rmr_store_bury(vm);
    return rc;
}

/* ------------------------------------------------------------ the host API */

size_t rmr_vm_min_size(const rmr_program *p)
{
    size_t n = sizeof(rmr_vm) + 64;
    n += 2 * 4u * p->max_regs + sizeof(fact *) * (p->max_pat + p->max_rule_pat)
         + sizeof(rmr_fact_view) * p->max_rule_pat;
    n += 2 * key_bytes(p->max_regs) + 4u * RMRB_MAX_STACK;
    n += sizeof(assertion_state) * (p->nassertions + 1);
    n += 2 * sizeof(fact *) * 64 + sizeof(bucket) * (p->npreds + 1);
    n += sizeof(rule_state) * (p->nrules + 1) + 2 * 4u * (p->nrules + 1) + 8 * 16 + p->ngoals + p->nrules + 16;
    return n + 256;
}

size_t rmr_vm_size(const rmr_program *p, uint32_t facts)
{
    size_t per = 0;
    uint32_t i;
    for (i = 0; i < p->npreds; i++)
        if (p->preds[i].fact_size + 8u * (1u + p->preds[i].nidx) > per)
            per = p->preds[i].fact_size + 8u * (1u + p->preds[i].nidx);
    /* each fact: its record, a hash slot, a bucket per index; and one match */
    return rmr_vm_min_size(p) + (size_t)facts * (per + 8 + sizeof(match) + 4 * sizeof(void *)) + 4096;
}

int rmr_vm_init(rmr_vm **out, const rmr_program *p, void *arena, size_t size, const rmr_vm_config *cfg)
{
    rmr_vm *vm = arena;
    size_t head = (sizeof(rmr_vm) + 7u) & ~(size_t)7u;
    int rc;
    *out = NULL;
    if (size < rmr_vm_min_size(p)) return RMR_E_ARENA;
    memset(vm, 0, sizeof *vm);
    vm->p = p;
    vm->cfg = *cfg;
    vm->cur = (char *)arena + head;
    vm->end = (char *)arena + size;
    vm->used = head;
    vm->prng = cfg->seed;
    vm->treap_rng = 0x2545F491u;
    rc = rmr_store_init(vm);
    if (!rc) rc = rmr_match_init(vm);
    if (rc) return RMR_E_ARENA;
    vm->jframe = rmr_alloc(vm, 4u * p->max_regs);
    vm->xframe = rmr_alloc(vm, 4u * p->max_regs);
    vm->jmatched = rmr_alloc(vm, sizeof(fact *) * p->max_pat);
    vm->xmatched = rmr_alloc(vm, sizeof(fact *) * p->max_rule_pat);     /* a firing's match */
    vm->views = rmr_alloc(vm, sizeof(rmr_fact_view) * p->max_rule_pat);
    vm->as = rmr_alloc(vm, sizeof(assertion_state) * (p->nassertions + 1));
    vm->akey = rmr_alloc(vm, key_bytes(p->max_regs));
    vm->aframe = rmr_alloc(vm, key_bytes(p->max_regs));
    vm->estack = rmr_alloc(vm, 4u * RMRB_MAX_STACK);
    if (!vm->jframe || !vm->xframe || !vm->jmatched || !vm->xmatched || !vm->views || !vm->as
        || !vm->akey || !vm->aframe || !vm->estack)
        return RMR_E_ARENA;
    memset(vm->jframe, 0, 4u * p->max_regs);
    memset(vm->xframe, 0, 4u * p->max_regs);
    memset(vm->as, 0, sizeof(assertion_state) * (p->nassertions + 1));
    *out = vm;
    return 0;
}

#define GUARD(vm) do { if ((vm)->fault.code) return (vm)->fault.code; } while (0)

static int finish_call(rmr_vm *vm, int rc)
{
    rmr_store_bury(vm);
    return rc;
}

int rmr_vm_start(rmr_vm *vm, rmr_ms now)
{
    const rmr_program *p = vm->p;
    uint32_t i, a;
    int rc = 0;
    GUARD(vm);
    vm->now = now;
    vm->started = 1;
    for (i = 0; i < p->ngoals; i++) {
        uint16_t owner = p->goal_rows[i].owner;
        if (owner == RMRB_NONE16 || rmr_const_word(p, owner) == vm->cfg.robot) vm->goal_open[i] = 1;
    }
    for (i = 0; i < p->nfacts && !rc; i++) {
        const rmrb_facts *fr = &p->fact_rows[i];
        const uint8_t *ka = p->data + fr->args;
        rmr_word args[32];
        if (fr->owner != RMRB_NONE16 && rmr_const_word(p, fr->owner) != vm->cfg.robot) continue;
        args[0] = vm->cfg.robot;
        for (a = 1; a < p->preds[fr->pred].arity; a++)
            args[a] = rmr_const_word(p, (uint16_t)(ka[2 * (a - 1)] | ka[2 * (a - 1) + 1] << 8));
        rc = insert(vm, fr->pred, args, RMR_WHERE_HOST, 0);
    }
    return finish_call(vm, rc);
}

void rmr_vm_set_now(rmr_vm *vm, rmr_ms now) { vm->now = now; }
rmr_ms rmr_vm_now(const rmr_vm *vm) { return vm->now; }

static void canon(const rmr_program *p, uint32_t pred, const rmr_word *args, rmr_word *out)
{
    uint32_t a, n = p->preds[pred].arity;
    for (a = 0; a < n; a++)
        out[a] = (p->preds[pred].types[a] == RMRB_TYPE_FLOAT && args[a] == 0x80000000u) ? 0 : args[a];
}

int rmr_vm_insert_fact(rmr_vm *vm, uint32_t pred, const rmr_word *args)
{
    rmr_word c[32];
    GUARD(vm);
    canon(vm->p, pred, args, c);
    return finish_call(vm, insert(vm, pred, c, RMR_WHERE_HOST, 0));
}

int rmr_vm_retract_fact(rmr_vm *vm, uint32_t pred, const rmr_word *args, int *removed)
{
    rmr_word c[32];
    fact *f;
    *removed = 0;
    GUARD(vm);
    if (vm->p->preds[pred].flags & RMRB_PRED_PERSISTENT) return RMR_E_PERSISTENT;
    canon(vm->p, pred, args, c);
    f = rmr_store_find(vm, pred, c);
    if (!f) return 0;
    *removed = 1;
    return finish_call(vm, remove_fact(vm, f));
}

int rmr_vm_complete_action(rmr_vm *vm, uint32_t pred, const rmr_word *args)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[pred];
    uint32_t e, a;
    int rc = 0;
    GUARD(vm);
    for (e = 0; e < pp->nens && !rc; e++) {
        const rmrb_ensures *en = &pp->ens[e];
        const uint8_t *src = p->data + en->args;
        rmr_word ea[32];
        for (a = 0; a < p->preds[en->fact].arity; a++) {
            uint16_t k = (uint16_t)(src[2 * a] | src[2 * a + 1] << 8);
            ea[a] = (k & RMRB_ENSURE_CONST) ? rmr_const_word(p, k & 0x7FFFu) : args[k];
        }
        canon(p, en->fact, ea, ea);
        rc = insert(vm, en->fact, ea, RMR_WHERE_HOST, 0);
    }
    return finish_call(vm, rc);
}

int rmr_vm_run(rmr_vm *vm, uint32_t *fired)
{
    uint32_t n = 0, r;
    match *m;
    int rc = 0;
    if (fired) *fired = 0;
    if (vm->fault.code) return 0;
    while (rmr_select(vm, &r, &m)) {
        rc = fire(vm, r, m);
        if (rc) break;
        n++;
    }
    if (fired) *fired = n;
    if (!rc) vm->work = 0;
    return finish_call(vm, rc);
}

uint32_t rmr_vm_output_count(const rmr_vm *vm) { return vm->outputs.n; }

rmr_output rmr_vm_output(const rmr_vm *vm, uint32_t i)
{
    rmr_output o;
    const rmr_word *w = (const rmr_word *)vm->outputs.data + (size_t)i * out_stride(vm->p);
    o.kind = (int)w[0];
    o.fact.pred = (uint16_t)w[1];
    o.fact.arity = vm->p->preds[w[1]].arity;
    o.fact.args = w + 3;
    o.to = w[2];
    return o;
}

void rmr_vm_clear_outputs(rmr_vm *vm) { vm->outputs.n = 0; }

int rmr_vm_next_deadline(rmr_vm *vm, rmr_ms *deadline)
{
    while (vm->nheap) {
        timer *t = vm->heap[0];
        armed *x = find_armed(vm, t->assertion, t->regs);
        if (x && x->generation == t->generation) { *deadline = t->deadline; return 1; }
        heap_pop(vm);
        rmr_free(vm, t, sizeof(timer) + key_bytes(vm->p->assertions[t->assertion].nregs));
    }
    return 0;
}

int rmr_vm_fire_timers(rmr_vm *vm, rmr_ms now)
{
    rmr_ms d;
    int rc = 0;
    GUARD(vm);
    vm->now = now;
    while (!rc && rmr_vm_next_deadline(vm, &d) && d <= now) {
        timer *t = vm->heap[0];
        uint32_t aid = t->assertion;
        const assertion_plan *a = &vm->p->assertions[aid];
        size_t kb = key_bytes(a->nregs);
        armed *x = find_armed(vm, aid, t->regs);
        rmr_word *frame = vm->aframe;        /* not akey: the violation's inserts use that */
        heap_pop(vm);
        rmr_free(vm, t, sizeof(timer) + kb);
        unlink_armed(vm, aid, x);
        memcpy(frame, x->regs, kb);
        rmr_free(vm, x, sizeof(armed) + kb);
        vm->as[aid].violated++;
        vm->as[aid].narmed--;
        if (vm->cfg.trace) event(vm, RMR_EV_ASSERT_VIOLATED, aid, NULL, d);
        vm->derived.n = 0;
        rc = derive(vm, &a->violation, frame, RMR_WHERE_ASSERTION, aid);
        if (!rc) rc = emit_derived(vm, RMR_WHERE_ASSERTION, aid);
    }
    return finish_call(vm, rc);
}

uint32_t rmr_vm_arming_seq(const rmr_vm *vm) { return vm->timer_seq; }

void rmr_vm_assertion_counts(const rmr_vm *vm, uint32_t assertion, uint32_t *met,
                             uint32_t *violated, uint32_t *narmed)
{
    *met = vm->as[assertion].met;
    *violated = vm->as[assertion].violated;
    *narmed = vm->as[assertion].narmed;
}

int rmr_vm_armed(const rmr_vm *vm, uint32_t assertion, uint32_t i, const rmr_word **regs,
                 const uint8_t **bound, uint32_t *generation, rmr_ms *deadline)
{
    armed *x = vm->as[assertion].first;
    while (x && i--) x = x->next;
    if (!x) return 0;
    *regs = x->regs;
    *bound = (const uint8_t *)(x->regs + vm->p->assertions[assertion].nregs);
    *generation = x->generation;
    *deadline = x->deadline;
    return 1;
}

int rmr_vm_next_fact(const rmr_vm *vm, uint32_t pred, const void **cursor, rmr_fact_view *view,
                     uint32_t *copies)
{
    const fact *f;
    if (!*cursor) f = vm->rels[pred].first;
    else f = rmr_links(vm->p, (const fact *)*cursor)[0].next;
    if (!f) return 0;
    *cursor = f;
    view->pred = f->pred;
    view->arity = f->arity;
    view->args = f->args;
    *copies = f->count;
    return 1;
}

uint32_t rmr_vm_count(const rmr_vm *vm, uint32_t pred, const rmr_word *args)
{
    rmr_word c[32];
    fact *f;
    canon(vm->p, pred, args, c);
    f = rmr_store_find(vm, pred, c);
    return f ? f->count : 0;
}

uint32_t rmr_vm_size_facts(const rmr_vm *vm) { return vm->size; }
int rmr_vm_goal_open(const rmr_vm *vm, uint32_t id) { return vm->goal_open[id]; }
uint64_t rmr_vm_firings(const rmr_vm *vm) { return vm->firings; }
uint64_t rmr_vm_prng_state(const rmr_vm *vm) { return vm->prng; }
const rmr_fault *rmr_vm_fault(const rmr_vm *vm) { return &vm->fault; }
size_t rmr_vm_memory_used(const rmr_vm *vm) { return vm->used; }
