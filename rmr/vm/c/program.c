/* program.c: load time. The verified .rmrb is read in place; rule bodies and
 * heads become matching plans exactly as rmr/vm/plan.py builds them: for
 * each MATCH, the argument positions known when the matcher gets there (a
 * constant, or a register bound by an earlier item) are the index the store
 * keeps for that predicate. Everything goes into the caller's buffer. */
#include <string.h>

#include "verify.h"
#include "vm_impl.h"

typedef struct planner {
    char *base;
    size_t used, size;
    const rmr_program *p;
    int err;                          /* 0, or 231 / 201 */
    const char *why;
} planner;

static void *palloc(planner *pl, size_t n)
{
    void *r;
    n = (n + 7u) & ~(size_t)7u;
    if (n == 0) n = 8;
    if (pl->err) return NULL;
    if (pl->used + n > pl->size) {
        pl->err = RMR_E_ARENA;
        pl->why = "the program's plan does not fit the memory given to rmr_program_load";
        return NULL;
    }
    r = pl->base + pl->used;
    memset(r, 0, n);
    pl->used += n;
    return r;
}

static const rmrb_header *hdr(const uint8_t *code) { return (const rmrb_header *)(const void *)code; }

static const void *section(const uint8_t *code, unsigned id)
{
    return code + hdr(code)->sections[id].offset;
}

static uint32_t section_count(const uint8_t *code, unsigned id)
{
    return hdr(code)->sections[id].count;
}

rmr_word rmr_const_word(const rmr_program *p, uint32_t k)
{
    const rmrb_constants *c = &p->consts[k];
    if (c->type == RMRB_TYPE_FLOAT && c->word == 0x80000000u) return 0;
    return c->word;
}


#define BIT(m, r) (((m)[(r) >> 3] >> ((r) & 7)) & 1u)
#define SETBIT(m, r) ((m)[(r) >> 3] |= (uint8_t)(1u << ((r) & 7)))

/* The local index of `pred` with these key positions (0: none). */
static uint16_t index_of(planner *pl, pred_plan *pp, const uint8_t *pos, uint8_t npos)
{
    unsigned i;
    uint8_t *copy;
    if (npos == 0) return 0;
    for (i = 1; i <= pp->nidx; i++)
        if (pp->npos[i] == npos && memcmp(pp->pos[i], pos, npos) == 0) return (uint16_t)i;
    if (pp->nidx >= RMR_MAX_INDEXES || pp->nidx >= pp->cap) {    /* cap: only on unverified code */
        if (!pl->err) {
            pl->err = RMR_E_ARENA;
            pl->why = "a predicate is read through more than 15 different key positions";
        }
        return 0;
    }
    copy = palloc(pl, npos);
    if (!copy) return 0;
    memcpy(copy, pos, npos);
    pp->nidx++;
    pp->npos[pp->nidx] = npos;
    pp->pos[pp->nidx] = copy;
    return pp->nidx;
}

/* A body from words [pc, end): matches and guards. `outer`: registers bound before. */
static body *plan_body(planner *pl, const uint32_t *pc, const uint32_t *end, const uint8_t *outer)
{
    const rmr_program *p = pl->p;
    body *b = palloc(pl, sizeof(body));
    const uint32_t *q;
    uint32_t n = 0, npat = 0, i;
    step *steps;
    uint8_t *consumes;
    uint16_t *preds;
    if (!b) return NULL;
    memcpy(b->bound, outer, 32);
    /* count the items */
    for (q = pc; q < end;) {
        uint8_t op = RMRB_INSTR_OP(*q);
        if (op == RMRB_OP_MATCH) {
            q += 1 + p->preds[RMRB_INSTR_B(*q)].arity;
            npat++;
        } else {
            while (q < end && RMRB_INSTR_OP(*q) != RMRB_OP_TEST && RMRB_INSTR_OP(*q) != RMRB_OP_STORE) q++;
            q++;
        }
        n++;
    }
    steps = palloc(pl, sizeof(step) * (n ? n : 1));
    consumes = palloc(pl, npat ? npat : 1);
    preds = palloc(pl, sizeof(uint16_t) * (npat ? npat : 1));
    if (!steps || !consumes || !preds) return NULL;
    b->steps = steps;
    b->nsteps = (uint16_t)n;
    b->npat = (uint16_t)npat;
    b->consumes = consumes;
    b->preds = preds;
    npat = 0;
    for (i = 0, q = pc; q < end; i++) {
        step *s = &steps[i];
        uint8_t op = RMRB_INSTR_OP(*q);
        if (op == RMRB_OP_MATCH) {
            uint16_t pred = RMRB_INSTR_B(*q);
            pred_plan *pp = &p->preds[pred];
            uint8_t arity = pp->arity, here[32], pos[32], a, pass;
            unsigned nk = 0, nb = 0, nc = 0;
            key_part *keys = NULL;
            pos_reg *binds = NULL, *checks = NULL;
            s->kind = S_MATCH;
            s->consume = RMRB_INSTR_A(*q) & RMRB_MATCH_CONSUME;
            s->pred = pred;
            s->pattern = (uint8_t)npat;
            consumes[npat] = s->consume;
            preds[npat] = pred;
            npat++;
            /* pass 0 counts the keys, checks and binds, pass 1 writes them
             * into plan memory of their exact sizes (no arity-sized scratch) */
            for (pass = 0; pass < 2; pass++) {
                if (pass) {
                    if (nk && !(keys = palloc(pl, sizeof(key_part) * nk))) return NULL;
                    if (nb && !(binds = palloc(pl, sizeof(pos_reg) * nb))) return NULL;
                    if (nc && !(checks = palloc(pl, sizeof(pos_reg) * nc))) return NULL;
                    s->nkey = (uint8_t)nk;
                    s->nbind = (uint8_t)nb;
                    s->ncheck = (uint8_t)nc;
                    s->key = keys;
                    s->binds = binds;
                    s->checks = checks;
                    nk = nb = nc = 0;
                }
                memset(here, 0, sizeof here);
                for (a = 0; a < arity; a++) {
                    uint32_t w = q[1 + a];
                    uint8_t pop = RMRB_INSTR_OP(w), reg = RMRB_INSTR_A(w);
                    if (pop == RMRB_OP_P_CONST) {
                        pos[nk] = a;
                        if (keys) { keys[nk].is_reg = 0; keys[nk].word = rmr_const_word(p, RMRB_INSTR_B(w)); }
                        nk++;
                    } else if (pop == RMRB_OP_P_EQ && BIT(b->bound, reg) && !BIT(here, reg)) {
                        pos[nk] = a;
                        if (keys) { keys[nk].is_reg = 1; keys[nk].reg = reg; }
                        nk++;
                    } else if (pop == RMRB_OP_P_EQ || (pop == RMRB_OP_P_BIND && BIT(here, reg))) {
                        if (checks) { checks[nc].pos = a; checks[nc].reg = reg; }
                        nc++;
                    } else if (pop == RMRB_OP_P_BIND) {
                        if (binds) { binds[nb].pos = a; binds[nb].reg = reg; }
                        nb++;
                        SETBIT(here, reg);
                    }
                }
            }
            for (a = 0; a < 32; a++) b->bound[a] |= here[a];
            s->index = index_of(pl, pp, pos, (uint8_t)nk);
            q += 1 + arity;
        } else {
            const uint32_t *start = q;
            while (q < end && RMRB_INSTR_OP(*q) != RMRB_OP_TEST && RMRB_INSTR_OP(*q) != RMRB_OP_STORE) q++;
            s->code = start;
            s->ncode = (uint32_t)(q - start);
            if (q < end && RMRB_INSTR_OP(*q) == RMRB_OP_STORE) {
                s->kind = S_STORE;
                s->reg = RMRB_INSTR_A(*q);
                SETBIT(b->bound, s->reg);
            } else {
                s->kind = S_TEST;
            }
            q++;
        }
    }
    return b;
}

/* Where the head item starting at pc ends (COMP: after its COMP_END). */
static const uint32_t *item_end(const uint32_t *pc, const uint32_t *end)
{
    if (RMRB_INSTR_OP(*pc) == RMRB_OP_COMP) {
        int depth = 0;
        for (; pc < end; pc++) {
            uint8_t op = RMRB_INSTR_OP(*pc);
            if (op == RMRB_OP_COMP) depth++;
            else if (op == RMRB_OP_COMP_END && --depth == 0) return pc + 1;
        }
        return end;
    }
    while (pc < end) {
        uint8_t op = RMRB_INSTR_OP(*pc++);
        if (op == RMRB_OP_FACT || op == RMRB_OP_SEND || op == RMRB_OP_ACTION) break;
    }
    return pc;
}

static int plan_head(planner *pl, head *h, const uint32_t *pc, const uint32_t *end, const uint8_t *bound)
{
    const uint32_t *q;
    uint32_t n = 0, i;
    head_item *items;
    for (q = pc; q < end; q = item_end(q, end)) n++;
    items = palloc(pl, sizeof(head_item) * (n ? n : 1));
    if (!items) return -1;
    h->n = n;
    h->items = items;
    for (i = 0, q = pc; q < end; i++) {
        const uint32_t *e = item_end(q, end);
        head_item *it = &items[i];
        if (RMRB_INSTR_OP(*q) == RMRB_OP_COMP) {
            const uint32_t *doo = q + 1;
            head *ch;
            while (doo < e && RMRB_INSTR_OP(*doo) != RMRB_OP_COMP_DO) doo++;
            it->kind = H_COMP;
            it->cbody = plan_body(pl, q + 1, doo, bound);
            ch = palloc(pl, sizeof(head));
            if (!it->cbody || !ch) return -1;
            if (plan_head(pl, ch, doo + 1, e - 1, it->cbody->bound)) return -1;
            it->chead = ch;
        } else {
            it->kind = H_EMIT;
            it->op = RMRB_INSTR_OP(e[-1]);
            it->pred = RMRB_INSTR_B(e[-1]);
            it->code = q;
            it->ncode = (uint32_t)(e - 1 - q);
        }
        q = e;
    }
    return 0;
}

static int plan(planner *pl, rmr_program *p, const uint8_t *code, uint32_t len)
{
    const rmrb_predicates *prow = section(code, RMRB_SECTION_PREDICATES);
    const rmrb_rules *rrow = section(code, RMRB_SECTION_RULES);
    const rmrb_assertions *arow = section(code, RMRB_SECTION_ASSERTIONS);
    const rmrb_actions *actrow = section(code, RMRB_SECTION_ACTIONS);
    const rmrb_ensures *ensrow = section(code, RMRB_SECTION_ENSURES);
    uint32_t i, j, nact = section_count(code, RMRB_SECTION_ACTIONS);
    uint8_t none[32];
    memset(none, 0, sizeof none);
    p->code = code;
    p->len = len;
    p->consts = section(code, RMRB_SECTION_CONSTANTS);
    p->words = section(code, RMRB_SECTION_CODE);
    p->data = section(code, RMRB_SECTION_DATA);
    p->nconsts = section_count(code, RMRB_SECTION_CONSTANTS);
    p->nstrings = section_count(code, RMRB_SECTION_STRINGS);
    p->npreds = section_count(code, RMRB_SECTION_PREDICATES);
    p->nrules = section_count(code, RMRB_SECTION_RULES);
    p->nassertions = section_count(code, RMRB_SECTION_ASSERTIONS);
    p->ngoals = section_count(code, RMRB_SECTION_GOALS);
    p->nfacts = section_count(code, RMRB_SECTION_FACTS);
    p->goal_rows = section(code, RMRB_SECTION_GOALS);
    p->fact_rows = section(code, RMRB_SECTION_FACTS);
    p->preds = palloc(pl, sizeof(pred_plan) * (p->npreds ? p->npreds : 1));
    p->rules = palloc(pl, sizeof(rule_plan) * (p->nrules ? p->nrules : 1));
    p->assertions = palloc(pl, sizeof(assertion_plan) * (p->nassertions ? p->nassertions : 1));
    if (pl->err) return pl->err;
    for (i = 0; i < p->npreds; i++) {
        pred_plan *pp = &p->preds[i];
        pp->arity = prow[i].arity;
        pp->flags = prow[i].flags;
        pp->types = p->data + prow[i].types;
        if (pp->arity > p->max_arity) p->max_arity = pp->arity;
    }
    /* index slots per predicate: one per MATCH of it in CODE (each planned
     * MATCH adds at most one index), at most RMR_MAX_INDEXES */
    for (i = 0; i < section_count(code, RMRB_SECTION_CODE); i++) {
        uint32_t w = p->words[i];
        if (RMRB_INSTR_OP(w) == RMRB_OP_MATCH && RMRB_INSTR_B(w) < p->npreds
            && p->preds[RMRB_INSTR_B(w)].cap < RMR_MAX_INDEXES)
            p->preds[RMRB_INSTR_B(w)].cap++;
    }
    for (i = 0; i < p->npreds; i++) {
        pred_plan *pp = &p->preds[i];
        if (!pp->cap) continue;
        pp->npos = palloc(pl, 1u + pp->cap);
        pp->pos = palloc(pl, sizeof(const uint8_t *) * (1u + pp->cap));
        if (pl->err) return pl->err;
    }
    for (i = 0; i < nact; i++) {
        pred_plan *pp = &p->preds[actrow[i].pred];
        pp->nens = actrow[i].nensures;
        pp->ens = ensrow + actrow[i].first_ensure;
    }
    for (i = 0; i < p->nrules; i++) {
        rule_plan *r = &p->rules[i];
        size_t before = pl->used;
        body *b;
        r->linear = rrow[i].flags & RMRB_RULE_LINEAR;
        r->nregs = rrow[i].nregs;
        r->ngoals = rrow[i].ngoals;
        r->goals = p->data + rrow[i].goals;
        b = plan_body(pl, p->words + rrow[i].body, p->words + rrow[i].body + rrow[i].body_len, none);
        if (!b) return pl->err ? pl->err : RMR_E_ARENA;
        r->body = *b;
        if (r->body.npat == 0) {
            pl->err = RMR_E_LOAD;
            pl->why = "a rule matches no fact";
            return pl->err;
        }
        if (plan_head(pl, &r->head, p->words + rrow[i].head,
                      p->words + rrow[i].head + rrow[i].head_len, r->body.bound))
            return pl->err ? pl->err : RMR_E_ARENA;
        if (!r->linear)
            for (j = 0; j < r->body.npat; j++)
                if (!(p->preds[r->body.preds[j]].flags & RMRB_PRED_PERSISTENT)) r->keeps_fired = 1;
        if (r->nregs > p->max_regs) p->max_regs = r->nregs;
        if (r->body.npat > p->max_pat) p->max_pat = r->body.npat;
        p->rule_bytes += (uint32_t)(pl->used - before + sizeof(rule_plan));
    }
    for (i = 0; i < p->nassertions; i++) {
        assertion_plan *a = &p->assertions[i];
        uint8_t all[32];
        memset(all, 0xFF, sizeof all);
        a->nregs = arow[i].nregs;
        a->deadline_reg = (arow[i].flags & RMRB_ASSERT_DEADLINE_REG) ? arow[i].deadline_reg : 0xFF;
        a->deadline_ms = arow[i].deadline_ms;
        if (a->deadline_reg != 0xFF)
            a->deadline_float = p->data[arow[i].reg_types + a->deadline_reg] == RMRB_TYPE_FLOAT;
        a->start = p->words + arow[i].start;
        a->finish = p->words + arow[i].finish;
        if (plan_head(pl, &a->violation, p->words + arow[i].violation,
                      p->words + arow[i].violation + arow[i].violation_len, all))
            return pl->err ? pl->err : RMR_E_ARENA;
        if (a->nregs > p->max_regs) p->max_regs = a->nregs;
    }
    p->max_rule_pat = p->max_pat ? p->max_pat : 1;
    /* comprehension bodies need pattern scratch too (the joins', jmatched) */
    if (p->max_pat < 64) p->max_pat = 64;
    /* per predicate: triggers, rebuilds, goals, assertions; the fact layout.
       Two passes over rules, goals and assertions (count, then fill), so
       loading is linear in the program; a trigger list stays in rule-id,
       then pattern, order. */
    for (i = 0; i < p->npreds; i++) {
        pred_plan *pp = &p->preds[i];
        pp->ntrig = pp->nrebuild = pp->ngoal = pp->nstart = pp->nfinish = 0;
    }
    {
        int fill;
        for (fill = 0; fill < 2; fill++) {
            uint32_t r, k, j;
            for (r = 0; r < p->nrules; r++) {
                const body *b = &p->rules[r].body;
                for (k = 0; k < b->npat; k++) {
                    uint32_t cons = 0;
                    pred_plan *pp;
                    if (b->preds[k] >= p->npreds) continue;
                    pp = &p->preds[b->preds[k]];
                    if (fill) {
                        trigger *t = (trigger *)pp->trig + pp->ntrig;
                        t->rule = (uint16_t)r;
                        t->pattern = (uint16_t)k;
                    }
                    pp->ntrig++;
                    /* the rule counts once per predicate, at its first pattern */
                    for (j = 0; j < k && b->preds[j] != b->preds[k]; j++) {}
                    if (j < k) continue;
                    for (j = k; j < b->npat; j++)
                        if (b->preds[j] == b->preds[k]) cons += b->consumes[j];
                    if (cons >= 2) {
                        if (fill) ((uint16_t *)pp->rebuild)[pp->nrebuild] = (uint16_t)r;
                        pp->nrebuild++;
                    }
                }
            }
            for (r = 0; r < p->ngoals; r++) {
                pred_plan *pp;
                if (p->goal_rows[r].pred >= p->npreds) continue;
                pp = &p->preds[p->goal_rows[r].pred];
                if (fill) ((uint16_t *)pp->goal_ids)[pp->ngoal] = (uint16_t)r;
                pp->ngoal++;
            }
            for (r = 0; r < p->nassertions; r++) {
                uint32_t s0 = RMRB_INSTR_B(p->assertions[r].start[0]);
                uint32_t f0 = RMRB_INSTR_B(p->assertions[r].finish[0]);
                if (s0 < p->npreds) {
                    pred_plan *pp = &p->preds[s0];
                    if (fill) ((uint16_t *)pp->starts)[pp->nstart] = (uint16_t)r;
                    pp->nstart++;
                }
                if (f0 < p->npreds) {
                    pred_plan *pp = &p->preds[f0];
                    if (fill) ((uint16_t *)pp->finishes)[pp->nfinish] = (uint16_t)r;
                    pp->nfinish++;
                }
            }
            if (fill) break;
            for (i = 0; i < p->npreds; i++) {
                pred_plan *pp = &p->preds[i];
                /* empty lists take no plan memory (NULL, never read with a count of 0) */
                pp->trig = pp->ntrig ? palloc(pl, sizeof(trigger) * pp->ntrig) : NULL;
                pp->rebuild = pp->nrebuild ? palloc(pl, 2 * pp->nrebuild) : NULL;
                pp->goal_ids = pp->ngoal ? palloc(pl, 2 * pp->ngoal) : NULL;
                pp->starts = pp->nstart ? palloc(pl, 2 * pp->nstart) : NULL;
                pp->finishes = pp->nfinish ? palloc(pl, 2 * pp->nfinish) : NULL;
                if (pl->err) return pl->err;
                pp->ntrig = pp->nrebuild = pp->ngoal = pp->nstart = pp->nfinish = 0;
            }
        }
    }
    for (i = 0; i < p->npreds; i++) {
        pred_plan *pp = &p->preds[i];
        pp->gidx = (uint16_t)p->nglobal_idx;
        p->nglobal_idx += 1u + pp->nidx;
        pp->links_off = (uint16_t)((sizeof(fact) + 4u * pp->arity + 7u) & ~7u);
        pp->fact_size = pp->links_off + (uint32_t)sizeof(flink) * (1u + pp->nidx);
    }
    if (p->max_regs == 0) p->max_regs = 1;
    if (p->max_arity == 0) p->max_arity = 1;
    return pl->err;
}

/* What palloc takes for n bytes. */
static size_t A(size_t n) { return n ? (n + 7u) & ~(size_t)7u : 8u; }

/* Planning memory of a body in words [pc, end): what plan_body allocates,
 * counted by the same scan (index positions: at most one copy per MATCH). */
static size_t body_bytes(const rmrb_predicates *prow, const uint32_t *pc, const uint32_t *end)
{
    const uint32_t *q;
    size_t n = 0, npat = 0, extra = 0;
    for (q = pc; q < end;) {
        if (RMRB_INSTR_OP(*q) == RMRB_OP_MATCH) {
            uint32_t arity = prow[RMRB_INSTR_B(*q)].arity;
            extra += A(sizeof(key_part) * arity) + 2 * A(sizeof(pos_reg) * arity) + A(arity);
            q += 1 + arity;
            npat++;
        } else {
            while (q < end && RMRB_INSTR_OP(*q) != RMRB_OP_TEST && RMRB_INSTR_OP(*q) != RMRB_OP_STORE) q++;
            q++;
        }
        n++;
    }
    if (!n) n = 1;
    if (!npat) npat = 1;
    return A(sizeof(body)) + A(sizeof(step) * n) + A(npat) + A(2 * npat) + extra;
}

static size_t head_bytes(const rmrb_predicates *prow, const uint32_t *pc, const uint32_t *end)
{
    const uint32_t *q;
    size_t n = 0, total = 0;
    for (q = pc; q < end; q = item_end(q, end)) {
        const uint32_t *e = item_end(q, end);
        if (RMRB_INSTR_OP(*q) == RMRB_OP_COMP) {
            const uint32_t *doo = q + 1;
            while (doo < e && RMRB_INSTR_OP(*doo) != RMRB_OP_COMP_DO) doo++;
            total += body_bytes(prow, q + 1, doo) + A(sizeof(head)) + head_bytes(prow, doo + 1, e - 1);
        }
        n++;
    }
    return total + A(sizeof(head_item) * (n ? n : 1));
}

size_t rmr_program_size(const uint8_t *code, uint32_t len, rmr_fault *err)
{
    rmr_verify_error ve;
    int rc = rmr_verify(code, len, &ve);
    const rmrb_predicates *prow;
    const rmrb_rules *rrow;
    const rmrb_assertions *arow;
    const uint32_t *words;
    size_t n, npat = 0, nmatch = 0;
    uint32_t np, nr, na, ng, i;
    if (rc) {
        if (err) {
            memset(err, 0, sizeof *err);
            err->code = rc;
            err->offset = ve.offset;
            err->message = ve.message;
        }
        return 0;
    }
    prow = section(code, RMRB_SECTION_PREDICATES);
    rrow = section(code, RMRB_SECTION_RULES);
    arow = section(code, RMRB_SECTION_ASSERTIONS);
    words = section(code, RMRB_SECTION_CODE);
    np = section_count(code, RMRB_SECTION_PREDICATES);
    nr = section_count(code, RMRB_SECTION_RULES);
    na = section_count(code, RMRB_SECTION_ASSERTIONS);
    ng = section_count(code, RMRB_SECTION_GOALS);
    /* exactly what plan() allocates, with the per-predicate lists bounded by
     * the totals (every pattern a trigger, every rule a rebuild) */
    n = A(sizeof(rmr_program)) + A(sizeof(pred_plan) * (np ? np : 1))
        + A(sizeof(rule_plan) * (nr ? nr : 1)) + A(sizeof(assertion_plan) * (na ? na : 1));
    for (i = 0; i < nr; i++) {
        const uint32_t *b = words + rrow[i].body, *h = words + rrow[i].head;
        const uint32_t *q;
        n += body_bytes(prow, b, b + rrow[i].body_len) + head_bytes(prow, h, h + rrow[i].head_len);
        for (q = b; q < b + rrow[i].body_len;) {
            if (RMRB_INSTR_OP(*q) == RMRB_OP_MATCH) { npat++; q += 1 + prow[RMRB_INSTR_B(*q)].arity; }
            else q++;
        }
    }
    for (i = 0; i < na; i++) {
        const uint32_t *v = words + arow[i].violation;
        n += head_bytes(prow, v, v + arow[i].violation_len);
    }
    /* per predicate: its index slots (1 + cap key lengths and pointers, cap
     * at most its MATCH words), each rounded to 8 */
    for (i = 0; i < section_count(code, RMRB_SECTION_CODE); i++)
        if (RMRB_INSTR_OP(words[i]) == RMRB_OP_MATCH) nmatch++;
    n += (1 + sizeof(void *)) * ((size_t)np + nmatch) + 16 * (size_t)np;
    /* per predicate: triggers (one per pattern in all), rebuild rules (at most
     * one per pattern), goals, assertion starts and finishes; each list at
     * least one entry, rounded to 8 */
    n += (size_t)np * (5 * 8 + sizeof(trigger) + 4 * 2) + sizeof(trigger) * npat + 2 * npat
         + 2 * (size_t)ng + 4 * (size_t)na;
    return n;
}

int rmr_program_load(rmr_program **out, const uint8_t *code, uint32_t len,
                     void *mem, size_t size, rmr_fault *err)
{
    rmr_verify_error ve;
    planner pl;
    rmr_program *p;
#ifdef RMR_NO_VERIFY
    /* a firmware image whose bytecode the host verified when it built the
     * image (rmr/firmware/build.py): the verifier is left out of the image */
    int rc = 0;
    (void)ve;
#else
    int rc = rmr_verify(code, len, &ve);
#endif
    if (err) memset(err, 0, sizeof *err);
    *out = NULL;
    if (rc) {
        if (err) { err->code = rc; err->offset = ve.offset; err->message = ve.message; }
        return rc;
    }
    memset(&pl, 0, sizeof pl);
    pl.base = mem;
    pl.size = size;
    p = palloc(&pl, sizeof(rmr_program));
    if (!p) rc = pl.err;
    else {
        pl.p = p;
        rc = plan(&pl, p, code, len);
    }
    if (rc) {
        if (err) { err->code = rc; err->message = pl.why ? pl.why : ""; }
        return rc;
    }
    p->plan_bytes = (uint32_t)pl.used;
    *out = p;
    return 0;
}

size_t rmr_program_bytes(const rmr_program *p) { return p->plan_bytes; }
size_t rmr_program_rule_bytes(const rmr_program *p) { return p->rule_bytes; }

uint32_t rmr_program_npreds(const rmr_program *p) { return p->npreds; }
uint32_t rmr_program_nstrings(const rmr_program *p) { return p->nstrings; }
uint8_t rmr_program_arity(const rmr_program *p, uint32_t pred) { return p->preds[pred].arity; }
const uint8_t *rmr_program_types(const rmr_program *p, uint32_t pred) { return p->preds[pred].types; }
int rmr_program_persistent(const rmr_program *p, uint32_t pred)
{
    return (p->preds[pred].flags & RMRB_PRED_PERSISTENT) != 0;
}
