/* The PartApi of one model (loop_part.h), included at the end of its generated <part id>_part.c
   (not a .c file: every .c file in an FMU's sources/ is compiled on its own),
   after the part's interface, sources and variable table: MODEL_IDENTIFIER, ModelVariables and
   model_variables are the part's here, and so is every external name (fmu_names.h). */
#include <math.h>
#include <string.h>
#include "loop_part.h"

struct LoopPart {
    Host host;
    ModelState *model;
    ModelVariables v;
};

static unsigned char *field_of(ModelVariables *v, uint32_t vr) {
    return (unsigned char *)v + model_variables[vr].offset;
}

static double value_of(const ModelVariables *v, uint32_t vr) {
    const unsigned char *f = (const unsigned char *)v + model_variables[vr].offset;
    return model_variables[vr].type == VT_REAL ? *(const double *)f : (double)*(const int32_t *)f;
}

static void start_values(ModelVariables *v) {
    for (uint32_t i = 0; i < MODEL_N_VARIABLES; i++) {
        unsigned char *f = field_of(v, i);
        if (model_variables[i].type == VT_REAL) *(double *)f = model_variables[i].start;
        else *(int32_t *)f = (int32_t)model_variables[i].start;
    }
}

static LoopPart *part_create(const Host *host) {
    LoopPart *p = (LoopPart *)host->alloc(host->ctx, 1, sizeof(LoopPart));
    if (!p) return NULL;
    p->host = *host;
    p->model = model_new(host);
    if (!p->model) {
        host->dealloc(host->ctx, p);
        return NULL;
    }
    start_values(&p->v);
    return p;
}

static void part_destroy(LoopPart *p) {
    if (!p) return;
    model_free(p->model);
    p->host.dealloc(p->host.ctx, p);
}

static void part_reset(LoopPart *p) {
    model_reset(p->model);
    start_values(&p->v);
}

static void part_set(LoopPart *p, uint32_t vr, double x) {
    unsigned char *f = field_of(&p->v, vr);
    if (model_variables[vr].type == VT_REAL) *(double *)f = x;
    else *(int32_t *)f = (int32_t)x;
}

static double part_get(const LoopPart *p, uint32_t vr) { return value_of(&p->v, vr); }

static ModelStatus part_initialize(LoopPart *p, const Experiment *x) { return model_initialize(p->model, &p->v, x); }

static ModelStatus part_do_step(LoopPart *p, double t, double h) { return model_do_step(p->model, &p->v, t, h); }

static void part_state_write(const LoopPart *p, BlobWriter *w) {
    blob_put_u64(w, sizeof(ModelVariables));
    blob_put(w, &p->v, sizeof(ModelVariables));
    model_state_write(p->model, w);
}

/* The part's variables from r, each in its domain as the wrapper requires of its own (an output
   finite, a Boolean 0 or 1); 0 if not. */
static int variables_ok(BlobReader *r, ModelVariables *v) {
    uint64_t size = blob_get_u64(r);
    blob_get(r, v, sizeof *v);
    if (r->failed || size != sizeof(ModelVariables)) return 0;
    for (uint32_t i = 0; i < MODEL_N_VARIABLES; i++) {
        const VariableInfo *info = &model_variables[i];
        double x = value_of(v, i);
        int ok = info->causality == CAUS_OUTPUT ? isfinite(x) : (isfinite(x) && x >= info->min && x <= info->max);
        if (info->type == VT_BOOLEAN) ok = x == 0.0 || x == 1.0;
        if (!ok) return 0;
    }
    return 1;
}

static ModelStatus part_state_read(LoopPart *p, const Experiment *x, BlobReader *r, int apply) {
    ModelVariables v;
    if (!variables_ok(r, &v)) MODEL_FAIL(&p->host, "the state of %s is truncated or holds an invalid value",
                                         MODEL_IDENTIFIER_STRING);
    if (model_state_read(p->model, &v, x, r, apply) != MODEL_OK) return MODEL_ERROR;
    if (apply) p->v = v;
    return MODEL_OK;
}

#define part_api FMU_NAME(part_api)
const PartApi part_api = {
    MODEL_IDENTIFIER_STRING, part_create, part_destroy, part_reset, part_set, part_get, part_initialize,
    part_do_step, part_state_write, part_state_read,
};
