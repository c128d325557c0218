/* _cvm.c: the CPython extension rmr.vm._cvm, a thin layer over vm.h.
 *
 * Values cross as 32-bit words (rmr/vm/cengine.py converts them to and from
 * Python values and formats messages exactly as the reference VM does).
 * Each Machine owns its arena: one initial block and the blocks its `more`
 * hook hands out, freed with it. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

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

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "rmr.vm._cvm", "The C VM (rmr/vm/c) for CPython.", -1, NULL,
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
