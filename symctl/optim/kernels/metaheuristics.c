/* AOA, PSO and TLBO on batches of problems, in C (symctl.optim.native).
 *
 * The same equations as symctl/optim/aoa.py, pso.py and tlbo.py, evaluated in the same order of
 * operations (no FMA contraction, no fast-math: every product, sum and comparison is the numpy
 * code's), on the same random numbers (drawn by numpy in the numpy solvers' order and passed in).
 * The cost is the caller's: a batch_cost function and its context (symctl.mpc.native_cost gives
 * the NNMPC kernel's), so a solve returns the numpy solver's decision bit for bit when the numpy
 * solver evaluates its populations with the same function.  Problems are independent, so they
 * are split into contiguous blocks solved by `threads` OpenMP threads: the result does not depend
 * on the thread count.  Arrays are C-contiguous: populations (M, P, D), draws as documented below.
 *
 * Return codes: 0 ok, 1 the cost function failed, 2 a -inf cost, 3 out of memory.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

/* f (M, P) = the cost of candidates X (M, P, D) of the M problems whose parameter rows are p
 * (M, n_p); nonzero on failure.  Called from several threads at once (one block of problems each). */
typedef int (*batch_cost)(const void* ctx, const double* p, const double* X, double* f, int64_t M, int64_t P);

typedef struct {
  batch_cost fn;
  const void* ctx;
  int64_t n_p;
} cost_ctx;

/* f = cost(X) for M problems (rows p) x P candidates; NaN / +inf -> +inf (counted), as
 * symctl.optim.base's evaluate does. */
static int evaluate(const cost_ctx* c, const double* p, const double* X, double* f, int64_t M, int64_t P,
                    int64_t* n_nan) {
  if (c->fn(c->ctx, p, X, f, M, P)) return 1;
  for (int64_t i = 0; i < M * P; ++i) {
    if (f[i] == -INFINITY) return 2;
    if (isnan(f[i]) || f[i] == INFINITY) {
      f[i] = INFINITY;
      ++*n_nan;
    }
  }
  return 0;
}

static inline double clip(double v, double lo, double hi) { /* np.clip: NaN stays NaN */
  v = v < lo ? lo : v;
  return v > hi ? hi : v;
}

static int64_t argmin_first(const double* f, int64_t P) { /* np.argmin: the first minimum */
  int64_t j = 0;
  for (int64_t k = 1; k < P; ++k)
    if (f[k] < f[j]) j = k;
  return j;
}

/* bf[b], bx[b] <- the best of f[b, :] (positions xs) when it beats bf[b], for every problem b */
static void keep_best(const double* f, const double* xs, double* bf, double* bx, int64_t B, int64_t P, int64_t D) {
  for (int64_t b = 0; b < B; ++b) {
    const int64_t j = argmin_first(f + b * P, P);
    if (f[b * P + j] < bf[b]) {
      bf[b] = f[b * P + j];
      for (int64_t d = 0; d < D; ++d) bx[b * D + d] = xs[b * P * D + j * D + d];
    }
  }
}

/* AOA's best object (AOA._best): position, density, volume and acceleration of the population's
 * best when it beats the best so far */
static void aoa_keep_best(const double* f, const double* x, const double* den, const double* vol, const double* acc,
                          double* bf, double* bx, double* bden, double* bvol, double* bacc, int64_t B, int64_t P,
                          int64_t D) {
  for (int64_t b = 0; b < B; ++b) {
    const int64_t j = argmin_first(f + b * P, P), o = b * P * D + j * D;
    if (f[b * P + j] < bf[b]) {
      bf[b] = f[b * P + j];
      for (int64_t d = 0; d < D; ++d) {
        bx[b * D + d] = x[o + d]; bden[b * D + d] = den[o + d];
        bvol[b * D + d] = vol[o + d]; bacc[b * D + d] = acc[o + d];
      }
    }
  }
}

/* the block's bests into the (M, D) / (M,) outputs */
static void write_out(const double* bf, const double* bx, double* bf_out, double* bx_out, int64_t m0, int64_t B,
                      int64_t D) {
  for (int64_t b = 0; b < B; ++b) {
    bf_out[m0 + b] = bf[b];
    for (int64_t d = 0; d < D; ++d) bx_out[(m0 + b) * D + d] = bx[b * D + d];
  }
}

#define ALLOC(ptr, count)                                        \
  do {                                                           \
    ptr = (double*)malloc(sizeof(double) * (size_t)(count) + 8); \
    if (!ptr) rc = 3;                                            \
  } while (0)

/* ---------------------------------------------------------------- AOA (eq. 2.14-2.23)
 * rinit (4, M, P, D): r_x, den, vol, r_acc; riter (S, 3, M, P, D): r_den, r_vol, r_pos;
 * iiter (S, 2, M, P): mr, pr; fiter (S, M, P): r_F; TF, dd (S): eq. 2.16 / 2.17 per iteration and
 * explore (S): TF <= tf_switch (all computed by numpy, as the numpy AOA computes them);
 * hyper: c1, c2, c3, c4, acc_low, acc_high. */
static int aoa_block(const cost_ctx* c, const double* p, const double* lo, const double* hi, const double* rinit,
                     const double* riter, const int64_t* iiter, const double* fiter, const double* TF,
                     const double* dd, const int64_t* explore, const double* hy, int64_t M, int64_t m0, int64_t m1,
                     int64_t P, int64_t D, int64_t S, double* bx_out, double* bf_out, int64_t* n_nan) {
  const int64_t B = m1 - m0, PD = P * D, MPD = M * PD;
  const double c1 = hy[0], c2 = hy[1], c3 = hy[2], c4 = hy[3], al = hy[4], ah = hy[5];
  int rc = 0;
  double *x, *den, *vol, *acc, *f, *xn, *dn, *vn, *an, *bden, *bvol, *bacc, *bx, *bf;
  ALLOC(x, B * PD); ALLOC(den, B * PD); ALLOC(vol, B * PD); ALLOC(acc, B * PD); ALLOC(f, B * P);
  ALLOC(xn, B * PD); ALLOC(dn, B * PD); ALLOC(vn, B * PD); ALLOC(an, B * PD);
  ALLOC(bden, B * D); ALLOC(bvol, B * D); ALLOC(bacc, B * D); ALLOC(bx, B * D); ALLOC(bf, B);
  if (rc) goto done;
  for (int64_t b = 0; b < B; ++b) { /* eq. 2.14 */
    const int64_t m = m0 + b;
    for (int64_t j = 0; j < P; ++j)
      for (int64_t d = 0; d < D; ++d) {
        const int64_t i = b * PD + j * D + d, g = m * PD + j * D + d;
        const double l = lo[m * D + d], h = hi[m * D + d];
        x[i] = l + rinit[g] * (h - l);
        den[i] = rinit[MPD + g];
        vol[i] = rinit[2 * MPD + g];
        acc[i] = l + rinit[3 * MPD + g] * (h - l);
      }
  }
  if ((rc = evaluate(c, p + m0 * c->n_p, x, f, B, P, n_nan))) goto done;
  for (int64_t b = 0; b < B; ++b) { /* best = object 0, then _best */
    bf[b] = INFINITY;
    for (int64_t d = 0; d < D; ++d) {
      bx[b * D + d] = x[b * PD + d]; bden[b * D + d] = den[b * PD + d];
      bvol[b * D + d] = vol[b * PD + d]; bacc[b * D + d] = acc[b * PD + d];
    }
  }
  aoa_keep_best(f, x, den, vol, acc, bf, bx, bden, bvol, bacc, B, P, D);
  for (int64_t s = 0; s < S; ++s) {
    const double tf = TF[s], dl = dd[s];
    const double* rd = riter + (s * 3) * MPD;
    const double* rv = riter + (s * 3 + 1) * MPD;
    const double* rp = riter + (s * 3 + 2) * MPD;
    const int64_t* mr = iiter + (s * 2) * M * P;
    const int64_t* pr = iiter + (s * 2 + 1) * M * P;
    const double* rF = fiter + s * M * P;
    for (int64_t b = 0; b < B; ++b) {
      const int64_t m = m0 + b;
      for (int64_t j = 0; j < P; ++j)
        for (int64_t d = 0; d < D; ++d) { /* eq. 2.15 */
          const int64_t i = b * PD + j * D + d, g = m * PD + j * D + d;
          dn[i] = den[i] + rd[g] * (bden[b * D + d] - den[i]);
          vn[i] = vol[i] + rv[g] * (bvol[b * D + d] - vol[i]);
        }
      for (int64_t j = 0; j < P; ++j)
        for (int64_t d = 0; d < D; ++d) {
          const int64_t i = b * PD + j * D + d;
          if (explore[s]) { /* eq. 2.18, the random object's previous state */
            const int64_t k = b * PD + mr[m * P + j] * D + d;
            an[i] = (den[k] + vol[k] * acc[k]) / (dn[i] * vn[i]);
          } else { /* eq. 2.19 */
            an[i] = (bden[b * D + d] + bvol[b * D + d] * bacc[b * D + d]) / (dn[i] * vn[i]);
          }
        }
      for (int64_t d = 0; d < D; ++d) { /* eq. 2.20, min / max over the population */
        double amin = an[b * PD + d], amax = amin;
        for (int64_t j = 1; j < P; ++j) {
          const double v = an[b * PD + j * D + d];
          if (isnan(amin) || isnan(v)) { amin = amax = NAN; continue; }
          amin = v < amin ? v : amin;
          amax = v > amax ? v : amax;
        }
        const double span = amax > amin ? amax - amin : 1.0;
        for (int64_t j = 0; j < P; ++j) {
          const int64_t i = b * PD + j * D + d;
          an[i] = ah * (an[i] - amin) / span + al;
        }
      }
      for (int64_t j = 0; j < P; ++j)
        for (int64_t d = 0; d < D; ++d) {
          const int64_t i = b * PD + j * D + d, g = m * PD + j * D + d;
          double v;
          if (explore[s]) { /* eq. 2.21 */
            const double xr = x[b * PD + pr[m * P + j] * D + d];
            v = x[i] + c1 * rp[g] * an[i] * dl * (xr - x[i]);
          } else { /* eq. 2.22 / 2.23 */
            const double F = 2.0 * rF[m * P + j] - c4 <= 0.5 ? 1.0 : -1.0;
            const double bxd = bx[b * D + d];
            v = bxd + F * c2 * rp[g] * an[i] * dl * (c3 * tf * bxd - x[i]);
          }
          xn[i] = clip(v, lo[m * D + d], hi[m * D + d]);
        }
    }
    double* t;
    t = x; x = xn; xn = t;
    t = den; den = dn; dn = t;
    t = vol; vol = vn; vn = t;
    t = acc; acc = an; an = t;
    if ((rc = evaluate(c, p + m0 * c->n_p, x, f, B, P, n_nan))) goto done;
    aoa_keep_best(f, x, den, vol, acc, bf, bx, bden, bvol, bacc, B, P, D);
  }
  write_out(bf, bx, bf_out, bx_out, m0, B, D);
done:
  free(x); free(den); free(vol); free(acc); free(f); free(xn); free(dn); free(vn); free(an);
  free(bden); free(bvol); free(bacc); free(bx); free(bf);
  return rc;
}

/* ---------------------------------------------------------------- PSO
 * rinit (M, P, D); riter (S, 2, M, P, D): r1, r2; w (S): the inertia of each iteration;
 * hyper: c1, c2, v_clamp. */
static int pso_block(const cost_ctx* c, const double* p, const double* lo, const double* hi, const double* rinit,
                     const double* riter, const double* w, const double* hy, int64_t M, int64_t m0, int64_t m1,
                     int64_t P, int64_t D, int64_t S, double* bx_out, double* bf_out, int64_t* n_nan) {
  const int64_t B = m1 - m0, PD = P * D, MPD = M * PD;
  const double c1 = hy[0], c2 = hy[1], vc = hy[2];
  int rc = 0;
  double *x, *v, *pbx, *pbf, *f, *bx, *bf;
  ALLOC(x, B * PD); ALLOC(v, B * PD); ALLOC(pbx, B * PD); ALLOC(pbf, B * P); ALLOC(f, B * P);
  ALLOC(bx, B * D); ALLOC(bf, B);
  if (rc) goto done;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t j = 0; j < P; ++j)
      for (int64_t d = 0; d < D; ++d) {
        const int64_t i = b * PD + j * D + d, m = m0 + b;
        const double l = lo[m * D + d], h = hi[m * D + d];
        x[i] = l + rinit[m * PD + j * D + d] * (h - l);
        v[i] = 0.0;
        pbx[i] = x[i];
      }
  if ((rc = evaluate(c, p + m0 * c->n_p, x, f, B, P, n_nan))) goto done;
  for (int64_t b = 0; b < B; ++b) {
    const int64_t j = argmin_first(f + b * P, P);
    for (int64_t k = 0; k < P; ++k) pbf[b * P + k] = f[b * P + k];
    bf[b] = f[b * P + j];
    for (int64_t d = 0; d < D; ++d) bx[b * D + d] = x[b * PD + j * D + d];
  }
  for (int64_t s = 0; s < S; ++s) {
    const double* r1 = riter + (s * 2) * MPD;
    const double* r2 = riter + (s * 2 + 1) * MPD;
    for (int64_t b = 0; b < B; ++b) {
      const int64_t m = m0 + b;
      for (int64_t j = 0; j < P; ++j)
        for (int64_t d = 0; d < D; ++d) {
          const int64_t i = b * PD + j * D + d, g = m * PD + j * D + d;
          const double vmax = vc * (hi[m * D + d] - lo[m * D + d]);
          double vv = w[s] * v[i] + c1 * r1[g] * (pbx[i] - x[i]) + c2 * r2[g] * (bx[b * D + d] - x[i]);
          vv = clip(vv, -vmax, vmax);
          v[i] = vv;
          x[i] = clip(x[i] + vv, lo[m * D + d], hi[m * D + d]);
        }
    }
    if ((rc = evaluate(c, p + m0 * c->n_p, x, f, B, P, n_nan))) goto done;
    for (int64_t b = 0; b < B; ++b) {
      for (int64_t j = 0; j < P; ++j)
        if (f[b * P + j] < pbf[b * P + j]) {
          pbf[b * P + j] = f[b * P + j];
          for (int64_t d = 0; d < D; ++d) pbx[b * PD + j * D + d] = x[b * PD + j * D + d];
        }
    }
    keep_best(pbf, pbx, bf, bx, B, P, D);
  }
  write_out(bf, bx, bf_out, bx_out, m0, B, D);
done:
  free(x); free(v); free(pbx); free(pbf); free(f); free(bx); free(bf);
  return rc;
}

/* ---------------------------------------------------------------- TLBO
 * rinit (M, P, D); riter (S, 2, M, P, D): teacher-phase and learner-phase r; iiter (S, 2, M, P):
 * T_F in {1, 2} and the learner's partner. */
static int tlbo_block(const cost_ctx* c, const double* p, const double* lo, const double* hi, const double* rinit,
                      const double* riter, const int64_t* iiter, int64_t M, int64_t m0, int64_t m1, int64_t P,
                      int64_t D, int64_t S, double* bx_out, double* bf_out, int64_t* n_nan) {
  const int64_t B = m1 - m0, PD = P * D, MPD = M * PD;
  int rc = 0;
  double *x, *f, *xn, *fn, *bx, *bf, *mean;
  ALLOC(x, B * PD); ALLOC(f, B * P); ALLOC(xn, B * PD); ALLOC(fn, B * P); ALLOC(bx, B * D); ALLOC(bf, B);
  ALLOC(mean, D);
  if (rc) goto done;
  for (int64_t b = 0; b < B; ++b)
    for (int64_t j = 0; j < P; ++j)
      for (int64_t d = 0; d < D; ++d) {
        const int64_t m = m0 + b;
        const double l = lo[m * D + d], h = hi[m * D + d];
        x[b * PD + j * D + d] = l + rinit[m * PD + j * D + d] * (h - l);
      }
  if ((rc = evaluate(c, p + m0 * c->n_p, x, f, B, P, n_nan))) goto done;
  for (int64_t b = 0; b < B; ++b) { /* best = object 0, then the best of the population */
    bf[b] = INFINITY;
    for (int64_t d = 0; d < D; ++d) bx[b * D + d] = x[b * PD + d];
  }
  keep_best(f, x, bf, bx, B, P, D);
  for (int64_t s = 0; s < S; ++s) {
    const double* rt = riter + (s * 2) * MPD;
    const double* rl = riter + (s * 2 + 1) * MPD;
    const int64_t* TF = iiter + (s * 2) * M * P;
    const int64_t* partner = iiter + (s * 2 + 1) * M * P;
    for (int64_t b = 0; b < B; ++b) { /* teacher phase */
      const int64_t m = m0 + b, jt = argmin_first(f + b * P, P);
      for (int64_t d = 0; d < D; ++d) { /* x.mean(axis=1): the rows added in order, then / P */
        double sum = x[b * PD + d];
        for (int64_t j = 1; j < P; ++j) sum += x[b * PD + j * D + d];
        mean[d] = sum / (double)P;
      }
      for (int64_t j = 0; j < P; ++j)
        for (int64_t d = 0; d < D; ++d) {
          const int64_t i = b * PD + j * D + d;
          const double tm = (double)TF[m * P + j] * mean[d];
          xn[i] = clip(x[i] + rt[m * PD + j * D + d] * (x[b * PD + jt * D + d] - tm), lo[m * D + d], hi[m * D + d]);
        }
    }
    if ((rc = evaluate(c, p + m0 * c->n_p, xn, fn, B, P, n_nan))) goto done;
    for (int64_t i = 0; i < B * P; ++i)
      if (fn[i] < f[i]) {
        f[i] = fn[i];
        for (int64_t d = 0; d < D; ++d) x[i * D + d] = xn[i * D + d];
      }
    for (int64_t b = 0; b < B; ++b) { /* learner phase */
      const int64_t m = m0 + b;
      for (int64_t j = 0; j < P; ++j) {
        const int64_t k = partner[m * P + j];
        const int toward = f[b * P + j] < f[b * P + k];
        for (int64_t d = 0; d < D; ++d) {
          const int64_t i = b * PD + j * D + d, ik = b * PD + k * D + d;
          const double dir = toward ? x[i] - x[ik] : x[ik] - x[i];
          xn[i] = clip(x[i] + rl[m * PD + j * D + d] * dir, lo[m * D + d], hi[m * D + d]);
        }
      }
    }
    if ((rc = evaluate(c, p + m0 * c->n_p, xn, fn, B, P, n_nan))) goto done;
    for (int64_t i = 0; i < B * P; ++i)
      if (fn[i] < f[i]) {
        f[i] = fn[i];
        for (int64_t d = 0; d < D; ++d) x[i * D + d] = xn[i * D + d];
      }
    keep_best(f, x, bf, bx, B, P, D);
  }
  write_out(bf, bx, bf_out, bx_out, m0, B, D);
done:
  free(x); free(f); free(xn); free(fn); free(bx); free(bf); free(mean);
  return rc;
}

/* One solve's arrays and sizes (mirrored by symctl.optim.native.MetaheuristicCall): the problems'
 * parameter rows p (M, n_p), the box lo / hi (M, D), the draws and schedules of the method (0 AOA,
 * 1 PSO, 2 TLBO; arrays a method does not read may be NULL), the outputs bx (M, D), bf (M) and
 * n_nan (threads): NaN / inf costs per thread block. */
typedef struct {
  const double *p, *lo, *hi, *rinit, *riter;
  const int64_t* iiter;
  const double *fiter, *sched;
  const int64_t* explore;
  const double* hyper;
  int64_t method, M, P, D, S, threads, n_p;
  double *bx, *bf;
  int64_t* n_nan;
} metaheuristic_call;

int metaheuristic_solve(batch_cost cost, const void* ctx, const metaheuristic_call* a) {
  const cost_ctx c = {cost, ctx, a->n_p};
  const int64_t M = a->M, P = a->P, D = a->D, S = a->S;
  int64_t threads = a->threads < 1 ? 1 : a->threads;
  int rc_all = 0;
  if (threads > M) threads = M;
#pragma omp parallel for if (threads > 1) num_threads(threads) schedule(static, 1) reduction(max : rc_all)
  for (int64_t t = 0; t < threads; ++t) {
    const int64_t m0 = M * t / threads, m1 = M * (t + 1) / threads;
    int64_t nn = 0;
    int rc = 0;
    if (m1 > m0) {
      if (a->method == 0)
        rc = aoa_block(&c, a->p, a->lo, a->hi, a->rinit, a->riter, a->iiter, a->fiter, a->sched, a->sched + S,
                       a->explore, a->hyper, M, m0, m1, P, D, S, a->bx, a->bf, &nn);
      else if (a->method == 1)
        rc = pso_block(&c, a->p, a->lo, a->hi, a->rinit, a->riter, a->sched, a->hyper, M, m0, m1, P, D, S, a->bx,
                       a->bf, &nn);
      else
        rc = tlbo_block(&c, a->p, a->lo, a->hi, a->rinit, a->riter, a->iiter, M, m0, m1, P, D, S, a->bx, a->bf,
                        &nn);
    }
    a->n_nan[t] = nn;
    rc_all = rc > rc_all ? rc : rc_all;
  }
  return rc_all;
}

/* The compiled AOA's random stream (symctl.optim.aoa_compiled.pack_draws_fast) in aoa_block's
 * layout, from its uniforms U (M, 4 P D + S (3 P D + 3 P)): per problem, r_x, den, vol, r_acc
 * (P, D) each, then per iteration r_den, r_vol (P, D), the uniforms of the random object (P),
 * r_pos (P, D), the uniforms of the random partner (P), r_F (P).  A random index != j from a
 * uniform u is r + (r >= j) with r = min(trunc(u (P - 1)), P - 2) (other_index_from_uniform). */
void aoa_stream_layout(const double* U, int64_t M, int64_t P, int64_t D, int64_t S, double* rinit, double* riter,
                       int64_t* iiter, double* fiter) {
  const int64_t PD = P * D, n_it = 3 * PD + 3 * P, row = 4 * PD + S * n_it, MPD = M * PD;
  for (int64_t m = 0; m < M; ++m) {
    const double* u = U + m * row;
    for (int64_t k = 0; k < 4; ++k)
      for (int64_t i = 0; i < PD; ++i) rinit[k * MPD + m * PD + i] = u[k * PD + i];
    for (int64_t s = 0; s < S; ++s) {
      const double* it = u + 4 * PD + s * n_it;
      double* rd = riter + (s * 3) * MPD + m * PD;
      for (int64_t i = 0; i < PD; ++i) {
        rd[i] = it[i];
        rd[MPD + i] = it[PD + i];
        rd[2 * MPD + i] = it[2 * PD + P + i];
      }
      int64_t* mr = iiter + (s * 2) * M * P + m * P;
      for (int64_t j = 0; j < P; ++j) {
        int64_t a = (int64_t)(it[2 * PD + j] * (double)(P - 1)), b = (int64_t)(it[3 * PD + P + j] * (double)(P - 1));
        a = a < P - 2 ? a : P - 2;
        b = b < P - 2 ? b : P - 2;
        mr[j] = a + (a >= j);
        mr[M * P + j] = b + (b >= j);
        fiter[s * M * P + m * P + j] = it[3 * PD + 2 * P + j];
      }
    }
  }
}
