/* naogait._kernels: the helpers every kernel uses: reading and building Python values, Python's float semantics.
 * Part of the one translation unit src/naogait/_kernels.c includes, in its order. */

/* ------------------------------------------------------------------ helpers */

/* The floats of a tuple of exactly n Python numbers (a tuple subclass, say a NamedTuple,
 * included) into out; 0 on success. */
static int
read_floats(PyObject *tuple, double *out, Py_ssize_t n, const char *what)
{
    if (!PyTuple_Check(tuple) || PyTuple_GET_SIZE(tuple) != n) {
        PyErr_Format(PyExc_TypeError, "%s must be a tuple of %zd floats", what, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyTuple_GET_ITEM(tuple, i);
        if (PyFloat_CheckExact(item)) {
            out[i] = PyFloat_AS_DOUBLE(item);
        } else {
            out[i] = PyFloat_AsDouble(item);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                return -1;
            }
        }
    }
    return 0;
}

static double
arg_float(PyObject *obj, int *failed)
{
    if (PyFloat_CheckExact(obj)) {
        return PyFloat_AS_DOUBLE(obj);
    }
    double v = PyFloat_AsDouble(obj);
    if (v == -1.0 && PyErr_Occurred()) {
        *failed = 1;
    }
    return v;
}

/* A new tuple of n floats, or NULL. */
static PyObject *
float_tuple(const double *v, Py_ssize_t n)
{
    PyObject *t = PyTuple_New(n);
    if (t == NULL) {
        return NULL;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* A tuple of tuples of floats: the lengths in sizes (count of them), the floats in v. */
static PyObject *
nested_tuple(const double *v, const Py_ssize_t *sizes, Py_ssize_t count)
{
    PyObject *t = PyTuple_New(count);
    if (t == NULL) {
        return NULL;
    }
    for (Py_ssize_t i = 0; i < count; i++) {
        PyObject *item = float_tuple(v, sizes[i]);
        if (item == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, item);
        v += sizes[i];
    }
    return t;
}

/* A tuple of the n new references in items (stolen), or NULL with all of them released
 * when any is NULL (a failed allocation) or the tuple cannot be made. */
static PyObject *
steal_tuple(PyObject **items, Py_ssize_t n)
{
    PyObject *t = NULL;
    int complete = 1;
    for (Py_ssize_t i = 0; i < n; i++) {
        complete = complete && items[i] != NULL;
    }
    if (complete) {
        t = PyTuple_New(n);
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        if (t != NULL) {
            PyTuple_SET_ITEM(t, i, items[i]);
        } else {
            Py_XDECREF(items[i]);
        }
    }
    return t;
}

/* The offset of an object slot of cls: d a member descriptor of cls itself, holding an object
 * (T_OBJECT_EX) within cls's instances; -1 for anything else. */
static Py_ssize_t
object_slot_offset(PyObject *d, PyTypeObject *cls)
{
    if (!Py_IS_TYPE(d, &PyMemberDescr_Type) || ((PyDescrObject *)d)->d_type != cls) {
        return -1;
    }
    const PyMemberDef *member = ((PyMemberDescrObject *)d)->d_member;
    if (member->type != T_OBJECT_EX || member->offset < (Py_ssize_t)sizeof(PyObject)
        || member->offset > cls->tp_basicsize - (Py_ssize_t)sizeof(PyObject *)) {
        return -1;
    }
    return member->offset;
}
