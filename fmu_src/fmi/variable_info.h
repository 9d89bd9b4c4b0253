/* The shape of one row of a model's variable table (model_interface.c, generated from the
   Python declaration). The FMI wrappers check every get and set against these rows. */
#ifndef VARIABLE_INFO_H
#define VARIABLE_INFO_H

#include <stddef.h>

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

#endif /* VARIABLE_INFO_H */
