/* GeneratedCombinedLaw.evaluate() as a C function of CPython (numeric.fast_evaluate).
 *
 * The same contract as the Python closure numeric.controller_codegen._evaluator builds:
 * evaluate(q, dq, dq_c, ref) copies q, q̇, q̇_c (float64 vectors of n) and the Reference's r, ṙ,
 * r̈ (m) and φ̇, φ̈ (n, or None: zeros) into the law's input buffer, calls the generated cc_step,
 * checks its return code and κ, and returns a fresh float64 array of the outputs. What the fast
 * path does not take as it is (anything but an exact, aligned, C-contiguous float64 ndarray of
 * the right length, or a reference that is not exactly a Reference) goes, as it is, to the
 * Python evaluate (`slow`), which accepts it or raises its named error; failures are raised
 * through the Python `fail` and `singular` functions, so every message is the Python path's.
 *
 * Built once per Python ABI and NumPy into the verified cache; without Python's or NumPy's
 * headers the Python closure is used instead (same results, ~3 µs more a call).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <string.h>

typedef int (*cc_law_fn)(const double *in, double *out);

typedef struct {
    cc_law_fn law;
    double *in, *out;
    Py_ssize_t n, m, out_size, kappa_at;
    Py_ssize_t at[8];          /* offsets of q, dq, dqc, r, dr, ddr, dphi, ddphi in the input */
    double max_condition;
    PyObject *reference_type;  /* numeric.control_laws.Reference */
    PyObject *slow, *fail, *singular, *keep;
} evaluator;

static void release(evaluator *e) {
    Py_XDECREF(e->reference_type);
    Py_XDECREF(e->slow);
    Py_XDECREF(e->fail);
    Py_XDECREF(e->singular);
    Py_XDECREF(e->keep);
    PyMem_Free(e);
}

static void evaluator_free(PyObject *capsule) {
    evaluator *e = (evaluator *)PyCapsule_GetPointer(capsule, "cc_evaluator");
    if (e) release(e);
}

/* Copy `o` into the slot if it is an exact float64 ndarray of `size` entries laid end to end. */
static int take(PyObject *o, double *slot, Py_ssize_t size) {
    if (!PyArray_CheckExact(o)) return 0;
    PyArrayObject *a = (PyArrayObject *)o;
    if (PyArray_NDIM(a) != 1 || PyArray_DIM(a, 0) != size || PyArray_TYPE(a) != NPY_DOUBLE ||
        !PyArray_ISCARRAY_RO(a) || !PyArray_ISNOTSWAPPED(a))
        return 0;
    memcpy(slot, PyArray_DATA(a), (size_t)size * sizeof(double));
    return 1;
}

static int take_or_zero(PyObject *o, double *slot, Py_ssize_t size) {
    if (o == Py_None) {
        memset(slot, 0, (size_t)size * sizeof(double));
        return 1;
    }
    return take(o, slot, size);
}

static PyObject *raise_from(PyObject *factory, PyObject *arg) {
    PyObject *exc = PyObject_CallOneArg(factory, arg);
    Py_DECREF(arg);
    if (!exc) return NULL;
    PyErr_SetObject((PyObject *)Py_TYPE(exc), exc);
    Py_DECREF(exc);
    return NULL;
}

static PyObject *evaluate(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    evaluator *e = (evaluator *)PyCapsule_GetPointer(self, "cc_evaluator");
    if (!e) return NULL;
    if (nargs != 4) {
        PyErr_Format(PyExc_TypeError, "evaluate(q, dq, dq_c, ref) takes 4 arguments, got %zd", nargs);
        return NULL;
    }
    PyObject *ref = args[3];
    Py_ssize_t n = e->n, m = e->m;
    double *in = e->in;
    int fast = (PyObject *)Py_TYPE(ref) == e->reference_type && PyTuple_GET_SIZE(ref) == 5 &&
               take(args[0], in + e->at[0], n) && take(args[1], in + e->at[1], n) && take(args[2], in + e->at[2], n) &&
               take(PyTuple_GET_ITEM(ref, 0), in + e->at[3], m) && take(PyTuple_GET_ITEM(ref, 1), in + e->at[4], m) &&
               take(PyTuple_GET_ITEM(ref, 2), in + e->at[5], m) &&
               take_or_zero(PyTuple_GET_ITEM(ref, 3), in + e->at[6], n) &&
               take_or_zero(PyTuple_GET_ITEM(ref, 4), in + e->at[7], n);
    if (!fast) {
        /* The Python evaluate takes it from here, with its named errors. The φ̇, φ̈ slots are
         * zeroed first: the Python path skips zeroing a slot it believes is still zero. */
        memset(in + e->at[6], 0, (size_t)n * sizeof(double));
        memset(in + e->at[7], 0, (size_t)n * sizeof(double));
        return PyObject_Vectorcall(e->slow, args, 4, NULL);
    }
    int rc = e->law(in, e->out);
    if (rc) return raise_from(e->fail, PyLong_FromLong(rc));
    double kappa = e->out[e->kappa_at];
    if (!(0.0 < kappa && kappa <= e->max_condition)) return raise_from(e->singular, PyFloat_FromDouble(kappa));
    npy_intp dims[1] = {(npy_intp)e->out_size};
    PyObject *result = PyArray_SimpleNew(1, dims, NPY_DOUBLE);
    if (!result) return NULL;
    memcpy(PyArray_DATA((PyArrayObject *)result), e->out, (size_t)e->out_size * sizeof(double));
    return result;
}

static PyMethodDef evaluate_def = {"evaluate", (PyCFunction)(void (*)(void))evaluate, METH_FASTCALL,
                                   "evaluate(q, dq, dq_c, ref): one step of the generated law as a flat array"};

/* cc_make_evaluator(law, in, out, sizes, offsets, max_condition, reference_type, slow, fail, singular, keep)
 * sizes = (n, m, out_size, kappa_at); offsets = the 8 input slots. Called through ctypes.PyDLL. */
PyObject *cc_make_evaluator(void *law, double *in, double *out, PyObject *sizes, PyObject *offsets, double max_condition,
                            PyObject *reference_type, PyObject *slow, PyObject *fail, PyObject *singular, PyObject *keep) {
    if (PyArray_API == NULL && _import_array() < 0) return NULL;
    evaluator *e = (evaluator *)PyMem_Calloc(1, sizeof(evaluator));
    if (!e) return PyErr_NoMemory();
    e->law = (cc_law_fn)law;
    e->in = in;
    e->out = out;
    e->n = PyLong_AsSsize_t(PyTuple_GetItem(sizes, 0));
    e->m = PyLong_AsSsize_t(PyTuple_GetItem(sizes, 1));
    e->out_size = PyLong_AsSsize_t(PyTuple_GetItem(sizes, 2));
    e->kappa_at = PyLong_AsSsize_t(PyTuple_GetItem(sizes, 3));
    for (int i = 0; i < 8; i++) e->at[i] = PyLong_AsSsize_t(PyTuple_GetItem(offsets, i));
    if (PyErr_Occurred()) {
        PyMem_Free(e);
        return NULL;
    }
    e->max_condition = max_condition;
    e->reference_type = Py_NewRef(reference_type);
    e->slow = Py_NewRef(slow);
    e->fail = Py_NewRef(fail);
    e->singular = Py_NewRef(singular);
    e->keep = Py_NewRef(keep);
    PyObject *capsule = PyCapsule_New(e, "cc_evaluator", evaluator_free);
    if (!capsule) {
        release(e);
        return NULL;
    }
    PyObject *fn = PyCFunction_New(&evaluate_def, capsule);
    Py_DECREF(capsule);
    return fn;
}
