/* A standalone experiment (own code, not a peer): is the coupled run's 9-point tensor
 * stencil faster in flux form (issue 14, item 3: each face's flux computed once and
 * shared by its two nodes) than in the edge form `fd::lanes` runs? Whole periodic
 * 200 x 200 field, f64, AVX-512 intrinsics, one thread (as `TensorDiffusion::apply`).
 *
 *   edge form (`fd::lanes`): per node sum_e w_e (v_e - v_n) over its 8 edges E, W, N, S,
 *     NE, SW, NW, SE, a multiply and seven multiply-adds; the blocks of the three
 *     potential rows and of the x-face, corner and corner-below rows carried from block
 *     to block and shifted by one lane for the west and east neighbours: 8 loads and
 *     one store per block of 8 nodes.
 *   flux form: rows in order; for node (i, j) the four fluxes of the edges it owns,
 *       fx = XF (v[j][i+1] - v[j][i]),        fy = YF (v[j+1][i] - v[j][i]),
 *       fd = CO (v[j+1][i+1] - v[j][i]),      fa = CO (v[j][i+1] - v[j+1][i]),
 *     and   L v = fx - fx_W + fy - fy_S + fd - fd_SW + fa_W - fa_S,
 *     the _W values the block's own fluxes shifted by one lane, the _S values those of
 *     the row below, kept in three row buffers (L1): 8 loads and 4 stores per block,
 *     4 multiplies, 4 differences and 7 sums instead of 8 differences and 8 multiply-adds,
 *     5 lane shifts instead of 12.
 *   flux form, fused: the same with the fluxes of the x face and the diagonal folded
 *     into multiply-adds (out = fma(XF, dx, fma(CO, dd, ...)) - ...), 4 fewer roundings.
 *
 *   flux form, calls of 4: the flux form restarted every 4 rows, each call first
 *     computing the fluxes of the row below it (the crate's tissue stepper computes a
 *     band's terms 4 rows at a time, and `DiffusionOperator::apply_row` keeps nothing).
 *
 * The forms differ in the last bits (they sum other roundings): it prints the largest
 * difference from a long-double edge sum, and the fastest of 30 interleaved rounds of
 * 2000 applications of each form. `./tensor_flux_form K` puts every array K doubles
 * past a 64-byte boundary (0 by default; a Rust `Vec<f64>` of this size comes from
 * `malloc` 16 bytes past one, K = 2).
 *
 * AMD EPYC Zen 5 (family 26 model 2), 2026-12-25, three runs each, ns/node:
 *   K = 0: edge 0.543-0.556, flux 0.464-0.479 (0.85x), calls of 4 0.494-0.508 (0.91x)
 *   K = 2: edge 0.576-0.597, flux 0.545-0.554 (0.93-0.95x), calls of 4 0.621-0.638
 *          (1.07-1.08x: slower than the edge form)
 * The flux form's four stores per block (against the edge form's one) split across
 * cache lines when the rows are not 64-byte aligned, which takes most of its gain, and
 * restarting every 4 rows the rest. An in-crate build (branch experiment/flux-form) in
 * exactly that situation was slower than the edge form (docs/electrics.md §10).
 * Build: gcc -O3 -march=native tensor_flux_form.c -o tensor_flux_form -lm */
#include <immintrin.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#define NX 200
#define NY 200
#define L 8
#define NB (NX / L)
static double *V, *OUT, *XF, *YF, *CO, *FY, *FD, *FA;
static inline __m512d westv(__m512d prev, __m512d cur) {
  return _mm512_castsi512_pd(_mm512_alignr_epi64(_mm512_castpd_si512(cur), _mm512_castpd_si512(prev), 7));
}
static inline __m512d eastv(__m512d cur, __m512d next) {
  return _mm512_castsi512_pd(_mm512_alignr_epi64(_mm512_castpd_si512(next), _mm512_castpd_si512(cur), 1));
}
static inline const double *row(const double *f, int j) { return f + ((j + NY) % NY) * NX; }
#define FORMS 4

/* ---- edge form, carried blocks (the crate's fd::lanes) ---- */
static void edge_row(int j) {
  const double *r[6] = {row(V, j), row(V, j + 1), row(V, j - 1), row(XF, j), row(CO, j), row(CO, j - 1)};
  const double *yf = row(YF, j), *yb = row(YF, j - 1);
  __m512d prev[6], cur[6];
  for (int k = 0; k < 6; k++) { prev[k] = _mm512_loadu_pd(r[k] + NX - L); cur[k] = _mm512_loadu_pd(r[k]); }
  for (int q = 0; q < NB; q++) {
    __m512d w_[6], e_[6];
    for (int k = 0; k < 6; k++) {
      __m512d n = _mm512_loadu_pd(r[k] + (q + 1 < NB ? q + 1 : 0) * L);
      w_[k] = westv(prev[k], cur[k]); e_[k] = eastv(cur[k], n);
      prev[k] = cur[k]; cur[k] = n;
    }
    /* after the shift, prev[] holds this block's centre */
    __m512d c = prev[0];
    __m512d acc = _mm512_mul_pd(prev[3], _mm512_sub_pd(e_[0], c));
    acc = _mm512_fmadd_pd(w_[3], _mm512_sub_pd(w_[0], c), acc);
    acc = _mm512_fmadd_pd(_mm512_loadu_pd(yf + q * L), _mm512_sub_pd(prev[1], c), acc);
    acc = _mm512_fmadd_pd(_mm512_loadu_pd(yb + q * L), _mm512_sub_pd(prev[2], c), acc);
    acc = _mm512_fmadd_pd(prev[4], _mm512_sub_pd(e_[1], c), acc);
    acc = _mm512_fmadd_pd(w_[5], _mm512_sub_pd(w_[2], c), acc);
    acc = _mm512_fnmadd_pd(w_[4], _mm512_sub_pd(w_[1], c), acc);
    acc = _mm512_fnmadd_pd(prev[5], _mm512_sub_pd(e_[2], c), acc);
    _mm512_storeu_pd(OUT + j * NX + q * L, acc);
  }
}
static void edge_apply(void) { for (int j = 0; j < NY; j++) edge_row(j); }

/* ---- flux form ---- */
/* the fluxes of row j's own edges, block q; here/above carried */
typedef struct { __m512d fx, fy, fd, fa; } Flux;
static inline Flux fluxes(__m512d h, __m512d he, __m512d a, __m512d ae, __m512d xf, __m512d yf, __m512d co) {
  Flux f;
  f.fx = _mm512_mul_pd(xf, _mm512_sub_pd(he, h));
  f.fy = _mm512_mul_pd(yf, _mm512_sub_pd(a, h));
  f.fd = _mm512_mul_pd(co, _mm512_sub_pd(ae, h));
  f.fa = _mm512_mul_pd(co, _mm512_sub_pd(he, a));
  return f;
}
/* row j's fluxes into the buffers only (the row below the first one) */
static void flux_row_only(int j) {
  const double *h = row(V, j), *a = row(V, j + 1), *xf = row(XF, j), *yf = row(YF, j), *co = row(CO, j);
  for (int q = 0; q < NB; q++) {
    int n = (q + 1 < NB ? q + 1 : 0) * L;
    __m512d hc = _mm512_loadu_pd(h + q * L), ac = _mm512_loadu_pd(a + q * L);
    Flux f = fluxes(hc, eastv(hc, _mm512_loadu_pd(h + n)), ac, eastv(ac, _mm512_loadu_pd(a + n)),
                    _mm512_loadu_pd(xf + q * L), _mm512_loadu_pd(yf + q * L), _mm512_loadu_pd(co + q * L));
    _mm512_storeu_pd(FY + q * L, f.fy); _mm512_storeu_pd(FD + q * L, f.fd); _mm512_storeu_pd(FA + q * L, f.fa);
  }
}
/* the west-wrapping block of row j's x and a fluxes and the row below's d flux (the
 * fluxes of the row's last block, needed as the first block's west neighbours) */
static void flux_row(int j, int fused) {
  const double *h = row(V, j), *a = row(V, j + 1), *xf = row(XF, j), *yf = row(YF, j), *co = row(CO, j);
  int last = (NB - 1) * L;
  __m512d hl = _mm512_loadu_pd(h + last), al = _mm512_loadu_pd(a + last);
  __m512d h0 = _mm512_loadu_pd(h), a0 = _mm512_loadu_pd(a);
  Flux fl = fluxes(hl, eastv(hl, h0), al, eastv(al, a0), _mm512_loadu_pd(xf + last),
                   _mm512_loadu_pd(yf + last), _mm512_loadu_pd(co + last));
  __m512d fx_prev = fl.fx, fa_prev = fl.fa, fd_s_prev = _mm512_loadu_pd(FD + last);
  __m512d hc = h0, ac = a0;
  for (int q = 0; q < NB; q++) {
    int n = (q + 1 < NB ? q + 1 : 0) * L;
    __m512d hn = _mm512_loadu_pd(h + n), an = _mm512_loadu_pd(a + n);
    __m512d he = eastv(hc, hn), ae = eastv(ac, an);
    __m512d x = _mm512_loadu_pd(xf + q * L), y = _mm512_loadu_pd(yf + q * L), c = _mm512_loadu_pd(co + q * L);
    __m512d fy_s = _mm512_loadu_pd(FY + q * L), fd_s = _mm512_loadu_pd(FD + q * L), fa_s = _mm512_loadu_pd(FA + q * L);
    Flux f = fluxes(hc, he, ac, ae, x, y, c);
    __m512d fx_w = westv(fx_prev, f.fx), fa_w = westv(fa_prev, f.fa), fd_sw = westv(fd_s_prev, fd_s);
    __m512d out;
    if (fused) {
      __m512d t = _mm512_sub_pd(f.fy, fy_s);
      t = _mm512_add_pd(t, _mm512_sub_pd(fa_w, fa_s));
      t = _mm512_sub_pd(t, _mm512_add_pd(fx_w, fd_sw));
      t = _mm512_fmadd_pd(c, _mm512_sub_pd(ae, hc), t);
      out = _mm512_fmadd_pd(x, _mm512_sub_pd(he, hc), t);
    } else {
      out = _mm512_sub_pd(f.fx, fx_w);
      out = _mm512_add_pd(out, _mm512_sub_pd(f.fy, fy_s));
      out = _mm512_add_pd(out, _mm512_sub_pd(f.fd, fd_sw));
      out = _mm512_add_pd(out, _mm512_sub_pd(fa_w, fa_s));
    }
    _mm512_storeu_pd(OUT + j * NX + q * L, out);
    _mm512_storeu_pd(FY + q * L, f.fy); _mm512_storeu_pd(FD + q * L, f.fd); _mm512_storeu_pd(FA + q * L, f.fa);
    fx_prev = f.fx; fa_prev = f.fa; fd_s_prev = fd_s; hc = hn; ac = an;
  }
}
static void flux_apply(int fused) {
  flux_row_only(NY - 1);
  for (int j = 0; j < NY; j++) flux_row(j, fused);
}
/* the flux form in calls of CALL rows that each start afresh (the crate's bands call
 * their operator 4 rows at a time, 800-cell scratch, and `apply_row` keeps no state):
 * each call first recomputes the fluxes of the row below it */
#define CALL 4
static void flux_apply_calls(void) {
  for (int j0 = 0; j0 < NY; j0 += CALL) {
    flux_row_only(j0 - 1);
    for (int j = j0; j < j0 + CALL; j++) flux_row(j, 0);
  }
}

/* ---- reference: the edge sum in long double ---- */
static double ref(int i, int j) {
  int ie = (i + 1) % NX, iw = (i + NX - 1) % NX;
  const double *h = row(V, j), *a = row(V, j + 1), *b = row(V, j - 1);
  long double c = h[i], s = 0;
  s += (long double)row(XF, j)[i] * (h[ie] - c) + (long double)row(XF, j)[iw] * (h[iw] - c);
  s += (long double)row(YF, j)[i] * (a[i] - c) + (long double)row(YF, j - 1)[i] * (b[i] - c);
  s += (long double)row(CO, j)[i] * (a[ie] - c) + (long double)row(CO, j - 1)[iw] * (b[iw] - c);
  s -= (long double)row(CO, j)[iw] * (a[iw] - c) + (long double)row(CO, j - 1)[i] * (b[ie] - c);
  return (double)s;
}
static double check(void) {
  double worst = 0;
  for (int j = 0; j < NY; j++)
    for (int i = 0; i < NX; i++) {
      double d = fabs(OUT[j * NX + i] - ref(i, j));
      if (d > worst) worst = d;
    }
  return worst;
}
static void apply(int m) {
  if (m == 0) edge_apply();
  else if (m == 3) flux_apply_calls();
  else flux_apply(m - 1);
}
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + t.tv_nsec * 1e-9; }
int main(int argc, char **argv) {
  int n = NX * NY, off = argc > 1 ? atoi(argv[1]) : 0; /* values past a 64-byte boundary */
  double **arrs[] = {&V, &OUT, &XF, &YF, &CO, &FY, &FD, &FA};
  for (int k = 0; k < 8; k++) *arrs[k] = (double *)aligned_alloc(64, (n + 64) * 8) + off;
  srand(1);
  for (int k = 0; k < n; k++) {
    V[k] = (double)rand() / RAND_MAX; XF[k] = 1 + 0.2 * rand() / RAND_MAX;
    YF[k] = 0.5 + 0.1 * rand() / RAND_MAX; CO[k] = 0.05 * ((double)rand() / RAND_MAX - 0.5);
  }
  const char *names[FORMS] = {"edge form (fd::lanes)", "flux form", "flux form, fused", "flux form, calls of 4"};
  double err[FORMS], best[FORMS] = {1e9, 1e9, 1e9, 1e9};
  for (int m = 0; m < FORMS; m++) { apply(m); err[m] = check(); }
  int steps = 2000;
  for (int round = 0; round < 30; round++)
    for (int m = 0; m < FORMS; m++) {
      double t = now();
      for (int s = 0; s < steps; s++) apply(m);
      double e = (now() - t) / steps / n * 1e9;
      if (e < best[m]) best[m] = e;
    }
  printf("arrays %d bytes past a 64-byte boundary\n", 8 * off);
  for (int m = 0; m < FORMS; m++) printf("%-24s %.3f ns/node   max |error| %.2e\n", names[m], best[m], err[m]);
  return 0;
}
