/* The rule checks generated into model_interface.h, run alone: each line of stdin is a
   parameter set (name=value ...) over the declared starts; each line of stdout says what
   MODEL_CHECK_RULES (at initialisation) and MODEL_CHECK_TUNABLE_RULES (before a step) make
   of it: "ok" or the message, separated by a tab. tests/test_rules.py compares it with Python. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* what model.h gives the model's code: here a failure prints its message */
#define MODEL_FAIL(host, ...)          \
    do {                               \
        (void)(host);                  \
        printf(__VA_ARGS__);           \
        return 1;                      \
    } while (0)

#include "model_interface.h"

static int at_initialisation(const ModelVariables *v) {
    MODEL_CHECK_RULES(0, v);
    return 0;
}

static int before_a_step(const ModelVariables *v) {
    MODEL_CHECK_TUNABLE_RULES(0, v);
    return 0;
}

static void set(ModelVariables *v, const char *name, double value) {
    for (int i = 0; i < MODEL_N_VARIABLES; i++) {
        const VariableInfo *row = &model_variables[i];
        if (strcmp(row->name, name) != 0) continue;
        char *at = (char *)v + row->offset;
        if (row->type == VT_REAL) *(double *)at = value;
        else *(int32_t *)at = (int32_t)value;
        return;
    }
    fprintf(stderr, "no variable %s\n", name);
    exit(2);
}

int main(void) {
    char line[65536];
    while (fgets(line, sizeof line, stdin)) {
        ModelVariables v;
        memset(&v, 0, sizeof v);
        for (int i = 0; i < MODEL_N_VARIABLES; i++) set(&v, model_variables[i].name, model_variables[i].start);
        for (char *item = strtok(line, " \n"); item; item = strtok(NULL, " \n")) {
            char *eq = strchr(item, '=');
            if (!eq) return 2;
            *eq = '\0';
            set(&v, item, strtod(eq + 1, NULL));
        }
        if (!at_initialisation(&v)) printf("ok");
        printf("\t");
        if (!before_a_step(&v)) printf("ok");
        printf("\n");
    }
    return 0;
}
