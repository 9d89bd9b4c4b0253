/* The shape of one row of a model's variable table (model_interface.c, generated from the
   Python declaration). The FMI wrappers check every get and set against these rows. */
#ifndef VARIABLE_INFO_H
#define VARIABLE_INFO_H

#include <stddef.h>
#include <stdint.h>

typedef enum { VT_REAL, VT_INTEGER, VT_BOOLEAN } VarType;
typedef enum { CAUS_PARAMETER, CAUS_INPUT, CAUS_OUTPUT, CAUS_LOCAL } Causality;
typedef enum { VAR_CONSTANT, VAR_FIXED, VAR_TUNABLE, VAR_DISCRETE, VAR_CONTINUOUS } Variability;

typedef struct {
    const char *name;
    VarType type;
    Causality causality;
    Variability variability;
    size_t offset;    /* of the field in ModelVariables */
    double start;     /* Integer and Boolean values are held as doubles here */
    double min, max;  /* inclusive, as in FMI; -INFINITY / INFINITY when unbounded (a value
                         is always finite, so an infinity is never inside) */
} VariableInfo;

/* The getters' and setters' fast path for scalar Reals (model_fast, beside model_variables and
   generated from the same declaration): per value reference the field's offset, who may write
   it, and its bounds made finite, so that a value is accepted by two comparisons and a mask
   test where the general path takes a dozen checks of a VariableInfo row. Only acceptance is
   decided here: whatever fails goes through the general checks, which give the refusal and its
   message (and would accept what this is too strict for). The write classes follow
   core_write_allowed's rules; each wrapper maps them to the states that allow them. */
typedef enum {
    FAST_OTHER,   /* not a scalar Real (an Integer, a Boolean, an FMI 3.0 array): the general path */
    FAST_READ,    /* a Real never written: an output, a local, a constant */
    FAST_FIXED,   /* a fixed parameter: written until initialisation ends */
    FAST_TUNABLE, /* a tunable parameter */
    FAST_INPUT,   /* an input (the only variables written in Model Exchange's continuous-time mode) */
    FAST_N_CLASSES
} FastClass;

typedef struct {
    double lo, hi;   /* [min, max] with -DBL_MAX / DBL_MAX for an infinite bound: lo <= x && x <= hi
                        is then false for a NaN and an infinity too, so no isfinite is needed */
    uint32_t offset; /* of the field in ModelVariables */
    uint32_t cls;    /* a FastClass */
} FastRow;

#endif /* VARIABLE_INFO_H */
