/* The divide/square-root unit's ceiling for the Aliev-Panfilov semi-implicit step (own
 * code): cells per second per core when the only work is each scheme's divider
 * operations, with enough independent chains to keep the unit busy, in 512-bit vectors
 * of f64.
 *   peers (numba, C): 3 divides + 1 root per cell (v' = N/Q, m = mu1/(mu2 + v'),
 *                     w' = -2C/(B + sqrt(.))), as ../shared/peers/c/divsqrt_peak.c;
 *   cardiomech `divide` kernel: 2 divides + 1 root (the recovery multiplied through by
 *                     mu2 + v', docs/electrics.md §10).
 * The ratio of the two ceilings is what the `divide` kernel can gain over the peers when
 * both are bound by this unit. Also prints each operation's own rate (lanes per second),
 * and the `divide` kernel's ceiling in f32 (16 lanes per vector), which the f32 runs are
 * compared with (against the peers' f64 ceiling it is what `--precision f32` can gain).
 * Build: gcc -O3 -march=native -fopenmp divider_ceiling.c -o divider_ceiling
 * Run:   OMP_NUM_THREADS=1 ./divider_ceiling [ITERS]   (AVX-512F CPUs) */
#include <immintrin.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

#define CHAINS 8

/* `divides` divides and `roots` roots per cell on CHAINS independent vectors of type V
 * (LANES lanes of T; intrinsics with suffix S): defines run_S and rate_S. */
#define CEILING(T, V, LANES, S)                                                            \
    static double run_##S(long iters, int divides, int roots) {                           \
        double sink = 0;                                                                   \
        _Pragma("omp parallel reduction(+ : sink)") {                                       \
            V d[3][CHAINS], s[CHAINS];                                                     \
            const V p = _mm512_set1_##S(1.7), q = _mm512_set1_##S(0.3);                    \
            for (int k = 0; k < CHAINS; k++) {                                             \
                for (int j = 0; j < 3; j++) d[j][k] = _mm512_set1_##S(1.1 + 0.01 * j + 1e-3 * k); \
                s[k] = _mm512_set1_##S(1.4 + 1e-3 * k);                                    \
            }                                                                              \
            for (long i = 0; i < iters; i++)                                               \
                for (int k = 0; k < CHAINS; k++) {                                         \
                    for (int j = 0; j < divides; j++) d[j][k] = _mm512_div_##S(p, d[j][k]); \
                    if (roots) s[k] = _mm512_add_##S(_mm512_sqrt_##S(s[k]), q);            \
                }                                                                          \
            T t[LANES];                                                                    \
            for (int k = 0; k < CHAINS; k++) {                                             \
                V x = _mm512_add_##S(_mm512_add_##S(d[0][k], d[1][k]),                     \
                                     _mm512_add_##S(d[2][k], s[k]));                       \
                _mm512_storeu_##S(t, x);                                                   \
                for (int l = 0; l < LANES; l++) sink += t[l];                              \
            }                                                                              \
        }                                                                                  \
        return sink;                                                                       \
    }                                                                                      \
    /* Cells (or lane operations) per second: the best of five runs. */                    \
    static double rate_##S(long iters, int divides, int roots, double *sink) {             \
        double best = 1e30;                                                                \
        for (int r = 0; r < 5; r++) {                                                      \
            double t0 = omp_get_wtime();                                                   \
            *sink += run_##S(iters, divides, roots);                                       \
            double t = omp_get_wtime() - t0;                                               \
            if (t < best) best = t;                                                        \
        }                                                                                  \
        return (double)LANES * CHAINS * iters * omp_get_max_threads() / best;              \
    }

CEILING(double, __m512d, 8, pd)
CEILING(float, __m512, 16, ps)

int main(int argc, char **argv) {
    long iters = argc > 1 ? atol(argv[1]) : 5000000L;
    double sink = 0;
    double peers = rate_pd(iters, 3, 1, &sink), divide = rate_pd(iters, 2, 1, &sink);
    double div = rate_pd(iters, 1, 0, &sink), root = rate_pd(iters, 0, 1, &sink);
    double divide32 = rate_ps(iters, 2, 1, &sink);
    printf("{\"threads\":%d,\"peers_3div_1sqrt_cells_per_s\":%.4g,"
           "\"divide_kernel_2div_1sqrt_cells_per_s\":%.4g,\"ratio\":%.3f,"
           "\"div_lanes_per_s\":%.4g,\"sqrt_lanes_per_s\":%.4g,"
           "\"divide_kernel_f32_2div_1sqrt_cells_per_s\":%.4g,\"sink\":%g}\n",
           omp_get_max_threads(), peers, divide, divide / peers, div, root, divide32, sink);
    return 0;
}
