/* The UUV depth mission: a piecewise-constant signal source (docs/fmus.md, "Mission source").

   z_ref(T) = ref_depth[k] for the last k <= n_ref with ref_time[k] <= T (ref_depth[1] before
   ref_time[1]); strong(T) = 1 inside a window [window_start[k], window_end[k]), else 0. The
   outputs are the signals at the FMU's current time T. A breakpoint counts as reached at T
   when it lies at most tol(T) = MODEL_TIME_TOLERANCE max(1, |T|) = 1e-9 max(1, |T|) after it: a master that accumulates t += H
   drifts by far less than that over a mission, and a breakpoint on a communication point is
   then taken there however the time was computed. */

#include <math.h>
#include <string.h>

#include "model.h"

struct ModelState {
    Host host;
    int initialised;
    double t; /* the time the outputs belong to */
};

static double tolerance(double t) { return MODEL_TIME_TOLERANCE * fmax(1.0, fabs(t)); }

static void set_outputs(const ModelState *m, ModelVariables *v) {
    double reached = m->t + tolerance(m->t);
    double z_ref = v->ref_depth[0];
    for (int k = 0; k < v->n_ref && v->ref_time[k] <= reached; k++) z_ref = v->ref_depth[k];
    double strong = 0.0;
    for (int k = 0; k < v->n_windows; k++)
        if (v->window_start[k] <= reached && reached < v->window_end[k]) strong = 1.0;
    v->z_ref = z_ref;
    v->strong = strong;
}

/* The values in use are finite; the declared rules (increasing breakpoints, ordered windows)
   are checked after this, by MODEL_CHECK_RULES (generated into model_interface.h). */
static ModelStatus check_finite(const ModelState *m, const ModelVariables *v) {
    for (int k = 0; k < v->n_ref; k++)
        if (!isfinite(v->ref_time[k]) || !isfinite(v->ref_depth[k]))
            MODEL_FAIL(&m->host, "breakpoint %d: ref_time or ref_depth is not finite", k + 1);
    for (int k = 0; k < v->n_windows; k++)
        if (!isfinite(v->window_start[k]) || !isfinite(v->window_end[k]))
            MODEL_FAIL(&m->host, "breakpoint %d: a window bound is not finite", k + 1);
    return MODEL_OK;
}

MODEL_SINGLE_BLOCK_LIFECYCLE

ModelStatus model_initialize(ModelState *m, ModelVariables *v, const Experiment *x) {
    if (check_finite(m, v) != MODEL_OK) return MODEL_ERROR;
    MODEL_CHECK_RULES(&m->host, v);
    m->host.log(m->host.ctx, MODEL_OK, LOG_CATEGORY_logEvents, "%d reference breakpoints, %d internal-wave windows",
                (int)v->n_ref, (int)v->n_windows);
    m->t = x->start_time;
    m->initialised = 1;
    set_outputs(m, v);
    return MODEL_OK;
}

ModelStatus model_do_step(ModelState *m, ModelVariables *v, double t, double h) {
    m->t = t + h;
    set_outputs(m, v);
    return MODEL_OK;
}

/* Blob share: u64 initialised; f64 t. */

void model_state_write(const ModelState *m, BlobWriter *w) {
    blob_put_u64(w, (uint64_t)m->initialised);
    blob_put_f64(w, m->t);
}

ModelStatus model_state_read(ModelState *m, const ModelVariables *v, const Experiment *x, BlobReader *r,
                             int apply) {
    (void)v;
    (void)x;
    uint64_t initialised = blob_get_u64(r);
    double t = blob_get_f64(r);
    const char *why = NULL;
    if (r->failed) why = "truncated";
    else if (initialised > 1) why = "a bad 'initialised' flag";
    else if (!isfinite(t)) why = "a non-finite time";
    if (why) {
        MODEL_FAIL(&m->host, "mission state rejected: %s", why);
    }
    if (!apply) return MODEL_OK;
    model_reset(m);
    m->initialised = (int)initialised;
    m->t = t; /* the outputs are restored with the variables, by the wrapper */
    return MODEL_OK;
}
