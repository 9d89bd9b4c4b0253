/* A part of a composed model: one of the product's models compiled into the composed model's
   binary under its own external names (fmu_names.h), behind this API. Each part's code is one
   compilation unit, generated as <part id>_part.c: the part's model_interface.h (under its own
   name), its model sources, its variable table, the blob cursors and loop_part.inc. The composed
   model (loop.c) sees a part only through its PartApi, so the parts' ModelVariables, which all
   share that type name, never meet. */
#ifndef LOOP_PART_H
#define LOOP_PART_H

#include <stddef.h>
#include <stdint.h>
#include "model.h"

typedef struct LoopPart LoopPart; /* a part's model and variables (loop_part.c) */

typedef struct {
    const char *name; /* the part's model identifier */
    /* A new instance with the part's start values; NULL when out of memory. The Host is copied. */
    LoopPart *(*create)(const Host *host);
    void (*destroy)(LoopPart *p);
    void (*reset)(LoopPart *p); /* as created: no history, the start values */
    /* A variable of the part by its value reference, as a double (Integer and Boolean widened);
       the composed model's generator checked every reference and type. */
    void (*set)(LoopPart *p, uint32_t vr, double x);
    double (*get)(const LoopPart *p, uint32_t vr);
    ModelStatus (*initialize)(LoopPart *p, const Experiment *x);
    ModelStatus (*do_step)(LoopPart *p, double t, double h);
    /* The part's FMU state: its variables, then the model's share, checked as the wrapper checks
       its own (every variable in its domain) before the model reads its share. */
    void (*state_write)(const LoopPart *p, BlobWriter *w);
    ModelStatus (*state_read)(LoopPart *p, const Experiment *x, BlobReader *r, int apply);
} PartApi;

#endif /* LOOP_PART_H */
