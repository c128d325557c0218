/* _cvm.c: the CPython extension rmr.vm._cvm, a thin layer over vm.h.
 *
 * Values cross as 32-bit words (rmr/vm/cengine.py converts them to and from
 * Python values and formats messages exactly as the reference VM does).
 * Each Machine owns its arena: one initial block and the blocks its `more`
 * hook hands out, freed with it. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <time.h>

#include "vm.h"

/* ------------------------------------------------------------ Program */

typedef struct {
    PyObject_HEAD
    PyObject *code;              /* bytes, kept alive: the VM reads it in place */
    void *mem;
    rmr_program *p;
    PyObject *symbols;           /* str -> word, shared with rmr/vm/cengine.py */
    PyObject *strings;           /* word -> str */
    PyObject *text;              /* rmr.vm.values.Text */
} ProgramObject;

#include "rmrb.h"

/* A Python value -> its word, by type (named values through the symbol table;
 * a name the table lacks gets the next word). */
static int to_word(ProgramObject *prog, uint8_t type, PyObject *v, rmr_word *out)
{
    switch (type) {
    case RMRB_TYPE_INT: {
        long long x = PyLong_AsLongLong(v);
        if (x == -1 && PyErr_Occurred()) return -1;
        *out = (rmr_word)(uint32_t)x;
        return 0;
    }
    case RMRB_TYPE_FLOAT: {
        double d = PyFloat_AsDouble(v);
        float f;
        if (d == -1.0 && PyErr_Occurred()) return -1;
        f = (float)d;
        memcpy(out, &f, 4);
        if (*out == 0x80000000u) *out = 0;
        return 0;
    }
    case RMRB_TYPE_BOOL: {
        int b = PyObject_IsTrue(v);
        if (b < 0) return -1;
        *out = (rmr_word)b;
        return 0;
    }
    default: {
        PyObject *w = PyDict_GetItemWithError(prog->symbols, v);
        if (w) { *out = (rmr_word)PyLong_AsUnsignedLong(w); return 0; }
        if (PyErr_Occurred()) return -1;
        if (!PyUnicode_Check(v)) { PyErr_SetString(PyExc_TypeError, "a name is a str"); return -1; }
        w = PyLong_FromSsize_t(PyList_GET_SIZE(prog->strings));
        if (!w || PyDict_SetItem(prog->symbols, v, w) || PyList_Append(prog->strings, v)) {
            Py_XDECREF(w);
            return -1;
        }
        *out = (rmr_word)PyLong_AsUnsignedLong(w);
        Py_DECREF(w);
        return 0;
    }
    }
}

static PyObject *from_word(ProgramObject *prog, uint8_t type, rmr_word w)
{
    switch (type) {
    case RMRB_TYPE_INT: return PyLong_FromLong((long)(int32_t)w);
    case RMRB_TYPE_FLOAT: { float f; memcpy(&f, &w, 4); return PyFloat_FromDouble((double)f); }
    case RMRB_TYPE_BOOL: return PyBool_FromLong(w != 0);
    default:
        if ((Py_ssize_t)w >= PyList_GET_SIZE(prog->strings)) {
            PyErr_SetString(PyExc_IndexError, "a word without a name");
            return NULL;
        }
        if (type == RMRB_TYPE_STRING)
            return PyObject_CallOneArg(prog->text, PyList_GET_ITEM(prog->strings, w));
        {
            PyObject *o = PyList_GET_ITEM(prog->strings, w);
            Py_INCREF(o);
            return o;
        }
    }
}

static PyObject *values_tuple(ProgramObject *prog, uint32_t pred, const rmr_word *w)
{
    uint32_t n = rmr_program_arity(prog->p, pred), i;
    const uint8_t *types = rmr_program_types(prog->p, pred);
    PyObject *t = PyTuple_New(n);
    if (!t) return NULL;
    for (i = 0; i < n; i++) {
        PyObject *v = from_word(prog, types[i], w[i]);
        if (!v) { Py_DECREF(t); return NULL; }
        PyTuple_SET_ITEM(t, i, v);
    }
    return t;
}

static int parse_values(ProgramObject *prog, uint32_t pred, PyObject *seq, rmr_word *out)
{
    uint32_t arity = rmr_program_arity(prog->p, pred);
    const uint8_t *types = rmr_program_types(prog->p, pred);
    Py_ssize_t n, i;
    PyObject *fast = PySequence_Fast(seq, "a fact's arguments: a sequence");
    if (!fast) return -1;
    n = PySequence_Fast_GET_SIZE(fast);
    if (n != (Py_ssize_t)arity) {
        Py_DECREF(fast);
        PyErr_Format(PyExc_ValueError, "expected %u arguments, got %zd", arity, n);
        return -1;
    }
    for (i = 0; i < n; i++)
        if (to_word(prog, types[i], PySequence_Fast_GET_ITEM(fast, i), &out[i])) {
            Py_DECREF(fast);
            return -1;
        }
    Py_DECREF(fast);
    return 0;
}

static void Program_dealloc(ProgramObject *self)
{
    Py_XDECREF(self->symbols);
    Py_XDECREF(self->strings);
    Py_XDECREF(self->text);
    Py_XDECREF(self->code);
    PyMem_Free(self->mem);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Program_init(ProgramObject *self, PyObject *args, PyObject *kw)
{
    PyObject *code, *symbols, *strings, *text;
    rmr_fault err;
    size_t n;
    int rc;
    (void)kw;
    if (!PyArg_ParseTuple(args, "SO!O!O", &code, &PyDict_Type, &symbols, &PyList_Type, &strings, &text))
        return -1;
    Py_INCREF(symbols);
    Py_XSETREF(self->symbols, symbols);
    Py_INCREF(strings);
    Py_XSETREF(self->strings, strings);
    Py_INCREF(text);
    Py_XSETREF(self->text, text);
    Py_INCREF(code);
    Py_XSETREF(self->code, code);
    n = rmr_program_size((const uint8_t *)PyBytes_AS_STRING(code), (uint32_t)PyBytes_GET_SIZE(code), &err);
    if (n == 0) {
        PyErr_Format(PyExc_ValueError, "E%d at byte %u: %s", err.code, err.offset,
                     err.message ? err.message : "");
        return -1;
    }
    self->mem = PyMem_Malloc(n);
    if (!self->mem) { PyErr_NoMemory(); return -1; }
    rc = rmr_program_load(&self->p, (const uint8_t *)PyBytes_AS_STRING(code),
                          (uint32_t)PyBytes_GET_SIZE(code), self->mem, n, &err);
    if (rc) {
        PyErr_Format(PyExc_ValueError, "E%d at byte %u: %s", err.code, err.offset,
                     err.message ? err.message : "");
        return -1;
    }
    return 0;
}

static PyTypeObject ProgramType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rmr.vm._cvm.Program",
    .tp_basicsize = sizeof(ProgramObject),
    .tp_dealloc = (destructor)Program_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A verified, planned .rmrb program (shared by VMs).",
    .tp_init = (initproc)Program_init,
    .tp_new = PyType_GenericNew,
};

/* ------------------------------------------------------------ Machine */

typedef struct block { struct block *next; } block;

typedef struct {
    PyObject_HEAD
    ProgramObject *program;
    PyObject *trace;             /* callable or NULL */
    void *arena;
    block *blocks;
    rmr_vm *vm;
    int trace_failed;
    size_t limit;                /* bytes the VM may take in all (0: no limit) */
    size_t taken;
} MachineObject;

static void *more(void *ctx, size_t size)
{
    MachineObject *self = ctx;
    block *b;
    if (self->limit && self->taken + size > self->limit) return NULL;
    b = PyMem_RawMalloc(sizeof(block) + 8 + size);
    if (!b) return NULL;
    self->taken += size;
    b->next = self->blocks;
    self->blocks = b;
    return (char *)b + ((sizeof(block) + 7) & ~(size_t)7);
}

static PyObject *words_tuple(const rmr_word *w, uint32_t n)
{
    PyObject *t = PyTuple_New(n);
    uint32_t i;
    if (!t) return NULL;
    for (i = 0; i < n; i++) PyTuple_SET_ITEM(t, i, PyLong_FromUnsignedLong(w[i]));
    return t;
}

static void on_event(void *ctx, const rmr_event *ev)
{
    MachineObject *self = ctx;
    PyObject *facts, *fact, *r;
    uint32_t i;
    if (self->trace_failed) return;
    facts = PyList_New(ev->nfacts);
    if (!facts) { self->trace_failed = 1; return; }
    for (i = 0; i < ev->nfacts; i++) {
        PyObject *one = Py_BuildValue("(iN)", ev->facts[i].pred,
                                      values_tuple(self->program, ev->facts[i].pred, ev->facts[i].args));
        PyList_SET_ITEM(facts, i, one);
    }
    fact = ev->fact.args ? values_tuple(self->program, ev->fact.pred, ev->fact.args)
                         : (Py_INCREF(Py_None), Py_None);
    r = PyObject_CallFunction(self->trace, "iIiNNL", ev->kind, ev->index, (int)ev->fact.pred, fact,
                              facts, (long long)ev->deadline);
    if (!r) self->trace_failed = 1;
    Py_XDECREF(r);
}

static void Machine_dealloc(MachineObject *self)
{
    while (self->blocks) { block *b = self->blocks; self->blocks = b->next; PyMem_RawFree(b); }
    PyMem_RawFree(self->arena);
    Py_XDECREF(self->program);
    Py_XDECREF(self->trace);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static int Machine_init(MachineObject *self, PyObject *args, PyObject *kw)
{
    static char *names[] = {"program", "robot", "seed", "capacity", "work_budget", "trace",
                            "memory_limit", NULL};
    ProgramObject *program;
    PyObject *robot;
    rmr_word robot_word;
    unsigned long long seed;
    unsigned long capacity, budget;
    PyObject *trace = Py_None;
    unsigned long long limit = 0;
    rmr_vm_config cfg;
    size_t size;
    if (!PyArg_ParseTupleAndKeywords(args, kw, "O!OKkk|OK", names, &ProgramType, &program, &robot,
                                     &seed, &capacity, &budget, &trace, &limit))
        return -1;
    Py_INCREF(program);
    Py_XSETREF(self->program, program);
    if (trace != Py_None) { Py_INCREF(trace); Py_XSETREF(self->trace, trace); }
    memset(&cfg, 0, sizeof cfg);
    if (to_word(program, RMRB_TYPE_ROBOT, robot, &robot_word)) return -1;
    cfg.robot = robot_word;
    cfg.seed = seed;
    cfg.capacity = (uint32_t)(capacity > 0xFFFFFFFFul ? 0xFFFFFFFFul : capacity);
    cfg.work_budget = (uint32_t)(budget > 0xFFFFFFFFul ? 0xFFFFFFFFul : budget);
    cfg.trace = self->trace ? on_event : NULL;
    cfg.trace_ctx = self;
    cfg.more = more;
    cfg.more_ctx = self;
    size = rmr_vm_size(program->p, 16);   /* more comes from `more` as the store grows */
    self->limit = (size_t)limit;
    if (self->limit && size > self->limit) size = self->limit;
    self->taken = size;
    self->arena = PyMem_RawMalloc(size);
    if (!self->arena) { PyErr_NoMemory(); return -1; }
    if (rmr_vm_init(&self->vm, program->p, self->arena, size, &cfg)) {
        PyErr_SetString(PyExc_MemoryError, "E231: the VM's arena is too small");
        return -1;
    }
    return 0;
}

static int check_pred(MachineObject *self, unsigned int pred)
{
    if (pred >= rmr_program_npreds(self->program->p)) {
        PyErr_Format(PyExc_KeyError, "no predicate %u", pred);
        return -1;
    }
    return 0;
}

#define AFTER(self) do { if ((self)->trace_failed) { (self)->trace_failed = 0; return NULL; } } while (0)

static PyObject *Machine_start(MachineObject *self, PyObject *args)
{
    long long now;
    int rc;
    if (!PyArg_ParseTuple(args, "L", &now)) return NULL;
    rc = rmr_vm_start(self->vm, now);
    AFTER(self);
    return PyLong_FromLong(rc);
}

static PyObject *Machine_insert(MachineObject *self, PyObject *args)
{
    unsigned int pred;
    PyObject *seq;
    rmr_word w[32];
    int rc;
    if (!PyArg_ParseTuple(args, "IO", &pred, &seq)) return NULL;
    if (check_pred(self, pred) || parse_values(self->program, pred, seq, w)) return NULL;
    rc = rmr_vm_insert_fact(self->vm, pred, w);
    AFTER(self);
    return PyLong_FromLong(rc);
}

static PyObject *Machine_retract(MachineObject *self, PyObject *args)
{
    unsigned int pred;
    PyObject *seq;
    rmr_word w[32];
    int rc, removed = 0;
    if (!PyArg_ParseTuple(args, "IO", &pred, &seq)) return NULL;
    if (check_pred(self, pred) || parse_values(self->program, pred, seq, w)) return NULL;
    rc = rmr_vm_retract_fact(self->vm, pred, w, &removed);
    AFTER(self);
    return Py_BuildValue("(ii)", rc, removed);
}

static PyObject *Machine_complete(MachineObject *self, PyObject *args)
{
    unsigned int pred;
    PyObject *seq;
    rmr_word w[32];
    int rc;
    if (!PyArg_ParseTuple(args, "IO", &pred, &seq)) return NULL;
    if (check_pred(self, pred) || parse_values(self->program, pred, seq, w)) return NULL;
    rc = rmr_vm_complete_action(self->vm, pred, w);
    AFTER(self);
    return PyLong_FromLong(rc);
}

static PyObject *Machine_run(MachineObject *self, PyObject *noargs)
{
    uint32_t fired = 0;
    int rc;
    (void)noargs;
    rc = rmr_vm_run(self->vm, &fired);
    AFTER(self);
    return Py_BuildValue("(iI)", rc, fired);
}

static PyObject *Machine_take_outputs(MachineObject *self, PyObject *noargs)
{
    uint32_t n = rmr_vm_output_count(self->vm), i;
    PyObject *list = PyList_New(n);
    (void)noargs;
    if (!list) return NULL;
    for (i = 0; i < n; i++) {
        rmr_output o = rmr_vm_output(self->vm, i);
        PyList_SET_ITEM(list, i, Py_BuildValue("(iiN)", o.kind, (int)o.fact.pred,
                                               values_tuple(self->program, o.fact.pred, o.fact.args)));
    }
    rmr_vm_clear_outputs(self->vm);
    return list;
}

static PyObject *Machine_next_deadline(MachineObject *self, PyObject *noargs)
{
    rmr_ms d;
    (void)noargs;
    if (rmr_vm_next_deadline(self->vm, &d)) return PyLong_FromLongLong(d);
    Py_RETURN_NONE;
}

static PyObject *Machine_fire_timers(MachineObject *self, PyObject *args)
{
    long long now;
    int rc;
    if (!PyArg_ParseTuple(args, "L", &now)) return NULL;
    rc = rmr_vm_fire_timers(self->vm, now);
    AFTER(self);
    return PyLong_FromLong(rc);
}

static PyObject *Machine_counts(MachineObject *self, PyObject *args)
{
    unsigned int a;
    uint32_t met, violated, armed;
    if (!PyArg_ParseTuple(args, "I", &a)) return NULL;
    rmr_vm_assertion_counts(self->vm, a, &met, &violated, &armed);
    return Py_BuildValue("(III)", met, violated, armed);
}

static PyObject *Machine_armed(MachineObject *self, PyObject *args)
{
    unsigned int a, nregs;
    uint32_t i, gen;
    const rmr_word *regs;
    const uint8_t *bound;
    rmr_ms deadline;
    PyObject *list;
    if (!PyArg_ParseTuple(args, "II", &a, &nregs)) return NULL;
    list = PyList_New(0);
    if (!list) return NULL;
    for (i = 0; rmr_vm_armed(self->vm, a, i, &regs, &bound, &gen, &deadline); i++) {
        PyObject *one = Py_BuildValue("(Ny#IL)", words_tuple(regs, nregs), (const char *)bound,
                                      (Py_ssize_t)32, gen, (long long)deadline);
        if (!one || PyList_Append(list, one)) { Py_XDECREF(one); Py_DECREF(list); return NULL; }
        Py_DECREF(one);
    }
    return list;
}

static PyObject *Machine_facts(MachineObject *self, PyObject *args)
{
    unsigned int pred;
    const void *cursor = NULL;
    rmr_fact_view v;
    uint32_t copies;
    PyObject *list;
    if (!PyArg_ParseTuple(args, "I", &pred)) return NULL;
    if (check_pred(self, pred)) return NULL;
    list = PyList_New(0);
    if (!list) return NULL;
    while (rmr_vm_next_fact(self->vm, pred, &cursor, &v, &copies)) {
        PyObject *one = Py_BuildValue("(NI)", values_tuple(self->program, pred, v.args), copies);
        if (!one || PyList_Append(list, one)) { Py_XDECREF(one); Py_DECREF(list); return NULL; }
        Py_DECREF(one);
    }
    return list;
}

static PyObject *Machine_count(MachineObject *self, PyObject *args)
{
    unsigned int pred;
    PyObject *seq;
    rmr_word w[32];
    if (!PyArg_ParseTuple(args, "IO", &pred, &seq)) return NULL;
    if (check_pred(self, pred) || parse_values(self->program, pred, seq, w)) return NULL;
    return PyLong_FromUnsignedLong(rmr_vm_count(self->vm, pred, w));
}

static PyObject *Machine_fault(MachineObject *self, PyObject *noargs)
{
    const rmr_fault *f = rmr_vm_fault(self->vm);
    (void)noargs;
    if (!f->code) Py_RETURN_NONE;
    return Py_BuildValue("(iiIiLLiN)", f->code, f->where, f->index, f->detail, (long long)f->value,
                         (long long)f->time_ms, (int)f->pred,
                         f->code == 202 ? values_tuple(self->program, f->pred, f->args) : PyTuple_New(0));
}

static PyObject *Machine_goal_open(MachineObject *self, PyObject *args)
{
    unsigned int g;
    if (!PyArg_ParseTuple(args, "I", &g)) return NULL;
    return PyBool_FromLong(rmr_vm_goal_open(self->vm, g));
}

static PyObject *Machine_set_now(MachineObject *self, PyObject *args)
{
    long long now;
    if (!PyArg_ParseTuple(args, "L", &now)) return NULL;
    rmr_vm_set_now(self->vm, now);
    Py_RETURN_NONE;
}

static PyObject *Machine_get_now(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromLongLong(rmr_vm_now(self->vm));
}

static PyObject *Machine_get_firings(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromUnsignedLongLong(rmr_vm_firings(self->vm));
}

static PyObject *Machine_get_arming_seq(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromUnsignedLong(rmr_vm_arming_seq(self->vm));
}

static PyObject *Machine_get_size(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromUnsignedLong(rmr_vm_size_facts(self->vm));
}

static PyObject *Machine_get_memory(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromSize_t(rmr_vm_memory_used(self->vm));
}

static PyObject *Machine_get_prng(MachineObject *self, void *c)
{
    (void)c;
    return PyLong_FromUnsignedLongLong(rmr_vm_prng_state(self->vm));
}

static PyMethodDef Machine_methods[] = {
    {"start", (PyCFunction)Machine_start, METH_VARARGS, "start(now) -> rc"},
    {"insert", (PyCFunction)Machine_insert, METH_VARARGS, "insert(pred, words) -> rc"},
    {"retract", (PyCFunction)Machine_retract, METH_VARARGS, "retract(pred, words) -> (rc, removed)"},
    {"complete", (PyCFunction)Machine_complete, METH_VARARGS, "complete(pred, words) -> rc"},
    {"run", (PyCFunction)Machine_run, METH_NOARGS, "run() -> (rc, fired)"},
    {"take_outputs", (PyCFunction)Machine_take_outputs, METH_NOARGS, "[(kind, pred, words, to)]"},
    {"next_deadline", (PyCFunction)Machine_next_deadline, METH_NOARGS, "ms or None"},
    {"fire_timers", (PyCFunction)Machine_fire_timers, METH_VARARGS, "fire_timers(now) -> rc"},
    {"counts", (PyCFunction)Machine_counts, METH_VARARGS, "counts(a) -> (met, violated, armed)"},
    {"armed", (PyCFunction)Machine_armed, METH_VARARGS, "armed(a, nregs) -> [(words, bound, gen, deadline)]"},
    {"facts", (PyCFunction)Machine_facts, METH_VARARGS, "facts(pred) -> [(words, copies)]"},
    {"count", (PyCFunction)Machine_count, METH_VARARGS, "count(pred, words) -> copies"},
    {"fault", (PyCFunction)Machine_fault, METH_NOARGS, "the fault tuple or None"},
    {"goal_open", (PyCFunction)Machine_goal_open, METH_VARARGS, "goal_open(id) -> bool"},
    {"set_now", (PyCFunction)Machine_set_now, METH_VARARGS, "set_now(ms)"},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Machine_getset[] = {
    {"now", (getter)Machine_get_now, NULL, "the VM's clock (ms)", NULL},
    {"firings", (getter)Machine_get_firings, NULL, "rules fired", NULL},
    {"arming_seq", (getter)Machine_get_arming_seq, NULL, "assertion armings", NULL},
    {"size", (getter)Machine_get_size, NULL, "fact copies held", NULL},
    {"memory", (getter)Machine_get_memory, NULL, "arena bytes used", NULL},
    {"prng_state", (getter)Machine_get_prng, NULL, "SplitMix64 state", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject MachineType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "rmr.vm._cvm.Machine",
    .tp_basicsize = sizeof(MachineObject),
    .tp_dealloc = (destructor)Machine_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "One robot's C VM (vm.h), values as words.",
    .tp_methods = Machine_methods,
    .tp_getset = Machine_getset,
    .tp_init = (initproc)Machine_init,
    .tp_new = PyType_GenericNew,
};

/* ------------------------------------------------------------ the logical fleet's loop */

/* run_fleet: the event loop of rmr/fleet/fleet.py (Fleet.run with its Network)
 * for the case rmr/fleet/native.py admits: C VMs, no trace, a radio without
 * loss or duplication whose retransmission timeout exceeds any round trip (so
 * no retransmission timer ever fires: they are not modelled). Events leave in
 * (time, phase, insertion order), as rmr/fleet/events.py;
 * latencies come from a copy of the network's random.Random (MT19937 drawn as
 * randint draws), so seeds, order and counts are the Python loop's. Actions
 * are the logical fleet's: `moveto` completes after the travel time of a
 * table the caller computed from its world (from the robot's area, row 0
 * when unknown), any other action never completes; every action started is
 * logged (robot, time, pred, args) for the caller's records and warnings.
 * Each robot has at most one timer event (phase 1) at its VM's next
 * deadline, re-armed after every activation as Fleet._arm_timer does.
 * Anything else the Python loop does (a fault, a send outside the fleet, a
 * fleet-wide limit) makes it stop with BAIL; the caller then runs the fleet
 * from scratch in Python, which is deterministic and says what happened. */

enum { FEV_START, FEV_DATA, FEV_ACK, FEV_LOCAL, FEV_COMPLETE, FEV_TIMER };
enum { FLEET_DONE = 0, FLEET_BAIL = 1, FLEET_WALL = 2 };

typedef struct fevent {
    int64_t time;
    uint64_t seq;
    uint32_t src, dst;           /* robot indexes; ACK: of the data message acknowledged */
    uint32_t lseq;               /* sequence number on the link src->dst */
    uint16_t pred;
    uint8_t kind, arity;
    uint8_t phase;               /* 1: a timer, after everything else of its ms */
    uint8_t cancelled;           /* dropped when it reaches the top */
    rmr_word args[RMRB_MAX_ARITY];
} fevent;

typedef struct early { uint32_t lseq, slot; } early;

typedef struct flink {
    uint64_t key;                /* src * n + dst + 1; 0: empty slot */
    uint32_t next_seq, expected, unacked;
    uint32_t nearly, capearly;
    early *early;                /* received out of order, not yet delivered */
} flink;

typedef struct mt19937 { uint32_t mt[624]; uint32_t index; } mt19937;

static uint32_t mt_next(mt19937 *m)
{
    uint32_t y;
    if (m->index >= 624) {
        static const uint32_t mag01[2] = {0x0u, 0x9908b0dfu};
        int kk;
        for (kk = 0; kk < 624 - 397; kk++) {
            y = (m->mt[kk] & 0x80000000u) | (m->mt[kk + 1] & 0x7fffffffu);
            m->mt[kk] = m->mt[kk + 397] ^ (y >> 1) ^ mag01[y & 1u];
        }
        for (; kk < 623; kk++) {
            y = (m->mt[kk] & 0x80000000u) | (m->mt[kk + 1] & 0x7fffffffu);
            m->mt[kk] = m->mt[kk + (397 - 624)] ^ (y >> 1) ^ mag01[y & 1u];
        }
        y = (m->mt[623] & 0x80000000u) | (m->mt[0] & 0x7fffffffu);
        m->mt[623] = m->mt[396] ^ (y >> 1) ^ mag01[y & 1u];
        m->index = 0;
    }
    y = m->mt[m->index++];
    y ^= (y >> 11);
    y ^= (y << 7) & 0x9d2c5680u;
    y ^= (y << 15) & 0xefc60000u;
    y ^= (y >> 18);
    return y;
}

typedef struct fleet {
    MachineObject **vm;
    uint32_t n;
    int32_t *robot_of;           /* word -> robot index, -1: not in the fleet */
    uint32_t nwords;
    rmr_word *word;              /* robot index -> word */
    const uint8_t *is_action;    /* per predicate */
    uint32_t npreds;
    int neighbor;                /* predicate inserted at start for every other robot, or -1 */
    int moveto, location;        /* predicates, or -1 */
    int32_t *area_of;            /* word -> column of `travel`, -1: not an area (nwords) */
    const int64_t *travel;       /* (1 + K) x K ms: row 0 from nowhere, row 1 + j from area j */
    uint32_t nareas;             /* K */
    int32_t *area;               /* robot -> its area's column, -1: unknown */
    uint32_t *timer;             /* robot -> slot of its armed timer event, UINT32_MAX: none */
    PyObject *log;               /* [(robot, ms, pred, args)] of the actions started */
    ProgramObject *program;
    int64_t latency;
    mt19937 rng;
    fevent *pool;
    uint32_t npool, cappool, *free_slots, nfree;
    uint32_t *heap, nheap, capheap;
    uint64_t seq;
    flink *links;
    uint32_t caplinks, nlinks;
    int64_t now, instant;
    uint64_t instant_firings, firings_cap, link_cap, flight_cap, in_flight;
    uint64_t events, sent, delivered, datagrams, acks;
    int nomem;
} fleet;

static int ev_before(const fleet *f, uint32_t a, uint32_t b)
{
    const fevent *x = &f->pool[a], *y = &f->pool[b];
    if (x->time != y->time) return x->time < y->time;
    if (x->phase != y->phase) return x->phase < y->phase;
    return x->seq < y->seq;
}

static void *grow(void *p, uint32_t *cap, size_t each, fleet *f)
{
    uint32_t c = *cap ? *cap * 2 : 64;
    void *q = PyMem_Realloc(p, (size_t)c * each);
    if (!q) { f->nomem = 1; return NULL; }
    *cap = c;
    return q;
}

/* A free event slot (its fields unset), or UINT32_MAX when out of memory. */
static uint32_t ev_new_slot(fleet *f)
{
    if (f->nfree) return f->free_slots[--f->nfree];
    if (f->npool == f->cappool) {
        uint32_t cap = f->cappool;
        fevent *p = grow(f->pool, &cap, sizeof(fevent), f);
        uint32_t *fr;
        if (!p) return UINT32_MAX;
        f->pool = p;
        fr = PyMem_Realloc(f->free_slots, (size_t)cap * sizeof(uint32_t));
        if (!fr) { f->nomem = 1; f->cappool = cap; return UINT32_MAX; }
        f->free_slots = fr;
        f->cappool = cap;
    }
    return f->npool++;
}

/* A free event slot of phase 0, not cancelled (other fields unset), or
 * UINT32_MAX when out of memory. */
static uint32_t ev_new(fleet *f)
{
    uint32_t slot = ev_new_slot(f);
    if (slot != UINT32_MAX) { f->pool[slot].phase = 0; f->pool[slot].cancelled = 0; }
    return slot;
}

static void ev_free(fleet *f, uint32_t slot) { f->free_slots[f->nfree++] = slot; }

static int ev_push(fleet *f, uint32_t slot, int64_t at)
{
    uint32_t i;
    f->pool[slot].time = at;
    f->pool[slot].seq = f->seq++;
    if (f->nheap == f->capheap) {
        uint32_t *h = grow(f->heap, &f->capheap, sizeof(uint32_t), f);
        if (!h) return -1;
        f->heap = h;
    }
    i = f->nheap++;
    while (i > 0) {
        uint32_t parent = (i - 1) / 2;
        if (!ev_before(f, slot, f->heap[parent])) break;
        f->heap[i] = f->heap[parent];
        i = parent;
    }
    f->heap[i] = slot;
    return 0;
}

static uint32_t ev_pop(fleet *f)
{
    uint32_t top = f->heap[0], last = f->heap[--f->nheap], i = 0;
    for (;;) {
        uint32_t c = 2 * i + 1;
        if (c >= f->nheap) break;
        if (c + 1 < f->nheap && ev_before(f, f->heap[c + 1], f->heap[c])) c++;
        if (!ev_before(f, f->heap[c], last)) break;
        f->heap[i] = f->heap[c];
        i = c;
    }
    if (f->nheap) f->heap[i] = last;
    return top;
}

static flink *link_of(fleet *f, uint32_t src, uint32_t dst)
{
    uint64_t key = (uint64_t)src * f->n + dst + 1, h;
    uint32_t i;
    if (2 * (f->nlinks + 1) > f->caplinks) {          /* keep the table at most half full */
        uint32_t cap = f->caplinks ? f->caplinks * 2 : 64, j;
        flink *t = PyMem_Calloc(cap, sizeof(flink));
        if (!t) { f->nomem = 1; return NULL; }
        for (j = 0; j < f->caplinks; j++) {
            flink *old = &f->links[j];
            if (!old->key) continue;
            for (h = old->key * 0x9E3779B97F4A7C15ull; t[(uint32_t)(h >> 32) & (cap - 1)].key; h += 0x100000000ull)
                ;
            t[(uint32_t)(h >> 32) & (cap - 1)] = *old;
        }
        PyMem_Free(f->links);
        f->links = t;
        f->caplinks = cap;
    }
    for (h = key * 0x9E3779B97F4A7C15ull;; h += 0x100000000ull) {
        i = (uint32_t)(h >> 32) & (f->caplinks - 1);
        if (f->links[i].key == key) return &f->links[i];
        if (!f->links[i].key) break;
    }
    f->links[i].key = key;
    f->nlinks++;
    return &f->links[i];
}

/* Network._latency: random.Random.randint(lat - lat//2, lat + lat//2). */
static int64_t latency(fleet *f)
{
    int64_t lat = f->latency, lo, width;
    uint32_t k = 0, r;
    if (lat == 0) return 0;
    lo = lat - lat / 2;
    width = lat + lat / 2 - lo + 1;
    while (((int64_t)1 << k) <= width) k++;        /* width.bit_length() (width < 2^31) */
    do r = mt_next(&f->rng) >> (32 - k); while ((int64_t)r >= width);
    return lo + r;
}

/* Network.send + _transmit + _datagram, and Fleet._check_in_flight. */
static int fleet_send(fleet *f, uint32_t src, uint32_t dst, const rmr_fact_view *fact)
{
    flink *l = link_of(f, src, dst);
    uint32_t slot;
    fevent *e;
    if (!l) return FLEET_BAIL;
    slot = ev_new(f);
    if (slot == UINT32_MAX) return FLEET_BAIL;
    e = &f->pool[slot];
    e->kind = FEV_DATA;
    e->src = src;
    e->dst = dst;
    e->lseq = l->next_seq++;
    e->pred = fact->pred;
    e->arity = fact->arity;
    memcpy(e->args, fact->args, fact->arity * sizeof(rmr_word));
    l->unacked++;
    f->in_flight++;
    f->sent++;
    f->datagrams++;
    if (ev_push(f, slot, f->now + latency(f))) return FLEET_BAIL;
    f->seq++;                                        /* the retransmission timer's place */
    if (l->unacked > f->link_cap || f->in_flight > f->flight_cap) return FLEET_BAIL;
    return FLEET_DONE;
}

/* Fleet._start_action: record it; a moveto completes after its travel time. */
static int fleet_action(fleet *f, uint32_t r, const rmr_fact_view *fact)
{
    PyObject *args = values_tuple(f->program, fact->pred, fact->args), *entry;
    if (!args) { PyErr_Clear(); return FLEET_BAIL; }
    entry = Py_BuildValue("(ILIN)", r, (long long)f->now, (unsigned)fact->pred, args);
    if (!entry || PyList_Append(f->log, entry)) { Py_XDECREF(entry); PyErr_Clear(); return FLEET_BAIL; }
    Py_DECREF(entry);
    if ((int)fact->pred == f->moveto) {
        int32_t goal = fact->arity == 2 && fact->args[1] < f->nwords ? f->area_of[fact->args[1]] : -1;
        uint32_t slot;
        fevent *e;
        if (goal < 0) return FLEET_BAIL;
        slot = ev_new(f);
        if (slot == UINT32_MAX) return FLEET_BAIL;
        e = &f->pool[slot];
        e->kind = FEV_COMPLETE;
        e->dst = r;
        e->pred = fact->pred;
        e->arity = fact->arity;
        memcpy(e->args, fact->args, fact->arity * sizeof(rmr_word));
        if (ev_push(f, slot, f->now + f->travel[(size_t)(f->area[r] + 1) * f->nareas + goal]))
            return FLEET_BAIL;
    }
    return FLEET_DONE;
}

/* Fleet._arm_timer: the robot's timer event at its VM's next deadline (kept
 * when it is there already, else cancelled and scheduled anew). */
static int fleet_arm_timer(fleet *f, uint32_t r)
{
    rmr_vm *vm = f->vm[r]->vm;
    rmr_ms deadline;
    int armed = rmr_vm_next_deadline(vm, &deadline);
    uint32_t old = f->timer[r], slot;
    if (old != UINT32_MAX && armed && f->pool[old].time == deadline) return FLEET_DONE;
    if (old != UINT32_MAX) {
        f->pool[old].cancelled = 1;
        f->timer[r] = UINT32_MAX;
    }
    if (!armed) return FLEET_DONE;
    slot = ev_new(f);
    if (slot == UINT32_MAX) return FLEET_BAIL;
    f->pool[slot].kind = FEV_TIMER;
    f->pool[slot].phase = 1;
    f->pool[slot].dst = r;
    if (ev_push(f, slot, deadline > f->now ? deadline : f->now)) return FLEET_BAIL;
    f->timer[r] = slot;
    return FLEET_DONE;
}

/* Fleet._activate: robot r reacts (kind START, or an insert of pred/args), runs
 * to quiescence, and its outputs are routed. */
static int fleet_activate(fleet *f, uint32_t r, int kind, uint32_t pred, const rmr_word *args)
{
    rmr_vm *vm = f->vm[r]->vm;
    uint64_t before = rmr_vm_firings(vm), fired;
    uint32_t i, nout;
    rmr_vm_set_now(vm, f->now);
    if (kind == FEV_START) {
        if (rmr_vm_start(vm, f->now)) return FLEET_BAIL;
        if (f->neighbor >= 0)
            for (i = 0; i < f->n; i++) {
                rmr_word w[2];
                if (i == r) continue;
                w[0] = f->word[r];
                w[1] = f->word[i];
                if (rmr_vm_insert_fact(vm, (uint32_t)f->neighbor, w)) return FLEET_BAIL;
            }
        if (f->location >= 0) {                      /* the area it starts in, if any */
            const void *cursor = NULL;
            rmr_fact_view v;
            uint32_t copies;
            while (rmr_vm_next_fact(vm, (uint32_t)f->location, &cursor, &v, &copies))
                if (v.arity == 2 && v.args[0] < f->nwords && f->robot_of[v.args[0]] == (int32_t)r) {
                    f->area[r] = v.args[1] < f->nwords ? f->area_of[v.args[1]] : -1;
                    break;
                }
        }
    } else if (kind == FEV_COMPLETE) {
        if (rmr_vm_complete_action(vm, pred, args)) return FLEET_BAIL;
    } else if (kind == FEV_TIMER) {
        if (rmr_vm_fire_timers(vm, f->now)) return FLEET_BAIL;
    } else if (rmr_vm_insert_fact(vm, pred, args)) {
        return FLEET_BAIL;
    }
    if (rmr_vm_run(vm, NULL)) return FLEET_BAIL;
    fired = rmr_vm_firings(vm) - before;
    if (f->now != f->instant) { f->instant = f->now; f->instant_firings = 0; }
    f->instant_firings += fired;
    if (f->instant_firings > f->firings_cap) return FLEET_BAIL;
    nout = rmr_vm_output_count(vm);
    for (i = 0; i < nout; i++) {
        rmr_output o = rmr_vm_output(vm, i);
        int32_t to = o.to < f->nwords ? f->robot_of[o.to] : -1;
        if (o.kind == RMR_OUT_ACTION) {
            int rc = fleet_action(f, r, &o.fact);
            if (rc) return rc;
            continue;
        }
        if (to < 0) return FLEET_BAIL;
        if ((uint32_t)to == r) {
            uint32_t slot = ev_new(f);
            fevent *e;
            if (slot == UINT32_MAX) return FLEET_BAIL;
            e = &f->pool[slot];
            e->kind = FEV_LOCAL;
            e->dst = r;
            e->pred = o.fact.pred;
            e->arity = o.fact.arity;
            memcpy(e->args, o.fact.args, o.fact.arity * sizeof(rmr_word));
            if (ev_push(f, slot, f->now)) return FLEET_BAIL;
        } else {
            int rc = fleet_send(f, r, (uint32_t)to, &o.fact);
            if (rc) return rc;
        }
    }
    rmr_vm_clear_outputs(vm);
    return fleet_arm_timer(f, r);
}

/* Fleet._receive: a fact wakes the robot; an action starts. */
static int fleet_receive(fleet *f, uint32_t r, const fevent *e)
{
    int rc;
    if (e->pred >= f->npreds) return FLEET_BAIL;
    if (f->is_action[e->pred]) {
        rmr_fact_view v;
        v.pred = e->pred;
        v.arity = e->arity;
        v.args = e->args;
        rc = fleet_action(f, r, &v);
        return rc ? rc : fleet_arm_timer(f, r);
    }
    return fleet_activate(f, r, FEV_LOCAL, e->pred, e->args);
}

/* Network._receive of a data datagram (the event's slot is this call's to
 * keep or free): acknowledge, then deliver in order. */
static int fleet_data(fleet *f, uint32_t slot)
{
    fevent *e = &f->pool[slot];
    uint32_t src = e->src, dst = e->dst, lseq = e->lseq, ack, i;
    flink *l;
    f->acks++;
    f->datagrams++;
    ack = ev_new(f);
    if (ack == UINT32_MAX) { ev_free(f, slot); return FLEET_BAIL; }
    f->pool[ack].kind = FEV_ACK;
    f->pool[ack].src = src;
    f->pool[ack].dst = dst;
    f->pool[ack].lseq = lseq;
    l = link_of(f, src, dst);
    if (!l || ev_push(f, ack, f->now + latency(f))) { ev_free(f, slot); return FLEET_BAIL; }
    for (i = 0; i < l->nearly; i++)
        if (l->early[i].lseq == lseq) break;
    if (lseq < l->expected || i < l->nearly) {       /* a duplicate: no radio here makes one */
        ev_free(f, slot);
        return FLEET_BAIL;
    }
    if (lseq != l->expected) {                       /* kept until its turn */
        if (l->nearly == l->capearly) {
            early *p = grow(l->early, &l->capearly, sizeof(early), f);
            if (!p) { ev_free(f, slot); return FLEET_BAIL; }
            l->early = p;
        }
        l->early[l->nearly].lseq = lseq;
        l->early[l->nearly++].slot = slot;
        return FLEET_DONE;
    }
    while (slot != UINT32_MAX) {
        int rc;
        l->expected++;
        f->delivered++;
        rc = fleet_receive(f, dst, &f->pool[slot]);
        ev_free(f, slot);
        if (rc) return rc;
        l = link_of(f, src, dst);                    /* sends may have moved the table */
        if (!l) return FLEET_BAIL;
        slot = UINT32_MAX;
        for (i = 0; i < l->nearly; i++)
            if (l->early[i].lseq == l->expected) {
                slot = l->early[i].slot;
                l->early[i] = l->early[--l->nearly];
                break;
            }
    }
    return FLEET_DONE;
}

static double mono_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static PyObject *run_fleet(PyObject *module, PyObject *args)
{
    PyObject *machines, *words, *members, *areas, *state, *out = NULL, *mt_out;
    Py_buffer actions, travel;
    int neighbor, moveto, location;
    unsigned int nareas;
    long long lat, until;
    unsigned long long firings_cap, link_cap, flight_cap;
    double wall_left, wall_end;
    uint32_t i;
    int status = FLEET_DONE;
    fleet f;
    (void)module;
    if (!PyArg_ParseTuple(args, "O!O!O!O!y*Iy*iiiLO!LKKKd", &PyList_Type, &machines,
                          &PyList_Type, &words, &PyList_Type, &members, &PyList_Type, &areas,
                          &travel, &nareas, &actions, &neighbor, &moveto, &location, &lat, &PyTuple_Type,
                          &state, &until, &firings_cap, &link_cap, &flight_cap, &wall_left))
        return NULL;
    memset(&f, 0, sizeof f);
    f.moveto = moveto;
    f.location = location;
    f.travel = travel.buf;
    f.nareas = nareas;
    f.log = PyList_New(0);
    if (!f.log) goto done;
    f.n = (uint32_t)PyList_GET_SIZE(machines);
    f.is_action = actions.buf;
    f.npreds = (uint32_t)actions.len;
    f.neighbor = neighbor;
    f.latency = lat;
    f.firings_cap = firings_cap;
    f.link_cap = link_cap;
    f.flight_cap = flight_cap;
    f.instant = -1;
    if (PyList_GET_SIZE(words) != (Py_ssize_t)f.n || PyTuple_GET_SIZE(state) != 625 || lat < 0
        || lat > 0x3FFFFFFF || PyList_GET_SIZE(areas) != PyList_GET_SIZE(members)) {
        PyErr_SetString(PyExc_ValueError, "run_fleet: one word per machine, a MT19937 state, "
                        "0 <= latency < 2^30, members and areas per word");
        goto done;
    }
    for (i = 0; i < 625; i++) {
        unsigned long v = PyLong_AsUnsignedLong(PyTuple_GET_ITEM(state, i));
        if (v == (unsigned long)-1 && PyErr_Occurred()) goto done;
        if (i < 624) f.rng.mt[i] = (uint32_t)v; else f.rng.index = (uint32_t)v;
    }
    f.vm = PyMem_Calloc(f.n ? f.n : 1, sizeof *f.vm);
    f.word = PyMem_Calloc(f.n ? f.n : 1, sizeof *f.word);
    f.area = PyMem_Malloc((f.n ? f.n : 1) * sizeof *f.area);
    f.timer = PyMem_Malloc((f.n ? f.n : 1) * sizeof *f.timer);
    if (!f.vm || !f.word || !f.area || !f.timer) { PyErr_NoMemory(); goto done; }
    for (i = 0; i < f.n; i++) { f.area[i] = -1; f.timer[i] = UINT32_MAX; }
    for (i = 0; i < f.n; i++) {
        PyObject *m = PyList_GET_ITEM(machines, i);
        unsigned long w;
        if (!PyObject_TypeCheck(m, &MachineType)) {
            PyErr_SetString(PyExc_TypeError, "run_fleet: machines are Machine objects");
            goto done;
        }
        f.vm[i] = (MachineObject *)m;
        if (i && f.vm[i]->program != f.vm[0]->program) {
            PyErr_SetString(PyExc_ValueError, "run_fleet: the machines run one program");
            goto done;
        }
        f.program = f.vm[0]->program;
        w = PyLong_AsUnsignedLong(PyList_GET_ITEM(words, i));
        if (w == (unsigned long)-1 && PyErr_Occurred()) goto done;
        f.word[i] = (rmr_word)w;
    }
    f.nwords = (uint32_t)PyList_GET_SIZE(members);
    f.robot_of = PyMem_Malloc((f.nwords ? f.nwords : 1) * sizeof(int32_t));
    f.area_of = PyMem_Malloc((f.nwords ? f.nwords : 1) * sizeof(int32_t));
    if (!f.robot_of || !f.area_of) { PyErr_NoMemory(); goto done; }
    for (i = 0; i < f.nwords; i++) {
        long r = PyLong_AsLong(PyList_GET_ITEM(members, i));
        long a = PyLong_AsLong(PyList_GET_ITEM(areas, i));
        if ((r == -1 || a == -1) && PyErr_Occurred()) goto done;
        if (r < -1 || r >= (long)f.n || a < -1 || a >= (long)f.nareas) {
            PyErr_SetString(PyExc_ValueError, "run_fleet: members and areas map words to robot "
                            "indexes and area columns, or -1");
            goto done;
        }
        f.robot_of[i] = (int32_t)r;
        f.area_of[i] = (int32_t)a;
    }
    if (f.nareas > 4096 || (size_t)travel.len != (size_t)(f.nareas + 1) * f.nareas * sizeof(int64_t)) {
        PyErr_SetString(PyExc_ValueError, "run_fleet: travel is (1 + K) x K int64 for K areas");
        goto done;
    }
    for (i = 0; i < f.n; i++) {                      /* Fleet.run: every robot starts at 0 */
        uint32_t slot = ev_new(&f);
        if (slot == UINT32_MAX || (f.pool[slot].kind = FEV_START, f.pool[slot].dst = i,
                                   ev_push(&f, slot, 0))) { PyErr_NoMemory(); goto done; }
    }
    wall_end = mono_seconds() + wall_left;
    for (;;) {
        uint32_t slot;
        fevent *e;
        int rc;
        while (f.nheap && f.pool[f.heap[0]].cancelled)   /* EventQueue._drop_cancelled */
            ev_free(&f, ev_pop(&f));
        if (!f.nheap) break;
        slot = f.heap[0];
        e = &f.pool[slot];
        if (until >= 0 && e->time > until) break;
        ev_pop(&f);
        f.now = e->time;
        f.events++;
        if ((f.events & 255) == 0) {
            if (mono_seconds() > wall_end) { status = FLEET_WALL; break; }
            if ((f.events & 4095) == 0 && PyErr_CheckSignals()) goto done;
        }
        switch (e->kind) {
        case FEV_START:
            rc = fleet_activate(&f, e->dst, FEV_START, 0, NULL);
            break;
        case FEV_TIMER:                              /* Fleet._timer */
            f.timer[e->dst] = UINT32_MAX;
            rc = fleet_activate(&f, e->dst, FEV_TIMER, 0, NULL);
            break;
        case FEV_COMPLETE:                           /* Fleet._complete */
            if ((int)e->pred == f.moveto) f.area[e->dst] = f.area_of[e->args[1]];
            rc = fleet_activate(&f, e->dst, FEV_COMPLETE, e->pred, e->args);
            break;
        case FEV_LOCAL:
            rc = fleet_receive(&f, e->dst, e);
            break;
        case FEV_DATA:
            rc = fleet_data(&f, slot);
            slot = UINT32_MAX;                       /* fleet_data kept or freed it */
            break;
        default: {                                   /* FEV_ACK */
            flink *l = link_of(&f, e->src, e->dst);
            if (!l) { rc = FLEET_BAIL; break; }
            l->unacked--;
            f.in_flight--;
            rc = 0;
        }
        }
        if (slot != UINT32_MAX) ev_free(&f, slot);
        if (rc) { status = rc; break; }
        if (f.nomem) { status = FLEET_BAIL; break; }
    }
    mt_out = PyTuple_New(625);
    if (!mt_out) goto done;
    for (i = 0; i < 625; i++)
        PyTuple_SET_ITEM(mt_out, i, PyLong_FromUnsignedLong(i < 624 ? f.rng.mt[i] : f.rng.index));
    out = Py_BuildValue("(iLKiKKKKKNO)", status, (long long)f.now, (unsigned long long)f.events,
                        f.nheap != 0, (unsigned long long)f.sent, (unsigned long long)f.delivered,
                        (unsigned long long)f.datagrams, (unsigned long long)f.acks,
                        (unsigned long long)f.in_flight, mt_out, f.log);
done:
    Py_XDECREF(f.log);
    PyBuffer_Release(&actions);
    PyBuffer_Release(&travel);
    for (i = 0; i < f.caplinks; i++) PyMem_Free(f.links[i].early);
    PyMem_Free(f.links);
    PyMem_Free(f.pool);
    PyMem_Free(f.free_slots);
    PyMem_Free(f.heap);
    PyMem_Free(f.vm);
    PyMem_Free(f.word);
    PyMem_Free(f.robot_of);
    PyMem_Free(f.area_of);
    PyMem_Free(f.area);
    PyMem_Free(f.timer);
    return out;
}

static PyMethodDef module_methods[] = {
    {"run_fleet", run_fleet, METH_VARARGS,
     "run_fleet(machines, words, members, areas, travel, nareas, is_action, neighbor, moveto, location, "
     "latency_ms, mt_state, until_ms, firings_cap, link_cap, in_flight_cap, wall_seconds) -> "
     "(status, now, events, pending, sent, delivered, datagrams, acks, in_flight, mt_state, "
     "actions); status 0 done, 1 not for this loop, 2 wall limit"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "rmr.vm._cvm", "The C VM (rmr/vm/c) for CPython.", -1, module_methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__cvm(void)
{
    PyObject *m;
    if (PyType_Ready(&ProgramType) < 0 || PyType_Ready(&MachineType) < 0) return NULL;
    m = PyModule_Create(&module);
    if (!m) return NULL;
    Py_INCREF(&ProgramType);
    PyModule_AddObject(m, "Program", (PyObject *)&ProgramType);
    Py_INCREF(&MachineType);
    PyModule_AddObject(m, "Machine", (PyObject *)&MachineType);
    return m;
}
