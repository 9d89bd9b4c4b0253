/* Numbers the models and the wrappers share, each defined once. */
#ifndef MODEL_CONSTANTS_H
#define MODEL_CONSTANTS_H

#define MODEL_PI 3.14159265358979323846 /* C99's <math.h> has no M_PI */

/* Two instants within MODEL_TIME_TOLERANCE * max(1, |t|) seconds are one: the round-off of a
   master that accumulates t += H, or shortens its last step to land on the stop time. The
   master's own rule (cosim/timeline.py, TIME_TOLERANCE) is the same number, which a test holds. */
#define MODEL_TIME_TOLERANCE 1e-9

#endif /* MODEL_CONSTANTS_H */
