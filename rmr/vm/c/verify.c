/* verify.c: the .rmrb verifier in C99 (see verify.h).
 *
 * A transcription of rmr/codegen/decode.py + verify.py: the same checks in
 * the same order, so the first failure carries the same code and offset.
 * Each Python step is named in a comment where it is mirrored. Every read
 * of the buffer happens after the check that puts it in bounds; sums are
 * compared without overflow (a + b > c is written b > c || a > c - b).
 * Two passes per piece of code, as in Python: framing (_CodeParser: opcodes,
 * operand fields, sequence structure) over all of a rule's code, then typing
 * (CodeChecker: registers, constants, the typed stack). */
#include <stddef.h>
#include <string.h>

#define RMRB_DEFINE_TABLES
#include "rmrb.h"
#include "verify.h"

#ifdef RMR_VERIFY_NO_MESSAGES
#define MSG(s) ""
#else
#define MSG(s) s
#endif

#define TRY(x) do { int e_ = (x); if (e_) return e_; } while (0)

enum { S_PRED = RMRB_SECTION_PREDICATES, S_RULES = RMRB_SECTION_RULES, S_CONST = RMRB_SECTION_CONSTANTS,
       S_STR = RMRB_SECTION_STRINGS, S_ACT = RMRB_SECTION_ACTIONS, S_ENS = RMRB_SECTION_ENSURES,
       S_GOALS = RMRB_SECTION_GOALS, S_ASSERT = RMRB_SECTION_ASSERTIONS, S_FACTS = RMRB_SECTION_FACTS,
       S_CODE = RMRB_SECTION_CODE, S_DATA = RMRB_SECTION_DATA, S_DFILES = RMRB_SECTION_DEBUG_FILES,
       S_DPRED = RMRB_SECTION_DEBUG_PREDICATES, S_DRULES = RMRB_SECTION_DEBUG_RULES,
       S_DASSERT = RMRB_SECTION_DEBUG_ASSERTIONS, S_DGOALS = RMRB_SECTION_DEBUG_GOALS,
       S_DFACTS = RMRB_SECTION_DEBUG_FACTS, S_DSTR = RMRB_SECTION_DEBUG_STRINGS,
       S_DDATA = RMRB_SECTION_DEBUG_DATA, S_HEADER = 0xFF };

#define HEADER_FIXED ((uint32_t)offsetof(rmrb_header, sections))   /* the fields before the directory */
#define DIR_ENTRY ((uint32_t)sizeof(rmrb_section))
#define AT(field) ((uint32_t)offsetof(rmrb_header, field))

typedef struct {
    const uint8_t *buf;
    uint32_t len;
    uint32_t off[RMRB_SECTION_COUNT], count[RMRB_SECTION_COUNT], size[RMRB_SECTION_COUNT];
    rmr_verify_error *err;
} V;

/* Little-endian loads at any alignment. memcpy compiles to one load where the
 * CPU allows unaligned access (x86, Cortex-M3), to byte loads elsewhere. */
static uint32_t rd8(const V *v, uint32_t at) { return v->buf[at]; }
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
static uint32_t rd16(const V *v, uint32_t at) { return (uint32_t)v->buf[at] | (uint32_t)v->buf[at + 1] << 8; }
static uint32_t rd32(const V *v, uint32_t at) {
    return (uint32_t)v->buf[at] | (uint32_t)v->buf[at + 1] << 8 | (uint32_t)v->buf[at + 2] << 16
         | (uint32_t)v->buf[at + 3] << 24;
}
#else
static uint32_t rd16(const V *v, uint32_t at) { uint16_t x; memcpy(&x, v->buf + at, 2); return x; }
static uint32_t rd32(const V *v, uint32_t at) { uint32_t x; memcpy(&x, v->buf + at, 4); return x; }
#endif

static const char *section_name(unsigned s) {
#ifdef RMR_VERIFY_NO_MESSAGES
    (void)s;
    return "";
#else
    static const char *const names[RMRB_SECTION_COUNT] = {RMRB_SECTION_NAMES};
    return s < RMRB_SECTION_COUNT ? names[s] : "HEADER";
#endif
}

static int fail(const V *v, int code, unsigned section, uint32_t offset, const char *message) {
    if (v->err) {
        v->err->offset = offset;
        v->err->section = section_name(section);
        v->err->message = message;
    }
    return code;
}

/* a + n <= limit, without overflow */
static int fits(uint32_t a, uint32_t n, uint32_t limit) { return n <= limit && a <= limit - n; }

static uint32_t row_at(const V *v, unsigned s, uint32_t i) {
    return v->off[s] + i * (uint32_t)rmrb_section_table[s].row_size;
}

/* ---------------------------------------------------------------- CRC32 */

static const RMRB_ROM uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
    0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};

uint32_t rmr_crc32(const uint8_t *buf, uint32_t len, uint32_t skip) {
    uint32_t crc = 0xFFFFFFFFu, i;
    for (i = 0; i < len; i++) {
        uint8_t b = (skip <= len && len - skip >= 4 && i >= skip && i - skip < 4) ? 0 : buf[i];
        crc ^= b;
        crc = (crc >> 4) ^ crc_nibble[crc & 15u];
        crc = (crc >> 4) ^ crc_nibble[crc & 15u];
    }
    return crc ^ 0xFFFFFFFFu;
}

/* ---------------------------------------------------------------- header (_Reader.header) */

static int header(V *v, uint32_t *flags_out) {
    const uint8_t *d = v->buf;
    uint32_t len = v->len, version, flags, header_size, nsec, size, end, s;
    if (len < 4 || rd32(v, AT(magic)) != RMRB_MAGIC)
        return fail(v, 100, S_HEADER, 0, MSG("not an RMR bytecode file (magic is not RMRB)"));
    if (len < HEADER_FIXED)
        return fail(v, 102, S_HEADER, len, MSG("file is shorter than the header"));
    version = rd16(v, AT(version));
    flags = rd16(v, AT(flags));
    header_size = rd16(v, AT(header_size));
    nsec = rd16(v, AT(section_count));
    size = rd32(v, AT(file_size));
    if (version != RMRB_VERSION)
        return fail(v, 101, S_HEADER, AT(version), MSG("format version is not the one this VM reads"));
    if (flags & ~RMRB_FLAG_DEBUG)
        return fail(v, 102, S_HEADER, AT(flags), MSG("unknown header flags"));
    if (nsec != RMRB_SECTION_COUNT)
        return fail(v, 102, S_HEADER, AT(section_count), MSG("wrong number of sections"));
    if (header_size != RMRB_HEADER_SIZE)
        return fail(v, 102, S_HEADER, AT(header_size), MSG("wrong header size"));
    if (size != len)
        return fail(v, 102, S_HEADER, AT(file_size), MSG("header size field differs from the file size (truncated?)"));
    if (len < RMRB_HEADER_SIZE)
        return fail(v, 102, S_HEADER, len, MSG("file ends inside the section directory"));
    if (rmr_crc32(d, len, RMRB_CRC_OFFSET) != rd32(v, RMRB_CRC_OFFSET))
        return fail(v, 103, S_HEADER, RMRB_CRC_OFFSET, MSG("CRC32 mismatch"));
    end = RMRB_HEADER_SIZE;
    for (s = 0; s < RMRB_SECTION_COUNT; s++) {
        uint32_t at = HEADER_FIXED + s * DIR_ENTRY;
        uint32_t off = rd32(v, at + offsetof(rmrb_section, offset)), count = rd32(v, at + offsetof(rmrb_section, count));
        uint32_t nbytes = rd32(v, at + offsetof(rmrb_section, size));
        uint32_t rs = rmrb_section_table[s].row_size;
        if (off % 4 || nbytes % 4)
            return fail(v, 104, s, at, MSG("directory entry: offset or size not 4-aligned"));
        if (off < end || !fits(off, nbytes, len))
            return fail(v, 104, s, at, MSG("directory entry: section overlaps another or leaves the file"));
        if (nbytes % rs || count != nbytes / rs)
            return fail(v, 104, s, at, MSG("directory entry: row count does not match the size"));
        if (rmrb_section_table[s].debug && !(flags & RMRB_FLAG_DEBUG) && count)
            return fail(v, 109, s, at, MSG("debug section present but the debug flag is clear"));
        v->off[s] = off;
        v->count[s] = count;
        v->size[s] = nbytes;
        end = off + nbytes;
    }
    if (end != len)
        return fail(v, 104, S_HEADER, end, MSG("bytes after the last section"));
    *flags_out = flags;
    return 0;
}

/* ---------------------------------------------------------------- rows, arrays, strings */

/* _Reader.rows: reserved fields zero, flag fields within their masks */
static int rows(const V *v, unsigned s) {
    uint32_t i, c;
    rmrb_section_info info = rmrb_section_table[s];
    for (i = 0; i < v->count[s]; i++) {
        uint32_t at = row_at(v, s, i);
        for (c = info.first_check; c < (uint32_t)info.first_check + info.nchecks; c++) {
            rmrb_field_check fc = rmrb_field_checks[c];
            uint32_t val = fc.size == 1 ? rd8(v, at + fc.offset)
                         : fc.size == 2 ? rd16(v, at + fc.offset) : rd32(v, at + fc.offset);
            if (val & ~(uint32_t)fc.allowed)
                return fail(v, 104, s, at, fc.allowed ? MSG("unknown flag bits") : MSG("reserved field is not zero"));
        }
    }
    return 0;
}

/* _Reader.array: count elements of elem bytes at blob offset off; *base gets its file offset */
static int array(const V *v, unsigned blob, uint32_t elem, uint32_t off, uint32_t count,
                 unsigned section, uint32_t at, uint32_t *base) {
    if (count == 0) {
        if (off != 0)
            return fail(v, 105, section, at, MSG("empty array with a non-zero offset"));
        *base = 0;
        return 0;
    }
    if (off % 4 || !fits(off, count * elem, v->size[blob]))
        return fail(v, 105, section, at, MSG("array is misaligned or leaves its section"));
    *base = v->off[blob] + off;
    return 0;
}

static int utf8_valid(const uint8_t *s, uint32_t n) {
    uint32_t i = 0, k, need;
    while (i < n) {
        uint8_t c = s[i], lo = 0x80, hi = 0xBF;
        if (c < 0x80) { i++; continue; }
        if (c >= 0xC2 && c <= 0xDF) need = 1;
        else if (c == 0xE0) { need = 2; lo = 0xA0; }
        else if (c == 0xED) { need = 2; hi = 0x9F; }
        else if (c >= 0xE1 && c <= 0xEF) need = 2;
        else if (c == 0xF0) { need = 3; lo = 0x90; }
        else if (c == 0xF4) { need = 3; hi = 0x8F; }
        else if (c >= 0xF1 && c <= 0xF3) need = 3;
        else return 0;
        if (n - i - 1 < need || s[i + 1] < lo || s[i + 1] > hi) return 0;
        for (k = 2; k <= need; k++)
            if ((s[i + k] & 0xC0) != 0x80) return 0;
        i += need + 1;
    }
    return 1;
}

/* _Reader.text: NUL-terminated exactly at length, no NUL inside, UTF-8 */
static int text(const V *v, unsigned blob, uint32_t off, uint32_t length, unsigned section, uint32_t at) {
    uint32_t nbytes = v->size[blob], base;
    if (off % 4 || length >= nbytes || off > nbytes - length - 1)
        return fail(v, 105, section, at, MSG("string leaves its section"));
    base = v->off[blob] + off;
    if (v->buf[base + length] != 0 || memchr(v->buf + base, 0, length) != NULL)
        return fail(v, 105, section, at, MSG("string is not NUL-terminated exactly at its length"));
    if (!utf8_valid(v->buf + base, length))
        return fail(v, 105, section, at, MSG("string is not valid UTF-8"));
    return 0;
}

/* _Reader.types: count type codes in DATA */
static int types(const V *v, uint32_t off, uint32_t count, unsigned section, uint32_t at) {
    uint32_t base, j;
    TRY(array(v, S_DATA, 1, off, count, section, at, &base));
    for (j = 0; j < count; j++)
        if (v->buf[base + j] >= RMRB_TYPE_COUNT)
            return fail(v, 106, section, at, MSG("unknown type code"));
    return 0;
}

/* ---------------------------------------------------------------- program tables, in place */

static uint32_t pred_arity(const V *v, uint32_t p) { return rd8(v, row_at(v, S_PRED, p) + offsetof(rmrb_predicates, arity)); }
static uint32_t pred_flags(const V *v, uint32_t p) { return rd8(v, row_at(v, S_PRED, p) + offsetof(rmrb_predicates, flags)); }
static int pred_is_action(const V *v, uint32_t p) { return (pred_flags(v, p) & RMRB_PRED_ACTION) != 0; }
static uint32_t pred_type(const V *v, uint32_t p, uint32_t j) {
    return rd8(v, v->off[S_DATA] + rd32(v, row_at(v, S_PRED, p) + offsetof(rmrb_predicates, types)) + j);
}
static uint32_t const_type(const V *v, uint32_t k) { return rd8(v, row_at(v, S_CONST, k) + offsetof(rmrb_constants, type)); }

/* decode.pred_at */
static int pred_at(const V *v, uint32_t p, unsigned section, uint32_t at, int want_action) {
    if (p >= v->count[S_PRED])
        return fail(v, 105, section, at, MSG("predicate out of range"));
    if (want_action >= 0 && pred_is_action(v, p) != want_action)
        return fail(v, 105, section, at, want_action ? MSG("predicate is a fact, expected an action")
                                                    : MSG("predicate is an action, expected a fact"));
    return 0;
}

/* ---------------------------------------------------------------- framing (_CodeParser) */

typedef struct {
    const V *v;
    uint32_t base, n, i;         /* file offset of word 0, words, position */
} Parser;

static uint32_t word_at(const V *v, uint32_t base, uint32_t i) { return rd32(v, base + 4 * i); }

static int p_fail(const Parser *p, int code, const char *message) {
    return fail(p->v, code, S_CODE, p->base + 4 * p->i, message);
}

static int peek(const Parser *p, uint32_t *op) {
    uint32_t w, num;
    rmrb_opinfo oi;
    if (p->i >= p->n)
        return p_fail(p, 107, MSG("code ends inside an instruction sequence"));
    w = word_at(p->v, p->base, p->i);
    num = RMRB_INSTR_OP(w);
    if (num >= RMRB_OPINFO_SIZE || rmrb_opinfo_table[num].group == 0)
        return p_fail(p, 107, MSG("unknown opcode"));
    oi = rmrb_opinfo_table[num];
    if ((!(oi.operands & RMRB_OPERAND_A) && RMRB_INSTR_A(w)) || (!(oi.operands & RMRB_OPERAND_B) && RMRB_INSTR_B(w)))
        return p_fail(p, 107, MSG("unused operand field is not zero"));
    *op = num;
    return 0;
}

static int take(Parser *p, uint32_t *op, uint32_t *a, uint32_t *b) {
    uint32_t w;
    TRY(peek(p, op));
    w = word_at(p->v, p->base, p->i);
    *a = RMRB_INSTR_A(w);
    *b = RMRB_INSTR_B(w);
    p->i++;
    return 0;
}

static int p_match(Parser *p) {
    uint32_t op, a, b, j, arity;
    TRY(take(p, &op, &a, &b));
    if (op != RMRB_OP_MATCH) { p->i--; return p_fail(p, 107, MSG("expected MATCH")); }
    if (a & ~RMRB_MATCH_CONSUME) { p->i--; return p_fail(p, 107, MSG("MATCH: unknown flags")); }
    if (b >= p->v->count[S_PRED]) { p->i--; return p_fail(p, 105, MSG("MATCH of a predicate out of range")); }
    arity = pred_arity(p->v, b);
    for (j = 0; j < arity; j++) {
        TRY(take(p, &op, &a, &b));
        if (rmrb_opinfo_table[op].group != RMRB_GROUP_PATTERN || op == RMRB_OP_MATCH) {   /* P_BIND ... P_ANY */
            p->i--;
            return p_fail(p, 107, MSG("expected an argument pattern"));
        }
    }
    return 0;
}

static int p_expr_until(Parser *p, uint32_t group) {
    uint32_t op, a, b;
    for (;;) {
        TRY(take(p, &op, &a, &b));
        if (rmrb_opinfo_table[op].group == RMRB_GROUP_EXPR) continue;
        if (rmrb_opinfo_table[op].group == group) return 0;
        p->i--;
        return p_fail(p, 107, MSG("unexpected instruction in an expression"));
    }
}

/* stop: 0 (until the end of the code) or the opcode that ends the sequence */
static int p_body(Parser *p, uint32_t stop) {
    uint32_t op;
    for (;;) {
        if (stop == 0 && p->i >= p->n) return 0;
        if (stop) {
            TRY(peek(p, &op));
            if (op == stop) { p->i++; return 0; }
        }
        TRY(peek(p, &op));
        if (op == RMRB_OP_MATCH) TRY(p_match(p));
        else TRY(p_expr_until(p, RMRB_GROUP_GUARD));
    }
}

static int p_head(Parser *p, uint32_t stop, uint32_t depth) {
    uint32_t op;
    for (;;) {
        if (stop == 0 && p->i >= p->n) return 0;
        if (stop) {
            TRY(peek(p, &op));
            if (op == stop) { p->i++; return 0; }
        }
        TRY(peek(p, &op));
        if (op == RMRB_OP_COMP) {
            if (depth >= RMRB_MAX_COMP_DEPTH)
                return p_fail(p, 107, MSG("comprehensions nested deeper than the limit"));
            p->i++;
            TRY(p_body(p, RMRB_OP_COMP_DO));
            TRY(p_head(p, RMRB_OP_COMP_END, depth + 1));
        } else {
            TRY(p_expr_until(p, RMRB_GROUP_HEAD));
        }
    }
}

/* ---------------------------------------------------------------- typing (CodeChecker) */

typedef struct {
    const V *v;
    uint32_t reg_types;          /* file offset of nregs type codes */
    uint32_t nregs;
    int linear;
    uint32_t base, n;            /* the code being checked (framing already passed) */
    uint8_t bound[32];           /* bit per register */
} Checker;

static int c_fail(const Checker *c, uint32_t index, int code, const char *message) {
    return fail(c->v, code, S_CODE, c->base + 4 * index, message);
}

static int is_bound(const Checker *c, uint32_t r) { return (c->bound[r >> 3] >> (r & 7)) & 1; }

static int c_reg(const Checker *c, uint32_t index, uint32_t r, uint32_t *t) {
    if (r >= c->nregs)
        return c_fail(c, index, 107, MSG("register out of range"));
    *t = rd8(c->v, c->reg_types + r);
    return 0;
}

static int c_const(const Checker *c, uint32_t index, uint32_t k, uint32_t *t) {
    if (k >= c->v->count[S_CONST])
        return c_fail(c, index, 105, MSG("constant out of range"));
    *t = const_type(c->v, k);
    return 0;
}

static int c_bind(Checker *c, uint32_t index, uint32_t r, uint32_t t) {
    uint32_t rt = 0;
    TRY(c_reg(c, index, r, &rt));
    if (is_bound(c, r))
        return c_fail(c, index, 108, MSG("register is already bound"));
    if (rt != t)
        return c_fail(c, index, 108, MSG("register bound to a value of another type"));
    c->bound[r >> 3] |= (uint8_t)(1u << (r & 7));
    return 0;
}

static int c_read(const Checker *c, uint32_t index, uint32_t r, uint32_t want, uint32_t *t) {
    TRY(c_reg(c, index, r, t));
    if (!is_bound(c, r))
        return c_fail(c, index, 108, MSG("register is read before it is bound"));
    if (want != RMRB_STACK_NONE && *t != want)
        return c_fail(c, index, 108, MSG("register has another type than expected"));
    return 0;
}

static int c_match(Checker *c, uint32_t index, int allow_consume) {
    uint32_t w = word_at(c->v, c->base, index), p = RMRB_INSTR_B(w), j, arity, flags;
    flags = pred_flags(c->v, p);
    if (flags & RMRB_PRED_ACTION)
        return c_fail(c, index, 107, MSG("MATCH of an action predicate"));
    if ((RMRB_INSTR_A(w) & RMRB_MATCH_CONSUME) && ((flags & RMRB_PRED_PERSISTENT) || !c->linear || !allow_consume))
        return c_fail(c, index, 107, MSG("MATCH consumes a fact it may not consume"));
    arity = pred_arity(c->v, p);
    for (j = 0; j < arity; j++) {
        uint32_t at = index + 1 + j, pw = word_at(c->v, c->base, at), t = pred_type(c->v, p, j), got;
        switch (RMRB_INSTR_OP(pw)) {
        case RMRB_OP_P_BIND: TRY(c_bind(c, at, RMRB_INSTR_A(pw), t)); break;
        case RMRB_OP_P_EQ: TRY(c_read(c, at, RMRB_INSTR_A(pw), t, &got)); break;
        case RMRB_OP_P_CONST:
            TRY(c_const(c, at, RMRB_INSTR_B(pw), &got));
            if (got != t)
                return c_fail(c, at, 106, MSG("constant of another type than the argument"));
            break;
        default: break;
        }
    }
    return 0;
}

/* the typed stack over the expression instructions from *index; stops at the first non-expression */
static int c_expr(Checker *c, uint32_t *index, uint8_t *stack, uint32_t *depth) {
    for (;;) {
        uint32_t w = word_at(c->v, c->base, *index), op = RMRB_INSTR_OP(w), t;
        rmrb_opinfo oi = rmrb_opinfo_table[op];
        if (oi.group != RMRB_GROUP_EXPR) return 0;
        if (oi.out == RMRB_STACK_REG) {
            TRY(c_read(c, *index, RMRB_INSTR_A(w), RMRB_STACK_NONE, &t));
            stack[(*depth)++] = (uint8_t)t;
        } else if (oi.out == RMRB_STACK_CONST) {
            TRY(c_const(c, *index, RMRB_INSTR_B(w), &t));
            stack[(*depth)++] = (uint8_t)t;
        } else {
            uint32_t j;
            if (*depth < oi.nin)
                return c_fail(c, *index, 108, MSG("not enough values on the stack"));
            *depth -= oi.nin;
            if (oi.in == RMRB_STACK_SAME) {
                if (stack[*depth] != stack[*depth + 1] || stack[*depth] == RMRB_TYPE_FLOAT)
                    return c_fail(c, *index, 108, MSG("comparison of values of different or float types"));
            } else {
                for (j = 0; j < oi.nin; j++)
                    if (stack[*depth + j] != oi.in)
                        return c_fail(c, *index, 108, MSG("operand of the wrong type"));
            }
            stack[(*depth)++] = oi.out;
        }
        if (*depth > RMRB_MAX_STACK)
            return c_fail(c, *index, 108, MSG("stack deeper than the limit"));
        (*index)++;
    }
}

static int c_guard(Checker *c, uint32_t *index) {
    uint8_t stack[RMRB_MAX_STACK + 1];
    uint32_t depth = 0, w;
    TRY(c_expr(c, index, stack, &depth));
    if (depth != 1)
        return c_fail(c, *index, 108, MSG("a guard must leave one value"));
    w = word_at(c->v, c->base, *index);
    if (RMRB_INSTR_OP(w) == RMRB_OP_TEST) {
        if (stack[0] != RMRB_TYPE_BOOL)
            return c_fail(c, *index, 108, MSG("TEST of a value that is not a bool"));
    } else {
        TRY(c_bind(c, *index, RMRB_INSTR_A(w), stack[0]));
    }
    (*index)++;
    return 0;
}

/* body items from *index up to stop (0: the end of the code); leaves *index at stop */
static int c_body(Checker *c, uint32_t *index, uint32_t stop, int allow_consume, int *matches) {
    while (*index < c->n) {
        uint32_t op = RMRB_INSTR_OP(word_at(c->v, c->base, *index));
        if (stop && op == stop) break;
        if (op == RMRB_OP_MATCH) {
            TRY(c_match(c, *index, allow_consume));
            if (matches) (*matches)++;
            *index += 1 + pred_arity(c->v, RMRB_INSTR_B(word_at(c->v, c->base, *index)));
        } else {
            TRY(c_guard(c, index));
        }
    }
    return 0;
}

static int c_head(Checker *c, uint32_t *index, uint32_t stop, int allow_comp) {
    while (*index < c->n) {
        uint32_t w = word_at(c->v, c->base, *index), op = RMRB_INSTR_OP(w);
        if (stop && op == stop) break;
        if (op == RMRB_OP_COMP) {
            uint8_t saved[sizeof c->bound];
            if (!allow_comp)
                return c_fail(c, *index, 107, MSG("comprehension not allowed here"));
            memcpy(saved, c->bound, sizeof saved);
            (*index)++;
            TRY(c_body(c, index, RMRB_OP_COMP_DO, 1, NULL));
            (*index)++;
            TRY(c_head(c, index, RMRB_OP_COMP_END, 1));
            memcpy(c->bound, saved, sizeof saved);
            (*index)++;
        } else {
            uint8_t stack[RMRB_MAX_STACK + 1];
            uint32_t depth = 0, p, j, arity, kind;
            TRY(c_expr(c, index, stack, &depth));
            w = word_at(c->v, c->base, *index);
            kind = RMRB_INSTR_OP(w);
            p = RMRB_INSTR_B(w);
            if (p >= c->v->count[S_PRED])
                return c_fail(c, *index, 105, MSG("predicate out of range"));
            if (kind != RMRB_OP_SEND && pred_is_action(c->v, p) != (kind == RMRB_OP_ACTION))
                return c_fail(c, *index, 107, kind == RMRB_OP_ACTION ? MSG("ACTION of a fact")
                                                                     : MSG("FACT of an action"));
            arity = pred_arity(c->v, p);
            if (depth != arity)
                return c_fail(c, *index, 108, MSG("emit: the stack does not hold the predicate's arguments"));
            for (j = 0; j < arity; j++)
                if (stack[j] != pred_type(c->v, p, j))
                    return c_fail(c, *index, 108, MSG("emit: an argument has the wrong type"));
            (*index)++;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- the tables (decode) */

static int strings(const V *v) {
    uint32_t i, j, n = v->count[S_STR];
    TRY(rows(v, S_STR));
    for (i = 0; i < n; i++) {
        uint32_t at = row_at(v, S_STR, i);
        TRY(text(v, S_DATA, rd32(v, at + offsetof(rmrb_strings, offset)),
                 rd32(v, at + offsetof(rmrb_strings, length)), S_STR, at));
    }
    for (i = 1; i < n; i++) {
        uint32_t ai = row_at(v, S_STR, i), li = rd32(v, ai + offsetof(rmrb_strings, length));
        for (j = 0; j < i; j++) {
            uint32_t aj = row_at(v, S_STR, j);
            if (rd32(v, aj + offsetof(rmrb_strings, length)) == li
                && memcmp(v->buf + v->off[S_DATA] + rd32(v, ai + offsetof(rmrb_strings, offset)),
                          v->buf + v->off[S_DATA] + rd32(v, aj + offsetof(rmrb_strings, offset)), li) == 0)
                return fail(v, 105, S_STR, ai, MSG("duplicate string"));
        }
    }
    return 0;
}

static int constants(const V *v) {
    uint32_t i;
    TRY(rows(v, S_CONST));
    for (i = 0; i < v->count[S_CONST]; i++) {
        uint32_t at = row_at(v, S_CONST, i), t = rd8(v, at + offsetof(rmrb_constants, type)), word = rd32(v, at + offsetof(rmrb_constants, word));
        if (t >= RMRB_TYPE_COUNT)
            return fail(v, 106, S_CONST, at, MSG("constant of an unknown type code"));
        if ((RMRB_TYPE_NAMED_MASK >> t & 1u) && word >= v->count[S_STR])
            return fail(v, 105, S_CONST, at, MSG("constant: string out of range"));
        if (t == RMRB_TYPE_BOOL && word > 1)
            return fail(v, 106, S_CONST, at, MSG("constant: bool word is not 0 or 1"));
        if (t == RMRB_TYPE_FLOAT && (word & RMRB_F32_EXP_MASK) == RMRB_F32_EXP_MASK)
            return fail(v, 116, S_CONST, at, MSG("constant: float word is NaN or infinite"));
    }
    return 0;
}

static int predicates(const V *v) {
    uint32_t i;
    TRY(rows(v, S_PRED));
    for (i = 0; i < v->count[S_PRED]; i++) {
        uint32_t at = row_at(v, S_PRED, i), arity = rd8(v, at + offsetof(rmrb_predicates, arity));
        uint32_t flags = rd8(v, at + offsetof(rmrb_predicates, flags));
        uint32_t iface = rd16(v, at + offsetof(rmrb_predicates, interface));
        int has_iface = (flags & RMRB_PRED_INTERFACE) != 0;
        if (arity < 1 || arity > RMRB_MAX_ARITY)
            return fail(v, 104, S_PRED, at, MSG("predicate arity out of range"));
        TRY(types(v, rd32(v, at + offsetof(rmrb_predicates, types)), arity, S_PRED, at));
        if (pred_type(v, i, 0) != RMRB_TYPE_ROBOT)
            return fail(v, 106, S_PRED, at, MSG("predicate: first argument is not a robot"));
        if (has_iface != (iface != RMRB_NONE16) || (has_iface && iface >= v->count[S_STR]))
            return fail(v, 105, S_PRED, at, MSG("predicate: interface name invalid"));
        if ((flags & RMRB_PRED_ACTION) && (flags & RMRB_PRED_PERSISTENT))
            return fail(v, 104, S_PRED, at, MSG("predicate: an action cannot be persistent"));
    }
    return 0;
}

static int actions(const V *v) {
    uint32_t nens = v->count[S_ENS], nact = 0, p, k, next_ensure = 0, want = 0;
    TRY(rows(v, S_ENS));
    TRY(rows(v, S_ACT));
    for (p = 0; p < v->count[S_PRED]; p++) nact += (uint32_t)pred_is_action(v, p);
    if (v->count[S_ACT] != nact)
        return fail(v, 105, S_ACT, v->off[S_ACT], MSG("ACTIONS rows do not match the action predicates"));
    for (k = 0; k < nact; k++, want++) {
        uint32_t at = row_at(v, S_ACT, k), pred = rd16(v, at + offsetof(rmrb_actions, pred)), e;
        uint32_t n = rd16(v, at + offsetof(rmrb_actions, nensures)), first = rd32(v, at + offsetof(rmrb_actions, first_ensure));
        while (!pred_is_action(v, want)) want++;
        if (pred != want)
            return fail(v, 105, S_ACT, at, MSG("ACTIONS row for the wrong predicate"));
        if (first != next_ensure || !fits(first, n, nens))
            return fail(v, 105, S_ACT, at, MSG("ENSURES rows out of order or range"));
        for (e = first; e < first + n; e++) {
            uint32_t eat = row_at(v, S_ENS, e), fact = rd16(v, eat + offsetof(rmrb_ensures, fact)), base, j, arity;
            TRY(pred_at(v, fact, S_ENS, eat, 0));
            arity = pred_arity(v, fact);
            TRY(array(v, S_DATA, 2, rd32(v, eat + offsetof(rmrb_ensures, args)), arity, S_ENS, eat, &base));
            for (j = 0; j < arity; j++) {
                uint32_t src = rd16(v, base + 2 * j), t = pred_type(v, fact, j);
                if (src & RMRB_ENSURE_CONST) {
                    uint32_t c = src & ~RMRB_ENSURE_CONST;
                    if (c >= v->count[S_CONST] || const_type(v, c) != t)
                        return fail(v, 106, S_ENS, eat, MSG("ensures argument: constant of the wrong type or range"));
                } else if (src >= pred_arity(v, pred) || pred_type(v, pred, src) != t) {
                    return fail(v, 106, S_ENS, eat, MSG("ensures argument: action parameter of the wrong type or range"));
                }
            }
        }
        next_ensure = first + n;
    }
    if (next_ensure != nens)
        return fail(v, 105, S_ENS, v->off[S_ENS], MSG("ENSURES rows not owned by any action"));
    return 0;
}

/* decode.ground: GOALS and FACTS rows (one layout) */
typedef char facts_like_goals[(sizeof(rmrb_facts) == sizeof(rmrb_goals) && offsetof(rmrb_facts, owner) ==
                               offsetof(rmrb_goals, owner) && offsetof(rmrb_facts, args) == offsetof(rmrb_goals, args)) ? 1 : -1];
static int ground(const V *v, unsigned s) {
    uint32_t i;
    TRY(rows(v, s));
    for (i = 0; i < v->count[s]; i++) {
        uint32_t at = row_at(v, s, i), pred = rd16(v, at + offsetof(rmrb_goals, pred)), base, j, arity;
        uint32_t owner = rd16(v, at + offsetof(rmrb_goals, owner));   /* FACTS rows have the GOALS layout */
        TRY(pred_at(v, pred, s, at, 0));
        if (owner != RMRB_NONE16 && (owner >= v->count[S_CONST] || const_type(v, owner) != RMRB_TYPE_ROBOT))
            return fail(v, 105, s, at, MSG("owner is not a robot constant"));
        arity = pred_arity(v, pred);
        TRY(array(v, S_DATA, 2, rd32(v, at + offsetof(rmrb_goals, args)), arity - 1, s, at, &base));
        for (j = 0; j + 1 < arity; j++) {
            uint32_t k = rd16(v, base + 2 * j);
            if (k >= v->count[S_CONST] || const_type(v, k) != pred_type(v, pred, j + 1))
                return fail(v, 106, s, at, MSG("argument constant invalid for its type"));
        }
    }
    return 0;
}

/* _Reader.code: words [start, start + length) of CODE; *base gets the file offset */
static int code_range(const V *v, uint32_t start, uint32_t length, unsigned section, uint32_t at, uint32_t *base) {
    if (!fits(start, length, v->count[S_CODE]))
        return fail(v, 105, section, at, MSG("code range leaves CODE"));
    *base = v->off[S_CODE] + 4 * start;
    return 0;
}

static int rules(const V *v) {
    uint32_t i;
    TRY(rows(v, S_RULES));
    for (i = 0; i < v->count[S_RULES]; i++) {
        uint32_t at = row_at(v, S_RULES, i);
        uint32_t flags = rd8(v, at + offsetof(rmrb_rules, flags)), home = rd8(v, at + offsetof(rmrb_rules, home));
        uint32_t nregs = rd8(v, at + offsetof(rmrb_rules, nregs)), ngoals = rd16(v, at + offsetof(rmrb_rules, ngoals));
        uint32_t blen = rd32(v, at + offsetof(rmrb_rules, body_len)), hlen = rd32(v, at + offsetof(rmrb_rules, head_len));
        uint32_t toff = rd32(v, at + offsetof(rmrb_rules, reg_types)), goals, g, bbase, hbase, index;
        int has_home = (flags & RMRB_RULE_HOME) != 0, matches = 0;
        Parser p;
        Checker c;
        TRY(types(v, toff, nregs, S_RULES, at));
        TRY(array(v, S_DATA, 2, rd32(v, at + offsetof(rmrb_rules, goals)), ngoals, S_RULES, at, &goals));
        for (g = 0; g < ngoals; g++) {
            uint32_t id = rd16(v, goals + 2 * g);
            if (id >= v->count[S_GOALS] || (g > 0 && id <= rd16(v, goals + 2 * g - 2)))
                return fail(v, 105, S_RULES, at, MSG("goal ids invalid or unsorted"));
        }
        if (has_home != (home != RMRB_NONE8))
            return fail(v, 105, S_RULES, at, MSG("home register inconsistent with the flags"));
        TRY(code_range(v, rd32(v, at + offsetof(rmrb_rules, body)), blen, S_RULES, at, &bbase));
        TRY(code_range(v, rd32(v, at + offsetof(rmrb_rules, head)), hlen, S_RULES, at, &hbase));
        p.v = v; p.base = bbase; p.n = blen; p.i = 0;
        TRY(p_body(&p, 0));
        p.base = hbase; p.n = hlen; p.i = 0;
        TRY(p_head(&p, 0, 0));
        c.v = v;
        c.reg_types = nregs ? v->off[S_DATA] + toff : 0;
        c.nregs = nregs;
        c.linear = (flags & RMRB_RULE_LINEAR) != 0;
        memset(c.bound, 0, sizeof c.bound);
        c.base = bbase; c.n = blen; index = 0;
        TRY(c_body(&c, &index, 0, 1, &matches));
        if (!matches)
            return fail(v, 107, S_CODE, bbase, MSG("a rule body needs a MATCH"));
        if (has_home && (home >= nregs || rd8(v, c.reg_types + home) != RMRB_TYPE_ROBOT || !is_bound(&c, home)))
            return fail(v, 105, S_RULES, at, MSG("home register is not a bound robot"));
        c.base = hbase; c.n = hlen; index = 0;
        TRY(c_head(&c, &index, 0, 1));
    }
    return 0;
}

static int assertions(const V *v) {
    uint32_t i;
    TRY(rows(v, S_ASSERT));
    for (i = 0; i < v->count[S_ASSERT]; i++) {
        uint32_t at = row_at(v, S_ASSERT, i);
        uint32_t flags = rd8(v, at + offsetof(rmrb_assertions, flags));
        uint32_t dreg = rd8(v, at + offsetof(rmrb_assertions, deadline_reg)), nregs = rd8(v, at + offsetof(rmrb_assertions, nregs));
        uint32_t dms = rd32(v, at + offsetof(rmrb_assertions, deadline_ms));
        uint32_t toff = rd32(v, at + offsetof(rmrb_assertions, reg_types));
        uint32_t base[3], len[3], k, index;
        uint8_t start_bound[32];
        Parser p;
        Checker c;
        TRY(types(v, toff, nregs, S_ASSERT, at));
        for (k = 0; k < 3; k++) {
            uint32_t field = offsetof(rmrb_assertions, start) + 8 * k;
            len[k] = rd32(v, at + field + 4);
            TRY(code_range(v, rd32(v, at + field), len[k], S_ASSERT, at, &base[k]));
        }
        p.v = v;
        for (k = 0; k < 2; k++) {
            p.base = base[k]; p.n = len[k]; p.i = 0;
            TRY(p_match(&p));
            if (p.i < p.n)
                return p_fail(&p, 107, k ? MSG("finish must be exactly one MATCH") : MSG("start must be exactly one MATCH"));
        }
        p.base = base[2]; p.n = len[2]; p.i = 0;
        TRY(p_head(&p, 0, RMRB_MAX_COMP_DEPTH));
        c.v = v;
        c.reg_types = nregs ? v->off[S_DATA] + toff : 0;
        c.nregs = nregs;
        c.linear = 0;
        memset(c.bound, 0, sizeof c.bound);
        c.base = base[0]; c.n = len[0];
        TRY(c_match(&c, 0, 0));
        memcpy(start_bound, c.bound, sizeof start_bound);
        if (flags & RMRB_ASSERT_DEADLINE_REG) {
            uint32_t t = dreg < nregs ? rd8(v, c.reg_types + dreg) : RMRB_STACK_NONE;
            if (!is_bound(&c, dreg) || (t != RMRB_TYPE_INT && t != RMRB_TYPE_FLOAT) || dms)
                return fail(v, 105, S_ASSERT, at, MSG("deadline register invalid"));
        } else if (dreg != RMRB_NONE8 || dms == 0) {
            return fail(v, 105, S_ASSERT, at, MSG("constant deadline invalid"));
        }
        c.base = base[1]; c.n = len[1];
        TRY(c_match(&c, 0, 0));
        memcpy(c.bound, start_bound, sizeof start_bound);
        c.base = base[2]; c.n = len[2]; index = 0;
        TRY(c_head(&c, &index, 0, 0));
    }
    return 0;
}

/* ---------------------------------------------------------------- debug sections (decode._debug) */

static int dstring(const V *v, uint32_t k, unsigned s, uint32_t at) {
    if (k >= v->count[S_DSTR])
        return fail(v, 109, s, at, MSG("debug string out of range"));
    return 0;
}

static int counted(const V *v, unsigned s, uint32_t want) {
    TRY(rows(v, s));
    if (v->count[s] != want)
        return fail(v, 109, s, v->off[s], MSG("debug section has the wrong number of rows"));
    return 0;
}

static int span(const V *v, uint32_t file, unsigned s, uint32_t at) {
    if (file >= v->count[S_DFILES])
        return fail(v, 109, s, at, MSG("debug file out of range"));
    return 0;
}

static int debug_items(const V *v, unsigned s, unsigned owners) {
    uint32_t i, j;
    TRY(counted(v, s, v->count[owners]));
    for (i = 0; i < v->count[s]; i++) {
        uint32_t at = row_at(v, s, i), base;
        uint32_t nregs = rd8(v, row_at(v, owners, i) + (owners == S_RULES ? offsetof(rmrb_rules, nregs)
                                                                           : offsetof(rmrb_assertions, nregs)));
        TRY(array(v, S_DDATA, 4, rd32(v, at + offsetof(rmrb_debug_rules, var_names)), nregs, s, at, &base));
        TRY(dstring(v, rd32(v, at + offsetof(rmrb_debug_rules, name)), s, at));
        TRY(span(v, rd32(v, at + offsetof(rmrb_debug_rules, file)), s, at));
        TRY(dstring(v, rd32(v, at + offsetof(rmrb_debug_rules, text)), s, at));
        for (j = 0; j < nregs; j++)
            TRY(dstring(v, rd32(v, base + 4 * j), s, at));
    }
    return 0;
}

static int debug(const V *v) {
    uint32_t i;
    unsigned k;
    TRY(rows(v, S_DSTR));
    for (i = 0; i < v->count[S_DSTR]; i++) {
        uint32_t at = row_at(v, S_DSTR, i);
        TRY(text(v, S_DDATA, rd32(v, at + offsetof(rmrb_debug_strings, offset)),
                 rd32(v, at + offsetof(rmrb_debug_strings, length)), S_DSTR, at));
    }
    TRY(rows(v, S_DFILES));
    for (i = 0; i < v->count[S_DFILES]; i++)
        TRY(dstring(v, rd32(v, row_at(v, S_DFILES, i) + offsetof(rmrb_debug_files, name)), S_DFILES,
                    row_at(v, S_DFILES, i)));
    TRY(counted(v, S_DPRED, v->count[S_PRED]));
    for (i = 0; i < v->count[S_DPRED]; i++)
        TRY(dstring(v, rd32(v, row_at(v, S_DPRED, i) + offsetof(rmrb_debug_predicates, name)), S_DPRED,
                    row_at(v, S_DPRED, i)));
    TRY(debug_items(v, S_DRULES, S_RULES));
    TRY(debug_items(v, S_DASSERT, S_ASSERT));
    for (k = 0; k < 2; k++) {
        unsigned s = k ? S_DFACTS : S_DGOALS;
        TRY(counted(v, s, v->count[k ? S_FACTS : S_GOALS]));
        for (i = 0; i < v->count[s]; i++)
            TRY(span(v, rd32(v, row_at(v, s, i) + offsetof(rmrb_debug_goals, file)), s, row_at(v, s, i)));
    }
    return 0;
}

/* ---------------------------------------------------------------- entry point (decode) */

int rmr_verify(const uint8_t *buf, uint32_t len, rmr_verify_error *err) {
    V v;
    uint32_t flags = 0;
    memset(&v, 0, sizeof v);
    v.buf = buf;
    v.len = buf ? len : 0;
    v.err = err;
    if (err) {
        err->offset = 0;
        err->section = "";
        err->message = "";
    }
    TRY(header(&v, &flags));
    TRY(strings(&v));
    TRY(constants(&v));
    TRY(predicates(&v));
    TRY(actions(&v));
    TRY(ground(&v, S_GOALS));
    TRY(ground(&v, S_FACTS));
    TRY(rules(&v));
    TRY(assertions(&v));
    if (flags & RMRB_FLAG_DEBUG)
        TRY(debug(&v));
    return 0;
}
