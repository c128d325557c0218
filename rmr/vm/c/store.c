/* store.c: memory and the fact store of one robot.
 *
 * Memory: size classes (8-byte steps up to 256 bytes, then powers of two)
 * with free lists, carved from the arena and then from the host's `more`
 * blocks. No malloc.
 *
 * The store: a distinct fact is one record (its copies counted), found by
 * value through a chained hash table. Per predicate, its arrival list (local
 * index 0) and one bucket per key of every keyed index; every list keeps
 * arrival (= stamp) order, so a lookup enumerates what a scan of the
 * predicate in stamp order, filtered, would (as rmr/vm/store.py does). A
 * fact whose last copy goes is unlinked at once and freed when the current
 * step ends (the graveyard), so a firing may still read it. */
#include <string.h>

#include "vm_impl.h"

/* ------------------------------------------------------------ memory */

static unsigned large_class(size_t n)
{
    unsigned c = 9;
    while (((size_t)1 << c) < n) c++;
    return c;
}

static void *bump(rmr_vm *vm, size_t n)
{
    void *r;
    if ((size_t)(vm->end - vm->cur) < n) {
        size_t want = n > 4096 ? n : 4096;        /* blocks grow with the VM: half what it holds */
        char *blk;
        if (vm->used / 2 > want) want = vm->used / 2;
        want = (want + 7u) & ~(size_t)7u;
        blk = vm->cfg.more ? vm->cfg.more(vm->cfg.more_ctx, want) : NULL;
        if (!blk) return NULL;
        vm->cur = blk;
        vm->end = blk + want;
    }
    r = vm->cur;
    vm->cur += n;
    vm->used += n;
    return r;
}

void *rmr_alloc(rmr_vm *vm, size_t n)
{
    void *r;
    n = (n + 7u) & ~(size_t)7u;
    if (n <= 256) {
        unsigned c = (unsigned)(n >> 3);
        if (vm->free_small[c]) {
            r = vm->free_small[c];
            vm->free_small[c] = *(void **)r;
            return r;
        }
        return bump(vm, n);
    } else {
        unsigned c = large_class(n);
        if (c >= RMR_LARGE_CLASSES) return NULL;
        if (vm->free_large[c]) {
            r = vm->free_large[c];
            vm->free_large[c] = *(void **)r;
            return r;
        }
        return bump(vm, (size_t)1 << c);
    }
}

void rmr_free(rmr_vm *vm, void *ptr, size_t n)
{
    if (!ptr) return;
    n = (n + 7u) & ~(size_t)7u;
    if (n <= 256) {
        unsigned c = (unsigned)(n >> 3);
        *(void **)ptr = vm->free_small[c];
        vm->free_small[c] = ptr;
    } else {
        unsigned c = large_class(n);
        *(void **)ptr = vm->free_large[c];
        vm->free_large[c] = ptr;
    }
}

int rmr_vec_reserve(rmr_vm *vm, vec *v, uint32_t n, uint32_t elem)
{
    uint32_t cap;
    void *d;
    if (n <= v->cap) return 0;
    cap = v->cap ? v->cap : 16;
    while (cap < n) cap *= 2;
    d = rmr_alloc(vm, (size_t)cap * elem);
    if (!d) return rmr_arena_fault(vm);
    if (v->n) memcpy(d, v->data, (size_t)v->n * elem);
    rmr_free(vm, v->data, (size_t)v->cap * elem);
    v->data = d;
    v->cap = cap;
    return 0;
}

int rmr_arena_fault(rmr_vm *vm)
{
    return rmr_raise(vm, RMR_E_ARENA, RMR_WHERE_HOST, 0, 1, 0);
}

/* ------------------------------------------------------------ hashing */

static uint32_t rotl(uint32_t x, int r) { return (x << r) | (x >> (32 - r)); }

uint32_t rmr_hash_words(uint32_t h, const rmr_word *w, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        uint32_t k = w[i] * 0xcc9e2d51u;
        k = rotl(k, 15) * 0x1b873593u;
        h ^= k;
        h = rotl(h, 13) * 5u + 0xe6546b64u;
    }
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    h *= 0xc2b2ae35u;
    h ^= h >> 16;
    return h;
}

static uint32_t fact_hash(uint32_t pred, const rmr_word *args, uint32_t arity)
{
    return rmr_hash_words(0x9747b28cu ^ pred * 0x27d4eb2fu, args, arity);
}

static uint32_t key_hash(uint32_t gidx, const rmr_word *key, uint32_t n)
{
    return rmr_hash_words(0x5bd1e995u ^ gidx * 0x165667b1u, key, n);
}

static int grow(rmr_vm *vm, void ***table, uint32_t *mask, size_t next_off, size_t hash_off)
{
    uint32_t n = *mask + 1, i, m2 = n * 2 - 1;
    void **t = rmr_alloc(vm, sizeof(void *) * (size_t)n * 2);
    if (!t) return rmr_arena_fault(vm);
    memset(t, 0, sizeof(void *) * (size_t)n * 2);
    for (i = 0; i < n; i++) {
        char *e = (*table)[i];
        while (e) {
            char *nx = *(char **)(e + next_off);
            uint32_t h = *(uint32_t *)(e + hash_off);
            *(void **)(e + next_off) = t[h & m2];
            t[h & m2] = e;
            e = nx;
        }
    }
    rmr_free(vm, *table, sizeof(void *) * (size_t)n);
    *table = t;
    *mask = m2;
    return 0;
}

/* ------------------------------------------------------------ the store */

int rmr_store_init(rmr_vm *vm)
{
    const rmr_program *p = vm->p;
    uint32_t i;
    vm->fh_mask = 63;
    vm->bh_mask = 63;
    vm->fh = rmr_alloc(vm, sizeof(fact *) * 64);
    vm->bh = rmr_alloc(vm, sizeof(bucket *) * 64);
    vm->rels = rmr_alloc(vm, sizeof(bucket) * (p->npreds ? p->npreds : 1));
    if (!vm->fh || !vm->bh || !vm->rels) return RMR_E_ARENA;
    memset(vm->fh, 0, sizeof(fact *) * 64);
    memset(vm->bh, 0, sizeof(bucket *) * 64);
    memset(vm->rels, 0, sizeof(bucket) * (p->npreds ? p->npreds : 1));
    for (i = 0; i < p->npreds; i++) vm->rels[i].gidx = p->preds[i].gidx;
    return 0;
}

fact *rmr_store_find(const rmr_vm *vm, uint32_t pred, const rmr_word *args)
{
    uint32_t arity = vm->p->preds[pred].arity;
    uint32_t h = fact_hash(pred, args, arity);
    fact *f = vm->fh[h & vm->fh_mask];
    for (; f; f = f->hnext)
        if (f->hash == h && f->pred == pred && memcmp(f->args, args, 4u * arity) == 0) return f;
    return NULL;
}

static void project(const pred_plan *pp, uint32_t local, const rmr_word *args, rmr_word *key)
{
    uint32_t i;
    for (i = 0; i < pp->npos[local]; i++) key[i] = args[pp->pos[local][i]];
}

static int key_equal(const pred_plan *pp, uint32_t local, const fact *f, const rmr_word *key)
{
    uint32_t i;
    for (i = 0; i < pp->npos[local]; i++)
        if (f->args[pp->pos[local][i]] != key[i]) return 0;
    return 1;
}

bucket *rmr_store_bucket(const rmr_vm *vm, uint32_t pred, uint32_t local, const rmr_word *key)
{
    const pred_plan *pp = &vm->p->preds[pred];
    uint32_t gidx, h;
    bucket *b;
    if (local == 0) return &vm->rels[pred];
    gidx = pp->gidx + local;
    h = key_hash(gidx, key, pp->npos[local]);
    for (b = vm->bh[h & vm->bh_mask]; b; b = b->hnext)
        if (b->hash == h && b->gidx == gidx && key_equal(pp, local, b->first, key)) return b;
    return NULL;
}

int rmr_store_in_bucket(const rmr_vm *vm, const fact *f, uint32_t local, const rmr_word *key)
{
    if (local == 0) return 1;
    return key_equal(&vm->p->preds[f->pred], local, f, key);
}

static void link_into(bucket *b, fact *f, flink *l)
{
    l->b = b;
    l->next = NULL;
    l->prev = b->last;
    if (b->last) {
        /* the previous last fact's link of the same index */
        flink *pl = (flink *)((char *)b->last + ((char *)l - (char *)f));
        pl->next = f;
    } else {
        b->first = f;
    }
    b->last = f;
    b->size++;
}

int rmr_store_add(rmr_vm *vm, uint32_t pred, const rmr_word *args, fact **out, int *fresh)
{
    const rmr_program *p = vm->p;
    const pred_plan *pp = &p->preds[pred];
    fact *f = rmr_store_find(vm, pred, args);
    flink *links;
    uint32_t i;
    *fresh = 0;
    if (f) {
        *out = f;
        if (pp->flags & RMRB_PRED_PERSISTENT) return 1;     /* already known */
        f->count++;
        vm->size++;
        return 0;
    }
    f = rmr_alloc(vm, pp->fact_size);
    if (!f) return -rmr_arena_fault(vm);
    memset(f, 0, pp->fact_size);
    f->pred = (uint16_t)pred;
    f->arity = pp->arity;
    f->count = 1;
    f->stamp = ++vm->stamp;
    memcpy(f->args, args, 4u * pp->arity);
    f->hash = fact_hash(pred, args, pp->arity);
    f->hnext = vm->fh[f->hash & vm->fh_mask];
    vm->fh[f->hash & vm->fh_mask] = f;
    if (++vm->fh_count > vm->fh_mask) {
        int rc = grow(vm, (void ***)&vm->fh, &vm->fh_mask, offsetof(fact, hnext), offsetof(fact, hash));
        if (rc) return -rc;
    }
    links = rmr_links(p, f);
    link_into(&vm->rels[pred], f, &links[0]);
    for (i = 1; i <= pp->nidx; i++) {
        rmr_word key[32];
        bucket *b;
        project(pp, i, args, key);
        b = rmr_store_bucket(vm, pred, i, key);
        if (!b) {
            b = rmr_alloc(vm, sizeof(bucket));
            if (!b) return -rmr_arena_fault(vm);
            memset(b, 0, sizeof *b);
            b->gidx = (uint16_t)(pp->gidx + i);
            b->hash = key_hash(b->gidx, key, pp->npos[i]);
            b->hnext = vm->bh[b->hash & vm->bh_mask];
            vm->bh[b->hash & vm->bh_mask] = b;
            if (++vm->bh_count > vm->bh_mask) {
                int rc = grow(vm, (void ***)&vm->bh, &vm->bh_mask, offsetof(bucket, hnext),
                              offsetof(bucket, hash));
                if (rc) return -rc;
            }
        }
        link_into(b, f, &links[i]);
    }
    vm->size++;
    *out = f;
    *fresh = 1;
    return 0;
}

static void unlink_from(rmr_vm *vm, fact *f, flink *l, int keyed)
{
    bucket *b = l->b;
    size_t off = (char *)l - (char *)f;
    if (l->prev) ((flink *)((char *)l->prev + off))->next = l->next;
    else b->first = l->next;
    if (l->next) ((flink *)((char *)l->next + off))->prev = l->prev;
    else b->last = l->prev;
    if (--b->size == 0 && keyed) {
        bucket **pp = &vm->bh[b->hash & vm->bh_mask];
        while (*pp != b) pp = &(*pp)->hnext;
        *pp = b->hnext;
        vm->bh_count--;
        rmr_free(vm, b, sizeof(bucket));
    }
}

void rmr_store_remove(rmr_vm *vm, fact *f)
{
    const pred_plan *pp = &vm->p->preds[f->pred];
    flink *links;
    fact **hp;
    uint32_t i;
    vm->size--;
    if (--f->count > 0) return;
    hp = &vm->fh[f->hash & vm->fh_mask];
    while (*hp != f) hp = &(*hp)->hnext;
    *hp = f->hnext;
    vm->fh_count--;
    links = rmr_links(vm->p, f);
    for (i = 0; i <= pp->nidx; i++) unlink_from(vm, f, &links[i], i > 0);
    f->dead = 1;
    f->gnext = vm->graveyard;
    vm->graveyard = f;
}

void rmr_store_bury(rmr_vm *vm)
{
    while (vm->graveyard) {
        fact *f = vm->graveyard;
        vm->graveyard = f->gnext;
        rmr_free(vm, f, vm->p->preds[f->pred].fact_size);
    }
}
