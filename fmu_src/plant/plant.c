/* DSRV depth plane with conventional and internal waves (docs/models.md section 1).

   State X = [w, q, theta, z, wave x1, wave x2, strong x1, strong x2, delta]. Each wave filter is
   h(s) = K s / (s^2 + 2 zeta w0 s + w0^2) in the realisation x1' = x2,
   x2' = -w0^2 x1 - 2 zeta w0 x2 + n, output K x2, with K = 2 zeta w0 sigma. The disturbance
   d = K_w x2_wave + strong K_s x2_strong + current enters dz/dt (E = [0, 0, 0, 1]); `current`
   is a constant vertical current (default 0). delta is the stern-plane angle: with
   servo_tau > 0 a first-order servo, delta' = (u - delta) / servo_tau, drives the vehicle
   (B delta); with servo_tau = 0, the default, the vehicle takes u itself (B u) and delta's row
   and column are zeros, so the transition's nonzeros, and every result, are those of the
   8-state model (delta then only mirrors u).

   Integration is exact: over an internal step of length dt the held inputs V = [u, n_wave,
   n_strong, 1] (the last carries the constant current) and the state advance as
   X+ = Phi X + Gamma V, where [[Phi, Gamma], [0, I]] = expm([[F, G], [0, 0]] dt). The
   exponential is computed by scaling and squaring with a degree-18 Taylor core: the scaled
   matrix has 1-norm <= 1/2, so the truncation error is below 0.5^19 / 19! * e^0.5 ~ 3e-23
   relative, far under rounding; what remains is rounding, about
   (squarings + 18) unit roundoffs times the growth of the squarings, ~1e-15 here. F depends on
   the gate `strong`, so transitions are cached per (gate, dt): a new pair costs one
   exponential (no heap), the common case none.

   Noise: the sea is a function of time and seed alone, whatever the importer's step. Time
   from the start is cut into cells of h_int; each cell holds one N(0, noise_psd / h_int)
   sample per filter, both from one Box-Muller pair of the instance's xoshiro256** generator
   (seeded by splitmix64 from `seed`; the pair's sine and cosine without libm, sincos_turn),
   drawn in cell order whether or not the internal wave is gated on, so the sea depends
   neither on the mission timeline nor on the communication step. A communication step is integrated exactly piece by piece: up to each cell boundary
   inside it, then the part of the last cell it reaches (the instance keeps where in its cell
   it stands, and that cell's sample). A step that is a multiple of h_int is whole cells:
   one piece of h_int each, the results of integrating by h_int. A piece that ends within
   1e-9 h_int of a cell's end reaches it (the round-off of the master's times), and a rest
   shorter than that is no piece.

   Model Exchange: the same X, held by the importer's integrator in the state variables
   (model_state_vr: w, q, theta, z, the four filter states, servo_delta), with dX/dt = F X + G V
   from the same augmented matrix and the inputs at that instant; the noise cells are time
   events (start + k h_int), each drawing the next cell's samples, in the same order, so the sea
   is the co-simulation's. */

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "model.h"

/* X's entries: the vehicle's four, the two wave filters', the stern-plane angle */
enum { X_W, X_Q, X_THETA, X_Z, X_WAVE1, X_WAVE2, X_STRONG1, X_STRONG2, X_DELTA, NX };
#define N_VEHICLE 4 /* w, q, theta, z: A is N_VEHICLE x N_VEHICLE */
/* The columns of the augmented matrix past X's: the held inputs V = [u, n_wave, n_strong, 1] */
enum { V_U = NX, V_NOISE_WAVE, V_NOISE_STRONG, V_ONE, NA };
#define NV (NA - NX)
#define RNG_WORDS 4 /* xoshiro256**'s state */
#define N_CACHE 4
#define TAYLOR_DEGREE 18
#define MAX_INTERNAL_STEPS 100000000.0

typedef struct {
    int used;
    int fixed; /* every nonzero lies in the default vehicle's pattern: step_fixed takes it */
    double gate, dt;
    uint64_t last_use;
    /* [Phi | Gamma's first NV - 1 columns], and each row's columns without its exact zeros, in
       column order: a zero times a finite value adds a zero, which leaves a sum as it is (a sum
       that starts at +0 is never -0), so the step gives the dense product's bits with a third of
       its work (the vehicle's, the two wave filters' blocks and the disturbance's column are all
       that is not zero): written out for the default vehicle's pattern (step_fixed), through the
       column lists for any other. */
    double e[NX][V_ONE];
    int nonzero[NX];
    unsigned char column[NX][V_ONE];
    double current[NX]; /* Gamma's last column: the current's input is 1 */
} Transition;

struct ModelState {
    Host host;
    int initialised;
    double x[NX];
    uint64_t rng[RNG_WORDS];
    double gate;      /* strong, as used over the last step */
    double u_applied; /* u after the limit, as used over the last step */
    double cell_pos;  /* how far into its noise cell the instance stands, in [0, h_int) */
    int have_noise;   /* the current cell's samples are drawn (noise) */
    double noise[2];  /* the current cell's samples: conventional, internal wave */
    double start;     /* Model Exchange: the start time, from which the cells are counted */
    uint64_t cell;    /* Model Exchange: the current cell's index */
    uint64_t clock;   /* for the cache's least-recently-used choice */
    Transition *last; /* the transition used last: a step's pieces are mostly whole cells */
    Transition cache[N_CACHE];
    /* Derived once from the parameters, which are fixed after initialisation (model_initialize,
       and model_state_read, whose variables are the ones the run goes on with): the same
       expressions the step evaluated each time, so the same bits. */
    double noise_sd;          /* sqrt(noise_psd / h_int): a cell sample's standard deviation, or 0 */
    double k_wave, k_strong;  /* the filters' output gains K (0 without waves) */
    double tol;               /* MODEL_TIME_TOLERANCE * h_int: the round-off of the master's times */
    int servo;                /* servo_tau > 0 */
    int has_current;          /* current != 0: Gamma's last column is added */
};

/* ---------------------------------------------------------------- random numbers */

static uint64_t splitmix64(uint64_t *s) {
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static uint64_t xoshiro256ss(uint64_t s[RNG_WORDS]) {
    uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

static void seed_rng(uint64_t s[RNG_WORDS], uint64_t seed) {
    for (int i = 0; i < RNG_WORDS; i++) s[i] = splitmix64(&seed);
}

/* sin(2 pi u) and cos(2 pi u) for u = k 2^-53 (0 <= k < 2^53), without libm and without a
   branch: k's top two bits are the quadrant and the next one the half of it, so that the angle
   left, pi/2 x with x = (that half's own bits or their complement) 2^-51 in [0, 1/2], is exact;
   sin(pi/2 x) / x and cos(pi/2 x) are their Taylor series in x^2 (to x^22) economised on
   [0, 1/4] by Chebyshev polynomials to 7 and 8 terms, which moves them by less than 5e-18 and
   3e-20 (exact rational arithmetic, then each coefficient rounded), evaluated by Horner;
   the quadrant and the half swap the two and set their signs. The result is within 1.7 units in
   the last place of the exact value (1.54 measured), and the same bits on every platform (no
   libm). It replaced libm's sincos of the rounded angle 2 pi u, which is off by up to half a unit
   of the angle (4.4e-16 near 2 pi) and by the rounding of 2 pi (2.4e-16): the two differ by less
   than 1e-15 (7.2e-16 measured; tests/c/plant_noise_check.c). libm's sincos branches on the
   angle's range and quadrant, which a random angle leaves the branch predictor to guess: 27 ns a
   call on this project's machine (14 ns with the angles sorted; sorting a cell batch's angles
   cost what it saved), against about 8 ns for these (tests/benchmarks/bench_plant_floor.py). */
static void sincos_turn(uint64_t k, double *sin_out, double *cos_out) {
    const uint64_t quadrant = k >> 51, r = k & ((UINT64_C(1) << 51) - 1), upper = r >> 50;
    const uint64_t mask = (uint64_t)0 - upper; /* all ones in the upper half: mirrored, x = 1 - t */
    const double x = (double)((((UINT64_C(1) << 51) - r) & mask) | (r & ~mask)) * 0x1.0p-51;
    const double x2 = x * x;
    double s = 5.633936132273835e-08; /* the x^13 coefficient, down to x's (pi/2) */
    s = s * x2 - 3.5986433706134926e-06;
    s = s * x2 + 0.00016044115074714992;
    s = s * x2 - 0.004681754132341619;
    s = s * x2 + 0.07969262624604304;
    s = s * x2 - 0.6459640975062443;
    s = (s * x2 + 1.5707963267948966) * x;
    double c = -6.32125892103571e-09; /* the x^14 coefficient, down to 1 */
    c = c * x2 + 4.710609744708149e-07;
    c = c * x2 - 2.5202036771077323e-05;
    c = c * x2 + 0.0009192602741832609;
    c = c * x2 - 0.02086348076331122;
    c = c * x2 + 0.2536695079010467;
    c = c * x2 - 1.2337005501361697;
    c = c * x2 + 1.0;
    /* the quadrant q's angle q pi/2 + theta: sin is +-sin(theta) or +-cos(theta), swapped in an odd
       quadrant and again in a mirrored half; sin negative in quadrants 2 and 3, cos in 1 and 2 */
    uint64_t sb, cb;
    memcpy(&sb, &s, sizeof sb);
    memcpy(&cb, &c, sizeof cb);
    const uint64_t swap = (uint64_t)0 - ((upper ^ quadrant) & 1);
    const uint64_t sin_bits = ((cb & swap) | (sb & ~swap)) ^ ((quadrant >> 1) << 63);
    const uint64_t cos_bits = ((sb & swap) | (cb & ~swap)) ^ (((quadrant ^ (quadrant >> 1)) & 1) << 63);
    memcpy(sin_out, &sin_bits, sizeof sin_bits);
    memcpy(cos_out, &cos_bits, sizeof cos_bits);
}

/* Two independent standard normals (Box-Muller): u1 in (0, 1] keeps the log finite, u2 = k 2^-53. */
static void normal_pair(uint64_t s[RNG_WORDS], double *a, double *b) {
    double u1 = ((xoshiro256ss(s) >> 11) + 1) * 0x1.0p-53;
    uint64_t k = xoshiro256ss(s) >> 11;
    double r = sqrt(-2.0 * log(u1)), sin_2pi_u2, cos_2pi_u2;
    sincos_turn(k, &sin_2pi_u2, &cos_2pi_u2);
    *a = r * cos_2pi_u2;
    *b = r * sin_2pi_u2;
}

/* ---------------------------------------------------------------- exact discretisation */

/* The top NX rows of a b. Every matrix here is [[., .], [0, 0]] (the augmented one) or
   [[., .], [0, I]] (its exponential and the Taylor partial sums): b's last NV rows are the
   identity's, so the k >= NX terms of a row are a[i][j] alone (j >= NX) or nothing, and the
   product's last NV rows are b's. A third of the work of the whole product, and the same sums
   in the same order, zeros left out. (C99 cannot pass 2-D arrays as const.) */
static void matmul_top(double a[NA][NA], double b[NA][NA], double out[NA][NA]) {
    for (int i = 0; i < NX; i++)
        for (int j = 0; j < NA; j++) {
            double sum = 0.0;
            for (int k = 0; k < NX; k++) sum += a[i][k] * b[k][j];
            out[i][j] = j < NX ? sum : sum + a[i][j];
        }
}

/* out = expm(m) for the augmented m: scaling and squaring, Taylor core in Horner form. */
static void expm(double m[NA][NA], double out[NA][NA]) {
    double norm = 0.0;
    for (int j = 0; j < NA; j++) {
        double col = 0.0;
        for (int i = 0; i < NA; i++) col += fabs(m[i][j]);
        norm = fmax(norm, col);
    }
    int squarings = norm > 0.5 ? (int)ceil(log2(norm / 0.5)) : 0;
    double scale = ldexp(1.0, -squarings);
    double a[NA][NA], t[NA][NA], tmp[NA][NA];
    for (int i = 0; i < NA; i++)
        for (int j = 0; j < NA; j++) {
            a[i][j] = m[i][j] * scale;
            t[i][j] = i == j;
        }
    for (int k = TAYLOR_DEGREE; k >= 1; k--) { /* t = I + a t / k; its last rows stay I's */
        matmul_top(a, t, tmp);
        for (int i = 0; i < NX; i++)
            for (int j = 0; j < NA; j++) t[i][j] = (i == j) + tmp[i][j] / k;
    }
    for (int s = 0; s < squarings; s++) {
        matmul_top(t, t, tmp);
        memcpy(t, tmp, sizeof(double) * NX * NA);
    }
    memcpy(out, t, sizeof t);
}

static double wave_gain(const ModelVariables *v, double sigma) {
    return v->waves ? 2.0 * v->zeta * v->w0 * sigma : 0.0;
}

/* [[F, G], [0, 0]] for the gate value `gate`. */
static void augmented_matrix(const ModelVariables *v, double gate, double m[NA][NA]) {
    memset(m, 0, sizeof(double) * NA * NA);
    const int servo = v->servo_tau > 0.0;
    for (int i = 0; i < N_VEHICLE; i++) {
        for (int j = 0; j < N_VEHICLE; j++) m[i][j] = v->A[i][j];
        m[i][servo ? X_DELTA : V_U] = v->B[i];
    }
    if (servo) {
        m[X_DELTA][X_DELTA] = -1.0 / v->servo_tau;
        m[X_DELTA][V_U] = 1.0 / v->servo_tau;
    }
    m[X_Z][X_WAVE2] = wave_gain(v, v->sigma_w);
    m[X_Z][X_STRONG2] = gate * wave_gain(v, v->sigma_w_strong);
    for (int f = X_WAVE1; f <= X_STRONG1; f += 2) { /* the two wave filters */
        m[f][f + 1] = 1.0;
        m[f + 1][f] = -v->w0 * v->w0;
        m[f + 1][f + 1] = -2.0 * v->zeta * v->w0;
    }
    m[X_WAVE2][V_NOISE_WAVE] = 1.0;
    m[X_STRONG2][V_NOISE_STRONG] = 1.0;
    m[X_Z][V_ONE] = v->current; /* with current = 0 the column is zero, and so is its Gamma column */
}

/* The nonzeros a row of [Phi | Gamma's first NV - 1 columns] has for the default vehicle, whose
   A has a zero z column (w, q and theta do not depend on the depth): the vehicle's rows take w,
   q, theta, delta (with a servo) and u; the depth's row everything but the current's column;
   each filter's rows its own two states and its noise; delta's row itself (1 without a servo: the
   exponential of a zero row; the row is then u_applied) and, with a servo, u.
   A transition whose nonzeros lie in it (gate off, no waves, no servo: fewer) takes step_fixed. */
#define BIT(j) (1u << (j))
static unsigned fixed_pattern(int row, int servo) {
    const unsigned delta = servo ? BIT(X_DELTA) : 0u;
    switch (row) {
    case X_W: case X_Q: case X_THETA: return BIT(X_W) | BIT(X_Q) | BIT(X_THETA) | delta | BIT(V_U);
    case X_Z: return (BIT(X_DELTA) - 1u) | delta | BIT(V_U) | BIT(V_NOISE_WAVE) | BIT(V_NOISE_STRONG);
    case X_WAVE1: case X_WAVE2: return BIT(X_WAVE1) | BIT(X_WAVE2) | BIT(V_NOISE_WAVE);
    case X_STRONG1: case X_STRONG2: return BIT(X_STRONG1) | BIT(X_STRONG2) | BIT(V_NOISE_STRONG);
    default: return BIT(X_DELTA) | (servo ? BIT(V_U) : 0u);
    }
}

/* The cached transition for (gate, dt), or a new one in the least recently used slot. */
static Transition *transition_lookup(ModelState *m, const ModelVariables *v, double gate, double dt) {
    Transition *slot = &m->cache[0];
    for (int i = 0; i < N_CACHE; i++) {
        Transition *c = &m->cache[i];
        if (c->used && c->gate == gate && c->dt == dt) {
            c->last_use = ++m->clock;
            return m->last = c;
        }
        if (!c->used || c->last_use < slot->last_use) slot = c;
    }
    double mat[NA][NA], e[NA][NA];
    augmented_matrix(v, gate, mat);
    for (int i = 0; i < NA; i++)
        for (int j = 0; j < NA; j++) mat[i][j] *= dt;
    expm(mat, e);
    slot->fixed = 1;
    for (int i = 0; i < NX; i++) {
        slot->current[i] = e[i][V_ONE];
        slot->nonzero[i] = 0;
        for (int j = 0; j < V_ONE; j++) { /* e's columns: Phi's, then Gamma's */
            double a = slot->e[i][j] = e[i][j];
            if (a != 0.0) {
                slot->column[i][slot->nonzero[i]++] = (unsigned char)j;
                if (!(fixed_pattern(i, m->servo) & BIT(j))) slot->fixed = 0;
            }
        }
    }
    slot->used = 1;
    slot->gate = gate;
    slot->dt = dt;
    slot->last_use = ++m->clock;
    m->host.log(m->host.ctx, MODEL_OK, LOG_CATEGORY_logEvents,
                "transition for dt = %.17g s, strong = %g computed", dt, gate);
    return m->last = slot;
}

static inline const Transition *transition(ModelState *m, const ModelVariables *v, double gate, double dt) {
    Transition *last = m->last;
    if (last && last->gate == gate && last->dt == dt) { /* the common case: as the last piece */
        last->last_use = ++m->clock;
        return last;
    }
    return transition_lookup(m, v, gate, dt);
}

/* The current cell's noise samples, drawn on entering it. */
static void draw_cell(ModelState *m, const ModelVariables *v) {
    m->noise[0] = m->noise[1] = 0.0;
    if (v->waves) {
        normal_pair(m->rng, &m->noise[0], &m->noise[1]);
        m->noise[0] *= m->noise_sd;
        m->noise[1] *= m->noise_sd;
    }
    m->have_noise = 1;
}

/* The rows of step_fixed, each sum in column order from +0 (as the sparse loop's). The state
   comes in as scalars (ModelState's x, read once): read through an array, the compiler copied it
   in 16-byte blocks, loads that wait for the last step's 8-byte stores of the same state. */
static inline double vehicle_row(const double r[V_ONE], double w, double q, double theta, double delta, double u,
                                 const int servo) {
    double sum = 0.0 + r[X_W] * w;
    sum += r[X_Q] * q;
    sum += r[X_THETA] * theta;
    if (servo) sum += r[X_DELTA] * delta;
    return sum + r[V_U] * u;
}

static inline double filter_row(const double r[V_ONE], int first, double x1, double x2, int noise, double n) {
    return 0.0 + r[first] * x1 + r[first + 1] * x2 + r[noise] * n;
}

/* x = Phi x + Gamma [u, n_wave, n_strong] over fixed_pattern's entries, written out: the sums
   of the sparse loop in internal_step with the pattern's entries a transition lacks (e.g. the
   internal wave's with the gate off) added as zeros, which leave them as they are. Inlined with
   servo a constant, once for each case; without a servo delta's row is left to the caller. */
#if defined(__GNUC__)
__attribute__((always_inline))
#endif
static inline void step_fixed(const double e[NX][V_ONE], double x[NX], double u, double n_wave, double n_strong,
                              const int servo) {
    const double w = x[X_W], q = x[X_Q], theta = x[X_THETA], z = x[X_Z], wave1 = x[X_WAVE1], wave2 = x[X_WAVE2],
                 strong1 = x[X_STRONG1], strong2 = x[X_STRONG2], delta = x[X_DELTA];
    const double *r = e[X_Z];
    double depth = 0.0 + r[X_W] * w;
    depth += r[X_Q] * q;
    depth += r[X_THETA] * theta;
    depth += r[X_Z] * z;
    depth += r[X_WAVE1] * wave1;
    depth += r[X_WAVE2] * wave2;
    depth += r[X_STRONG1] * strong1;
    depth += r[X_STRONG2] * strong2;
    if (servo) depth += r[X_DELTA] * delta;
    depth += r[V_U] * u;
    depth += r[V_NOISE_WAVE] * n_wave;
    x[X_Z] = depth + r[V_NOISE_STRONG] * n_strong;
    x[X_W] = vehicle_row(e[X_W], w, q, theta, delta, u, servo);
    x[X_Q] = vehicle_row(e[X_Q], w, q, theta, delta, u, servo);
    x[X_THETA] = vehicle_row(e[X_THETA], w, q, theta, delta, u, servo);
    x[X_WAVE1] = filter_row(e[X_WAVE1], X_WAVE1, wave1, wave2, V_NOISE_WAVE, n_wave);
    x[X_WAVE2] = filter_row(e[X_WAVE2], X_WAVE1, wave1, wave2, V_NOISE_WAVE, n_wave);
    x[X_STRONG1] = filter_row(e[X_STRONG1], X_STRONG1, strong1, strong2, V_NOISE_STRONG, n_strong);
    x[X_STRONG2] = filter_row(e[X_STRONG2], X_STRONG1, strong1, strong2, V_NOISE_STRONG, n_strong);
    x[X_DELTA] = servo ? 0.0 + e[X_DELTA][X_DELTA] * delta + e[X_DELTA][V_U] * u : 0.0;
}

/* dt of the current cell, its samples and u held. */
static void internal_step(ModelState *m, const ModelVariables *v, double dt) {
    const Transition *tr = transition(m, v, m->gate, dt);
    double *next = m->x; /* each path reads the state before it writes it */
    if (tr->fixed && m->servo) step_fixed(tr->e, next, m->u_applied, m->noise[0], m->noise[1], 1);
    else if (tr->fixed) step_fixed(tr->e, next, m->u_applied, m->noise[0], m->noise[1], 0);
    else { /* another vehicle: the rows' nonzeros as they are */
        double in[V_ONE]; /* the state, then the held inputs u and the two noise samples */
        memcpy(in, m->x, sizeof m->x);
        in[V_U] = m->u_applied, in[V_NOISE_WAVE] = m->noise[0], in[V_NOISE_STRONG] = m->noise[1];
        for (int i = 0; i < NX; i++) {
            double sum = 0.0;
            for (int k = 0; k < tr->nonzero[i]; k++) sum += tr->e[i][tr->column[i][k]] * in[tr->column[i][k]];
            next[i] = sum;
        }
    }
    if (m->has_current) /* its input is 1: Gamma's last column, added as it is */
        for (int i = 0; i < NX; i++) next[i] += tr->current[i];
    if (!m->servo) next[X_DELTA] = m->u_applied; /* no servo: the plane is where commanded */
}

/* fmax(-u_max, fmin(u_max, u)) for the finite u and u_max >= 0 the wrapper lets through, signed
   zeros included, without two calls into libm a step. */
static double limited(const ModelVariables *v) {
    const double upper = v->u_max < v->u ? v->u_max : v->u;
    return -v->u_max > upper ? -v->u_max : upper;
}

static void set_outputs(const ModelState *m, ModelVariables *v) {
    v->w = m->x[X_W];
    v->q = m->x[X_Q];
    v->theta = m->x[X_THETA];
    v->theta_deg = m->x[X_THETA] * (180.0 / MODEL_PI);
    v->z = m->x[X_Z];
    v->d_wave = m->k_wave * m->x[X_WAVE2];
    v->d_strong = m->k_strong * m->x[X_STRONG2];
    v->d = v->d_wave + m->gate * v->d_strong + v->current;
    v->u_applied = m->u_applied;
    v->delta = m->x[X_DELTA];
    v->wave_x1 = m->x[X_WAVE1]; /* the states Model Exchange adds to the outputs' */
    v->wave_x2 = m->x[X_WAVE2];
    v->strong_x1 = m->x[X_STRONG1];
    v->strong_x2 = m->x[X_STRONG2];
    v->servo_delta = m->servo ? m->x[X_DELTA] : 0.0;
}

/* What the step takes from the parameters, once (the fields' comment in ModelState). */
static void derive(ModelState *m, const ModelVariables *v) {
    m->noise_sd = v->waves ? sqrt(v->noise_psd / v->h_int) : 0.0;
    m->k_wave = wave_gain(v, v->sigma_w);
    m->k_strong = wave_gain(v, v->sigma_w_strong);
    m->tol = MODEL_TIME_TOLERANCE * v->h_int;
    m->servo = v->servo_tau > 0.0;
    m->has_current = v->current != 0.0;
}

/* ---------------------------------------------------------------- model API */

MODEL_SINGLE_BLOCK_LIFECYCLE

ModelStatus model_initialize(ModelState *m, ModelVariables *v, const Experiment *x) {
    model_reset(m); /* parameters may have changed: no cached transition survives */
    derive(m, v);
    memset(m->x, 0, sizeof m->x);
    for (int i = 0; i < N_VEHICLE; i++) m->x[i] = v->x0[i];
    seed_rng(m->rng, (uint64_t)v->seed);
    m->gate = v->strong;
    m->u_applied = limited(v);
    if (v->servo_tau == 0.0) m->x[X_DELTA] = m->u_applied; /* a servo starts at neutral (0) */
    m->cell_pos = 0.0;
    m->have_noise = 0;
    m->start = x->start_time;
    m->cell = 0;
    m->initialised = 1;
    set_outputs(m, v);
#if MODEL_N_STATES > 0
    return model_me_update(m, v, x->start_time); /* the derivatives too, for a Model Exchange importer */
#else
    return MODEL_OK;
#endif
}

ModelStatus model_do_step(ModelState *m, ModelVariables *v, double t, double h) {
    (void)t;
    double ratio = h / v->h_int;
    if (ratio > MAX_INTERNAL_STEPS) {
        MODEL_FAIL(&m->host, "a step of %g s is %.3g internal steps of h_int = %g s: too many", h, ratio, v->h_int);
    }
    const double tol = m->tol; /* the round-off of the master's times (header) */
    m->gate = v->strong;
    m->u_applied = limited(v);
    for (double left = h; left > tol;) {
        if (!m->have_noise) draw_cell(m, v);
        const double room = v->h_int - m->cell_pos;
        if (left >= room - tol) { /* to the cell's end: the next piece is in the next cell */
            internal_step(m, v, room);
            left -= room;
            m->cell_pos = 0.0;
            m->have_noise = 0;
        } else {
            internal_step(m, v, left);
            m->cell_pos += left;
            left = 0.0;
        }
    }
    set_outputs(m, v);
    return MODEL_OK;
}

/* ---------------------------------------------------------------- Model Exchange
   (in a build whose wrapper offers it: FMI 2.0) */

#if MODEL_N_STATES > 0
ModelStatus model_me_update(ModelState *m, ModelVariables *v, double t) {
    (void)t; /* time enters through the events alone */
    const double state[NX] = { v->w, v->q, v->theta, v->z, v->wave_x1, v->wave_x2, v->strong_x1, v->strong_x2,
                               v->servo_delta };
    memcpy(m->x, state, sizeof state);
    m->gate = v->strong;
    m->u_applied = limited(v);
    if (v->servo_tau == 0.0) m->x[X_DELTA] = m->u_applied; /* no servo: the plane is where commanded */
    double f[NA][NA], in[NA];
    augmented_matrix(v, m->gate, f);
    memcpy(in, m->x, sizeof m->x);
    in[V_U] = m->u_applied, in[V_NOISE_WAVE] = m->noise[0], in[V_NOISE_STRONG] = m->noise[1], in[V_ONE] = 1.0;
    double der[NX];
    for (int i = 0; i < NX; i++) {
        double sum = 0.0;
        for (int j = 0; j < NA; j++) sum += f[i][j] * in[j];
        der[i] = sum;
    }
    v->der__w = der[X_W], v->der__q = der[X_Q], v->der__theta = der[X_THETA], v->der__z = der[X_Z];
    v->der__wave_x1 = der[X_WAVE1], v->der__wave_x2 = der[X_WAVE2];
    v->der__strong_x1 = der[X_STRONG1], v->der__strong_x2 = der[X_STRONG2];
    v->der__servo_delta = v->servo_tau > 0.0 ? der[X_DELTA] : 0.0;
    set_outputs(m, v);
    return MODEL_OK;
}

ModelStatus model_me_event(ModelState *m, ModelVariables *v, double t, double *next_time) {
    const double tol = MODEL_TIME_TOLERANCE * v->h_int; /* a cell's end reached by the master's sum of steps */
    double cells = (t - m->start) / v->h_int - (double)m->cell;
    if (cells > MAX_INTERNAL_STEPS) {
        MODEL_FAIL(&m->host, "an event at t = %g s is %.3g noise cells of h_int = %g s ahead: too many", t, cells,
                   v->h_int);
    }
    if (!m->have_noise) draw_cell(m, v); /* the first event: the first cell's samples */
    while (t >= m->start + (double)(m->cell + 1) * v->h_int - tol) { /* each cell entered: its samples */
        m->cell++;
        draw_cell(m, v);
    }
    *next_time = m->start + (double)(m->cell + 1) * v->h_int;
    return model_me_update(m, v, t);
}
#endif

/* Blob share: u64 initialised; f64 x[NX]; u64 rng[RNG_WORDS]; f64 gate; f64 u_applied; f64 cell_pos;
   u64 have_noise; f64 noise[2]; f64 start; u64 cell. The cache is not part of the state: it is rebuilt on demand. */

void model_state_write(const ModelState *m, BlobWriter *w) {
    blob_put_u64(w, (uint64_t)m->initialised);
    for (int i = 0; i < NX; i++) blob_put_f64(w, m->x[i]);
    for (int i = 0; i < RNG_WORDS; i++) blob_put_u64(w, m->rng[i]);
    blob_put_f64(w, m->gate);
    blob_put_f64(w, m->u_applied);
    blob_put_f64(w, m->cell_pos);
    blob_put_u64(w, (uint64_t)m->have_noise);
    for (int i = 0; i < 2; i++) blob_put_f64(w, m->noise[i]);
    blob_put_f64(w, m->start);
    blob_put_u64(w, m->cell);
}

ModelStatus model_state_read(ModelState *m, const ModelVariables *v, const Experiment *x, BlobReader *r,
                             int apply) {
    (void)x;
    uint64_t initialised = blob_get_u64(r);
    double state[NX], gate, u_applied, cell_pos, noise[2];
    uint64_t rng[RNG_WORDS], have_noise;
    for (int i = 0; i < NX; i++) state[i] = blob_get_f64(r);
    for (int i = 0; i < RNG_WORDS; i++) rng[i] = blob_get_u64(r);
    gate = blob_get_f64(r);
    u_applied = blob_get_f64(r);
    cell_pos = blob_get_f64(r);
    have_noise = blob_get_u64(r);
    for (int i = 0; i < 2; i++) noise[i] = blob_get_f64(r);
    double start = blob_get_f64(r);
    uint64_t cell = blob_get_u64(r);
    const char *why = NULL;
    if (r->failed) why = "truncated";
    else if (initialised > 1) why = "a bad 'initialised' flag";
    else if (initialised && !(rng[0] | rng[1] | rng[2] | rng[3])) why = "an all-zero generator state";
    else if (!(gate >= 0.0 && gate <= 1.0) || !(fabs(u_applied) <= v->u_max)) why = "inputs out of range";
    else if (!(cell_pos >= 0.0 && cell_pos < v->h_int) || have_noise > 1) why = "a bad place in the noise cell";
    else if (!isfinite(start) || cell > (uint64_t)1 << 53) why = "a bad noise cell";
    for (int i = 0; !why && i < NX; i++)
        if (!isfinite(state[i])) why = "a non-finite state";
    for (int i = 0; !why && i < 2; i++)
        if (!isfinite(noise[i])) why = "a non-finite noise sample";
    if (why) {
        MODEL_FAIL(&m->host, "plant state rejected: %s", why);
    }
    if (!apply) return MODEL_OK;
    model_reset(m);
    derive(m, v);
    memcpy(m->x, state, sizeof state);
    memcpy(m->rng, rng, sizeof rng);
    m->gate = gate;
    m->u_applied = u_applied;
    m->cell_pos = cell_pos;
    m->have_noise = (int)have_noise;
    memcpy(m->noise, noise, sizeof noise);
    m->start = start;
    m->cell = cell;
    m->initialised = (int)initialised;
    return MODEL_OK;
}
