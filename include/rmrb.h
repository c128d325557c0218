/* rmrb.h: the RMR node bytecode (.rmrb) format, for a C VM reading it in place.
 * GENERATED from rmr/codegen/format.py by `python -m rmr.codegen.cheader --write`; do not edit.
 * Little-endian; every table row is naturally aligned; offsets, never pointers.
 * Instruction word: bits 0-7 opcode, 8-15 operand A (u8), 16-31 operand B (u16). */
#ifndef RMRB_H
#define RMRB_H

#include <stdint.h>

#define RMRB_MAGIC 0x42524D52u /* "RMRB" */
#define RMRB_VERSION 2u
#define RMRB_FLAG_DEBUG 0x0001u
#define RMRB_HEADER_SIZE 248u
#define RMRB_CRC_OFFSET 16u
#define RMRB_SECTION_COUNT 19u
#define RMRB_NONE8 0xFFu
#define RMRB_NONE16 0xFFFFu
#define RMRB_MAX_STACK 48u
#define RMRB_MAX_REGS 255u
#define RMRB_MAX_ARITY 32u
#define RMRB_MAX_COMP_DEPTH 8u
#define RMRB_F32_EXP_MASK 0x7F800000u

/* value types */
#define RMRB_TYPE_ROBOT 0u
#define RMRB_TYPE_INT 1u
#define RMRB_TYPE_FLOAT 2u
#define RMRB_TYPE_BOOL 3u
#define RMRB_TYPE_ATOM 4u
#define RMRB_TYPE_AREA 5u
#define RMRB_TYPE_STRING 6u
#define RMRB_TYPE_COUNT 7u
#define RMRB_TYPE_NAMED_MASK 0x71u /* bit per type whose words are string ids */

/* flags */
#define RMRB_ASSERT_DEADLINE_REG 0x01u
#define RMRB_ENSURE_CONST 0x8000u
#define RMRB_MATCH_CONSUME 0x01u
#define RMRB_PRED_ACTION 0x02u
#define RMRB_PRED_GENERATED 0x04u
#define RMRB_PRED_INTERFACE 0x08u
#define RMRB_PRED_PERSISTENT 0x01u
#define RMRB_RULE_GENERATED 0x02u
#define RMRB_RULE_HOME 0x04u
#define RMRB_RULE_LINEAR 0x01u

/* sections: index into rmrb_header.sections */
#define RMRB_SECTION_PREDICATES 0u /* one row per fact or action predicate; the row index is its id */
#define RMRB_SECTION_RULES 1u /* one row per node-level rule, in rule id order */
#define RMRB_SECTION_CONSTANTS 2u /* typed 32-bit values referenced by patterns and code */
#define RMRB_SECTION_STRINGS 3u /* interned names of robots, areas, atoms, string values and interface names */
#define RMRB_SECTION_ACTIONS 4u /* one row per action predicate, by predicate id */
#define RMRB_SECTION_ENSURES 5u /* facts an action's completion inserts, grouped by action */
#define RMRB_SECTION_GOALS 6u /* goal facts `?p(...)`; the row index is the goal id */
#define RMRB_SECTION_ASSERTIONS 7u /* time assertions `assert(Start, Finish, Deadline, Violation)` */
#define RMRB_SECTION_FACTS 8u /* initial facts inserted when the VM starts */
#define RMRB_SECTION_CODE 9u /* 32-bit instruction words (see the opcode table) */
#define RMRB_SECTION_DATA 10u /* arrays referenced by byte offset from the tables */
#define RMRB_SECTION_DEBUG_FILES 11u /* source files named by spans */
#define RMRB_SECTION_DEBUG_PREDICATES 12u /* one row per predicate */
#define RMRB_SECTION_DEBUG_RULES 13u /* one row per rule */
#define RMRB_SECTION_DEBUG_ASSERTIONS 14u /* one row per assertion */
#define RMRB_SECTION_DEBUG_GOALS 15u /* one span per goal */
#define RMRB_SECTION_DEBUG_FACTS 16u /* one span per initial fact */
#define RMRB_SECTION_DEBUG_STRINGS 17u /* strings used only by the debug sections */
#define RMRB_SECTION_DEBUG_DATA 18u /* arrays referenced from the debug tables */
#define RMRB_SECTION_NAMES "PREDICATES", "RULES", "CONSTANTS", "STRINGS", "ACTIONS", "ENSURES", "GOALS", "ASSERTIONS", "FACTS", "CODE", "DATA", "DEBUG_FILES", "DEBUG_PREDICATES", "DEBUG_RULES", "DEBUG_ASSERTIONS", "DEBUG_GOALS", "DEBUG_FACTS", "DEBUG_STRINGS", "DEBUG_DATA"

/* opcodes */
#define RMRB_OP_MATCH 0x01u /* match a local fact of pred (A&1: consume it); arity pattern words follow [A:flags B:pred] */
#define RMRB_OP_P_BIND 0x02u /* argument: bind unbound register A to it [A:reg] */
#define RMRB_OP_P_EQ 0x03u /* argument: must equal bound register A [A:reg] */
#define RMRB_OP_P_CONST 0x04u /* argument: must equal constant B [B:const] */
#define RMRB_OP_P_ANY 0x05u /* argument: anything */
#define RMRB_OP_TEST 0x06u /* end of a guard: the match fails unless the bool is true */
#define RMRB_OP_STORE 0x07u /* end of a guard: pop into unbound register A [A:reg] */
#define RMRB_OP_PUSH_VAR 0x10u /* push bound register A [A:reg] */
#define RMRB_OP_PUSH_CONST 0x11u /* push constant B [B:const] */
#define RMRB_OP_ADD_I 0x12u /* int add (overflow is a runtime error) */
#define RMRB_OP_SUB_I 0x13u /* int subtract (overflow is a runtime error) */
#define RMRB_OP_MUL_I 0x14u /* int multiply (overflow is a runtime error) */
#define RMRB_OP_DIV_I 0x15u /* int divide, truncating (by zero is a runtime error) */
#define RMRB_OP_MOD_I 0x16u /* int remainder, sign of the dividend (by zero: error) */
#define RMRB_OP_NEG_I 0x17u /* int negate (of -2^31 is a runtime error) */
#define RMRB_OP_ADD_F 0x18u /* binary32 add */
#define RMRB_OP_SUB_F 0x19u /* binary32 subtract */
#define RMRB_OP_MUL_F 0x1Au /* binary32 multiply */
#define RMRB_OP_DIV_F 0x1Bu /* binary32 divide */
#define RMRB_OP_MOD_F 0x1Cu /* binary32 remainder (fmodf) */
#define RMRB_OP_NEG_F 0x1Du /* binary32 negate */
#define RMRB_OP_EQ 0x20u /* equal words (same non-float type) */
#define RMRB_OP_NE 0x21u /* different words (same non-float type) */
#define RMRB_OP_LT_I 0x22u /* int less than */
#define RMRB_OP_LE_I 0x23u /* int less or equal */
#define RMRB_OP_GT_I 0x24u /* int greater than */
#define RMRB_OP_GE_I 0x25u /* int greater or equal */
#define RMRB_OP_EQ_F 0x26u /* binary32 equal (IEEE) */
#define RMRB_OP_NE_F 0x27u /* binary32 not equal (IEEE) */
#define RMRB_OP_LT_F 0x28u /* binary32 less than */
#define RMRB_OP_LE_F 0x29u /* binary32 less or equal */
#define RMRB_OP_GT_F 0x2Au /* binary32 greater than */
#define RMRB_OP_GE_F 0x2Bu /* binary32 greater or equal */
#define RMRB_OP_AND 0x2Cu /* bool and */
#define RMRB_OP_OR 0x2Du /* bool or */
#define RMRB_OP_NOT 0x2Eu /* bool not */
#define RMRB_OP_FACT 0x30u /* pop arity(B) values; insert the fact at this robot [B:pred] */
#define RMRB_OP_SEND 0x31u /* pop arity(B) values; send the fact (or action) to the robot in argument 0 [B:pred] */
#define RMRB_OP_ACTION 0x32u /* pop arity(B) values; hand the action to the host [B:pred] */
#define RMRB_OP_COMP 0x38u /* begin a comprehension: its body (patterns, guards) follows */
#define RMRB_OP_COMP_DO 0x39u /* end of the comprehension body; its head follows */
#define RMRB_OP_COMP_END 0x3Au /* end of the comprehension: run its head per body match */

#define RMRB_INSTR_OP(w) ((uint8_t)((w) & 0xFFu))
#define RMRB_INSTR_A(w) ((uint8_t)(((w) >> 8) & 0xFFu))
#define RMRB_INSTR_B(w) ((uint16_t)(((w) >> 16) & 0xFFFFu))

typedef struct rmrb_section {
    uint32_t  offset;          /* byte offset of the section, 4-aligned */
    uint32_t  count;           /* number of rows (CODE: words, DATA: bytes) */
    uint32_t  size;            /* size in bytes, a multiple of 4 */
} rmrb_section;
typedef char rmrb_section_size_check[(sizeof(rmrb_section) == 12) ? 1 : -1];

typedef struct rmrb_header {
    uint32_t  magic;           /* the bytes `RMRB` */
    uint16_t  version;         /* format version */
    uint16_t  flags;           /* 1: debug sections present */
    uint16_t  header_size;     /* bytes up to the first section */
    uint16_t  section_count;   /* number of directory entries */
    uint32_t  file_size;       /* total file size in bytes */
    uint32_t  crc32;           /* CRC32 of the file with this field zero */
    rmrb_section sections[19];
} rmrb_header;
typedef char rmrb_header_size_check[(sizeof(rmrb_header) == 248) ? 1 : -1];

/* PREDICATES: one row per fact or action predicate; the row index is its id */
typedef struct rmrb_predicates {
    uint8_t   arity;           /* number of arguments, the owner robot first */
    uint8_t   flags;           /* 1 persistent, 2 action, 4 generated, 8 has interface name */
    uint16_t  interface;       /* string id of the name the host knows (0xFFFF: internal) */
    uint32_t  types;           /* DATA offset of arity u8 type codes */
} rmrb_predicates;
typedef char rmrb_predicates_size_check[(sizeof(rmrb_predicates) == 8) ? 1 : -1];

/* RULES: one row per node-level rule, in rule id order */
typedef struct rmrb_rules {
    uint8_t   flags;           /* 1 linear, 2 generated, 4 home is a register */
    uint8_t   home;            /* register holding the robot that runs the rule */
    uint8_t   nregs;           /* number of registers */
    uint8_t   _pad;            /* zero */
    uint16_t  source;          /* index of the user rule it comes from */
    uint16_t  ngoals;          /* number of goal ids at `goals` */
    uint32_t  body;            /* CODE word index of the body */
    uint32_t  body_len;        /* body length in words */
    uint32_t  head;            /* CODE word index of the head */
    uint32_t  head_len;        /* head length in words */
    uint32_t  goals;           /* DATA offset of ngoals u16 goal ids it can derive */
    uint32_t  reg_types;       /* DATA offset of nregs u8 type codes */
} rmrb_rules;
typedef char rmrb_rules_size_check[(sizeof(rmrb_rules) == 32) ? 1 : -1];

/* CONSTANTS: typed 32-bit values referenced by patterns and code */
typedef struct rmrb_constants {
    uint8_t   type;            /* type code */
    uint8_t   _pad;            /* zero */
    uint16_t  _pad2;           /* zero */
    uint32_t  word;            /* the value: int32/binary32 bits, bool 0/1, or a string id */
} rmrb_constants;
typedef char rmrb_constants_size_check[(sizeof(rmrb_constants) == 8) ? 1 : -1];

/* STRINGS: interned names of robots, areas, atoms, string values and interface names */
typedef struct rmrb_strings {
    uint32_t  offset;          /* DATA offset of the UTF-8 bytes, NUL-terminated */
    uint32_t  length;          /* length in bytes, without the NUL */
} rmrb_strings;
typedef char rmrb_strings_size_check[(sizeof(rmrb_strings) == 8) ? 1 : -1];

/* ACTIONS: one row per action predicate, by predicate id */
typedef struct rmrb_actions {
    uint16_t  pred;            /* the action predicate */
    uint16_t  nensures;        /* number of ENSURES rows */
    uint32_t  first_ensure;    /* index of its first ENSURES row */
} rmrb_actions;
typedef char rmrb_actions_size_check[(sizeof(rmrb_actions) == 8) ? 1 : -1];

/* ENSURES: facts an action's completion inserts, grouped by action */
typedef struct rmrb_ensures {
    uint16_t  fact;            /* the fact predicate its completion inserts */
    uint16_t  _pad;            /* zero */
    uint32_t  args;            /* DATA offset of arity(fact) u16 argument sources: an action-parameter index, or ENSURE_CONST | constant id */
} rmrb_ensures;
typedef char rmrb_ensures_size_check[(sizeof(rmrb_ensures) == 8) ? 1 : -1];

/* GOALS: goal facts `?p(...)`; the row index is the goal id */
typedef struct rmrb_goals {
    uint16_t  pred;            /* the goal's predicate */
    uint16_t  owner;           /* constant id of the robot; 0xFFFF: every robot */
    uint32_t  args;            /* DATA offset of arity-1 u16 constant ids */
} rmrb_goals;
typedef char rmrb_goals_size_check[(sizeof(rmrb_goals) == 8) ? 1 : -1];

/* ASSERTIONS: time assertions `assert(Start, Finish, Deadline, Violation)` */
typedef struct rmrb_assertions {
    uint8_t   flags;           /* 1 deadline is a register (seconds) */
    uint8_t   deadline_reg;    /* register of the deadline, 0xFF when constant */
    uint8_t   nregs;           /* number of registers */
    uint8_t   _pad;            /* zero */
    uint32_t  deadline_ms;     /* deadline in milliseconds (when constant) */
    uint32_t  start;           /* CODE index: MATCH + patterns of the start fact */
    uint32_t  start_len;       /* words */
    uint32_t  finish;          /* CODE index: MATCH + patterns of the finish fact */
    uint32_t  finish_len;      /* words */
    uint32_t  violation;       /* CODE index: head code derived on violation */
    uint32_t  violation_len;   /* words */
    uint32_t  reg_types;       /* DATA offset of nregs u8 type codes */
} rmrb_assertions;
typedef char rmrb_assertions_size_check[(sizeof(rmrb_assertions) == 36) ? 1 : -1];

/* FACTS: initial facts inserted when the VM starts */
typedef struct rmrb_facts {
    uint16_t  pred;            /* the fact's predicate */
    uint16_t  owner;           /* constant id of the robot; 0xFFFF: every robot */
    uint32_t  args;            /* DATA offset of arity-1 u16 constant ids */
} rmrb_facts;
typedef char rmrb_facts_size_check[(sizeof(rmrb_facts) == 8) ? 1 : -1];

/* DEBUG_FILES: source files named by spans */
typedef struct rmrb_debug_files {
    uint32_t  name;            /* debug string id of the path */
} rmrb_debug_files;
typedef char rmrb_debug_files_size_check[(sizeof(rmrb_debug_files) == 4) ? 1 : -1];

/* DEBUG_PREDICATES: one row per predicate */
typedef struct rmrb_debug_predicates {
    uint32_t  name;            /* debug string id of the predicate's name */
} rmrb_debug_predicates;
typedef char rmrb_debug_predicates_size_check[(sizeof(rmrb_debug_predicates) == 4) ? 1 : -1];

/* DEBUG_RULES: one row per rule */
typedef struct rmrb_debug_rules {
    uint32_t  name;            /* display name */
    uint32_t  file;            /* index into DEBUG_FILES */
    uint32_t  line;            /* first line (from 1) */
    uint16_t  col;             /* first column (from 1) */
    uint16_t  end_col;         /* column after the last character */
    uint32_t  end_line;        /* last line */
    uint32_t  text;            /* source text of the statement */
    uint32_t  var_names;       /* DEBUG_DATA offset of nregs u32 debug-string ids */
} rmrb_debug_rules;
typedef char rmrb_debug_rules_size_check[(sizeof(rmrb_debug_rules) == 28) ? 1 : -1];

/* DEBUG_ASSERTIONS: one row per assertion */
typedef rmrb_debug_rules rmrb_debug_assertions;

/* DEBUG_GOALS: one span per goal */
typedef struct rmrb_debug_goals {
    uint32_t  file;            /* index into DEBUG_FILES */
    uint32_t  line;            /* first line (from 1) */
    uint16_t  col;             /* first column (from 1) */
    uint16_t  end_col;         /* column after the last character */
    uint32_t  end_line;        /* last line */
} rmrb_debug_goals;
typedef char rmrb_debug_goals_size_check[(sizeof(rmrb_debug_goals) == 16) ? 1 : -1];

/* DEBUG_FACTS: one span per initial fact */
typedef rmrb_debug_goals rmrb_debug_facts;

/* DEBUG_STRINGS: strings used only by the debug sections */
typedef struct rmrb_debug_strings {
    uint32_t  offset;          /* DEBUG_DATA offset of the UTF-8 bytes, NUL-terminated */
    uint32_t  length;          /* length in bytes, without the NUL */
} rmrb_debug_strings;
typedef char rmrb_debug_strings_size_check[(sizeof(rmrb_debug_strings) == 8) ? 1 : -1];

/* Tables for the C verifier and VM. A translation unit defining RMRB_DEFINE_TABLES
 * before including this header defines them (verify.c does); RMRB_ROM places them in
 * program memory where data memory is separate (AVR). */
#if defined(__AVR__) && defined(__FLASH) && !defined(__cplusplus)
#define RMRB_ROM __flash
#else
#define RMRB_ROM
#endif

#define RMRB_GROUP_PATTERN 1u
#define RMRB_GROUP_GUARD 2u
#define RMRB_GROUP_EXPR 3u
#define RMRB_GROUP_HEAD 4u
#define RMRB_GROUP_COMP 5u
#define RMRB_OPERAND_A 0x01u
#define RMRB_OPERAND_B 0x02u
#define RMRB_STACK_SAME 0xF0u   /* two values of one non-float type */
#define RMRB_STACK_ARITY 0xF1u  /* the argument types of predicate B */
#define RMRB_STACK_REG 0xF2u    /* the type of register A */
#define RMRB_STACK_CONST 0xF3u  /* the type of constant B */
#define RMRB_STACK_NONE 0xFFu
#define RMRB_OPINFO_SIZE 59u /* opcode numbers below this index rmrb_opinfo */

typedef struct rmrb_opinfo {
    uint8_t   group;           /* RMRB_GROUP_*; 0: not an opcode */
    uint8_t   operands;        /* RMRB_OPERAND_* bits of the fields it uses; the others are zero */
    uint8_t   nin;             /* values it pops (expressions) */
    uint8_t   in;              /* type of each popped value (RMRB_TYPE_* or RMRB_STACK_*) */
    uint8_t   out;             /* type it pushes (RMRB_TYPE_*, RMRB_STACK_*) */
} rmrb_opinfo;

typedef struct rmrb_section_info {
    uint8_t   row_size;        /* bytes per row (CODE: 4, DATA: 1) */
    uint8_t   debug;           /* 1: present only with RMRB_FLAG_DEBUG */
    uint8_t   first_check;     /* index of its first rmrb_field_check */
    uint8_t   nchecks;         /* reserved (must be zero) and flag fields of each row */
} rmrb_section_info;

typedef struct rmrb_field_check {
    uint8_t   offset;          /* byte offset in the row */
    uint8_t   size;            /* 1, 2 or 4 */
    uint8_t   allowed;         /* bits that may be set: 0 for reserved fields */
} rmrb_field_check;

#define RMRB_FIELD_CHECKS 8u

extern const RMRB_ROM rmrb_opinfo rmrb_opinfo_table[RMRB_OPINFO_SIZE];
extern const RMRB_ROM rmrb_section_info rmrb_section_table[RMRB_SECTION_COUNT];
extern const RMRB_ROM rmrb_field_check rmrb_field_checks[RMRB_FIELD_CHECKS];

#ifdef RMRB_DEFINE_TABLES
const RMRB_ROM rmrb_opinfo rmrb_opinfo_table[RMRB_OPINFO_SIZE] = {
    {0, 0, 0, 0, 0},
    {RMRB_GROUP_PATTERN, RMRB_OPERAND_A | RMRB_OPERAND_B, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x01 MATCH */
    {RMRB_GROUP_PATTERN, RMRB_OPERAND_A, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x02 P_BIND */
    {RMRB_GROUP_PATTERN, RMRB_OPERAND_A, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x03 P_EQ */
    {RMRB_GROUP_PATTERN, RMRB_OPERAND_B, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x04 P_CONST */
    {RMRB_GROUP_PATTERN, 0, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x05 P_ANY */
    {RMRB_GROUP_GUARD, 0, 1, RMRB_TYPE_BOOL, RMRB_STACK_NONE}, /* 0x06 TEST */
    {RMRB_GROUP_GUARD, RMRB_OPERAND_A, 1, RMRB_STACK_SAME, RMRB_STACK_NONE}, /* 0x07 STORE */
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {RMRB_GROUP_EXPR, RMRB_OPERAND_A, 0, RMRB_STACK_NONE, RMRB_STACK_REG}, /* 0x10 PUSH_VAR */
    {RMRB_GROUP_EXPR, RMRB_OPERAND_B, 0, RMRB_STACK_NONE, RMRB_STACK_CONST}, /* 0x11 PUSH_CONST */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x12 ADD_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x13 SUB_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x14 MUL_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x15 DIV_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x16 MOD_I */
    {RMRB_GROUP_EXPR, 0, 1, RMRB_TYPE_INT, RMRB_TYPE_INT}, /* 0x17 NEG_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x18 ADD_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x19 SUB_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x1A MUL_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x1B DIV_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x1C MOD_F */
    {RMRB_GROUP_EXPR, 0, 1, RMRB_TYPE_FLOAT, RMRB_TYPE_FLOAT}, /* 0x1D NEG_F */
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {RMRB_GROUP_EXPR, 0, 2, RMRB_STACK_SAME, RMRB_TYPE_BOOL}, /* 0x20 EQ */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_STACK_SAME, RMRB_TYPE_BOOL}, /* 0x21 NE */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_BOOL}, /* 0x22 LT_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_BOOL}, /* 0x23 LE_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_BOOL}, /* 0x24 GT_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_INT, RMRB_TYPE_BOOL}, /* 0x25 GE_I */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x26 EQ_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x27 NE_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x28 LT_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x29 LE_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x2A GT_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_FLOAT, RMRB_TYPE_BOOL}, /* 0x2B GE_F */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_BOOL, RMRB_TYPE_BOOL}, /* 0x2C AND */
    {RMRB_GROUP_EXPR, 0, 2, RMRB_TYPE_BOOL, RMRB_TYPE_BOOL}, /* 0x2D OR */
    {RMRB_GROUP_EXPR, 0, 1, RMRB_TYPE_BOOL, RMRB_TYPE_BOOL}, /* 0x2E NOT */
    {0, 0, 0, 0, 0},
    {RMRB_GROUP_HEAD, RMRB_OPERAND_B, 0, RMRB_STACK_ARITY, RMRB_STACK_NONE}, /* 0x30 FACT */
    {RMRB_GROUP_HEAD, RMRB_OPERAND_B, 0, RMRB_STACK_ARITY, RMRB_STACK_NONE}, /* 0x31 SEND */
    {RMRB_GROUP_HEAD, RMRB_OPERAND_B, 0, RMRB_STACK_ARITY, RMRB_STACK_NONE}, /* 0x32 ACTION */
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {0, 0, 0, 0, 0},
    {RMRB_GROUP_COMP, 0, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x38 COMP */
    {RMRB_GROUP_COMP, 0, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x39 COMP_DO */
    {RMRB_GROUP_COMP, 0, 0, RMRB_STACK_NONE, RMRB_STACK_NONE}, /* 0x3A COMP_END */
};
const RMRB_ROM rmrb_section_info rmrb_section_table[RMRB_SECTION_COUNT] = {
    {8, 0, 0, 1}, /* PREDICATES */
    {32, 0, 1, 2}, /* RULES */
    {8, 0, 3, 2}, /* CONSTANTS */
    {8, 0, 5, 0}, /* STRINGS */
    {8, 0, 5, 0}, /* ACTIONS */
    {8, 0, 5, 1}, /* ENSURES */
    {8, 0, 6, 0}, /* GOALS */
    {36, 0, 6, 2}, /* ASSERTIONS */
    {8, 0, 8, 0}, /* FACTS */
    {4, 0, 8, 0}, /* CODE */
    {1, 0, 8, 0}, /* DATA */
    {4, 1, 8, 0}, /* DEBUG_FILES */
    {4, 1, 8, 0}, /* DEBUG_PREDICATES */
    {28, 1, 8, 0}, /* DEBUG_RULES */
    {28, 1, 8, 0}, /* DEBUG_ASSERTIONS */
    {16, 1, 8, 0}, /* DEBUG_GOALS */
    {16, 1, 8, 0}, /* DEBUG_FACTS */
    {8, 1, 8, 0}, /* DEBUG_STRINGS */
    {1, 1, 8, 0}, /* DEBUG_DATA */
};
const RMRB_ROM rmrb_field_check rmrb_field_checks[RMRB_FIELD_CHECKS] = {
    {1, 1, 0x0Fu}, /* PREDICATES.flags */
    {0, 1, 0x07u}, /* RULES.flags */
    {3, 1, 0x00u}, /* RULES._pad */
    {1, 1, 0x00u}, /* CONSTANTS._pad */
    {2, 2, 0x00u}, /* CONSTANTS._pad2 */
    {2, 2, 0x00u}, /* ENSURES._pad */
    {0, 1, 0x01u}, /* ASSERTIONS.flags */
    {3, 1, 0x00u}, /* ASSERTIONS._pad */
};
#endif /* RMRB_DEFINE_TABLES */

#endif /* RMRB_H */
