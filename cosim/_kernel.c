/* cosim's stepping kernel: the fixed-step loop of cosim.stepping.Loop in C.

   The master plans in Python (order, connections, what is recorded, where inputs change) and
   hands the kernel, per component, the FMU's already loaded FMI functions, its instance, the
   value references and the buffers; the kernel steps from step `state->i` up to `end`, moves
   connection values through the result frame exactly as the Python loop does (the same
   reads, the same rows, the same order of calls), checks them for NaN and inf, and returns at
   `end` or at the first failure, which it describes in `state` for the master to report.
   It is a CPython extension module only so that pip builds it at install time; Python calls
   cosim_kernel_run through ctypes, once per stretch between input events. */

#include <Python.h>

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef int (*Set2)(void *, const uint32_t *, size_t, const double *);
typedef int (*Get2)(void *, const uint32_t *, size_t, double *);
typedef int (*Step2)(void *, double, double, int);
typedef int (*Set3)(void *, const uint32_t *, size_t, const double *, size_t);
typedef int (*Get3)(void *, const uint32_t *, size_t, double *, size_t);
typedef int (*Step3)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* One component, in stepping order. Mirrors cosim.kernel.Component (ctypes). */
typedef struct {
    int64_t version; /* 2 or 3 */
    void *instance;
    Set2 set2;
    Step2 step2;
    Get2 get2;
    Set3 set3;
    Step3 step3;
    Get3 get3;
    uint64_t n_in; /* inputs set before each step: connections first, then system inputs */
    const uint32_t *in_vr;
    double *in_buf;
    uint64_t n_feeds; /* connections into this component: slot in in_buf <- column of the frame */
    const int64_t *feed_slot;
    const int64_t *feed_col;
    const int64_t *feed_fresh; /* 1: the value of this step's row (source stepped earlier) */
    uint64_t n_out;            /* outputs read after each step into the row, from column col0 */
    const uint32_t *out_vr;
    uint64_t col0;
} Component;

typedef struct {
    uint64_t n_components;
    const Component *components;
    double *frame; /* rows of ncols: recorded rows, then two scratch rows */
    uint64_t ncols;
    uint64_t scratch0, scratch1;
    const double *times; /* times[i]: the start of step i */
    double h;
    uint64_t every; /* record_every */
    int64_t check_finite;
} Plan;

enum { KERNEL_OK = 0, KERNEL_SET = 1, KERNEL_STEP = 2, KERNEL_GET = 3, KERNEL_CONNECTION = 4,
       KERNEL_TERMINATE = 5 };

typedef struct {
    uint64_t i;        /* in: the next step; out: the step that failed, or end */
    uint64_t prev_row; /* the row written by the last step (0 after initialisation); after a
                          failure the run is over and it is not kept */
    int64_t what;      /* KERNEL_*: what failed */
    int64_t status;    /* the FMI status it returned */
    int64_t component; /* its index in plan->components */
    int64_t slot;      /* for KERNEL_CONNECTION: the input slot */
    double time;       /* the start of the failed step */
    double value;      /* for KERNEL_CONNECTION: the value that arrived */
} State;

#if defined(_WIN32)
#define KERNEL_EXPORT __declspec(dllexport)
#else
#define KERNEL_EXPORT __attribute__((visibility("default")))
#endif

static int64_t fail(State *s, uint64_t i, int64_t what, int64_t status, uint64_t k, double t) {
    s->i = i;
    s->what = what;
    s->status = status;
    s->component = (int64_t)k;
    s->time = t;
    return what;
}

KERNEL_EXPORT int64_t cosim_kernel_run(const Plan *p, State *s, uint64_t end) {
    const uint64_t ncols = p->ncols;
    const double h = p->h;
    uint64_t prev_row = s->prev_row;
    s->what = KERNEL_OK;
    for (uint64_t i = s->i; i < end; i++) {
        const double t = p->times[i];
        const uint64_t n = i + 1; /* the step ends at times[n] */
        const uint64_t row = n % p->every == 0 ? n / p->every : (prev_row != p->scratch0 ? p->scratch0 : p->scratch1);
        double *const row_ptr = p->frame + row * ncols;
        const double *const prev_ptr = p->frame + prev_row * ncols;
        for (uint64_t k = 0; k < p->n_components; k++) {
            const Component *c = &p->components[k];
            for (uint64_t f = 0; f < c->n_feeds; f++) {
                const double v = (c->feed_fresh[f] ? row_ptr : prev_ptr)[c->feed_col[f]];
                if (p->check_finite && !isfinite(v)) {
                    s->slot = c->feed_slot[f];
                    s->value = v;
                    return fail(s, i, KERNEL_CONNECTION, 0, k, t);
                }
                c->in_buf[c->feed_slot[f]] = v;
            }
            int st;
            if (c->version == 2) {
                if (c->n_in && (st = c->set2(c->instance, c->in_vr, c->n_in, c->in_buf)) > 1)
                    return fail(s, i, KERNEL_SET, st, k, t);
                if ((st = c->step2(c->instance, t, h, 1)) > 1)
                    return fail(s, i, KERNEL_STEP, st, k, t);
                if (c->n_out && (st = c->get2(c->instance, c->out_vr, c->n_out, row_ptr + c->col0)) > 1)
                    return fail(s, i, KERNEL_GET, st, k, t);
            } else {
                bool event = false, terminate = false, early = false;
                double last = 0.0;
                if (c->n_in && (st = c->set3(c->instance, c->in_vr, c->n_in, c->in_buf, c->n_in)) > 1)
                    return fail(s, i, KERNEL_SET, st, k, t);
                if ((st = c->step3(c->instance, t, h, true, &event, &terminate, &early, &last)) > 1)
                    return fail(s, i, KERNEL_STEP, st, k, t);
                if (terminate) return fail(s, i, KERNEL_TERMINATE, st, k, t);
                if (c->n_out && (st = c->get3(c->instance, c->out_vr, c->n_out, row_ptr + c->col0, c->n_out)) > 1)
                    return fail(s, i, KERNEL_GET, st, k, t);
            }
        }
        prev_row = row;
    }
    s->i = end;
    s->prev_row = prev_row;
    return KERNEL_OK;
}

/* The sizes of the structs as this compiler lays them out, for cosim.kernel to compare with
   its ctypes mirrors before the first run. */
KERNEL_EXPORT void cosim_kernel_sizes(uint64_t sizes[3]) {
    sizes[0] = sizeof(Component);
    sizes[1] = sizeof(Plan);
    sizes[2] = sizeof(State);
}

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "cosim's stepping kernel; called through ctypes (cosim.kernel), nothing to import", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&kernel_module); }
