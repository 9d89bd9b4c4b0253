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

/* A fault (cosim.manipulators): what is delivered instead of a clean value of the frame.
   Mirrors cosim.kernel.Fault; deliver() is the C twin of cosim.manipulators.deliver. */
enum { FAULT_OVERRIDE = 0, FAULT_STUCK, FAULT_BIAS, FAULT_GAIN, FAULT_NOISE, FAULT_DELAY, FAULT_DROPOUT, FAULT_NAN };

typedef struct {
    int64_t kind;
    uint64_t source_col; /* the clean value, written by the component this fault follows */
    uint64_t col;        /* the delivered value; the faulted connections read it */
    uint64_t first, last; /* active at the communication points first <= n < last */
    double value;
    const double *noise;  /* FAULT_NOISE: a standard normal draw per communication point */
    const uint8_t *drop;  /* FAULT_DROPOUT: 1 where the value delivered before is kept */
    double *ring;         /* FAULT_DELAY: the last delay + 1 clean values */
    uint64_t delay;
    double held;          /* FAULT_STUCK: the value held; FAULT_DROPOUT: the value delivered last */
    int64_t have_held;
    int64_t check;        /* 1: the clean value is an FMU's own; refuse it when not finite */
} Fault;

static double deliver(Fault *f, uint64_t n, double clean) {
    if (f->kind == FAULT_DELAY) f->ring[n % (f->delay + 1)] = clean;
    if (!(f->first <= n && n < f->last)) {
        if (f->kind == FAULT_DROPOUT) f->held = clean;
        return clean;
    }
    switch (f->kind) {
    case FAULT_OVERRIDE: return f->value;
    case FAULT_STUCK:
        if (!f->have_held) {
            f->held = clean;
            f->have_held = 1;
        }
        return f->held;
    case FAULT_BIAS: return clean + f->value;
    case FAULT_GAIN: return clean * f->value;
    case FAULT_NOISE: return clean + f->value * f->noise[n];
    case FAULT_DELAY: return n >= f->delay ? f->ring[(n - f->delay) % (f->delay + 1)] : f->ring[0];
    case FAULT_DROPOUT:
        if (!(f->drop[n] && n > 0)) f->held = clean;
        return f->held;
    default: return NAN;
    }
}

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
    const int64_t *feed_check; /* 1: refuse a non-finite value (0: a fault delivered it, on purpose) */
    uint64_t n_out;            /* outputs read after each step into the row, from column col0 */
    const uint32_t *out_vr;
    uint64_t col0;
    uint64_t n_faults;         /* the faults of this component's outputs, applied after its get */
    Fault *faults;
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
       KERNEL_TERMINATE = 5, KERNEL_FAULT = 6 };

typedef struct {
    uint64_t i;        /* in: the next step; out: the step that failed, or end */
    uint64_t prev_row; /* the row written by the last step (0 after initialisation); after a
                          failure the run is over and it is not kept */
    int64_t what;      /* KERNEL_*: what failed */
    int64_t status;    /* the FMI status it returned */
    int64_t component; /* its index in plan->components */
    int64_t slot;      /* for KERNEL_CONNECTION: the input slot; for KERNEL_FAULT: the fault */
    double time;       /* the start of the failed step */
    double value;      /* for KERNEL_CONNECTION and KERNEL_FAULT: the non-finite value */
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
                if (p->check_finite && c->feed_check[f] && !isfinite(v)) {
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
            for (uint64_t j = 0; j < c->n_faults; j++) {
                Fault *fault = &c->faults[j];
                const double clean = row_ptr[fault->source_col];
                if (p->check_finite && fault->check && !isfinite(clean)) {
                    s->slot = (int64_t)j;
                    s->value = clean;
                    return fail(s, i, KERNEL_FAULT, 0, k, t);
                }
                row_ptr[fault->col] = deliver(fault, n, clean);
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
KERNEL_EXPORT void cosim_kernel_sizes(uint64_t sizes[4]) {
    sizes[0] = sizeof(Component);
    sizes[1] = sizeof(Plan);
    sizes[2] = sizeof(State);
    sizes[3] = sizeof(Fault);
}

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "cosim's stepping kernel; called through ctypes (cosim.kernel), nothing to import", -1,
    NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&kernel_module); }
