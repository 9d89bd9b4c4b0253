/* The tail of the Grunwald-Letnikov sum, sum_{j=J..N} w_j x_{n-j} (J = GL_HEAD), as a sum of
   exponentials: w_j = sum_k c_k r_k^j to within GL_TAIL_TOLERANCE for every j in [J, N], so the
   tail is sum_k c_k S_k(n) with S_k(n) = sum_{j=J..N} r_k^j x_{n-j}, and each S_k follows
   S_k(n) = r_k S_k(n-1) + r_k^J x_{n-J} - r_k^(N+1) x_{n-N-1}: a few dozen states a sample
   instead of N - J products (docs/performance.md, "The controller's step").

   Where the exponentials come from. For j > alpha, w_j = (-1)^j binom(alpha, j) =
   -(sin(pi alpha) / pi) int_0^inf e^(-u j) F(u) du with F(u) = e^(alpha u) (1 - e^(-u))^alpha
   (Euler's Beta integral, t = e^-u). With u = e^x the integrand is smooth and decays at both
   ends, so the trapezoidal rule in x converges exponentially; its nodes r_k = e^(-u_k) do not
   depend on alpha, so the three orders share the states and differ only in c_k. The nodes with
   u_k < u_c = GL_TAIL_LOW / N change by less than a tenth over the window: they are merged
   into GL_TAIL_MERGED nodes on [0, u_c] with the same first GL_TAIL_MERGED moments, sum c u^m
   (a Taylor expansion of e^(-u j) shows the error is (u_c N)^M / M! of them). An order whose
   weights vanish before J (an integer order) keeps its direct sum; and if the exponentials miss
   any weight by more than the tolerance (they do not, for any order in [0, 2] and any window:
   the check is the guarantee) the instance keeps the direct sum for every order.

   Every platform gives the same bits: the states advance element by element (plain C, or SSE2
   or AVX vectors, which do the same operations lane by lane), and the sum over them is gl_sum's
   order. Included by controller.c and by tests/c/gl_tail_check.c: everything here is static. */
#ifndef GL_TAIL_H
#define GL_TAIL_H

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "gl_sum.h"
#include "model_constants.h"

#define GL_TAIL_ORDERS 3        /* orders that share the states: the controller's alpha1..alpha3 */
#define GL_HEAD 32              /* terms summed directly: two blocks of GL_LANES */
#define GL_TAIL_MAX 96          /* states at most (a multiple of GL_LANES): N = 1e7 needs 81 */
#define GL_TAIL_MIN_WINDOW 256  /* a shorter window N is summed directly */
#define GL_TAIL_DX 0.25         /* the trapezoidal rule's step in x = ln u */
#define GL_TAIL_X_LOW -50.0     /* below, the integrand is under e^-50 of its peak for any order */
#define GL_TAIL_REACH 40.0      /* above u = REACH / (J - 2), e^(-u (j - alpha)) < e^-40 for j >= J */
#define GL_TAIL_LOW 0.1         /* u_c = LOW / N */
#define GL_TAIL_MERGED 6
#define GL_TAIL_TOLERANCE 1e-16 /* largest |w_j - sum_k c_k r_k^j| accepted, j = J..N (w_0 = 1) */
#define GL_TAIL_DENSE 256       /* every j checked up to J + this, then every GL_TAIL_STRIDE-th, and N */
#define GL_TAIL_STRIDE 16

typedef struct GlTail GlTail;
/* Advance the states s to out (x_head = x_{n-J}, x_out = x_{n-N-1}, 0 before the start) and
   return sum_k c_k out_k, summed in gl_sum's order. */
typedef double (*GlTailStep)(const GlTail *t, const double *s, double x_head, double x_out, const double *c,
                             double *out);
/* The same advance without the sum, for a sample whose order keeps its direct sum (an integer
   order: alpha1 = 1 in the variable-order window) and would discard it: the same states. */
typedef void (*GlTailAdvance)(const GlTail *t, const double *s, double x_head, double x_out, double *out);

struct GlTail {
    size_t n;                     /* states in use, padded to whole blocks; 0 = the direct sum */
    GlTailStep step;              /* for this CPU: the same bits on every one */
    GlTailAdvance advance;        /* the same, without the sum */
    int used[GL_TAIL_ORDERS];     /* the order's sum takes its tail from the states */
    double u[GL_TAIL_MAX];        /* r_k = e^(-u_k) */
    double r[GL_TAIL_MAX], r_head[GL_TAIL_MAX], r_out[GL_TAIL_MAX]; /* r_k, r_k^J, r_k^(N+1); 0 padding */
    double c[GL_TAIL_ORDERS][GL_TAIL_MAX]; /* c_k(alpha_i); 0 padding */
    double s[2][GL_TAIL_MAX];     /* S_k after the last sample taken: s[cur]; a sample writes the other */
    int cur;
};

/* Each state is r s + (r^J x_head - r^(N+1) x_out), element by element, so vectors of any width
   give the scalar loop's bits; the sum's lanes are gl_sum's. The scalar step is aarch64's (and
   any other CPU's) production path: its accumulators are named, as gl_sum_c's are, since GCC
   keeps an array of them in memory. */
#define GL_TAIL_C(l)                                                                                    \
    do {                                                                                                \
        const double v = t->r[k + l] * s[k + l] + (t->r_head[k + l] * x_head - t->r_out[k + l] * x_out); \
        out[k + l] = v;                                                                                 \
        a##l += c[k + l] * v;                                                                           \
    } while (0)

static double gl_tail_step_c(const GlTail *t, const double *s, double x_head, double x_out, const double *c,
                             double *out) {
    double a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
    double a8 = 0, a9 = 0, a10 = 0, a11 = 0, a12 = 0, a13 = 0, a14 = 0, a15 = 0;
    for (size_t k = 0; k < t->n; k += GL_LANES) {
        GL_TAIL_C(0); GL_TAIL_C(1); GL_TAIL_C(2); GL_TAIL_C(3); GL_TAIL_C(4); GL_TAIL_C(5); GL_TAIL_C(6);
        GL_TAIL_C(7); GL_TAIL_C(8); GL_TAIL_C(9); GL_TAIL_C(10); GL_TAIL_C(11); GL_TAIL_C(12); GL_TAIL_C(13);
        GL_TAIL_C(14); GL_TAIL_C(15);
    }
    double acc[GL_LANES] = { a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15 };
    return gl_finish(acc);
}

static void gl_tail_advance_c(const GlTail *t, const double *s, double x_head, double x_out, double *out) {
    for (size_t k = 0; k < t->n; k++) out[k] = t->r[k] * s[k] + (t->r_head[k] * x_head - t->r_out[k] * x_out);
}

#if defined(__x86_64__) && defined(__GNUC__)
#define GL_TAIL_SSE2(q)                                                                                          \
    do {                                                                                                         \
        const size_t i = k + 2 * (q);                                                                            \
        __m128d v = _mm_add_pd(_mm_mul_pd(_mm_loadu_pd(t->r + i), _mm_loadu_pd(s + i)),                          \
                               _mm_sub_pd(_mm_mul_pd(_mm_loadu_pd(t->r_head + i), xh),                           \
                                          _mm_mul_pd(_mm_loadu_pd(t->r_out + i), xo)));                          \
        _mm_storeu_pd(out + i, v);                                                                               \
        a##q = _mm_add_pd(a##q, _mm_mul_pd(_mm_loadu_pd(c + i), v));                                             \
    } while (0)

static double gl_tail_step_sse2(const GlTail *t, const double *s, double x_head, double x_out, const double *c,
                                double *out) {
    const __m128d xh = _mm_set1_pd(x_head), xo = _mm_set1_pd(x_out);
    __m128d a0 = _mm_setzero_pd(), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0;
    for (size_t k = 0; k < t->n; k += GL_LANES) {
        GL_TAIL_SSE2(0); GL_TAIL_SSE2(1); GL_TAIL_SSE2(2); GL_TAIL_SSE2(3);
        GL_TAIL_SSE2(4); GL_TAIL_SSE2(5); GL_TAIL_SSE2(6); GL_TAIL_SSE2(7);
    }
    return gl_finish_sse2(a0, a1, a2, a3, a4, a5, a6, a7);
}

#define GL_ADVANCE_SSE2(i)                                                                          \
    _mm_storeu_pd(out + (i), _mm_add_pd(_mm_mul_pd(_mm_loadu_pd(t->r + (i)), _mm_loadu_pd(s + (i))), \
                                        _mm_sub_pd(_mm_mul_pd(_mm_loadu_pd(t->r_head + (i)), xh),    \
                                                   _mm_mul_pd(_mm_loadu_pd(t->r_out + (i)), xo))))

static void gl_tail_advance_sse2(const GlTail *t, const double *s, double x_head, double x_out, double *out) {
    const __m128d xh = _mm_set1_pd(x_head), xo = _mm_set1_pd(x_out);
    for (size_t k = 0; k < t->n; k += GL_LANES) { /* whole blocks, as the step's loop */
        GL_ADVANCE_SSE2(k); GL_ADVANCE_SSE2(k + 2); GL_ADVANCE_SSE2(k + 4); GL_ADVANCE_SSE2(k + 6);
        GL_ADVANCE_SSE2(k + 8); GL_ADVANCE_SSE2(k + 10); GL_ADVANCE_SSE2(k + 12); GL_ADVANCE_SSE2(k + 14);
    }
}

#define GL_TAIL_AVX(q)                                                                                           \
    do {                                                                                                         \
        const size_t i = k + 4 * (q);                                                                            \
        __m256d v = _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(t->r + i), _mm256_loadu_pd(s + i)),              \
                                  _mm256_sub_pd(_mm256_mul_pd(_mm256_loadu_pd(t->r_head + i), xh),               \
                                                _mm256_mul_pd(_mm256_loadu_pd(t->r_out + i), xo)));              \
        _mm256_storeu_pd(out + i, v);                                                                            \
        a##q = _mm256_add_pd(a##q, _mm256_mul_pd(_mm256_loadu_pd(c + i), v));                                    \
    } while (0)

__attribute__((target("avx"))) static double gl_tail_step_avx(const GlTail *t, const double *s, double x_head,
                                                              double x_out, const double *c, double *out) {
    const __m256d xh = _mm256_set1_pd(x_head), xo = _mm256_set1_pd(x_out);
    __m256d a0 = _mm256_setzero_pd(), a1 = a0, a2 = a0, a3 = a0;
    for (size_t k = 0; k < t->n; k += GL_LANES) {
        GL_TAIL_AVX(0); GL_TAIL_AVX(1); GL_TAIL_AVX(2); GL_TAIL_AVX(3);
    }
    return gl_finish_avx(a0, a1, a2, a3);
}

#define GL_ADVANCE_AVX(i)                                                                                     \
    _mm256_storeu_pd(out + (i), _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(t->r + (i)), _mm256_loadu_pd(s + (i))), \
                                              _mm256_sub_pd(_mm256_mul_pd(_mm256_loadu_pd(t->r_head + (i)), xh),    \
                                                            _mm256_mul_pd(_mm256_loadu_pd(t->r_out + (i)), xo))))

__attribute__((target("avx"))) static void gl_tail_advance_avx(const GlTail *t, const double *s, double x_head,
                                                                double x_out, double *out) {
    const __m256d xh = _mm256_set1_pd(x_head), xo = _mm256_set1_pd(x_out);
    for (size_t k = 0; k < t->n; k += GL_LANES) {
        GL_ADVANCE_AVX(k); GL_ADVANCE_AVX(k + 4); GL_ADVANCE_AVX(k + 8); GL_ADVANCE_AVX(k + 12);
    }
    _mm256_zeroupper(); /* as gl_finish_avx: the rest of the FMU is SSE code */
}

static GlTailStep gl_tail_step_choose(void) {
    (void)gl_tail_step_c; /* the definition, which tests/c/gl_tail_check.c holds the vector ones to */
    return gl_cpu_has_avx() ? gl_tail_step_avx : gl_tail_step_sse2;
}

static GlTailAdvance gl_tail_advance_choose(void) {
    (void)gl_tail_advance_c;
    return gl_cpu_has_avx() ? gl_tail_advance_avx : gl_tail_advance_sse2;
}
#else
static GlTailStep gl_tail_step_choose(void) { return gl_tail_step_c; }
static GlTailAdvance gl_tail_advance_choose(void) { return gl_tail_advance_c; }
#endif

/* a x = b for the GL_TAIL_MERGED x GL_TAIL_MERGED system (Gaussian elimination, partial pivots). */
static void gl_tail_solve(double a[GL_TAIL_MERGED][GL_TAIL_MERGED], double b[GL_TAIL_MERGED]) {
    const int n = GL_TAIL_MERGED;
    for (int col = 0; col < n; col++) {
        int piv = col;
        for (int i = col + 1; i < n; i++)
            if (fabs(a[i][col]) > fabs(a[piv][col])) piv = i;
        for (int j = 0; j < n; j++) {
            double tmp = a[col][j];
            a[col][j] = a[piv][j], a[piv][j] = tmp;
        }
        double tmp = b[col];
        b[col] = b[piv], b[piv] = tmp;
        for (int i = col + 1; i < n; i++) {
            double f = a[i][col] / a[col][col];
            for (int j = col; j < n; j++) a[i][j] -= f * a[col][j];
            b[i] -= f * b[col];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        for (int j = i + 1; j < n; j++) b[i] -= a[i][j] * b[j];
        b[i] /= a[i][i];
    }
}

/* 1 - e^-u without cancellation: its series below 1/2 (22 terms: the next is under 1e-26), in
   plain arithmetic, so that it is the same on every platform (expm1 is not one of the functions
   glibc builds alike everywhere). */
static double one_minus_exp(double u) {
    if (u >= 0.5) return 1.0 - exp(-u);
    double term = u, sum = 0.0;
    for (int k = 1; k <= 22; k++) {
        sum += term;
        term *= -u / (k + 1);
    }
    return sum;
}

/* The trapezoidal rule's weight for order alpha at node u, without -(sin(pi alpha) / pi). */
static double gl_tail_node(double alpha, double u) {
    return GL_TAIL_DX * u * exp(alpha * u) * pow(one_minus_exp(u), alpha);
}

/* c_k for one order: the kept nodes directly, the merged ones by their moments. */
static void gl_tail_coefficients(const GlTail *t, double alpha, size_t kept, double u_c, double *c) {
    const double pre = -sin(MODEL_PI * alpha) / MODEL_PI;
    double moments[GL_TAIL_MERGED] = { 0 }, v[GL_TAIL_MERGED][GL_TAIL_MERGED];
    for (double x = GL_TAIL_X_LOW; exp(x) < u_c; x += GL_TAIL_DX) {
        double u = exp(x), w = gl_tail_node(alpha, u), power = 1.0;
        for (int m = 0; m < GL_TAIL_MERGED; m++, power *= u / u_c) moments[m] += w * power;
    }
    for (int m = 0; m < GL_TAIL_MERGED; m++)
        for (int i = 0; i < GL_TAIL_MERGED; i++) v[m][i] = pow(t->u[kept + i] / u_c, m);
    gl_tail_solve(v, moments);
    memset(c, 0, GL_TAIL_MAX * sizeof(double));
    for (size_t k = 0; k < kept; k++) c[k] = pre * gl_tail_node(alpha, t->u[k]);
    for (int i = 0; i < GL_TAIL_MERGED; i++) c[kept + i] = pre * moments[i];
}

/* The largest |w_j - sum_k c_k r_k^j| over j = J..J + GL_TAIL_DENSE - 1, where the weights and the
   misses are largest, then every GL_TAIL_STRIDE-th j up to N, and N itself; the powers by running
   products (their rounding, a few hundred eps of terms below 1e-3, stays under 1e-17). */
static double gl_tail_miss(const GlTail *t, const double *c, size_t n_states, size_t n_mem, const double *w) {
    double p[GL_TAIL_MAX], stride[GL_TAIL_MAX], worst = 0.0;
    for (size_t k = 0; k < n_states; k++) p[k] = t->r_head[k], stride[k] = pow(t->r[k], GL_TAIL_STRIDE);
    for (size_t j = GL_HEAD;;) {
        double approx = 0.0;
        for (size_t k = 0; k < n_states; k++) approx += c[k] * p[k];
        worst = fmax(worst, fabs(approx - w[j]));
        if (j == n_mem) return worst;
        size_t next = j + (j < GL_HEAD + GL_TAIL_DENSE ? 1 : GL_TAIL_STRIDE);
        if (next > n_mem) next = n_mem;
        for (size_t k = 0; k < n_states; k++) /* the last jump, to N, may be shorter: computed afresh */
            p[k] = next - j == 1 ? p[k] * t->r[k] : next - j == GL_TAIL_STRIDE ? p[k] * stride[k]
                                                                                : exp(-t->u[k] * (double)next);
        j = next;
    }
}

/* The nodes u_k for a window of n_mem terms: the trapezoidal rule's down to u_c, then the merged
   ones; returns how many are kept directly (the merged follow), and sets *n_states (0: the window
   is summed directly). */
static size_t gl_tail_nodes(size_t n_mem, double *u, size_t *n_states) {
    *n_states = 0;
    if (n_mem < GL_TAIL_MIN_WINDOW) return 0;
    const double u_c = GL_TAIL_LOW / (double)n_mem, x_top = log(GL_TAIL_REACH / (GL_HEAD - 2));
    size_t kept = 0;
    for (double x = GL_TAIL_X_LOW; x <= x_top + 1e-12; x += GL_TAIL_DX)
        if (exp(x) >= u_c && kept < GL_TAIL_MAX) u[kept++] = exp(x);
    if (kept + GL_TAIL_MERGED > GL_TAIL_MAX) return 0;
    for (int i = 0; i < GL_TAIL_MERGED; i++) /* Chebyshev points of [0, u_c] */
        u[kept + i] = u_c * 0.5 * (1.0 - cos(MODEL_PI * (i + 0.5) / GL_TAIL_MERGED));
    *n_states = kept + GL_TAIL_MERGED;
    return kept;
}

/* The states a window of n_mem terms keeps (padded to whole blocks; 0 = none), whatever the
   orders: what a saved state must carry if any order has a tail. */
static size_t gl_tail_size(size_t n_mem) {
    double u[GL_TAIL_MAX];
    size_t n_states;
    gl_tail_nodes(n_mem, u, &n_states);
    return gl_blocks(n_states);
}

/* The set-up in its three parts, which the controller calls one by one to keep each order's
   coefficients from run to run (set_up_tail: they depend on the order and the window alone).
   First t zeroed, the nodes u_k for a window of n_mem terms and, if `any` order has a tail and the
   window is long enough, r_k, r_k^J and r_k^(N+1); returns how many nodes are kept directly and
   sets *n_states (0: the direct sum stays, for every order). */
static size_t gl_tail_begin(GlTail *t, size_t n_mem, int any, size_t *n_states) {
    memset(t, 0, sizeof *t);
    const size_t kept = gl_tail_nodes(n_mem, t->u, n_states);
    if (!any) *n_states = 0;
    for (size_t k = 0; k < *n_states; k++) {
        t->r[k] = exp(-t->u[k]);
        t->r_head[k] = exp(-t->u[k] * GL_HEAD);
        t->r_out[k] = exp(-t->u[k] * (double)(n_mem + 1));
    }
    return kept;
}

/* Then c_k for order alpha (w: its exact weights, j = 0..n_mem) into c, from t's nodes: whether
   they pass the check. They depend on alpha, n_mem and the nodes (n_mem's) alone. */
static int gl_tail_order(const GlTail *t, double alpha, size_t kept, size_t n_states, size_t n_mem,
                         const double *w, double *c) {
    gl_tail_coefficients(t, alpha, kept, GL_TAIL_LOW / (double)n_mem, c);
    return gl_tail_miss(t, c, n_states, n_mem, w) <= GL_TAIL_TOLERANCE; /* a NaN miss fails */
}

/* Last, once every tailed order has passed: the states in use and the step for this CPU. */
static void gl_tail_finish(GlTail *t, size_t n_states) {
    t->n = gl_blocks(n_states);
    t->step = gl_tail_step_choose();
    t->advance = gl_tail_advance_choose();
}

/* The nodes and the coefficients of the orders marked `tailed` (w[i]: order i's exact weights,
   j = 0..n_mem); t->n = 0 if the direct sum stays (t all 0 if an order misses the tolerance).
   The states start at 0. */
static void gl_tail_setup(GlTail *t, const double *orders, const int *tailed, int n_orders, size_t n_mem,
                          const double *const *w) {
    int any = 0;
    for (int i = 0; i < n_orders; i++) any |= tailed[i];
    size_t n_states;
    const size_t kept = gl_tail_begin(t, n_mem, any, &n_states);
    if (n_states == 0) return;
    for (int i = 0; i < n_orders; i++) {
        if (!tailed[i]) continue;
        if (!gl_tail_order(t, orders[i], kept, n_states, n_mem, w[i], t->c[i])) {
            memset(t, 0, sizeof *t);
            return;
        }
        t->used[i] = 1;
    }
    gl_tail_finish(t, n_states);
}

#endif /* GL_TAIL_H */
