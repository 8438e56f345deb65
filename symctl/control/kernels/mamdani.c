/* Two-input Mamdani inference with the exact centre of gravity (symctl.control.native_fuzzy).
 *
 * symctl.control.fuzzy.Mamdani.__call__ operation for operation: the same memberships, the same
 * rule strengths, the same multiset of cut points (the term vertices and edge intersections fixed
 * by the system, plus every strength level with every edge, invalid ones at -1), sorted, the
 * same trapezoid areas and moments, summed as numpy sums a contiguous row (pairwise, blocks of
 * 8): the result equals numpy's bit for bit (tests/test_native_fuzzy.py).  No FMA contraction,
 * no fast-math.
 *
 * mf_in (3 x 3): the input terms' (a, b, c); mf_out (5 x 3); rule_out (3 x 3): output term of
 * rule (e term, de term); edges (E x 4): (x0, x1, y0, y1); fixed (F): sorted.
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#define MAXP 256

/* trimf's clip(min(up, down), 0, 1) with one division: min(up, down) is up left of the peak b
 * (down >= 1 >= up there: rounding is monotone) and down right of it, the same value */
static inline double trimf1(double x, const double* abc) {
  const double a = abc[0], b = abc[1], c = abc[2];
  const int left = x < b;
  const double ramp = left ? (x - a) / (b > a ? b - a : 1.0) : (c - x) / (c > b ? c - b : 1.0);
  const double flat = left ? (x >= a ? 1.0 : 0.0) : (x <= c ? 1.0 : 0.0);
  double m = (left ? b > a : c > b) ? ramp : flat;
  m = m < 0.0 ? 0.0 : m;
  return m > 1.0 ? 1.0 : m;
}

static inline double clip1(double v) { return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v); }

#define ML 16 /* evaluations per block: every array [point][lane], loops over lanes innermost */

/* numpy's pairwise sum of a[0..n-1][l] for every lane l (the same grouping as pairwise_sum) */
static void pairwise_sum_lanes(double (*a)[ML], int64_t n, double* res) {
  int l;
  if (n < 8) {
    for (l = 0; l < ML; ++l) res[l] = -0.0;
    for (int64_t i = 0; i < n; ++i)
      for (l = 0; l < ML; ++l) res[l] += a[i][l];
    return;
  }
  if (n <= 128) {
    double r[8][ML];
    int64_t i;
    for (int j = 0; j < 8; ++j)
      for (l = 0; l < ML; ++l) r[j][l] = a[j][l];
    for (i = 8; i < n - (n % 8); i += 8)
      for (int j = 0; j < 8; ++j)
        for (l = 0; l < ML; ++l) r[j][l] += a[i + j][l];
    for (l = 0; l < ML; ++l) res[l] = ((r[0][l] + r[1][l]) + (r[2][l] + r[3][l])) + ((r[4][l] + r[5][l]) + (r[6][l] + r[7][l]));
    for (; i < n; ++i)
      for (l = 0; l < ML; ++l) res[l] += a[i][l];
    return;
  }
  int64_t n2 = n / 2;
  n2 -= n2 % 8;
  double lo[ML], hi[ML];
  pairwise_sum_lanes(a, n2, lo);
  pairwise_sum_lanes(a + n2, n - n2, hi);
  for (l = 0; l < ML; ++l) res[l] = lo[l] + hi[l];
}

/* net (ncomp x 2): a sorting network for the F + 5 E points (comparator (i, j), i < j, puts the
 * smaller value at i): branch-free, so the sort vectorises across lanes; any correct network
 * yields numpy's sorted array (the same multiset). */
int mamdani_eval(const double* mf_in, const double* mf_out, const int64_t* rule_out, const double* edges,
                 int64_t E, const double* fixed, int64_t F, const double* e_in, const double* de_in, double* out,
                 int64_t N, const int64_t* net, int64_t ncomp) {
  const int64_t NP = F + 5 * E;
  if (NP > MAXP || NP < 2) return 1;
  static __thread double pts[MAXP][ML], mu[MAXP][ML], area[MAXP][ML], moment[MAXP][ML];
  int l;
  for (int64_t k0 = 0; k0 < N; k0 += ML) {
    const int64_t nl = N - k0 < ML ? N - k0 : ML;
    double e[ML], de[ML], me[3][ML], mde[3][ML], s[5][ML];
    for (l = 0; l < ML; ++l) {
      const int64_t k = k0 + (l < nl ? l : nl - 1); /* pad a partial block with its last evaluation */
      e[l] = clip1(e_in[k]);
      de[l] = clip1(de_in[k]);
    }
    for (int t = 0; t < 3; ++t)
      for (l = 0; l < ML; ++l) {
        me[t][l] = trimf1(e[l], mf_in + 3 * t);
        mde[t][l] = trimf1(de[l], mf_in + 3 * t);
      }
    for (int t = 0; t < 5; ++t)
      for (l = 0; l < ML; ++l) s[t][l] = 0.0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const int64_t o = rule_out[3 * i + j];
        for (l = 0; l < ML; ++l) {
          const double fire = me[i][l] < mde[j][l] ? me[i][l] : mde[j][l];
          s[o][l] = s[o][l] > fire ? s[o][l] : fire;
        }
      }
    /* the points: the fixed ones, then every strength level with every edge (invalid: -1) */
    for (int64_t p = 0; p < F; ++p)
      for (l = 0; l < ML; ++l) pts[p][l] = fixed[p];
    for (int t = 0; t < 5; ++t)
      for (int64_t q = 0; q < E; ++q) {
        const double x0 = edges[4 * q], x1 = edges[4 * q + 1], y0 = edges[4 * q + 2], y1 = edges[4 * q + 3];
        double* dst = pts[F + t * E + q];
        for (l = 0; l < ML; ++l) {
          const double lev = s[t][l];
          const double x = x0 + (lev - y0) * (x1 - x0) / (y1 - y0);
          const int ok = lev > 0 && x >= x0 && x <= x1 && x >= -1.0 && x <= 1.0;
          dst[l] = ok ? x : -1.0;
        }
      }
    for (int64_t c = 0; c < ncomp; ++c) {
      /* through local copies: the compiler cannot prove the two rows apart and would not
       * vectorise the exchange in place (4x slower) */
      double* a = pts[net[2 * c]];
      double* b = pts[net[2 * c + 1]];
      double u[ML], v[ML], lo[ML], hi[ML];
      memcpy(u, a, sizeof u);
      memcpy(v, b, sizeof v);
      for (l = 0; l < ML; ++l) {
        lo[l] = v[l] < u[l] ? v[l] : u[l];
        hi[l] = v[l] < u[l] ? u[l] : v[l];
      }
      memcpy(a, lo, sizeof lo);
      memcpy(b, hi, sizeof hi);
    }
    /* aggregated membership: max over terms of min(strength, term) */
    for (int64_t p = 0; p < NP; ++p)
      for (l = 0; l < ML; ++l) mu[p][l] = 0.0;
    for (int t = 0; t < 5; ++t) {
      /* a term no lane fires adds max(mu, min(0, .)) = mu (mu >= 0): skipped */
      int fires = 0;
      for (l = 0; l < ML; ++l) fires |= s[t][l] > 0.0;
      if (!fires) continue;
      const double* abc = mf_out + 3 * t;
      for (int64_t p = 0; p < NP; ++p)
        for (l = 0; l < ML; ++l) {
          const double tm = trimf1(pts[p][l], abc);
          const double cl = s[t][l] < tm ? s[t][l] : tm;
          mu[p][l] = mu[p][l] > cl ? mu[p][l] : cl;
        }
    }
    for (int64_t p = 0; p + 1 < NP; ++p)
      for (l = 0; l < ML; ++l) {
        const double dx = pts[p + 1][l] - pts[p][l], m0 = mu[p][l], m1 = mu[p + 1][l];
        area[p][l] = 0.5 * dx * (m0 + m1);
        moment[p][l] = dx * (pts[p][l] * (2 * m0 + m1) + pts[p + 1][l] * (m0 + 2 * m1)) / 6.0;
      }
    double A[ML], Mo[ML];
    pairwise_sum_lanes(area, NP - 1, A);
    pairwise_sum_lanes(moment, NP - 1, Mo);
    for (l = 0; l < nl; ++l) out[k0 + l] = A[l] > 0 ? Mo[l] / A[l] : 0.0;
  }
  return 0;
}
