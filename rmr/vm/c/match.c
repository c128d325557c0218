/* match.c: incremental matching and selection (docs/runtime.md, the
 * algorithm both engines implement).
 *
 * Per rule, its matches are kept in a treap ordered by stamp tuple (the
 * canonical order), with subtree sizes of all matches and of goal-deriving
 * ones, so "the i-th (goal) match" is O(log n). Every fact lists the
 * matches holding it (the reverse index). Two Fenwick trees over rule ids
 * give "the i-th rule with a (goal) match". Updates are eager:
 *   first copy of f: for each (rule, pattern k) reading pred(f), the body is
 *     enumerated as the plan does with pattern k's candidates [f] (if f is
 *     in the bucket looked up), patterns j < k of pred(f) excluding f;
 *   another copy added or removed: rules with >= 2 consumed patterns of
 *     pred(f) are rebuilt;
 *   last copy removed: every match holding f is dropped.
 * Work (E203): += candidates at every lookup, after the restriction. */
#include <string.h>

#include "f32.h"
#include "vm_impl.h"

#define BIT(m, r) (((m)[(r) >> 3] >> ((r) & 7)) & 1u)

enum { SINK_MATCH = 0, SINK_COMP = 1 };

typedef struct walker {
    rmr_vm *vm;
    const body *b;
    rmr_word *frame;
    fact **matched;
    const fact *f;                  /* join: the new fact, else NULL */
    uint32_t k;                     /* join: the pattern restricted to [f] */
    uint32_t rule;                  /* SINK_MATCH: the rule */
    int sink;
    int where;                      /* fault location */
    uint32_t index;
} walker;

/* ------------------------------------------------------------ treap */

static uint32_t sz(const match *m) { return m ? m->size : 0; }
static uint32_t gsz(const match *m) { return m ? m->gsize : 0; }
static void upd(match *m) { m->size = 1 + sz(m->l) + sz(m->r); m->gsize = m->goal + gsz(m->l) + gsz(m->r); }

static int mcmp(const match *a, const match *b)
{
    uint32_t i;
    for (i = 0; i < a->k; i++) {
        uint32_t sa = a->facts[i]->stamp, sb = b->facts[i]->stamp;
        if (sa != sb) return sa < sb ? -1 : 1;
    }
    return 0;
}

static match *tinsert(match *t, match *n)
{
    if (!t) return n;
    if (mcmp(n, t) < 0) {
        t->l = tinsert(t->l, n);
        if (t->l->prio > t->prio) { match *l = t->l; t->l = l->r; l->r = t; upd(t); t = l; }
    } else {
        t->r = tinsert(t->r, n);
        if (t->r->prio > t->prio) { match *r = t->r; t->r = r->l; r->l = t; upd(t); t = r; }
    }
    upd(t);
    return t;
}

static match *tmerge(match *a, match *b)
{
    if (!a) return b;
    if (!b) return a;
    if (a->prio > b->prio) { a->r = tmerge(a->r, b); upd(a); return a; }
    b->l = tmerge(a, b->l);
    upd(b);
    return b;
}

static match *tdelete(match *t, match *n)
{
    if (t == n) return tmerge(t->l, t->r);
    if (mcmp(n, t) < 0) t->l = tdelete(t->l, n);
    else t->r = tdelete(t->r, n);
    upd(t);
    return t;
}

static match *nth(match *t, uint32_t i)
{
    while (t) {
        uint32_t ls = sz(t->l);
        if (i < ls) { t = t->l; continue; }
        if (i == ls) return t;
        i -= ls + 1;
        t = t->r;
    }
    return NULL;
}

static match *nth_goal(match *t, uint32_t i)
{
    while (t) {
        uint32_t ls = gsz(t->l);
        if (i < ls) { t = t->l; continue; }
        i -= ls;
        if (t->goal) { if (i == 0) return t; i--; }
        t = t->r;
    }
    return NULL;
}

static mlink *mlinks(match *m) { return (mlink *)(void *)(m->facts + m->k); }
static size_t match_size(uint32_t k) { return sizeof(match) + k * (sizeof(fact *) + sizeof(mlink)); }

/* ------------------------------------------------------------ rule sets */

static void fen_add(uint32_t *fen, uint32_t n, uint32_t i, int d)
{
    for (i++; i <= n; i += i & (0u - i)) fen[i] += (uint32_t)d;
}

/* The rule id of the k-th (from 0) rule counted in fen. */
static uint32_t fen_find(const uint32_t *fen, uint32_t n, uint32_t top, uint32_t k)
{
    uint32_t pos = 0, step;
    for (step = top; step; step >>= 1)
        if (pos + step <= n && fen[pos + step] <= k) { pos += step; k -= fen[pos]; }
    return pos;
}

static void sync_rule(rmr_vm *vm, uint32_t r)
{
    rule_state *rs = &vm->rules[r];
    uint8_t any = rs->root != NULL, goal = rs->root && rs->root->gsize > 0;
    uint32_t n = vm->p->nrules;
    if (any != rs->has_any) {
        fen_add(vm->fen_any, n, r, any ? 1 : -1);
        vm->n_any += any ? 1u : (uint32_t)-1;
        rs->has_any = any;
    }
    if (goal != rs->has_goal) {
        fen_add(vm->fen_goal, n, r, goal ? 1 : -1);
        vm->n_goal += goal ? 1u : (uint32_t)-1;
        rs->has_goal = goal;
    }
}

int rmr_match_init(rmr_vm *vm)
{
    const rmr_program *p = vm->p;
    uint32_t n = p->nrules, top = 1;
    vm->rules = rmr_alloc(vm, sizeof(rule_state) * (n ? n : 1));
    vm->fen_any = rmr_alloc(vm, sizeof(uint32_t) * (n + 1));
    vm->fen_goal = rmr_alloc(vm, sizeof(uint32_t) * (n + 1));
    vm->fd_mask = 15;
    vm->fdh = rmr_alloc(vm, sizeof(fired_entry *) * 16);
    vm->goal_open = rmr_alloc(vm, p->ngoals ? p->ngoals : 1);
    vm->goal_mark = rmr_alloc(vm, n ? n : 1);
    if (!vm->rules || !vm->fen_any || !vm->fen_goal || !vm->fdh || !vm->goal_open || !vm->goal_mark)
        return RMR_E_ARENA;
    memset(vm->rules, 0, sizeof(rule_state) * (n ? n : 1));
    memset(vm->fen_any, 0, sizeof(uint32_t) * (n + 1));
    memset(vm->fen_goal, 0, sizeof(uint32_t) * (n + 1));
    memset(vm->fdh, 0, sizeof(fired_entry *) * 16);
    memset(vm->goal_open, 0, p->ngoals ? p->ngoals : 1);
    memset(vm->goal_mark, 0, n ? n : 1);
    while (top * 2 <= n) top *= 2;
    vm->fen_top = n ? top : 0;
    return 0;
}

/* ------------------------------------------------------------ fired `:-` matches */

static uint32_t fired_hash(const rmr_program *p, uint32_t rule, fact *const *facts, uint32_t k)
{
    uint32_t h = 0x811c9dc5u ^ rule, i;
    (void)p;
    for (i = 0; i < k; i++) h = rmr_hash_words(h, facts[i]->args, facts[i]->arity);
    return h;
}

static int fired_has(const rmr_vm *vm, uint32_t rule, fact *const *facts, uint32_t k)
{
    uint32_t h = fired_hash(vm->p, rule, facts, k), i;
    fired_entry *e;
    for (e = vm->fdh[h & vm->fd_mask]; e; e = e->hnext) {
        const rmr_word *w;
        if (e->hash != h || e->rule != rule) continue;
        w = e->words;
        for (i = 0; i < k; i++) {
            if (memcmp(w, facts[i]->args, 4u * facts[i]->arity) != 0) break;
            w += facts[i]->arity;
        }
        if (i == k) return 1;
    }
    return 0;
}

static int fired_add(rmr_vm *vm, uint32_t rule, fact *const *facts, uint32_t k)
{
    uint32_t h = fired_hash(vm->p, rule, facts, k), i, nw = 0;
    fired_entry *e;
    rmr_word *w;
    for (i = 0; i < k; i++) nw += facts[i]->arity;
    e = rmr_alloc(vm, sizeof(fired_entry) + 4u * nw);
    if (!e) return rmr_arena_fault(vm);
    e->hash = h;
    e->rule = (uint16_t)rule;
    e->nwords = (uint16_t)nw;
    w = e->words;
    for (i = 0; i < k; i++) { memcpy(w, facts[i]->args, 4u * facts[i]->arity); w += facts[i]->arity; }
    e->hnext = vm->fdh[h & vm->fd_mask];
    vm->fdh[h & vm->fd_mask] = e;
    if (++vm->fd_count > vm->fd_mask) {
        uint32_t n = vm->fd_mask + 1, m2 = 2 * n - 1;
        fired_entry **t = rmr_alloc(vm, sizeof(fired_entry *) * 2 * n);
        if (!t) return rmr_arena_fault(vm);
        memset(t, 0, sizeof(fired_entry *) * 2 * n);
        for (i = 0; i < n; i++) {
            fired_entry *x = vm->fdh[i];
            while (x) { fired_entry *nx = x->hnext; x->hnext = t[x->hash & m2]; t[x->hash & m2] = x; x = nx; }
        }
        rmr_free(vm, vm->fdh, sizeof(fired_entry *) * n);
        vm->fdh = t;
        vm->fd_mask = m2;
    }
    return 0;
}

/* ------------------------------------------------------------ matches */

static int add_match(rmr_vm *vm, uint32_t r, fact *const *facts, const rmr_word *frame)
{
    const rule_plan *rp = &vm->p->rules[r];
    uint32_t k = rp->body.npat, i;
    match *m;
    mlink *ml;
    if (rp->keeps_fired && fired_has(vm, r, facts, k)) return 0;
    m = rmr_alloc(vm, match_size(k));
    if (!m) return rmr_arena_fault(vm);
    m->l = m->r = NULL;
    vm->treap_rng ^= vm->treap_rng << 13;
    vm->treap_rng ^= vm->treap_rng >> 17;
    vm->treap_rng ^= vm->treap_rng << 5;
    m->prio = vm->treap_rng;
    m->rule = (uint16_t)r;
    m->k = (uint8_t)k;
    m->goal = rp->ngoals ? (uint8_t)rmr_derives_open_goal(vm, rp, frame) : 0;
    m->size = 1;
    m->gsize = m->goal;
    memcpy(m->facts, facts, sizeof(fact *) * k);
    ml = mlinks(m);
    for (i = 0; i < k; i++) {
        fact *f = facts[i];
        ml[i].m = m;
        ml[i].prev = NULL;
        ml[i].next = f->mlist;
        if (f->mlist) f->mlist->prev = &ml[i];
        f->mlist = &ml[i];
    }
    vm->rules[r].root = tinsert(vm->rules[r].root, m);
    sync_rule(vm, r);
    return 0;
}

static void drop_match(rmr_vm *vm, match *m)
{
    uint32_t r = m->rule, i;
    mlink *ml = mlinks(m);
    vm->rules[r].root = tdelete(vm->rules[r].root, m);
    for (i = 0; i < m->k; i++) {
        if (ml[i].prev) ml[i].prev->next = ml[i].next;
        else m->facts[i]->mlist = ml[i].next;
        if (ml[i].next) ml[i].next->prev = ml[i].prev;
    }
    rmr_free(vm, m, match_size(m->k));
    sync_rule(vm, r);
}

static void drop_tree(rmr_vm *vm, match *t)
{
    uint32_t i;
    mlink *ml;
    if (!t) return;
    drop_tree(vm, t->l);
    drop_tree(vm, t->r);
    ml = mlinks(t);
    for (i = 0; i < t->k; i++) {
        if (ml[i].prev) ml[i].prev->next = ml[i].next;
        else t->facts[i]->mlist = ml[i].next;
        if (ml[i].next) ml[i].next->prev = ml[i].prev;
    }
    rmr_free(vm, t, match_size(t->k));
}

/* ------------------------------------------------------------ enumeration */

static int found(walker *w)
{
    rmr_vm *vm = w->vm;
    if (w->sink == SINK_MATCH) return add_match(vm, w->rule, w->matched, w->frame);
    {
        uint32_t k = w->b->npat;
        int rc = rmr_vec_reserve(vm, &vm->found, vm->found.n + k, sizeof(fact *));
        if (rc) return rc;
        memcpy((fact **)vm->found.data + vm->found.n, w->matched, sizeof(fact *) * k);
        vm->found.n += k;
    }
    return 0;
}

/* The guards from step i to the next MATCH (or the end): 0 and *next, or
 * -1 (a guard failed) or a fault code. Kept out of walk() so its stack is
 * not on every level of the recursion. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static int guards(walker *w, uint32_t i, uint32_t *next)
{
    const body *b = w->b;
    for (; i < b->nsteps && b->steps[i].kind != S_MATCH; i++) {
        const step *s = &b->steps[i];
        rmr_word *stack = w->vm->estack;
        uint32_t sp = 0;
        int64_t value = 0;
        int rc = rmr_eval(w->vm->p, s->code, s->ncode, w->frame, stack, &sp, &value);
        if (rc) return rmr_raise(w->vm, RMR_E_ARITH, w->where, w->index, rc, value);
        if (s->kind == S_TEST) { if (!stack[0]) return -1; }
        else w->frame[s->reg] = stack[0];
    }
    *next = i;
    return 0;
}

#if defined(__GNUC__)
__attribute__((noinline))
#endif
static bucket *lookup(walker *w, const step *s, int *f_in)
{
    rmr_word key[32];
    bucket *bk;
    uint32_t j;
    for (j = 0; j < s->nkey; j++) key[j] = s->key[j].is_reg ? w->frame[s->key[j].reg] : s->key[j].word;
    bk = rmr_store_bucket(w->vm, s->pred, s->index, key);
    *f_in = bk && w->f && s->pred == w->f->pred && rmr_store_in_bucket(w->vm, w->f, s->index, key);
    return bk;
}

static int walk(walker *w, uint32_t i)
{
    rmr_vm *vm = w->vm;
    const body *b = w->b;
    const step *s;
    bucket *bk;
    fact *c;
    const fact *only = NULL, *skip = NULL;
    uint32_t n, j, pat;
    size_t loff;
    int rc, in;
    rc = guards(w, i, &i);
    if (rc) return rc < 0 ? 0 : rc;
    if (i == b->nsteps) return found(w);
    s = &b->steps[i];
    bk = lookup(w, s, &in);
    pat = s->pattern;
    n = bk ? bk->size : 0;
    if (w->f && s->pred == w->f->pred) {
        if (pat == w->k) { n = in; only = w->f; }
        else if (pat < w->k) { n -= (uint32_t)in; skip = w->f; }
    }
    if (n == 0) return 0;
    vm->work += n;
    if (vm->work > vm->cfg.work_budget) return rmr_raise(vm, RMR_E_BUDGET, w->where, w->index, 0, 0);
    loff = vm->p->preds[s->pred].links_off + sizeof(flink) * s->index;
    for (c = only ? (fact *)only : bk->first; c; c = only ? NULL : ((flink *)((char *)c + loff))->next) {
        if (c == skip) continue;
        for (j = 0; j < s->nbind; j++) w->frame[s->binds[j].reg] = c->args[s->binds[j].pos];
        for (j = 0; j < s->ncheck; j++)
            if (c->args[s->checks[j].pos] != w->frame[s->checks[j].reg]) break;
        if (j < s->ncheck) continue;
        if (s->consume) {
            uint32_t taken = 0, q;
            for (q = 0; q < pat; q++) taken += b->consumes[q] && w->matched[q] == c;
            if (taken >= c->count) continue;
        }
        w->matched[pat] = c;
        rc = walk(w, i + 1);
        if (rc) return rc;
    }
    return 0;
}

/* All matches of rule r, afresh (its match set is emptied first). */
static int rebuild(rmr_vm *vm, uint32_t r)
{
    walker w;
    drop_tree(vm, vm->rules[r].root);
    vm->rules[r].root = NULL;
    sync_rule(vm, r);
    memset(&w, 0, sizeof w);
    w.vm = vm;
    w.b = &vm->p->rules[r].body;
    w.frame = vm->jframe;
    w.matched = vm->jmatched;
    w.rule = r;
    w.sink = SINK_MATCH;
    w.where = RMR_WHERE_RULE;
    w.index = r;
    return walk(&w, 0);
}

int rmr_on_insert(rmr_vm *vm, fact *f, int fresh)
{
    const pred_plan *pp = &vm->p->preds[f->pred];
    uint32_t i;
    int rc;
    if (fresh) {
        walker w;
        memset(&w, 0, sizeof w);
        w.vm = vm;
        w.frame = vm->jframe;
        w.matched = vm->jmatched;
        w.f = f;
        w.sink = SINK_MATCH;
        w.where = RMR_WHERE_RULE;
        for (i = 0; i < pp->ntrig; i++) {
            w.rule = w.index = pp->trig[i].rule;
            w.k = pp->trig[i].pattern;
            w.b = &vm->p->rules[w.rule].body;
            rc = walk(&w, 0);
            if (rc) return rc;
        }
        return 0;
    }
    for (i = 0; i < pp->nrebuild; i++) {
        rc = rebuild(vm, pp->rebuild[i]);
        if (rc) return rc;
    }
    return 0;
}

int rmr_on_remove(rmr_vm *vm, fact *f, int last)
{
    const pred_plan *pp = &vm->p->preds[f->pred];
    uint32_t i;
    int rc;
    if (last) {
        while (f->mlist) drop_match(vm, f->mlist->m);
        return 0;
    }
    for (i = 0; i < pp->nrebuild; i++) {
        rc = rebuild(vm, pp->rebuild[i]);
        if (rc) return rc;
    }
    return 0;
}

/* A `:-` match fired: remember it by value, drop it. */
int rmr_drop_fired(rmr_vm *vm, uint32_t rule, match *m)
{
    int rc = 0;
    if (vm->p->rules[rule].keeps_fired) rc = fired_add(vm, rule, m->facts, m->k);
    if (rc) return rc;
    drop_match(vm, m);
    return 0;
}

/* Comprehension: every match of b (frame: the enclosing registers) onto vm->found. */
int rmr_enumerate_comp(rmr_vm *vm, const body *b, rmr_word *frame, int where, uint32_t index)
{
    walker w;
    /* jmatched (max_pat >= 64 slots) is free here: joins never run inside a
     * head, and the enumeration ends before the head's nested ones begin */
    fact **mp = vm->jmatched;
    if (b->npat > 64) return rmr_arena_fault(vm);
    memset(&w, 0, sizeof w);
    w.vm = vm;
    w.b = b;
    w.frame = frame;
    w.matched = mp;
    w.sink = SINK_COMP;
    w.where = where;
    w.index = index;
    return walk(&w, 0);
}

/* The registers of a match, from its facts (guards re-evaluated: they
 * succeeded on these values before, so they cannot fault now). */
void rmr_rebuild_frame(rmr_vm *vm, const body *b, fact *const *facts, rmr_word *frame)
{
    const rmr_program *p = vm->p;
    uint32_t i, j;
    for (i = 0; i < b->nsteps; i++) {
        const step *s = &b->steps[i];
        if (s->kind == S_MATCH) {
            const fact *c = facts[s->pattern];
            for (j = 0; j < s->nbind; j++) frame[s->binds[j].reg] = c->args[s->binds[j].pos];
        } else if (s->kind == S_STORE) {
            rmr_word *stack = vm->estack;
            uint32_t sp = 0;
            int64_t v;
            rmr_eval(p, s->code, s->ncode, frame, stack, &sp, &v);
            frame[s->reg] = stack[0];
        }
    }
}

/* ------------------------------------------------------------ selection */

static uint64_t next64(rmr_vm *vm)
{
    uint64_t z = (vm->prng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* below(n) of SplitMix64: (next64 * n) >> 64; nothing drawn when n = 1. */
static uint32_t choose(rmr_vm *vm, uint32_t n)
{
    uint64_t x, a, b;
    if (n <= 1) return 0;
    x = next64(vm);
    a = (x & 0xFFFFFFFFu) * n;
    b = (x >> 32) * n;
    return (uint32_t)((b + (a >> 32)) >> 32);
}

int rmr_select(rmr_vm *vm, uint32_t *rule, match **m)
{
    uint32_t n = vm->p->nrules, r;
    if (vm->n_goal) {
        r = fen_find(vm->fen_goal, n, vm->fen_top, choose(vm, vm->n_goal));
        *rule = r;
        *m = nth_goal(vm->rules[r].root, choose(vm, vm->rules[r].root->gsize));
        return 1;
    }
    if (vm->n_any) {
        r = fen_find(vm->fen_any, n, vm->fen_top, choose(vm, vm->n_any));
        *rule = r;
        *m = nth(vm->rules[r].root, choose(vm, vm->rules[r].root->size));
        return 1;
    }
    return 0;
}

/* ------------------------------------------------------------ goals */

static uint16_t goal_id(const uint8_t *goals, uint32_t i) { return (uint16_t)(goals[2 * i] | goals[2 * i + 1] << 8); }


static int lists_goal(const rule_plan *r, uint32_t g)
{
    uint32_t i;
    for (i = 0; i < r->ngoals; i++) if (goal_id(r->goals, i) == g) return 1;
    return 0;
}

/* Argument a of a derived fact: (values, wild) in place, or, for what an
 * action ensures (ens: its ENSURES args, u16 each), a constant or one of the
 * action's values. 1 when it is wild (unknown). */
static int arg_of(const rmr_program *p, const rmr_word *vals, const uint8_t *wild, const uint8_t *ens,
                  uint32_t a, rmr_word *w)
{
    uint16_t k;
    if (!ens) { *w = vals[a]; return wild[a]; }
    k = (uint16_t)(ens[2 * a] | ens[2 * a + 1] << 8);
    if (k & RMRB_ENSURE_CONST) { *w = rmr_const_word(p, k & 0x7FFFu); return 0; }
    *w = vals[k];
    return wild[k];
}

/* An open goal of this robot among the rule's `goals` is like the fact
 * (pred, arguments by arg_of). */
static int open_goal_like(rmr_vm *vm, const rule_plan *r, uint32_t pred, const rmr_word *vals,
                          const uint8_t *wild, const uint8_t *ens)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[pred];
    uint32_t i, a;
    rmr_word w;
    for (i = 0; i < pp->ngoal; i++) {
        uint32_t g = pp->goal_ids[i];
        const uint8_t *ga;
        if (!vm->goal_open[g] || !lists_goal(r, g)) continue;
        if (!arg_of(p, vals, wild, ens, 0, &w) && w != vm->cfg.robot) continue;
        ga = p->data + p->goal_rows[g].args;
        for (a = 1; a < pp->arity; a++) {
            uint16_t k = (uint16_t)(ga[2 * (a - 1)] | ga[2 * (a - 1) + 1] << 8);
            if (!arg_of(p, vals, wild, ens, a, &w) && w != rmr_const_word(p, k)) break;
        }
        if (a == pp->arity) return 1;
    }
    return 0;
}

/* Dry-run stack code: values of registers outside `bound` are unknown
 * (wild), and so is whatever depends on them or faults. */
static void dry_eval(const rmr_program *p, const uint32_t *code, uint32_t n, const uint8_t *bound,
                     const rmr_word *frame, rmr_word *st, uint8_t *wild, uint32_t *sp)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        uint32_t ins = code[i];
        uint8_t op = RMRB_INSTR_OP(ins);
        if (op == RMRB_OP_PUSH_VAR) {
            uint8_t r = RMRB_INSTR_A(ins);
            uint8_t w = (uint8_t)!BIT(bound, r);
            wild[*sp] = w;
            st[*sp] = w ? 0 : frame[r];
            (*sp)++;
        } else if (op == RMRB_OP_PUSH_CONST) {
            wild[*sp] = 0;
            st[*sp] = rmr_const_word(p, RMRB_INSTR_B(ins));
            (*sp)++;
        } else {
            const rmrb_opinfo *oi = &rmrb_opinfo_table[op];
            uint32_t nin = oi->nin, base = *sp - nin, j;
            uint8_t w = 0;
            rmr_word tmp[2];
            uint32_t tsp = 0;
            int64_t v;
            for (j = 0; j < nin; j++) w |= wild[base + j];
            if (!w) {
                uint32_t one = ins;
                for (j = 0; j < nin; j++) tmp[tsp++] = st[base + j];
                /* evaluate the single instruction on its operands */
                if (rmr_eval(p, &one, 1, NULL, tmp, &tsp, &v)) w = 1;
            }
            *sp = base;
            wild[*sp] = w;
            st[(*sp)++] = w ? 0 : tmp[0];
        }
    }
}

static int head_derives(rmr_vm *vm, const rule_plan *r, const head *h, const uint8_t *bound, const rmr_word *frame)
{
    const rmr_program *p = vm->p;
    uint32_t i, e;
    for (i = 0; i < h->n; i++) {
        const head_item *it = &h->items[i];
        rmr_word *st = vm->estack;       /* the nested head_derives above returns first */
        uint8_t wild[RMRB_MAX_STACK];
        uint32_t sp = 0;
        const pred_plan *pp;
        if (it->kind == H_COMP) {
            if (head_derives(vm, r, it->chead, bound, frame)) return 1;
            continue;
        }
        dry_eval(p, it->code, it->ncode, bound, frame, st, wild, &sp);
        if (!wild[0] && st[0] != vm->cfg.robot) continue;
        pp = &p->preds[it->pred];
        if (pp->flags & RMRB_PRED_ACTION) {
            for (e = 0; e < pp->nens; e++) {
                const rmrb_ensures *en = &pp->ens[e];
                if (open_goal_like(vm, r, en->fact, st, wild, p->data + en->args)) return 1;
            }
        } else if (open_goal_like(vm, r, it->pred, st, wild, NULL)) {
            return 1;
        }
    }
    return 0;
}

int rmr_derives_open_goal(rmr_vm *vm, const rule_plan *r, const rmr_word *frame)
{
    uint32_t i, any = 0;
    for (i = 0; i < r->ngoals && !any; i++) any = vm->goal_open[goal_id(r->goals, i)];
    if (!any) return 0;
    return head_derives(vm, r, &r->head, r->body.bound, frame);
}

static void reflag(rmr_vm *vm, const rule_plan *rp, match *t)
{
    if (!t) return;
    reflag(vm, rp, t->l);
    reflag(vm, rp, t->r);
    rmr_rebuild_frame(vm, &rp->body, t->facts, vm->jframe);
    t->goal = (uint8_t)rmr_derives_open_goal(vm, rp, vm->jframe);
    upd(t);
}

/* Goals closed: the rules marked in goal_mark recompute their goal flags. */
int rmr_goals_closed(rmr_vm *vm)
{
    uint32_t r;
    for (r = 0; r < vm->p->nrules; r++) {
        if (!vm->goal_mark[r]) continue;
        vm->goal_mark[r] = 0;
        reflag(vm, &vm->p->rules[r], vm->rules[r].root);
        sync_rule(vm, r);
    }
    return 0;
}
