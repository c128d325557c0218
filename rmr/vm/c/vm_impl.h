/* vm_impl.h: the C VM's internal structures (not part of the host API).
 *
 * program.c plans the in-place bytecode into these read-only tables once;
 * store.c, match.c and exec.c run one robot with them. */
#ifndef RMR_VM_IMPL_H
#define RMR_VM_IMPL_H

#include "rmrb.h"
#include "vm.h"

#define RMR_MAX_INDEXES 15          /* keyed indexes per predicate (plus its arrival list) */
#define RMR_NONE32 0xFFFFFFFFu

/* ------------------------------------------------------------ the plan */

enum { S_MATCH = 0, S_TEST = 1, S_STORE = 2 };

typedef struct key_part { uint8_t is_reg; uint8_t reg; uint16_t _pad; rmr_word word; } key_part;
typedef struct pos_reg { uint8_t pos; uint8_t reg; } pos_reg;

typedef struct step {
    uint8_t kind;                   /* S_* */
    uint8_t consume;                /* MATCH: consumes its fact */
    uint8_t pattern;                /* MATCH: its number among the body's matches */
    uint8_t reg;                    /* STORE: the register */
    uint16_t pred;
    uint16_t index;                 /* MATCH: local index of pred (0: its arrival list) */
    uint8_t nkey, nbind, ncheck, _pad;
    const key_part *key;            /* values at the index's positions, in order */
    const pos_reg *binds;
    const pos_reg *checks;
    const uint32_t *code;           /* guard: expression code (without TEST/STORE) */
    uint32_t ncode;
} step;

typedef struct body {
    uint16_t nsteps;
    uint16_t npat;                  /* MATCH steps */
    const step *steps;
    const uint8_t *consumes;        /* per pattern */
    const uint16_t *preds;          /* per pattern */
    uint8_t bound[32];              /* registers bound once the body matched (bit set) */
} body;

enum { H_EMIT = 0, H_COMP = 1 };
struct head;
typedef struct head_item {
    uint8_t kind;                   /* H_* */
    uint8_t op;                     /* EMIT: RMRB_OP_FACT / SEND / ACTION */
    uint16_t pred;
    const uint32_t *code;           /* EMIT: pushes arity(pred) values */
    uint32_t ncode;
    const body *cbody;              /* COMP */
    const struct head *chead;
} head_item;

typedef struct head { uint32_t n; const head_item *items; } head;

typedef struct rule_plan {
    uint8_t linear;
    uint8_t nregs;
    uint8_t keeps_fired;            /* a `:-` rule reading a temporary fact: fired set by value */
    uint8_t _pad;
    uint16_t ngoals;
    uint16_t _pad2;
    const uint8_t *goals;           /* ngoals u16 little-endian goal ids (in place) */
    body body;
    head head;
} rule_plan;

typedef struct trigger { uint16_t rule; uint16_t pattern; } trigger;

typedef struct pred_plan {
    uint8_t arity;
    uint8_t flags;                  /* RMRB_PRED_* */
    uint8_t nidx;                   /* keyed indexes (local 1..nidx) */
    uint8_t cap;                    /* slots of npos/pos: its MATCHes in CODE, at most 15 */
    const uint8_t *types;
    uint8_t *npos;                  /* [1 + cap]: key length of each keyed index */
    const uint8_t **pos;            /* [1 + cap]: positions of each keyed index (ascending) */
    uint16_t gidx;                  /* global id of local index 0 */
    uint16_t links_off;             /* byte offset of a fact record's index links */
    uint32_t fact_size;             /* bytes of one fact record */
    uint32_t ntrig; const trigger *trig;       /* (rule, pattern) reading it, rule-id order */
    uint32_t nrebuild; const uint16_t *rebuild;/* rules with >= 2 consumed patterns of it */
    uint32_t ngoal; const uint16_t *goal_ids;  /* goals of this predicate */
    uint32_t nstart; const uint16_t *starts;   /* assertions started by it */
    uint32_t nfinish; const uint16_t *finishes;/* assertions finished by it */
    uint32_t nens; const rmrb_ensures *ens;    /* action: what its completion inserts */
} pred_plan;

typedef struct assertion_plan {
    uint8_t nregs;
    uint8_t deadline_reg;           /* 0xFF: constant deadline */
    uint8_t deadline_float;
    uint8_t _pad;
    uint32_t deadline_ms;
    const uint32_t *start;          /* MATCH word + arity pattern words */
    const uint32_t *finish;
    head violation;
} assertion_plan;

struct rmr_program {
    const uint8_t *code;            /* the .rmrb, in place */
    uint32_t len;
    const rmrb_constants *consts;
    const uint32_t *words;          /* CODE */
    const uint8_t *data;            /* DATA */
    uint32_t nconsts, nstrings, npreds, nrules, nassertions, ngoals, nfacts;
    const rmrb_goals *goal_rows;
    const rmrb_facts *fact_rows;
    pred_plan *preds;
    rule_plan *rules;
    assertion_plan *assertions;
    uint32_t nglobal_idx;
    uint32_t max_regs, max_pat, max_arity;
    uint32_t max_rule_pat;          /* patterns of the largest rule body (>= 1): a firing's scratch */
    uint32_t plan_bytes;            /* of the load buffer, this struct included */
    uint32_t rule_bytes;            /* of plan_bytes: the rules' bodies and heads */
};

/* ------------------------------------------------------------ run time */

typedef struct bucket bucket;
typedef struct fact fact;
typedef struct match match;
typedef struct mlink mlink;

typedef struct flink { fact *prev, *next; bucket *b; } flink;

struct bucket {                     /* the facts of one index key, in arrival order */
    bucket *hnext;
    fact *first, *last;
    uint32_t hash;
    uint32_t size;
    uint16_t gidx;
};

struct fact {
    fact *hnext;                    /* fact table chain */
    mlink *mlist;                   /* matches holding this fact */
    fact *gnext;                    /* graveyard: freed when the step ends */
    uint32_t hash, stamp, count;
    uint16_t pred;
    uint8_t arity, dead;
    rmr_word args[];                /* then, at links_off: flink per index */
};

struct mlink { mlink *prev, *next; match *m; };

struct match {                      /* one match of a rule body, in its rule's treap */
    match *l, *r;
    uint32_t prio, size, gsize;
    uint16_t rule;
    uint8_t goal, k;
    fact *facts[];                  /* k, then k mlinks */
};

typedef struct fired_entry {        /* a `:-` match that fired, by value */
    struct fired_entry *hnext;
    uint32_t hash;
    uint16_t rule;
    uint16_t nwords;
    rmr_word words[];
} fired_entry;

typedef struct rule_state {
    match *root;
    uint8_t has_any, has_goal;
} rule_state;

typedef struct armed {              /* an armed assertion instance */
    struct armed *prev, *next;
    rmr_ms deadline;
    uint32_t generation;
    rmr_word regs[];                /* nregs words, then the bound bitmask (32 bytes) */
} armed;

typedef struct timer {
    rmr_ms deadline;
    uint32_t seq, generation;
    uint16_t assertion;
    uint16_t _pad;
    rmr_word regs[];                /* the key: nregs words + 32 bytes bound mask */
} timer;

typedef struct assertion_state {
    armed *first, *last;
    uint32_t met, violated, narmed;
} assertion_state;

typedef struct vec { void *data; uint32_t n, cap; } vec;   /* grows through the allocator */

#define RMR_SMALL_CLASSES 33        /* 8-byte classes up to 256 bytes */
#define RMR_LARGE_CLASSES 48

struct rmr_vm {
    const rmr_program *p;
    rmr_vm_config cfg;
    /* memory */
    char *cur, *end;
    size_t used;
    void *free_small[RMR_SMALL_CLASSES];
    void *free_large[RMR_LARGE_CLASSES];
    /* clock, PRNG, counters */
    rmr_ms now;
    uint64_t prng;
    uint32_t treap_rng;
    uint64_t firings;
    uint64_t work;
    uint32_t size;                  /* fact copies held */
    uint32_t stamp;                 /* the newest fact's stamp */
    int started;
    rmr_fault fault;
    /* the store */
    fact **fh; uint32_t fh_mask, fh_count;
    bucket **bh; uint32_t bh_mask, bh_count;
    bucket *rels;                   /* per predicate: its arrival list */
    fact *graveyard;
    /* matching */
    rule_state *rules;
    uint32_t *fen_any, *fen_goal;   /* Fenwick trees over rules (1-based) */
    uint32_t n_any, n_goal, fen_top;
    fired_entry **fdh; uint32_t fd_mask, fd_count;
    uint8_t *goal_open;
    uint8_t *goal_mark;             /* scratch: rules whose goal flags to recompute */
    /* assertions */
    assertion_state *as;
    timer **heap; uint32_t nheap, heap_cap;
    uint32_t timer_seq;
    /* scratch */
    rmr_word *jframe;               /* joins and rebuilds */
    fact **jmatched;
    rmr_word *xframe;               /* firing */
    fact **xmatched;
    rmr_fact_view *views;
    rmr_word *akey;                 /* an assertion instance's key: regs + bound mask (start, finish) */
    rmr_word *aframe;               /* a violated instance's frame while its head runs */
    rmr_word *estack;               /* RMRB_MAX_STACK words: the evaluation stack of a guard,
                                     * a head item or a dry run; each use ends before the next
                                     * begins (none is live across a call that evaluates) */
    vec outputs;                    /* words: kind, pred, to, args... */
    vec derived;                    /* words: op, pred, args... */
    vec found;                      /* fact pointers of comprehension matches */
    vec out_views;
};

/* ------------------------------------------------------------ shared internals */

void *rmr_alloc(rmr_vm *vm, size_t n);
void rmr_free(rmr_vm *vm, void *ptr, size_t n);
int rmr_vec_reserve(rmr_vm *vm, vec *v, uint32_t n, uint32_t elem);

uint32_t rmr_hash_words(uint32_t h, const rmr_word *w, uint32_t n);
int rmr_arena_fault(rmr_vm *vm);

/* store.c */
int rmr_store_init(rmr_vm *vm);
fact *rmr_store_find(const rmr_vm *vm, uint32_t pred, const rmr_word *args);
int rmr_store_add(rmr_vm *vm, uint32_t pred, const rmr_word *args, fact **out, int *fresh);
void rmr_store_remove(rmr_vm *vm, fact *f);        /* one copy; last copy: unlinked, to graveyard */
bucket *rmr_store_bucket(const rmr_vm *vm, uint32_t pred, uint32_t local, const rmr_word *key);
int rmr_store_in_bucket(const rmr_vm *vm, const fact *f, uint32_t local, const rmr_word *key);
void rmr_store_bury(rmr_vm *vm);
static inline flink *rmr_links(const rmr_program *p, const fact *f)
{
    return (flink *)((char *)f + p->preds[f->pred].links_off);
}

/* match.c */
int rmr_match_init(rmr_vm *vm);
int rmr_on_insert(rmr_vm *vm, fact *f, int fresh);
int rmr_on_remove(rmr_vm *vm, fact *f, int last);
int rmr_drop_fired(rmr_vm *vm, uint32_t rule, match *m);
int rmr_select(rmr_vm *vm, uint32_t *rule, match **m);
int rmr_enumerate_comp(rmr_vm *vm, const body *b, rmr_word *frame, int where, uint32_t index);
void rmr_rebuild_frame(rmr_vm *vm, const body *b, fact *const *facts, rmr_word *frame);
int rmr_goals_closed(rmr_vm *vm);
int rmr_derives_open_goal(rmr_vm *vm, const rule_plan *r, const rmr_word *frame);

/* exec.c */
int rmr_eval(const rmr_program *p, const uint32_t *code, uint32_t n, const rmr_word *frame,
             rmr_word *stack, uint32_t *sp, int64_t *value);
int rmr_raise(rmr_vm *vm, int code, int where, uint32_t index, int detail, int64_t value);
rmr_word rmr_const_word(const rmr_program *p, uint32_t k);

#endif /* RMR_VM_IMPL_H */
