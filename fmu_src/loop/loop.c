/* A system of the product's models as one model: the depth loop as one FMU (vdsiflc/loop_fmu.py
   generates loop_system.h/.c, its parts, wiring and variables, from the system file).

   Every variable of the composed model is one of a part's, named part.variable: the parts'
   parameters (start values: the system's parameter sets), their outputs, and any input that no
   connection feeds. The parts are coupled as cosim's Gauss-Seidel master couples their FMUs
   (cosim/algorithm.py, cosim/simulation.py), so that this FMU gives that master's results bit for
   bit: in stepping order, each part's connected inputs are set from its sources' current outputs
   (those already stepped give t + H, the others t), then it steps. The coupling step H is the
   parameter coupling_step; a communication step of the importer that spans k coupling steps on
   the grid start + i H is taken as those k steps at the times start + i H, the master's own
   times; a step off that grid is cut at the grid points it crosses. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model.h"
#include "loop_part.h"
#include "loop_system.h"

/* What a part gets as its Host: its messages prefixed with its name, the composed model's memory. */
typedef struct {
    const Host *host;
    const char *name;
} PartHost;

struct ModelState {
    Host host;
    double start_time; /* the origin of the coupling grid */
    LoopPart *part[LOOP_N_PARTS];
    PartHost part_host[LOOP_N_PARTS];
};

static void part_log(void *ctx, ModelStatus status, int category, const char *fmt, ...) MODEL_PRINTF(4, 5);
static void part_log(void *ctx, ModelStatus status, int category, const char *fmt, ...) {
    const PartHost *ph = (const PartHost *)ctx;
    char message[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(message, sizeof message, fmt, ap);
    va_end(ap);
    ph->host->log(ph->host->ctx, status, category, "%s: %s", ph->name, message);
}

static void *part_alloc(void *ctx, size_t n, size_t size) {
    const PartHost *ph = (const PartHost *)ctx;
    return ph->host->alloc(ph->host->ctx, n, size);
}

static void part_dealloc(void *ctx, void *p) {
    const PartHost *ph = (const PartHost *)ctx;
    ph->host->dealloc(ph->host->ctx, p);
}

ModelState *model_new(const Host *host) {
    ModelState *m = (ModelState *)host->alloc(host->ctx, 1, sizeof(ModelState));
    if (!m) return NULL;
    m->host = *host;
    for (size_t k = 0; k < LOOP_N_PARTS; k++) {
        m->part_host[k] = (PartHost){ &m->host, loop_part_names[k] };
        Host h = { &m->part_host[k], part_log, part_alloc, part_dealloc };
        m->part[k] = loop_parts[k]->create(&h);
        if (!m->part[k]) {
            model_free(m);
            return NULL;
        }
    }
    return m;
}

void model_free(ModelState *m) {
    if (!m) return;
    for (size_t k = 0; k < LOOP_N_PARTS; k++) {
        if (m->part[k]) loop_parts[k]->destroy(m->part[k]);
    }
    m->host.dealloc(m->host.ctx, m);
}

void model_reset(ModelState *m) {
    for (size_t k = 0; k < LOOP_N_PARTS; k++) loop_parts[k]->reset(m->part[k]);
    m->start_time = 0.0;
}

/* ---------------------------------------------------------------- variables */

static double own_value(const ModelVariables *v, uint32_t vr) {
    const unsigned char *f = (const unsigned char *)v + model_variables[vr].offset;
    return model_variables[vr].type == VT_REAL ? *(const double *)f : (double)*(const int32_t *)f;
}

static void set_own(ModelVariables *v, uint32_t vr, double x) {
    unsigned char *f = (unsigned char *)v + model_variables[vr].offset;
    if (model_variables[vr].type == VT_REAL) *(double *)f = x;
    else *(int32_t *)f = (int32_t)x;
}

/* The parts' parameters and free inputs from this model's variables: all of them (at
   initialisation), or only those a master may change between steps. */
static void copy_to_parts(ModelState *m, const ModelVariables *v, int all) {
    for (size_t b = 0; b < LOOP_N_BINDINGS; b++) {
        const LoopBinding *e = &loop_bindings[b];
        const VariableInfo *info = &model_variables[e->own_vr];
        if (info->causality == CAUS_OUTPUT) continue;
        if (all || info->causality == CAUS_INPUT || info->variability == VAR_TUNABLE)
            loop_parts[e->part]->set(m->part[e->part], e->part_vr, own_value(v, e->own_vr));
    }
}

static void copy_outputs(const ModelState *m, ModelVariables *v) {
    for (size_t b = 0; b < LOOP_N_BINDINGS; b++) {
        const LoopBinding *e = &loop_bindings[b];
        if (model_variables[e->own_vr].causality == CAUS_OUTPUT)
            set_own(v, e->own_vr, loop_parts[e->part]->get(m->part[e->part], e->part_vr));
    }
}

/* Part k's connected inputs from its sources' current outputs. */
static void feed(ModelState *m, size_t k) {
    for (size_t c = 0; c < LOOP_N_CONNECTIONS; c++) {
        const LoopConnection *e = &loop_connections[c];
        if (e->target == k)
            loop_parts[k]->set(m->part[k], e->target_vr, loop_parts[e->source]->get(m->part[e->source], e->source_vr));
    }
}

/* ---------------------------------------------------------------- initialisation and steps */

/* As the master initialises the parts' FMUs: the connections at the start time propagated in
   stepping order, once per part (each pass carries a chain one link further), a part's outputs
   computed from its inputs as it is read; then every part initialised with its final inputs. */
ModelStatus model_initialize(ModelState *m, ModelVariables *v, const Experiment *x) {
    copy_to_parts(m, v, 1);
    for (size_t pass = 0; pass < LOOP_N_PARTS; pass++) {
        for (size_t k = 0; k < LOOP_N_PARTS; k++) {
            for (size_t c = 0; c < LOOP_N_CONNECTIONS; c++) {
                size_t s = loop_connections[c].source;
                if (loop_connections[c].target == k && loop_parts[s]->initialize(m->part[s], x) != MODEL_OK)
                    return MODEL_ERROR;
            }
            feed(m, k);
        }
    }
    for (size_t k = 0; k < LOOP_N_PARTS; k++) {
        if (loop_parts[k]->initialize(m->part[k], x) != MODEL_OK) return MODEL_ERROR;
    }
    m->start_time = x->start_time;
    copy_outputs(m, v);
    return MODEL_OK;
}

/* One coupling step of every part, Gauss-Seidel in stepping order. */
static ModelStatus couple(ModelState *m, double t, double h) {
    ModelStatus worst = MODEL_OK;
    for (size_t k = 0; k < LOOP_N_PARTS; k++) {
        feed(m, k);
        ModelStatus st = loop_parts[k]->do_step(m->part[k], t, h);
        if (st == MODEL_ERROR) return MODEL_ERROR;
        if (st > worst) worst = st;
    }
    return worst;
}

static int same_time(double a, double b) {
    return fabs(a - b) <= MODEL_TIME_TOLERANCE * fmax(1.0, fmax(fabs(a), fabs(b)));
}

/* [t, t + h] cut at the coupling grid's points. */
static ModelStatus couple_off_grid(ModelState *m, double t, double h, double step) {
    double end = t + h, now = t;
    ModelStatus worst = MODEL_OK;
    while (!same_time(now, end) && now < end) {
        double next = m->start_time + (floor((now - m->start_time) / step) + 1.0) * step;
        if (same_time(next, now)) next += step;
        if (next > end || same_time(next, end)) next = end;
        ModelStatus st = couple(m, now, next - now);
        if (st == MODEL_ERROR) return MODEL_ERROR;
        if (st > worst) worst = st;
        now = next;
    }
    return worst;
}

ModelStatus model_do_step(ModelState *m, ModelVariables *v, double t, double h) {
    copy_to_parts(m, v, 0);
    double step = v->coupling_step;
    double first = nearbyint((t - m->start_time) / step), count = nearbyint(h / step);
    ModelStatus worst = MODEL_OK;
    if (count >= 1.0 && same_time(m->start_time + first * step, t) &&
        same_time(m->start_time + (first + count) * step, t + h)) {
        for (double i = first; i < first + count; i++) {
            ModelStatus st = couple(m, m->start_time + step * i, step);
            if (st == MODEL_ERROR) return MODEL_ERROR;
            if (st > worst) worst = st;
        }
    } else {
        worst = couple_off_grid(m, t, h, step);
        if (worst == MODEL_ERROR) return MODEL_ERROR;
    }
    copy_outputs(m, v);
    return worst;
}

/* ---------------------------------------------------------------- FMU state */

void model_state_write(const ModelState *m, BlobWriter *w) {
    blob_put_f64(w, m->start_time);
    for (size_t k = 0; k < LOOP_N_PARTS; k++) loop_parts[k]->state_write(m->part[k], w);
}

ModelStatus model_state_read(ModelState *m, const ModelVariables *v, const Experiment *x, BlobReader *r, int apply) {
    (void)v;
    double start_time = blob_get_f64(r);
    if (r->failed || !isfinite(start_time)) MODEL_FAIL(&m->host, "loop state rejected: a bad start time");
    for (size_t k = 0; k < LOOP_N_PARTS; k++) {
        if (loop_parts[k]->state_read(m->part[k], x, r, apply) != MODEL_OK) return MODEL_ERROR;
    }
    if (apply) m->start_time = start_time;
    return MODEL_OK;
}
