/* rmrb.h: the RMR node bytecode (.rmrb) format, for a C VM reading it in place.
 * GENERATED from rmr/codegen/format.py by `python -m rmr.codegen.cheader`; do not edit.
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

/* value types */
#define RMRB_TYPE_ROBOT 0u
#define RMRB_TYPE_INT 1u
#define RMRB_TYPE_FLOAT 2u
#define RMRB_TYPE_BOOL 3u
#define RMRB_TYPE_ATOM 4u
#define RMRB_TYPE_AREA 5u
#define RMRB_TYPE_STRING 6u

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

#endif /* RMRB_H */
