/* CSV rows of a float64 matrix, every value as Python's repr writes it (the shortest string
   that reads back to the same double, PyOS_double_to_string 'r'), comma-separated, one line
   per row: the text of fmpy.util.write_csv without a Python object per value. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <string.h>

static PyObject *format_rows(PyObject *self, PyObject *args) {
    (void)self;
    Py_buffer view;
    Py_ssize_t ncols;
    if (!PyArg_ParseTuple(args, "y*n", &view, &ncols)) return NULL;
    if (ncols < 1 || view.len % (Py_ssize_t)(ncols * sizeof(double)) != 0) {
        PyBuffer_Release(&view);
        PyErr_SetString(PyExc_ValueError, "format_rows: the buffer is not whole rows of float64");
        return NULL;
    }
    const double *x = (const double *)view.buf;
    const Py_ssize_t n = view.len / (Py_ssize_t)sizeof(double);
    /* a repr is at most 24 characters ("-1.2345678901234567e-308"), plus a separator */
    char *out = PyMem_Malloc((size_t)n * 25 + 1);
    if (!out) {
        PyBuffer_Release(&view);
        return PyErr_NoMemory();
    }
    size_t pos = 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        char *text = PyOS_double_to_string(x[i], 'r', 0, Py_DTSF_ADD_DOT_0, NULL);
        if (!text) {
            PyMem_Free(out);
            PyBuffer_Release(&view);
            return NULL;
        }
        size_t len = strlen(text);
        memcpy(out + pos, text, len);
        PyMem_Free(text);
        pos += len;
        out[pos++] = (i + 1) % ncols == 0 ? '\n' : ',';
    }
    PyBuffer_Release(&view);
    PyObject *result = PyBytes_FromStringAndSize(out, (Py_ssize_t)pos);
    PyMem_Free(out);
    return result;
}

static PyMethodDef methods[] = {
    {"format_rows", format_rows, METH_VARARGS,
     "format_rows(buffer, ncols) -> bytes: C-contiguous float64 rows as CSV lines (Python's repr of each value)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef csv_module = {PyModuleDef_HEAD_INIT, "_csv", "fast CSV rows for cosim.results", -1,
                                        methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__csv(void) { return PyModule_Create(&csv_module); }
