/* NNMPC cost of many candidates of many problems (symctl.mpc.native_cost).
 *
 * The problem (networks, horizons, weights, bounds) is data: one compiled library serves every
 * predictor, horizon and population.  The cost is MPCProblem.cost_batch's (thesis eq. 2.6 / 2.11
 * with the output weight of eq. 2.12-2.13, the terminal term of eq. 3.34, the prescribed-
 * performance term of eq. 4.8 and the |du| penalties), evaluated for "lanes" (one lane = one
 * candidate of one problem) in blocks of LANES, every intermediate stored [feature][lane] so that
 * the loops over lanes are innermost and unit-stride: gcc vectorises them (AVX2 / AVX-512)
 * without reassociating any sum, so a lane's value does not depend on the vector width.
 *
 * Multiply-adds are explicit fma() calls: one rounding each, the same bits on every machine (a
 * CPU without FMA units computes them exactly in software, slowly), and one instruction each on
 * this one.
 *
 * Exponentials: exp_poly (below, the default) vectorises; exp_kind = 0 calls libm's exp per lane
 * (the reference; not vectorised).  The two differ by at most 2 ulp (measured in
 * tests/test_native_cost.py).  With both vectorised, the sigmoid's IEEE division is the largest
 * single cost (symctl bench cost).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#define LANES 32
#define MAXF 512 /* regressor entries, hidden neurons, outputs x lags: checked by the Python side */
/* a loop over lanes gcc must vectorise (a block of 8 lanes, a constant trip count it would fully
 * unroll into scalar code); never on a loop that calls libm (a vector libm's exp is not the scalar
 * one's bits) */
#define LANE_SIMD _Pragma("omp simd")

/* exp(x) for x in [-708, 709] (clamped outside: the sigmoid needs no more), Cody-Waite reduction
 * x = k ln2 + r, |r| <= ln2 / 2, and the degree-13 Taylor polynomial of exp(r) (truncation
 * < 4e-18 relative), scaled by 2^k built from the exponent bits: no table, no branch, no call. */
static inline double exp_poly(double x) {
  const double shift = 6755399441055744.0; /* 1.5 * 2^52: t = x / ln2 + shift rounds to an integer */
  x = x < -708.0 ? -708.0 : x;
  x = x > 709.0 ? 709.0 : x;
  double t = fma(x, 1.4426950408889634, shift);
  double k = t - shift;
  double r = fma(-k, 6.93147180369123816490e-01, x); /* ln2 high part */
  r = fma(-k, 1.90821492927058770002e-10, r);        /* ln2 low part */
  double p = 1.0 / 6227020800.0;
  p = fma(p, r, 1.0 / 479001600.0);
  p = fma(p, r, 1.0 / 39916800.0);
  p = fma(p, r, 1.0 / 3628800.0);
  p = fma(p, r, 1.0 / 362880.0);
  p = fma(p, r, 1.0 / 40320.0);
  p = fma(p, r, 1.0 / 5040.0);
  p = fma(p, r, 1.0 / 720.0);
  p = fma(p, r, 1.0 / 120.0);
  p = fma(p, r, 1.0 / 24.0);
  p = fma(p, r, 1.0 / 6.0);
  p = fma(p, r, 0.5);
  p = fma(p, r, 1.0);
  p = fma(p, r, 1.0);
  int64_t bits, sbits;
  memcpy(&bits, &t, 8);
  memcpy(&sbits, &shift, 8);
  int64_t e = ((bits - sbits) + 1023) << 52; /* 2^k */
  double two_k;
  memcpy(&two_k, &e, 8);
  return p * two_k;
}

/* The input moves' terms of the cost (eq. 2.6 / 3.34), added to acc[l] for the lanes l < nv: R du^2
 * for every move, and rho times the squared excess of |du| over its limit for the later moves (the
 * exact penalty).  U[i * n + j] holds move i of joint j, uprev[j] the input applied before the first.
 * One definition: the exported controller (control/kernels/nnmpc_export.c) compiles this text with
 * its own real type and lane count (symctl.control.nnmpc_c). */
static inline void move_costs(int64_t Nu, int64_t n, int64_t j0, int64_t j1, int64_t nv, double U[][LANES],
                              double uprev[][LANES], const double* R, const double* dmax, double rho, double* acc) {
  for (int64_t i = 0; i < Nu; ++i) {
    double sr[LANES], sv[LANES];
    for (int64_t l = 0; l < nv; ++l) sr[l] = sv[l] = 0;
    for (int64_t j = j0; j < j1; ++j)
      for (int64_t l = 0; l < nv; ++l) {
        const double prev = i == 0 ? uprev[j][l] : U[(i - 1) * n + j][l];
        const double du = U[i * n + j][l] - prev;
        const double v = fabs(du) - dmax[j] > 0 ? fabs(du) - dmax[j] : 0;
        sr[l] += R[j] * (du * du);
        sv[l] += v * v;
      }
    for (int64_t l = 0; l < nv; ++l) acc[l] += sr[l];
    if (i > 0)
      for (int64_t l = 0; l < nv; ++l) acc[l] += rho * sv[l];
  }
}

/* iv: n, nu, ny, I, H, Nh, N1, N2, Nu, m, joint (-1: coupled), soft, prescribed, n_p, exp_kind
 * dv: nu_term, rho, pp_lim, pp_penalty
 * W1 (H, I) row-major with the input normalisation folded in, b1 (H), W2 (n, H), b2 (n),
 * Q, R, eps, dmax (n) (dmax: inf replaced by a large number), p (M, n_p), X (M, P, D), J (M, P). */
/* lanes c in [c_begin, c_end) in blocks of NVB (a compile-time constant at both call sites, so the
 * per-block accumulators live in registers: with a variable lane count they were spilled and every
 * fma waited for a store) */
static inline __attribute__((always_inline)) int cost_range(
    const int64_t* iv, const double* dv, const double* W1, const double* b1, const double* W2, const double* b2,
    const double* Q, const double* R, const double* eps, const double* dmax, const double* p, const double* X,
    double* J, int64_t P, int64_t c_begin, int64_t c_end, const int64_t NVB) {
  const int64_t n = iv[0], nu = iv[1], ny = iv[2], I = iv[3], H = iv[4], Nh = iv[5], N1 = iv[6], N2 = iv[7];
  const int64_t Nu = iv[8], m = iv[9], joint = iv[10], soft = iv[11], prescribed = iv[12], n_p = iv[13];
  const int64_t exp_kind = iv[14];
  const double nu_term = dv[0], rho = dv[1], lim = dv[2], pp_pen = dv[3];
  const int64_t D = Nu * m, nuh = nu + 1, nyh = ny + 1;
  const int64_t o_y = n * nuh, o_ref = o_y + n * nyh, o_lo = o_ref + Nh * n, o_hi = o_lo + N2 * n,
                o_eta = o_hi + N2 * n;
  const int64_t j0 = joint < 0 ? 0 : joint, j1 = joint < 0 ? n : joint + 1;
  if (I > MAXF || H > MAXF || n * nuh > MAXF || n * nyh > MAXF) return 1;
  static __thread double chi[MAXF][LANES], hid[MAXF][LANES], yhat[MAXF][LANES], U[MAXF][LANES];
  static __thread double uprev[MAXF][LANES], acc[LANES];
  static __thread const double* prow[LANES];
  for (int64_t c0 = c_begin; c0 < c_end; c0 += NVB) {
    const int64_t nl = c_end - c0 < NVB ? c_end - c0 : NVB;
    const int64_t nv = NVB;
    int64_t l;
    for (l = 0; l < nv; ++l) {
      int64_t c = c0 + (l < nl ? l : nl - 1); /* pad a partial block with its last lane */
      prow[l] = p + (c / P) * n_p;
      acc[l] = 0.0;
    }
    /* regressor state: chi = [u history (n x nuh), y history (n x nyh)], lag 0 first */
    for (int64_t f = 0; f < n * nuh + n * nyh; ++f)
      for (l = 0; l < nv; ++l) chi[f][l] = prow[l][f];
    for (int64_t j = 0; j < n; ++j)
      for (l = 0; l < nv; ++l) uprev[j][l] = prow[l][j * nuh];
    /* the input moves U[i * n + j] of every lane */
    for (int64_t i = 0; i < Nu; ++i)
      for (int64_t j = 0; j < n; ++j)
        for (l = 0; l < nv; ++l) {
          int64_t c = c0 + (l < nl ? l : nl - 1);
          const double* x = X + c * D;
          U[i * n + j][l] = joint < 0 ? x[i * m + j] : (j == joint ? x[i] : uprev[j][l]);
        }
    for (int64_t i = 0; i < Nh; ++i) {
      const int64_t iu = i < Nu ? i : Nu - 1;
      /* shift the input history: lag d <- lag d-1, lag 0 <- u(k+i) */
      for (int64_t j = 0; j < n; ++j) {
        for (int64_t d = nuh - 1; d > 0; --d)
          for (l = 0; l < nv; ++l) chi[j * nuh + d][l] = chi[j * nuh + d - 1][l];
        for (l = 0; l < nv; ++l) chi[j * nuh][l] = U[iu * n + j][l];
      }
      /* hidden layer: pre-activations W1 chi + b1 of every neuron first, then the sigmoids of all
       * of them in one pass (H x NVB independent evaluations the out-of-order core overlaps; one
       * neuron's sigmoid right after its sums was latency-bound).  Every neuron's sum runs over
       * the entries f in order, whichever loop order: the same bits. */
      if (NVB > 8) {
        /* two neurons per pass, the lane vectors' accumulators in registers: two independent fma
         * chains per vector (one chain's latency would halve the throughput) */
        for (int64_t h = 0; h < H; h += 2) {
          const int64_t h1 = h + 1 < H ? h + 1 : h; /* an odd last neuron pairs with itself */
          double z0[LANES], z1[LANES];
          for (l = 0; l < nv; ++l) z0[l] = z1[l] = 0.0;
          const double* w0 = W1 + h * I;
          const double* w1 = W1 + h1 * I;
          for (int64_t f = 0; f < I; ++f) {
            const double a = w0[f], b = w1[f];
            /* an entry a network does not read has an exact zero weight: skipped, not multiplied */
            if (a != 0.0 && b != 0.0) {
              for (l = 0; l < nv; ++l) {
                z0[l] = fma(a, chi[f][l], z0[l]);
                z1[l] = fma(b, chi[f][l], z1[l]);
              }
            } else if (a != 0.0) {
              for (l = 0; l < nv; ++l) z0[l] = fma(a, chi[f][l], z0[l]);
            } else if (b != 0.0) {
              for (l = 0; l < nv; ++l) z1[l] = fma(b, chi[f][l], z1[l]);
            }
          }
          for (l = 0; l < nv; ++l) hid[h][l] = z0[l] + b1[h];
          for (l = 0; l < nv; ++l) hid[h1][l] = z1[l] + b1[h1];
        }
      } else {
        /* a small block (one problem's population): its few lane vectors would make two neurons'
         * chains latency-bound, so all H neurons advance together, entry by entry (H independent
         * chains per vector, accumulated in hid) */
        for (int64_t h = 0; h < H; ++h) {
          LANE_SIMD
          for (l = 0; l < nv; ++l) hid[h][l] = 0.0;
        }
        for (int64_t f = 0; f < I; ++f)
          for (int64_t h = 0; h < H; ++h) {
            const double a = W1[h * I + f];
            if (a == 0.0) continue; /* (as above) */
            LANE_SIMD
            for (l = 0; l < nv; ++l) hid[h][l] = fma(a, chi[f][l], hid[h][l]);
          }
        for (int64_t h = 0; h < H; ++h) {
          LANE_SIMD
          for (l = 0; l < nv; ++l) hid[h][l] = hid[h][l] + b1[h];
        }
      }
      if (exp_kind == 0) {
        for (int64_t h = 0; h < H; ++h)
          for (l = 0; l < nv; ++l) hid[h][l] = 1.0 / (1.0 + exp(-hid[h][l]));
      } else {
        for (int64_t h = 0; h < H; ++h) {
          LANE_SIMD
          for (l = 0; l < nv; ++l) hid[h][l] = 1.0 / (1.0 + exp_poly(-hid[h][l]));
        }
      }
      /* outputs: W2 hid + b2 */
      for (int64_t o = 0; o < n; ++o) {
        double y[LANES];
        for (l = 0; l < nv; ++l) y[l] = 0.0;
        const double* w = W2 + o * H;
        for (int64_t h = 0; h < H; ++h) {
          const double wh = w[h];
          if (wh == 0.0) continue; /* another network's neuron */
          for (l = 0; l < nv; ++l) y[l] = fma(wh, hid[h][l], y[l]);
        }
        for (l = 0; l < nv; ++l) yhat[o][l] = y[l] + b2[o];
      }
      /* shift the output history */
      for (int64_t j = 0; j < n; ++j) {
        double* base = &chi[n * nuh + j * nyh][0];
        for (int64_t d = nyh - 1; d > 0; --d)
          for (l = 0; l < nv; ++l) chi[n * nuh + j * nyh + d][l] = chi[n * nuh + j * nyh + d - 1][l];
        for (l = 0; l < nv; ++l) base[l] = yhat[j][l];
      }
      /* the stage's cost terms, decided joints only: summed over the joints, then added (the
       * order of MPCProblem.cost_batch) */
      double st[LANES];
      for (l = 0; l < nv; ++l) st[l] = 0.0;
      for (int64_t j = j0; j < j1; ++j) {
        for (l = 0; l < nv; ++l) {
          const double y = yhat[j][l], r = prow[l][o_ref + i * n + j], e = r - y;
          double term = 0.0;
          if (i + 1 > N2) {
            term = Q[j] * (e * e);
          } else if (i + 1 >= N1 && prescribed) {
            const double xr = e / prow[l][o_eta + i * n + j];
            const double xc = xr < -lim ? -lim : (xr > lim ? lim : xr);
            const double a = atanh(xc), over = fabs(xr) - lim > 0.0 ? fabs(xr) - lim : 0.0;
            term = Q[j] * a * a + pp_pen * over * over;
          } else if (i + 1 >= N1 && soft) {
            const double lo = prow[l][o_lo + i * n + j], hi = prow[l][o_hi + i * n + j];
            const double dl = y < lo ? (y - lo) * (y - lo) : 0.0, dh = y > hi ? (y - hi) * (y - hi) : 0.0;
            term = Q[j] * (1.0 + eps[j] * (dl + dh)) * (e * e);
          } else if (i + 1 >= N1) {
            term = Q[j] * (e * e);
          }
          st[l] += term;
        }
      }
      if (i + 1 > N2) {
        for (l = 0; l < nv; ++l) acc[l] += nu_term * st[l];
      } else {
        for (l = 0; l < nv; ++l) acc[l] += st[l];
      }
    }
    move_costs(Nu, n, j0, j1, nv, U, uprev, R, dmax, rho, acc);
    for (l = 0; l < nl; ++l) J[c0 + l] = acc[l];
  }
  return 0;
}

int nnmpc_cost(const int64_t* iv, const double* dv, const double* W1, const double* b1, const double* W2,
               const double* b2, const double* Q, const double* R, const double* eps, const double* dmax,
               const double* p, const double* X, double* J, int64_t M, int64_t P) {
  /* full blocks of 32 lanes, then the rest in blocks of 8 (one AVX-512 vector: a small batch, such
   * as one problem's population, does not pay for a whole block) */
  const int64_t total = M * P, full = total / LANES * LANES;
  if (cost_range(iv, dv, W1, b1, W2, b2, Q, R, eps, dmax, p, X, J, P, 0, full, LANES)) return 1;
  return cost_range(iv, dv, W1, b1, W2, b2, Q, R, eps, dmax, p, X, J, P, full, total, 8);
}

/* y = exp_poly(x) elementwise (the kernel's exponential, exposed for its error measurement). */
void nnmpc_exp(const double* x, double* y, int64_t count) {
  for (int64_t i = 0; i < count; ++i) y[i] = exp_poly(x[i]);
}

/* Roofline probes (symctl bench cost): the kernel's two inner patterns alone, from L1.
 * nnmpc_probe_madd: z[l] += w[f] * chi[f][l] over F x LANES, `reps` times: returns the sum (so
 * nothing is optimised away); nnmpc_probe_sigmoid: y = 1 / (1 + exp_poly(-x)) over `count`, `reps`
 * times (the repetitions inside: a Python call per block would time ctypes, not the sigmoid). */
double nnmpc_probe_madd(const double* w, int64_t F, int64_t reps) {
  static __thread double chi[MAXF][LANES];
  double z0[LANES], z1[LANES];
  for (int64_t f = 0; f < F; ++f)
    for (int64_t l = 0; l < LANES; ++l) chi[f][l] = 1e-3 * (double)(f + l);
  for (int64_t l = 0; l < LANES; ++l) z0[l] = z1[l] = 0.0;
  for (int64_t r = 0; r < reps; ++r)
    for (int64_t f = 0; f < F; ++f) { /* the hidden layer's pass: two neurons, two fma chains */
      const double a = w[f], b = w[F - 1 - f];
      for (int64_t l = 0; l < LANES; ++l) {
        z0[l] = fma(a, chi[f][l], z0[l]);
        z1[l] = fma(b, chi[f][l], z1[l]);
      }
    }
  double s = 0.0;
  for (int64_t l = 0; l < LANES; ++l) s += z0[l] + z1[l];
  return s;
}

void nnmpc_probe_sigmoid(const double* x, double* y, int64_t count, int64_t reps) {
  for (int64_t r = 0; r < reps; ++r)
    for (int64_t i = 0; i < count; ++i) y[i] = 1.0 / (1.0 + exp_poly(-x[i] - 1e-300 * (double)r));
}

/* The cost's description, built once per problem (mirrored by symctl.mpc.native_cost.NNMPCProblem),
 * and the cost as a batch_cost of the metaheuristics (symctl.optim's kernels/metaheuristics.c):
 * ctx is a const nnmpc_problem*. */
typedef struct {
  const int64_t* iv;
  const double *dv, *W1, *b1, *W2, *b2, *Q, *R, *eps, *dmax;
} nnmpc_problem;

int nnmpc_cost_call(const void* ctx, const double* p, const double* X, double* J, int64_t M, int64_t P) {
  const nnmpc_problem* c = (const nnmpc_problem*)ctx;
  return nnmpc_cost(c->iv, c->dv, c->W1, c->b1, c->W2, c->b2, c->Q, c->R, c->eps, c->dmax, p, X, J, M, P);
}
