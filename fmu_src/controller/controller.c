/* VD-SIFLC depth controller (docs/models.md section 2), and the SIFLC baseline as mode 1.

   A sampled controller with its own sample period h: sample n falls at t0 + n h (t0 = the
   start time). model_do_step(t, H), for any H > 0, takes every sample due in [t, t + H) with
   the inputs as the master set them at t (co-simulation's zero-order hold) and leaves the
   outputs at the command of the last sample taken, which holds until the next sample. At
   H = h that is one sample per step, read at t: a Gauss-Seidel master that steps the
   controller first has zero delay. The Grunwald-Letnikov derivative keeps the error history
   (the last N = memory / h samples, or every sample up to the stop time for memory = 0) in a
   mirrored ring, newest first, so that the window of the sum is always one contiguous run
   (gl_sum.h), and precomputed weights for each of the orders; both are allocated in
   model_initialize, so a step allocates nothing, and kept from run to run (WeightBlock). The sum
   takes its first GL_HEAD terms from the history and the rest from a few dozen exponential states
   that advance every sample
   (gl_tail.h): each weight past GL_HEAD within 1e-16 of the exact one. With fd_input = 1 the
   derivative takes -z instead of e (no set-point kick): a second ring of the same layout holds
   -z, and e's ring still serves the disturbance detector's e(t - tau). */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "model.h"
#include "gl_sum.h"
#include "gl_tail.h"

#define N_ORDERS GL_TAIL_ORDERS /* alpha1, alpha2, alpha3 (SIFLC: alpha_siflc alone) */
#define CACHE_LINE 64 /* bytes */
#define MAX_HISTORY 10000000u /* samples: 3 weight arrays of 80 MB and a history of 160 MB at most */
#define MAX_SAMPLES_PER_STEP 1e8 /* a step longer than this many samples is refused, not a hang */
#define SIGMOID_SLOPE 27.6    /* end sets: mu = 0.01 at |xi| = 2/3, 0.99 at |xi| = 1 */
#define END_SHIFT 0x1.226af33b1fdd3p+33 /* exp(SIGMOID_SLOPE * (5.0 / 6.0)) = e^23.000000000000004,
                                           correctly rounded: the end sets' centres as a factor */

/* Sizes that follow from the parameters and the experiment. */
typedef struct {
    size_t n_mem;    /* the sum runs over j = 0..n_mem */
    size_t n_sum;    /* n_mem + 1 rounded up to whole blocks of GL_LANES: the weights beyond are 0 */
    size_t ring_len; /* error samples kept: enough for the sum and for e(t - tau) */
    size_t n_tau;    /* tau in samples */
} Plan;

/* The tail's set-up, kept from run to run in two parts (set_up_tail), since a tuning's candidates
   differ in alpha3 alone and a robust run's seas in nothing the tail depends on, and an order's
   coefficients and their check were most of an initialisation (~35 us an order). The nodes, r_k,
   r_k^J and r_k^(N+1) depend on the window alone: */
typedef struct {
    int valid;
    size_t n_mem;            /* the window they were made for */
    size_t kept, n_states;   /* gl_tail_begin's: nodes kept directly, and all (0: the direct sum) */
    GlTail t;                /* gl_tail_begin's for n_mem with `any`: the nodes, the rest 0 */
} TailNodes;

/* and order slot i's coefficients, and the check's verdict on them, on the order and the window
   alone (gl_tail_order: the nodes are the window's, the exact weights the order's and the window's),
   each compared by its bits: the same operations on the same inputs, so a fresh instance's bits. */
typedef struct {
    int valid, passed;       /* made; its exponentials met the tolerance */
    double alpha;            /* the order they were made for */
    size_t n_mem;            /* and the window */
    double c[GL_TAIL_MAX];   /* gl_tail_order's c_k */
} TailOrder;

/* An order's weight block, kept across initialisations and fmi2Reset, as the histories are: a run
   initialises at least twice (at a read in initialisation mode after a set, and at
   exitInitializationMode), a tuning's candidates differ in alpha3 alone and a robust run's seas in
   nothing the weights depend on, and allocating, zeroing and refilling every buffer each time was
   most of an initialisation that sets up no new tail (exitInitializationMode in a tuning: 17 us,
   5 us with the buffers kept). The block is replaced only when its length changes; the weights
   (and n_live) are refilled only when the window or the order changed, h_pow taken again only when
   the order or h did, each compared by its bits: the same operations on the same inputs, so the
   same bits as a fresh instance's. */
typedef struct {
    double *block;  /* the allocation (NULL: none); the order's weights lie in it, on a cache line */
    size_t n_sum;   /* its length in weights (past the alignment's slack) */
    int filled;     /* the weights, n_live and h_pow are those of: */
    size_t n_mem;   /* the window the weights were filled for (zeros past it, up to n_sum) */
    double alpha;   /* the order */
    double h;       /* the sample period of h_pow = h^-alpha */
} WeightBlock;

/* What changes from sample to sample besides the error history. */
typedef struct {
    double ref_now, ref_before; /* current and previous reference */
    uint64_t have_event;    /* a t_c exists (a reference step or a large disturbance) */
    uint64_t n_c;           /* sample index of t_c */
    uint64_t r_above;       /* r > r_min at the last sample (for rising edges) */
    double rc_lag;          /* lagged scale factor, when scale_tau > 0 */
} Bookkeeping;

struct ModelState {
    Host host;
    int prepared;              /* initialised: a run's history and plan, which a saved state holds
                                  (the buffers may outlive it: kept for the next run, WeightBlock) */
    double t0;                 /* start time: sample n falls at t0 + n h */
    Plan plan;
    double *weights[N_ORDERS]; /* w_j(alpha_i), j = 0..n_mem, then zeros up to n_sum; 64-byte aligned */
    WeightBlock block[N_ORDERS]; /* the allocations they lie in, and what they hold; none past the
                                    run's orders (SIFLC keeps one) */
    double k_seen, k_scale;    /* 1 / sqrt(1 + k^2) of the k last seen (k is tunable) */
    double d_range_seen, d_scale; /* 1 / d_range of the d_range last seen (tunable) */
    double pwm_seen[2], pwm_high; /* D_PWM / 100 * T_PWM of the D_PWM, T_PWM last seen (both tunable) */
    double lag;                /* 1 - exp(-h / scale_tau), when scale_tau > 0 (both fixed) */
    double h_pow[N_ORDERS];    /* h^-alpha_i */
    size_t n_live[N_ORDERS];   /* the last j <= n_mem with w_j(alpha_i) != 0: an integer order's weights
                                  vanish past alpha, and the zeros' products add nothing to the sum */
    double order[N_ORDERS];    /* alpha_i; mode 1 uses order[0] = alpha_siflc only */
    double *hist;              /* 2 ring_len values: e(t_n) at slot(n) and slot(n) + ring_len */
    double *hist_fd;           /* the derivative's input: hist itself, or -z(t_n) in the same layout */
    size_t hist_len;           /* the length of hist (and of hist_fd), kept as the blocks are; 0: none */
    size_t pos;                /* slot(n): kept as the samples advance (a 64-bit n % ring_len each of the
                                  five look-ups a sample makes was a tenth of its time) */
    GlSum gl_sum;              /* the sum's implementation for this CPU (the same bits on every one) */
    GlTail tail;               /* the sum past GL_HEAD by exponentials (gl_tail.h), if tail.n > 0 */
    TailNodes tail_nodes;      /* the tail's nodes for the last window (TailNodes) */
    TailOrder tail_order[N_ORDERS]; /* and each order slot's coefficients, kept from run to run */
    uint64_t n;                /* samples taken */
    Bookkeeping bk;
};

/* ---------------------------------------------------------------- pieces of docs/models.md 2 */

/* The end sets' exp. Under the glibc floor (glibc_floor.h) exp is exp@GLIBC_2.2.5 (aarch64:
   @GLIBC_2.17), a compatibility wrapper around glibc's exp that adds the old SVID error handling:
   a call and a few tests more, about 1.5 ns of each of the two a sample. __exp_finite (GLIBC_2.15,
   aarch64 GLIBC_2.17: under the floor) is that same exp without the wrapper, on every glibc since
   2.15 (__ieee754_exp; on glibc 2.28 on, an alias of the new exp itself): the same value for every
   argument (overflow gives inf and underflow 0 either way), only without errno. Elsewhere (mingw-w64,
   musl, a build without the floor) it is exp. */
#if defined(GLIBC_FLOOR_VERSION) && defined(__x86_64__)
#define EXP_FINITE_VERSION "GLIBC_2.15"
#elif defined(GLIBC_FLOOR_VERSION) && defined(__aarch64__)
#define EXP_FINITE_VERSION "GLIBC_2.17"
#endif
#ifdef EXP_FINITE_VERSION
double __exp_finite(double x);
__asm__(".symver __exp_finite,__exp_finite@" EXP_FINITE_VERSION);
#define end_set_exp __exp_finite
#else
#define end_set_exp exp
#endif

/* fmax and fmin without the libm call, for the finite values they get here. */
static double larger(double a, double b) { return a > b ? a : b; }
static double smaller(double a, double b) { return a < b ? a : b; }

/* One triangle's share: mu_i = max(0, 1 - 3 |xi - centre|) into den, and mu_i times its
   singleton (i - 3) / 3 into num unless it is the middle one (singleton 0), both only if
   mu_i != 0. */
static void add_triangle(double xi, double centre, double singleton, double *num, double *den) {
    const double mu = larger(0.0, 1.0 - 3.0 * fabs(xi - centre));
    if (mu != 0.0) {
        if (singleton != 0.0) *num += mu * singleton;
        *den += mu;
    }
}

/* 2.3: seven input sets, singleton outputs, weighted-average defuzzification: num = sum_i mu_i
   (i - 3) / 3 and den = sum_i mu_i, each added in increasing i from 0.0. Of the five triangles at
   most two overlap xi, and a set with mu_i = 0 adds a zero, which leaves num and den as they are
   (neither is ever -0: each starts as 0.0, and a sum is -0 only of two -0), so only the nonzero
   ones are added; the middle singleton (i = 3) adds mu_3 * 0, a zero for any finite xi (a NaN xi
   makes the end sets NaN, and den > 0 is then false either way). The end sets' two exponentials
   are one, E = exp(SLOPE xi): exp(SLOPE (xi + 5/6)) = E END_SHIFT and exp(-SLOPE (xi - 5/6)) =
   END_SHIFT / E; the singletons are factors, the doubles nearest (i - 3) / 3 (the end sets' -mu_0
   and mu_6 exactly), not a multiplication and a division by 3. Not the literal formula's bits: y
   moves by a few units in the last place (tests/test_fuzzy_one_exp.py bounds it over the mission). */
static double fuzzy_output(double xi) {
    const double ex = end_set_exp(SIGMOID_SLOPE * xi);
    const double lnl = 1.0 / (1.0 + ex * END_SHIFT); /* mu_0, LNL: 1 / (1 + exp(SLOPE (xi + 5/6))) */
    const double lpl = 1.0 / (1.0 + END_SHIFT / ex); /* mu_6, LPL: 1 / (1 + exp(-SLOPE (xi - 5/6))) */
    double num = 0.0, den = 0.0;
    num += -lnl; /* singletons at -1, -2/3, ..., 1 */
    den += lnl;
    add_triangle(xi, -2 / 3.0, -2 / 3.0, &num, &den); /* LNM .. LPM, centres and singletons (i - 3) / 3 */
    add_triangle(xi, -1 / 3.0, -1 / 3.0, &num, &den);
    add_triangle(xi, 0.0, 0.0, &num, &den);
    add_triangle(xi, 1 / 3.0, 1 / 3.0, &num, &den);
    add_triangle(xi, 2 / 3.0, 2 / 3.0, &num, &den);
    num += lpl;
    den += lpl;
    return den > 0.0 ? num / den : 0.0;
}

static double softsign(double x) { return x / (1.0 + fabs(x)); }

/* 2.5, literally: it jumps at x_p and at x_e. */
static double scale_factor(const ModelVariables *v, double x) {
    if (x > v->x_p) return 0.5 * (v->b - v->a1) * softsign(-v->k1 * x + v->m1) + 0.5 * (v->b + v->a1);
    if (x > v->x_e) return 0.5 * (v->b - v->a2) * softsign(-v->k2 * x + v->m2) + 0.5 * (v->b + v->a2);
    return v->b;
}

/* The history, newest first: sample n sits at slot(n) and again ring_len further on, so that
   e_n, e_{n-1}, ..., e_{n-ring_len+1} are hist[slot(n)], hist[slot(n) + 1], ... in one run. */
static size_t slot(const ModelState *m, uint64_t n) {
    return m->plan.ring_len - 1 - (size_t)(n % m->plan.ring_len);
}

/* slot(m->n - back) for back <= ring_len (and m->n >= back) from the kept position, m->pos =
   slot(m->n): the slot of a sample `back` samples earlier is `back` further on, modulo ring_len. */
static size_t slot_back(const ModelState *m, size_t back) {
    const size_t s = m->pos + back; /* < 2 ring_len: pos < ring_len */
    return s >= m->plan.ring_len ? s - m->plan.ring_len : s;
}

/* Sample m->n's value into a ring. */
static void remember(double *ring, const ModelState *m, double value) {
    ring[m->pos] = ring[m->pos + m->plan.ring_len] = value;
}

/* 2.2: h^-alpha * sum_{j=0..min(n, N)} w_j e_{n-j}, summed over whole blocks: the weights
   past N are zero, and so is every history value before the first sample (never written), so
   the extra products are zeros, which leave every partial sum as it is. For the same reason the
   sum stops at n_live, past which an integer order's weights are all zero (order 1 sums two
   terms, not N). */
static double gl_derivative(const ModelState *m, int idx, double tail_sum) {
    const double *x = m->hist_fd + m->pos;
    if (m->tail.n > 0 && m->tail.used[idx]) /* the first GL_HEAD terms, and the rest by exponentials */
        return m->h_pow[idx] * (m->gl_sum(m->weights[idx], x, GL_HEAD) + tail_sum);
    const size_t terms = (m->n < m->n_live[idx] ? (size_t)m->n : m->n_live[idx]) + 1;
    return m->h_pow[idx] * m->gl_sum(m->weights[idx], x, gl_blocks(terms)); /* at most n_sum */
}

/* 2.1: a new reference is an event: t_c = now. */
static void follow_reference(const ModelState *m, const ModelVariables *v, Bookkeeping *b, uint64_t n, int commit) {
    if (v->z_ref == b->ref_now) return;
    if (commit)
        m->host.log(m->host.ctx, MODEL_OK, LOG_CATEGORY_logEvents, "sample %llu (t - t0 = %g s): reference %g -> %g m",
                    (unsigned long long)n, (double)n * v->h, b->ref_now, v->z_ref);
    b->ref_before = b->ref_now;
    b->ref_now = v->z_ref;
    b->have_event = 1;
    b->n_c = n;
}

/* Sample n's error (and -z, for fd_input = 1) into the history. The tail needs x_{n-J} and
   x_{n-N-1}: read first, since sample n takes x_{n-N-1}'s slot (both 0 before the start). */
static void record(ModelState *m, const ModelVariables *v, uint64_t n, double e, double *x_head, double *x_out) {
    *x_head = *x_out = 0.0;
    if (m->tail.n > 0) {
        if (n >= GL_HEAD) *x_head = m->hist_fd[slot_back(m, GL_HEAD)];
        if (n > m->plan.n_mem) *x_out = m->hist_fd[slot_back(m, m->plan.n_mem + 1)];
    }
    remember(m->hist, m, e);
    if (m->hist_fd != m->hist) remember(m->hist_fd, m, -v->z);
}

/* fmod(x, y) for 0 <= x and 0 < y, exactly as fmod (whose result is exact: x - n y for the n that
   leaves it in [0, y), with fmod's +0 for a zero), in integers: for x, y normal, x = mx 2^ex and
   y = my 2^ey with 53-bit integers mx, my, so fmod(x, y) = ((mx 2^(ex - ey)) mod my) 2^ey, with
   the shift taken 11 bits at a time so that it stays in 64 bits. The PWM phase asks it every
   sample, with x = k h growing past y = T_PWM by a few hundred periods: glibc's fmod (before 2.38)
   takes one branchy iteration per bit of x / y, and a phase below one period is x itself. */
static double phase_mod(double x, double y) {
    if (x < y) return x; /* fmod(x, y) = x: n = 0 */
    const uint64_t mantissa = ((uint64_t)1 << 52) - 1;
    uint64_t bx, by;
    memcpy(&bx, &x, sizeof bx);
    memcpy(&by, &y, sizeof by);
    const int ex = (int)(bx >> 52), ey = (int)(by >> 52); /* biased: x, y > 0, so no sign bit */
    if (ey <= 64 || ex == 0x7ff) return fmod(x, y); /* y tiny (below 2^-958: the scaling below
                                                       would leave the normal range), or x infinite */
    uint64_t r = (bx & mantissa) | ((uint64_t)1 << 52);
    const uint64_t my = (by & mantissa) | ((uint64_t)1 << 52);
    for (int d = ex - ey;; d -= 11) { /* d >= 0: x >= y */
        r = (r << (d < 11 ? d : 11)) % my; /* r < 2^53 before the shift */
        if (d <= 11) break;
    }
    if (r == 0) return 0.0;
    uint64_t scale_bits = (uint64_t)(ey - 52) << 52; /* 2^(ey - 1075): normal, as ey > 64 */
    double scale;
    memcpy(&scale, &scale_bits, sizeof scale);
    return (double)r * scale; /* r < my < 2^53 is exact as a double, and so is the product */
}

/* The PWM wave's high phase, D_PWM / 100 * T_PWM, for the tunables as they are now: computed
   again only when one of them changed. */
static double pwm_high(ModelState *m, const ModelVariables *v) {
    if (v->D_PWM != m->pwm_seen[0] || v->T_PWM != m->pwm_seen[1]) {
        m->pwm_seen[0] = v->D_PWM, m->pwm_seen[1] = v->T_PWM;
        m->pwm_high = v->D_PWM / 100.0 * v->T_PWM;
    }
    return m->pwm_high;
}

/* 2.4: a rising edge of r > r_min more than tau after t_c is a large disturbance (a new t_c);
   for tau after t_c the PWM wave picks alpha1 (high) or alpha2 (low), then alpha3. Returns
   the order's index and sets the wave's value. */
static int choose_order(ModelState *m, const ModelVariables *v, Bookkeeping *b, uint64_t n, double e,
                        double dz, int commit, double *pwm) {
    const size_t n_tau = m->plan.n_tau;
    const double e_tau = n >= n_tau ? m->hist[slot_back(m, n_tau)] : 0.0;
    const double r = dz > 0.0 ? fabs(fabs(e) - fabs(e_tau)) / dz : 0.0;
    const uint64_t above = r > v->r_min;
    if (above && !b->r_above && (!b->have_event || n - b->n_c > n_tau)) {
        if (commit)
            m->host.log(m->host.ctx, MODEL_OK, LOG_CATEGORY_logEvents,
                        "sample %llu (t - t0 = %g s): r = %g rose above r_min: new t_c", (unsigned long long)n,
                        (double)n * v->h, r);
        b->have_event = 1;
        b->n_c = n;
    }
    b->r_above = above;
    const uint64_t k = n - b->n_c; /* samples since t_c (since the start if none) */
    *pwm = phase_mod((double)k * v->h, v->T_PWM) < pwm_high(m, v) ? 1.0 : 0.0;
    return (b->have_event && k <= n_tau) ? (*pwm > 0.0 ? 0 : 1) : 2;
}

/* 2.5, and the scale factor's first-order lag when scale_tau > 0. */
static double choose_scale(const ModelState *m, const ModelVariables *v, Bookkeeping *b, double e, double dz) {
    double rc = scale_factor(v, dz > 0.0 ? fabs(e) / dz : 0.0);
    if (v->scale_tau > 0.0) {
        b->rc_lag += m->lag * (rc - b->rc_lag);
        rc = b->rc_lag;
    }
    return rc;
}

/* 2.2-2.3: the fractional distance (frac + k e) / sqrt(1 + k^2) with the derivative of order
   index idx, as a product with 1 / sqrt(1 + k^2) (taken when k changes). The tail's states advance every sample, whichever order is in force, into the spare
   buffer, which a committed sample takes over; their sum only for an order that uses it. */
static double fractional_distance(ModelState *m, const ModelVariables *v, int idx, double e, double x_head,
                                  double x_out, double *frac) {
    GlTail *tl = &m->tail;
    double tail_sum = 0.0;
    if (tl->n > 0 && tl->used[idx])
        tail_sum = tl->step(tl, tl->s[tl->cur], x_head, x_out, tl->c[idx], tl->s[1 - tl->cur]);
    else if (tl->n > 0)
        tl->advance(tl, tl->s[tl->cur], x_head, x_out, tl->s[1 - tl->cur]);
    *frac = gl_derivative(m, idx, tail_sum);
    if (v->k != m->k_seen) {
        m->k_seen = v->k;
        m->k_scale = 1.0 / sqrt(1.0 + v->k * v->k);
    }
    return (*frac + v->k * e) * m->k_scale;
}

/* One sample at t_n = start + n h from the inputs in v: every output is set. With commit,
   the sample becomes history; without, the state stays as it was (the preview of the first
   command that exitInitializationMode shows). SIFLC (mode 1) has one order, order[0] =
   alpha_siflc, and the fixed gain K_s. */
static void take_sample(ModelState *m, ModelVariables *v, int commit) {
    Bookkeeping b = m->bk;
    const uint64_t n = m->n;
    follow_reference(m, v, &b, n, commit);
    const double e = b.ref_now - v->z;
    double x_head, x_out;
    record(m, v, n, e, &x_head, &x_out);
    const double dz = fabs(b.ref_now - b.ref_before);
    double pwm = 0.0, scale = v->K_s, frac;
    int idx = 0;
    if (v->mode != 1) {
        idx = choose_order(m, v, &b, n, e, dz, commit, &pwm);
        scale = choose_scale(m, v, &b, e, dz);
    }
    const double d_fd = fractional_distance(m, v, idx, e, x_head, x_out, &frac);
    if (v->d_range != m->d_range_seen) {
        m->d_range_seen = v->d_range;
        m->d_scale = 1.0 / v->d_range;
    }
    const double y = fuzzy_output(d_fd * m->d_scale);

    v->e = e;
    v->frac_derivative = frac;
    v->d_fd = d_fd;
    v->alpha = v->mode == 1 ? v->alpha_siflc : m->order[idx];
    v->pwm = pwm;
    v->scale = scale;
    v->y_flc = y;
    v->u = scale * y;
    if (commit) {
        m->bk = b;
        m->n = n + 1;
        m->pos = m->pos > 0 ? m->pos - 1 : m->plan.ring_len - 1; /* slot(n + 1) */
        m->tail.cur = 1 - m->tail.cur;
    }
}

/* ---------------------------------------------------------------- set-up */

/* The number of samples due before `end`: those n with t0 + n h < end. A master that
   accumulates t += H, or shortens its last step to land on the stop time, ends a step a few
   ulps before or after a sample instant; the tolerance (MODEL_TIME_TOLERANCE of the time, at
   most a thousandth of a sample) keeps such a sample for the step that starts there, so that no
   instant is taken twice or lost. */
static double samples_before(double t0, double h, double end) {
    double tol = smaller(1e-3, MODEL_TIME_TOLERANCE * larger(1.0, fabs(end)) / h);
    return larger(0.0, ceil((end - t0) / h - tol));
}

/* The history a run needs, once the declared rules between parameters hold (generated into
   model_interface.h from vdsiflc/declarations/controller.py: x_e < x_p, a1 <= b, a2 <= b,
   tau >= h, memory = 0 or memory >= h). */
static ModelStatus plan_run(const ModelState *m, const ModelVariables *v, const Experiment *x, Plan *p) {
    const Host *H = &m->host;
    MODEL_CHECK_RULES(H, v);
    double n_mem;
    if (v->memory == 0.0) {
        if (!x->stop_time_defined)
            MODEL_FAIL(H, "memory = 0 (full memory) needs a stop time: give one in fmi2SetupExperiment "
                   "(fmi3EnterInitializationMode) or set memory > 0");
        n_mem = samples_before(x->start_time, v->h, x->stop_time); /* every sample a step may take */
    } else {
        n_mem = floor(v->memory / v->h + 0.5);
    }
    p->n_tau = (size_t)floor(v->tau / v->h + 0.5);
    if (n_mem > MAX_HISTORY || (double)p->n_tau > MAX_HISTORY)
        MODEL_FAIL(H, "the history would hold %.0f samples, more than the %u this FMU allows: "
               "shorten memory or tau, or enlarge h", fmax(n_mem, (double)p->n_tau), MAX_HISTORY);
    p->n_mem = (size_t)n_mem;
    p->ring_len = (p->n_mem > p->n_tau ? p->n_mem : p->n_tau) + 1;
    p->n_sum = gl_blocks(p->n_mem + 1);
    return MODEL_OK;
}

/* Every buffer freed (model_free): fmi2Reset keeps them for the next run (WeightBlock). */
static void release_buffers(ModelState *m) {
    for (int i = 0; i < N_ORDERS; i++) {
        m->host.dealloc(m->host.ctx, m->block[i].block);
        memset(&m->block[i], 0, sizeof m->block[i]);
        m->weights[i] = NULL;
    }
    if (m->hist_fd != m->hist) m->host.dealloc(m->host.ctx, m->hist_fd);
    m->host.dealloc(m->host.ctx, m->hist);
    m->hist = m->hist_fd = NULL;
    m->hist_len = 0;
    m->tail.n = 0;
    m->prepared = 0;
}

/* Whether an order's weights reach past GL_HEAD: the recurrence's w_j (the weights' own, the same
   operations) is exactly zero from j = alpha + 1 on for an integer order (0, 1, 2), never otherwise. */
static int order_has_tail(double alpha) {
    double w = 1.0;
    for (int j = 1; j <= GL_HEAD; j++) w *= 1.0 - (alpha + 1.0) / (double)j;
    return w != 0.0;
}

static int tail_wanted(const ModelVariables *v) {
    if (v->mode == 1) return order_has_tail(v->alpha_siflc);
    return order_has_tail(v->alpha1) || order_has_tail(v->alpha2) || order_has_tail(v->alpha3);
}

/* The orders of a run: VD-SIFLC's three, or SIFLC's one (mode 1). Returns how many. */
static int run_orders(const ModelVariables *v, double order[N_ORDERS]) {
    order[0] = v->alpha1, order[1] = v->alpha2, order[2] = v->alpha3;
    if (v->mode != 1) return N_ORDERS;
    order[0] = v->alpha_siflc;
    return 1;
}

/* w_j(alpha) for j = 0..n_mem by the recurrence, zeros up to n_sum; returns the last j with
   w_j != 0 (n_live). */
static size_t fill_weights(double *w, double alpha, const Plan *p) {
    memset(w, 0, p->n_sum * sizeof(double));
    w[0] = 1.0;
    for (size_t j = 1; j <= p->n_mem; j++) w[j] = w[j - 1] * (1.0 - (alpha + 1.0) / (double)j);
    size_t live = p->n_mem;
    while (live > 0 && w[live] == 0.0) live--;
    return live;
}

static int same_bits(double a, double b) { return memcmp(&a, &b, sizeof a) == 0; }

/* Whether order slot i's exponentials for alpha (w: its exact weights) pass the check, their c_k
   in m->tail_order[i].c: the kept ones if made for the same order and window, else new ones, then
   kept, whatever the verdict (a failing order fails again: the same bits). */
static int order_tail(ModelState *m, int i, double alpha, size_t n_mem, const double *w) {
    TailOrder *o = &m->tail_order[i];
    const TailNodes *nd = &m->tail_nodes;
    if (!o->valid || !same_bits(o->alpha, alpha) || o->n_mem != n_mem) {
        o->passed = gl_tail_order(&nd->t, alpha, nd->kept, nd->n_states, n_mem, w, o->c);
        o->valid = 1, o->alpha = alpha, o->n_mem = n_mem;
    }
    return o->passed;
}

/* The tail for these orders and window, as gl_tail_setup makes it, from the kept parts (TailNodes,
   TailOrder): only a changed window's nodes and a changed order's coefficients are computed. The
   rule stays gl_tail_setup's: if any tailed order misses the tolerance, every order keeps its direct
   sum (t all 0). Nothing here fails: a failed allocation never gets this far. */
static void set_up_tail(ModelState *m, const double order[N_ORDERS], int n_orders, const Plan *p,
                        double *const w[N_ORDERS]) {
    (void)gl_tail_setup; /* the one-call set-up (tests/c/gl_tail_check.c's): the t this makes */
    int tailed[N_ORDERS] = { 0 }, any = 0; /* order_has_tail: as a saved state's check */
    for (int i = 0; i < n_orders; i++) tailed[i] = order_has_tail(order[i]), any |= tailed[i];
    TailNodes *nd = &m->tail_nodes;
    if (!nd->valid || nd->n_mem != p->n_mem) {
        nd->kept = gl_tail_begin(&nd->t, p->n_mem, 1, &nd->n_states);
        nd->valid = 1, nd->n_mem = p->n_mem;
    }
    GlTail *t = &m->tail;
    *t = nd->t; /* the nodes; c, used, the states, n and the steps 0 */
    if (!any) { /* gl_tail_begin's without `any`: the nodes u_k alone (unread with t->n = 0) */
        memset(t->r, 0, sizeof t->r), memset(t->r_head, 0, sizeof t->r_head), memset(t->r_out, 0, sizeof t->r_out);
        return;
    }
    if (nd->n_states == 0) return; /* a short window: the direct sum */
    for (int i = 0; i < n_orders; i++) {
        if (!tailed[i]) continue;
        if (!order_tail(m, i, order[i], p->n_mem, w[i])) {
            memset(t, 0, sizeof *t);
            return;
        }
        memcpy(t->c[i], m->tail_order[i].c, sizeof t->c[i]);
        t->used[i] = 1;
    }
    gl_tail_finish(t, nd->n_states);
}

/* Order i's weights for alpha and window p, and h^-alpha, into its block: each only if the block
   holds another's (WeightBlock). */
static void fill_order(ModelState *m, int i, double alpha, double h, const Plan *p) {
    WeightBlock *b = &m->block[i];
    const int same_order = b->filled && same_bits(b->alpha, alpha);
    if (!same_order || b->n_mem != p->n_mem) m->n_live[i] = fill_weights(m->weights[i], alpha, p);
    if (!same_order || !same_bits(b->h, h)) m->h_pow[i] = pow(h, -alpha);
    b->filled = 1, b->n_mem = p->n_mem, b->alpha = alpha, b->h = h;
}

/* The buffers of plan p, the kept ones where their lengths (and the fd_input layout) are the same,
   and the weights; the history zeroed, as at every initialisation. On failure m is unchanged. */
static ModelStatus allocate_buffers(ModelState *m, const ModelVariables *v, const Plan *p) {
    double order[N_ORDERS];
    const int n_orders = run_orders(v, order);
    double *block[N_ORDERS] = { NULL };
    /* the window of a sum may reach GL_LANES - 1 values past the mirror: zeros, never written */
    const size_t hist_len = 2 * p->ring_len + GL_LANES;
    const int keep_hist = m->hist != NULL && m->hist_len == hist_len;
    double *hist = keep_hist ? m->hist : (double *)m->host.alloc(m->host.ctx, hist_len, sizeof(double));
    double *hist_fd = hist; /* -z's ring, for fd_input = 1: the kept one if there is one of this length */
    if (v->fd_input == 1 && keep_hist && m->hist_fd != m->hist) hist_fd = m->hist_fd;
    else if (v->fd_input == 1) hist_fd = (double *)m->host.alloc(m->host.ctx, hist_len, sizeof(double));
    int ok = hist != NULL && hist_fd != NULL;
    /* the weights on a cache line's start: an AVX load of them then never straddles two lines
       (an importer's allocator gives 16 bytes; a straddling half of the loads made the sum 25 %
       slower) */
    for (int i = 0; ok && i < n_orders; i++) {
        const size_t len = p->n_sum + CACHE_LINE / sizeof(double);
        block[i] = m->block[i].block != NULL && m->block[i].n_sum == p->n_sum
                       ? m->block[i].block
                       : (double *)m->host.alloc(m->host.ctx, len, sizeof(double));
        ok = block[i] != NULL;
    }
    if (!ok) { /* only the new ones */
        for (int i = 0; i < N_ORDERS; i++)
            if (block[i] != m->block[i].block) m->host.dealloc(m->host.ctx, block[i]);
        if (hist_fd != hist && hist_fd != m->hist_fd) m->host.dealloc(m->host.ctx, hist_fd);
        if (hist != m->hist) m->host.dealloc(m->host.ctx, hist);
        MODEL_FAIL(&m->host, "out of memory for a history of %zu samples", p->ring_len);
    }
    /* the new buffers in, and out the kept ones this run does not take over: never more than it needs */
    for (int i = 0; i < N_ORDERS; i++) {
        if (block[i] == m->block[i].block) continue;
        m->host.dealloc(m->host.ctx, m->block[i].block);
        memset(&m->block[i], 0, sizeof m->block[i]);
        m->block[i].block = block[i];
        m->block[i].n_sum = block[i] ? p->n_sum : 0;
        const uintptr_t start = ((uintptr_t)block[i] + CACHE_LINE - 1) & ~(uintptr_t)(CACHE_LINE - 1);
        m->weights[i] = block[i] ? (double *)start : NULL; /* NULL past n_orders */
    }
    if (m->hist_fd != m->hist && m->hist_fd != hist_fd) m->host.dealloc(m->host.ctx, m->hist_fd);
    if (m->hist != hist) m->host.dealloc(m->host.ctx, m->hist);
    m->hist = hist;
    m->hist_fd = hist_fd;
    m->hist_len = hist_len;
    memset(hist, 0, hist_len * sizeof(double));
    if (hist_fd != hist) memset(hist_fd, 0, hist_len * sizeof(double));
    for (int i = 0; i < n_orders; i++) fill_order(m, i, order[i], v->h, p);
    m->lag = v->scale_tau > 0.0 ? 1.0 - exp(-v->h / v->scale_tau) : 0.0; /* h and scale_tau are fixed */
    for (int i = 0; i < N_ORDERS; i++) m->order[i] = order[i];
    set_up_tail(m, order, n_orders, p, m->weights);
    m->plan = *p;
    m->prepared = 1;
    return MODEL_OK;
}

static Bookkeeping initial_bookkeeping(const ModelVariables *v) {
    Bookkeeping b;
    memset(&b, 0, sizeof b);
    b.ref_now = b.ref_before = v->z_initial;
    b.rc_lag = v->b; /* at rest (x = 0) the selector gives b */
    return b;
}

/* ---------------------------------------------------------------- model API */

ModelState *model_new(const Host *host) {
    ModelState *m = (ModelState *)host->alloc(host->ctx, 1, sizeof(ModelState));
    if (m) {
        m->host = *host;
        m->gl_sum = gl_sum_choose();
        m->k_seen = m->d_range_seen = NAN; /* none seen yet: the first sample computes 1 / sqrt(1 + k^2), 1 / d_range */
        m->pwm_seen[0] = m->pwm_seen[1] = NAN; /* and D_PWM / 100 * T_PWM */
    }
    return m;
}

void model_free(ModelState *m) {
    if (!m) return;
    release_buffers(m);
    m->host.dealloc(m->host.ctx, m);
}

/* As after model_new, but for the buffers, kept for the next run: an initialisation zeroes the
   history and refills what the new parameters change (allocate_buffers), as in a new instance. */
void model_reset(ModelState *m) {
    m->prepared = 0;
    m->tail.n = 0;
    m->n = 0;
    m->pos = 0;
    memset(&m->bk, 0, sizeof m->bk);
}

ModelStatus model_initialize(ModelState *m, ModelVariables *v, const Experiment *x) {
    Plan p;
    if (plan_run(m, v, x, &p) != MODEL_OK || allocate_buffers(m, v, &p) != MODEL_OK) return MODEL_ERROR;
    m->n = 0;
    m->pos = slot(m, 0);
    m->t0 = x->start_time;
    m->bk = initial_bookkeeping(v);
    take_sample(m, v, 0);
    if (v->mode == 0 && v->D_PWM > 0.0 && v->h > v->T_PWM * v->D_PWM / 100.0) {
        m->host.log(m->host.ctx, MODEL_WARNING, LOG_CATEGORY_logStatusWarning,
                    "h = %g s is longer than the PWM high phase T_PWM * D_PWM / 100 = %g s: "
                    "the order selector cannot resolve it", v->h, v->T_PWM * v->D_PWM / 100.0);
        return MODEL_WARNING;
    }
    return MODEL_OK;
}

ModelStatus model_do_step(ModelState *m, ModelVariables *v, double t, double H) {
    /* the wrapper has checked t against its clock and H > 0; a tunable may have changed since */
    MODEL_CHECK_TUNABLE_RULES(&m->host, v);
    double due = samples_before(m->t0, v->h, t + H);
    if (due - (double)m->n > MAX_SAMPLES_PER_STEP) { /* also keeps the count inside uint64_t */
        MODEL_FAIL(&m->host, "a step of %g s holds %.3g samples of h = %g s: more than the %.0f one step may take",
                   H, due - (double)m->n, v->h, MAX_SAMPLES_PER_STEP);
    }
    if (v->memory == 0.0 && due > (double)m->plan.n_mem + 1.0) {
        MODEL_FAIL(&m->host, "full memory holds %zu samples and a step to %.17g s needs %.0f", m->plan.n_mem + 1,
                   t + H, due);
    }
    const uint64_t last = (uint64_t)due;
    while (m->n < last) take_sample(m, v, 1); /* inputs held: every sample of the step reads them */
    return MODEL_OK;
}

/* Blob share: u64 prepared; if prepared: u64 n_mem, ring_len, n_tau, n; Bookkeeping fields;
   f64 ring[ring_len], e_k at ring[k % ring_len] (the layout of the earlier ring buffer, kept
   so that a saved state stays readable); with fd_input = 1, then -z's ring in the same layout;
   then u64 the tail's state count and f64 its states (gl_tail.h). The weights and the tail's
   coefficients are recomputed from the parameters on restore (or kept, if made for the same). */

static void put_ring(BlobWriter *w, const double *ring, size_t len) {
    for (size_t i = 0; i < len; i++) blob_put_f64(w, ring[len - 1 - i]); /* slot(k) = L - 1 - k % L */
}

/* A ring of `len` values from the blob, each finite, or NULL. */
static const unsigned char *take_ring(BlobReader *r, size_t len) {
    const unsigned char *ring = blob_take(r, len * sizeof(double));
    for (size_t i = 0; ring && i < len; i++) {
        double e;
        memcpy(&e, ring + i * sizeof(double), sizeof e);
        if (!isfinite(e)) return NULL;
    }
    return ring;
}

static void restore_ring(double *ring, const unsigned char *blob, size_t len) {
    for (size_t i = 0; i < len; i++) {
        double e;
        memcpy(&e, blob + i * sizeof(double), sizeof e);
        ring[len - 1 - i] = ring[2 * len - 1 - i] = e;
    }
}

void model_state_write(const ModelState *m, BlobWriter *w) {
    blob_put_u64(w, (uint64_t)m->prepared);
    if (!m->prepared) return;
    blob_put_u64(w, m->plan.n_mem);
    blob_put_u64(w, m->plan.ring_len);
    blob_put_u64(w, m->plan.n_tau);
    blob_put_u64(w, m->n);
    blob_put_f64(w, m->bk.ref_now);
    blob_put_f64(w, m->bk.ref_before);
    blob_put_u64(w, m->bk.have_event);
    blob_put_u64(w, m->bk.n_c);
    blob_put_u64(w, m->bk.r_above);
    blob_put_f64(w, m->bk.rc_lag);
    put_ring(w, m->hist, m->plan.ring_len);
    if (m->hist_fd != m->hist) put_ring(w, m->hist_fd, m->plan.ring_len);
    blob_put_u64(w, m->tail.n);
    for (size_t k = 0; k < m->tail.n; k++) blob_put_f64(w, m->tail.s[m->tail.cur][k]);
}

ModelStatus model_state_read(ModelState *m, const ModelVariables *v, const Experiment *x, BlobReader *r, int apply) {
    const Host *H = &m->host;
#define BAD(what) MODEL_FAIL(H, "controller state rejected: %s", what)
    uint64_t prepared = blob_get_u64(r);
    if (r->failed || prepared > 1) BAD("truncated, or a bad 'prepared' flag");
    if (!prepared) {
        if (apply) model_reset(m);
        return MODEL_OK;
    }
    Plan p, expected;
    p.n_mem = (size_t)blob_get_u64(r);
    p.ring_len = (size_t)blob_get_u64(r);
    p.n_tau = (size_t)blob_get_u64(r);
    uint64_t n = blob_get_u64(r);
    Bookkeeping b;
    b.ref_now = blob_get_f64(r);
    b.ref_before = blob_get_f64(r);
    b.have_event = blob_get_u64(r);
    b.n_c = blob_get_u64(r);
    b.r_above = blob_get_u64(r);
    b.rc_lag = blob_get_f64(r);
    if (r->failed) BAD("truncated");
    if (plan_run(m, v, x, &expected) != MODEL_OK) BAD("its parameters are inconsistent");
    if (p.n_mem != expected.n_mem || p.ring_len != expected.ring_len || p.n_tau != expected.n_tau)
        BAD("its history length does not follow from its parameters");
    p.n_sum = expected.n_sum;
    if (!isfinite(b.ref_now) || !isfinite(b.ref_before) || !isfinite(b.rc_lag) || b.have_event > 1 ||
        b.r_above > 1 || b.n_c > n || (v->memory == 0.0 && n > p.n_mem + 1))
        BAD("its bookkeeping is out of range");
    const unsigned char *hist = take_ring(r, p.ring_len);
    if (!hist) BAD("its error history is truncated or holds a non-finite value");
    const unsigned char *hist_fd = v->fd_input == 1 ? take_ring(r, p.ring_len) : hist;
    if (!hist_fd) BAD("its history of -z is truncated or holds a non-finite value");
    const uint64_t n_tail = blob_get_u64(r);
    if (r->failed || n_tail != (tail_wanted(v) ? gl_tail_size(p.n_mem) : 0))
        BAD("its tail state count does not follow from its parameters");
    const unsigned char *tail = take_ring(r, (size_t)n_tail);
    if (!tail) BAD("its tail states are truncated or hold a non-finite value");
#undef BAD
    if (!apply) return MODEL_OK;
    if (allocate_buffers(m, v, &p) != MODEL_OK) return MODEL_ERROR;
    if (m->tail.n != n_tail) /* only if the exponentials passed their check in one and not the other */
        MODEL_FAIL(H, "controller state rejected: it sums the tail by exponentials, and this instance does not");
    memcpy(m->tail.s[m->tail.cur], tail, (size_t)n_tail * sizeof(double));
    restore_ring(m->hist, hist, p.ring_len);
    if (m->hist_fd != m->hist) restore_ring(m->hist_fd, hist_fd, p.ring_len);
    m->t0 = x->start_time;
    m->n = n;
    m->pos = slot(m, n);
    m->bk = b;
    return MODEL_OK;
}
