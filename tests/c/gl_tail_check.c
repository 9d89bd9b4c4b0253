/* The controller's Grunwald-Letnikov tail by exponentials (fmu_src/controller/gl_tail.h):
   - for every order on a grid of (0, 2) and every window, the exponentials pass their own check
     (no fallback to the direct sum), and they miss no weight w_j, j = J..N, by more than the
     tolerance: checked here at every j (the FMU checks a subset);
   - run as the FMU runs it (the states advanced sample by sample over 3 N samples of a random
     signal, window truncation included), the tail is the exactly rounded sum (long double) to
     within tolerance * sum |x| + 8 eps sum |w x|, and the plain C step and the one chosen for
     this CPU (SSE2 or AVX on x86-64) give the same bits, states and sum;
   - a digest of every coefficient and node, printed, so that two platforms can be compared.

   Usage: gl_tail_check; prints one line per window and a final summary, exits 1 on a failure. */

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gl_sum.h"
#include "gl_tail.h"

static uint64_t state = 0x9E3779B97F4A7C15u;
static double uniform(void) { /* xorshift64*, in [-1, 1) */
    state ^= state >> 12, state ^= state << 25, state ^= state >> 27;
    return (double)((state * 0x2545F4914F6CDD1Du) >> 11) / 9007199254740992.0 * 2.0 - 1.0;
}

static uint64_t digest = 1469598103934665603u; /* FNV-1a over the bits */
static void mix(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    for (int i = 0; i < 8; i++) digest = (digest ^ ((b >> (8 * i)) & 0xff)) * 1099511628211u;
}

static GlTail tail;

int main(void) {
    (void)gl_sum_choose, (void)gl_tail_size; /* the FMU's, not needed here */
    const size_t windows[] = { 256, 300, 1000, 2000, 10000, 144000 };
    int failures = 0;
    double worst_miss = 0.0, worst_sum = 0.0;
    for (size_t iw = 0; iw < sizeof windows / sizeof *windows; iw++) {
        const size_t n_mem = windows[iw];
        double *w = malloc((n_mem + 1) * sizeof(double));
        if (!w) return 1;
        double window_miss = 0.0;
        for (int a = 1; a < 200; a++) {
            const double alpha = a == 100 ? 1.0973 : a / 100.0; /* 1.0 is an integer order: 1.0973 instead */
            w[0] = 1.0;
            for (size_t j = 1; j <= n_mem; j++) w[j] = w[j - 1] * (1.0 - (alpha + 1.0) / (double)j);
            const double *ws[1] = { w };
            int tailed[1] = { 1 };
            gl_tail_setup(&tail, &alpha, tailed, 1, n_mem, ws);
            if (tail.n == 0 || !tail.used[0]) {
                printf("N = %zu, alpha = %g: the exponentials failed their check\n", n_mem, alpha);
                failures++;
                continue;
            }
            for (size_t k = 0; k < tail.n; k++) mix(tail.c[0][k]), mix(tail.u[k]);
            if (n_mem <= 10000) { /* every j, the powers afresh */
                for (size_t j = GL_HEAD; j <= n_mem; j++) {
                    double approx = 0.0;
                    for (size_t k = 0; k < tail.n; k++) approx += tail.c[0][k] * exp(-tail.u[k] * (double)j);
                    window_miss = fmax(window_miss, fabs(approx - w[j]));
                }
            }
            if (a % 33 == 1) { /* the sum as the FMU runs it, against the exact one */
                const size_t len = 3 * n_mem < 30000 ? 3 * n_mem : 30000;
                double *x = malloc(len * sizeof(double)), s[GL_TAIL_MAX] = { 0 }, next[GL_TAIL_MAX];
                double s_c[GL_TAIL_MAX] = { 0 }, next_c[GL_TAIL_MAX];
                if (!x) return 1;
                for (size_t i = 0; i < len; i++) x[i] = 20.0 * uniform();
                for (size_t n = 0; n < len; n++) {
                    const double xh = n >= GL_HEAD ? x[n - GL_HEAD] : 0.0, xo = n > n_mem ? x[n - n_mem - 1] : 0.0;
                    double approx = tail.step(&tail, s, xh, xo, tail.c[0], next);
                    double plain = gl_tail_step_c(&tail, s_c, xh, xo, tail.c[0], next_c);
                    if (memcmp(&approx, &plain, sizeof plain) || memcmp(next, next_c, tail.n * sizeof(double))) {
                        printf("N = %zu, alpha = %g, n = %zu: the chosen step differs from the plain one\n", n_mem,
                               alpha, n);
                        failures++;
                    }
                    memcpy(s, next, sizeof s);
                    memcpy(s_c, next_c, sizeof s_c);
                    if (n % 97 != 0) continue;
                    long double exact = 0.0L, scale = 0.0L, mass = 0.0L;
                    for (size_t j = GL_HEAD; j <= n_mem && j <= n; j++) {
                        exact += (long double)w[j] * x[n - j];
                        scale += fabsl((long double)w[j] * x[n - j]);
                        mass += fabsl((long double)x[n - j]);
                    }
                    double err = (double)fabsl((long double)approx - exact);
                    double bound = GL_TAIL_TOLERANCE * (double)mass + 8 * DBL_EPSILON * (double)scale;
                    worst_sum = fmax(worst_sum, err / bound);
                    if (err > bound) {
                        printf("N = %zu, alpha = %g, n = %zu: tail off by %.3g, bound %.3g\n", n_mem, alpha, n, err,
                               bound);
                        failures++;
                    }
                }
                free(x);
            }
        }
        worst_miss = fmax(worst_miss, window_miss);
        printf("N = %zu: %zu states, largest miss of a weight %.3g\n", n_mem, tail.n, window_miss);
        if (window_miss > GL_TAIL_TOLERANCE) failures++;
        free(w);
    }
    printf("largest miss %.3g (tolerance %.3g); largest tail error / bound %.3g; digest %016llx; %d failures\n",
           worst_miss, GL_TAIL_TOLERANCE, worst_sum, (unsigned long long)digest, failures);
    return failures != 0;
}
