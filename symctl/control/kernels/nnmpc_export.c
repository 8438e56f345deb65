/* The NNMPC step of an exported controller (symctl.control.nnmpc_c): one problem at a time,
 * fixed memory (the population lives in @NAME@_state), the random numbers from the run's own
 * stream (run_stream.c).
 *
 * The arithmetic is that of the library's solve, candidate by candidate: the cost of
 * kernels/nnmpc_cost.c (the same explicit fma chains over the regressor entries in order, zero
 * weights skipped, the same exponential) and the AOA / PSO / TLBO updates of
 * kernels/metaheuristics.c for a batch of one problem, operation for operation: the double export
 * returns the Python controller's torques bit for bit when both are compiled without FMA
 * contraction (tests/test_export_controller.py).  Sizes and constants are the macros and arrays the
 * generator writes before this text: NN joints, NUH / NYH history lengths, NI regressor entries,
 * NH hidden neurons, NHOR rollout samples (N2 + Ns), NN1 / NN2 / NNU horizons, NPOP population,
 * NITER iterations, NDMAX the largest decision vector, NPAR problem parameters. */

static real nn_clip(real v, real lo, real hi) { /* np.clip */
  v = v < lo ? lo : v;
  return v > hi ? hi : v;
}

#if NMETHOD < 3
/* the population's costs (MPCProblem.cost_batch, eq. 2.6 / 2.11-2.13, 3.34, 4.8), every
 * intermediate stored [entry][candidate] so that the innermost loops run over the NPOP candidates
 * (vectorised by a compiler told the machine, -O3 -march=native; each candidate's operations and
 * their order are those of one kernel lane whatever the vector width) */
static void nn_costs(const real* p, const real* X, real* J, int joint, int D) {
  real chi[NI][NPOP], hid[NH][NPOP], yhat[NN][NPOP], U[NNU * NN][NPOP], uprev[NN][NPOP], acc[NPOP], st[NPOP];
  const int m = joint < 0 ? NN : 1, j0 = joint < 0 ? 0 : joint, j1 = joint < 0 ? NN : joint + 1;
  const int o_ref = NN * NUH + NN * NYH, o_lo = o_ref + NHOR * NN, o_hi = o_lo + NN2 * NN, o_eta = o_hi + NN2 * NN;
  int i, j, f, h, d, c;
  for (f = 0; f < NN * NUH + NN * NYH; ++f)
    for (c = 0; c < NPOP; ++c) chi[f][c] = p[f];
  for (i = 0; i < NNU; ++i)
    for (j = 0; j < NN; ++j)
      for (c = 0; c < NPOP; ++c) U[i * NN + j][c] = joint < 0 ? X[c * D + i * m + j] : (j == joint ? X[c * D + i] : p[j * NUH]);
  for (c = 0; c < NPOP; ++c) acc[c] = 0;
  for (i = 0; i < NHOR; ++i) {
    const int iu = i < NNU ? i : NNU - 1;
    for (j = 0; j < NN; ++j) { /* the input history: lag d <- lag d - 1, lag 0 <- u(k + i) */
      for (d = NUH - 1; d > 0; --d)
        for (c = 0; c < NPOP; ++c) chi[j * NUH + d][c] = chi[j * NUH + d - 1][c];
      for (c = 0; c < NPOP; ++c) chi[j * NUH][c] = U[iu * NN + j][c];
    }
    /* every neuron's sum runs over the entries f in order; the neurons advance together (NH
     * independent multiply-add chains: one neuron's chain alone waits on each fma's latency) */
    for (h = 0; h < NH; ++h)
      for (c = 0; c < NPOP; ++c) hid[h][c] = 0;
    for (f = 0; f < NI; ++f)
      for (h = 0; h < NH; ++h) {
        const real a = W1[h * NI + f];
        if (a == 0) continue; /* (a zero weight: another network's input) */
        for (c = 0; c < NPOP; ++c) hid[h][c] = FMA(a, chi[f][c], hid[h][c]);
      }
    for (h = 0; h < NH; ++h)
      for (c = 0; c < NPOP; ++c) hid[h][c] = 1 / (1 + EXPF(-(hid[h][c] + B1[h])));
    for (j = 0; j < NN; ++j) {
      for (c = 0; c < NPOP; ++c) yhat[j][c] = 0;
      for (h = 0; h < NH; ++h) {
        const real w = W2[j * NH + h];
        if (w == 0) continue;
        for (c = 0; c < NPOP; ++c) yhat[j][c] = FMA(w, hid[h][c], yhat[j][c]);
      }
      for (c = 0; c < NPOP; ++c) yhat[j][c] = yhat[j][c] + B2[j];
    }
    for (j = 0; j < NN; ++j) {
      for (d = NYH - 1; d > 0; --d)
        for (c = 0; c < NPOP; ++c) chi[NN * NUH + j * NYH + d][c] = chi[NN * NUH + j * NYH + d - 1][c];
      for (c = 0; c < NPOP; ++c) chi[NN * NUH + j * NYH][c] = yhat[j][c];
    }
    for (c = 0; c < NPOP; ++c) st[c] = 0;
    for (j = j0; j < j1; ++j)
      for (c = 0; c < NPOP; ++c) {
        const real y = yhat[j][c], r = p[o_ref + i * NN + j], e = r - y;
        real term = 0;
        if (i + 1 > NN2) {
          term = QW[j] * (e * e);
        } else if (i + 1 >= NN1 && NPRESCRIBED) {
          const real xr = e / p[o_eta + i * NN + j];
          const real xc = xr < -PP_LIM ? -PP_LIM : (xr > PP_LIM ? PP_LIM : xr);
          const real a = ATANH(xc), over = FABS(xr) - PP_LIM > 0 ? FABS(xr) - PP_LIM : 0;
          term = QW[j] * a * a + PP_PENALTY * over * over;
        } else if (i + 1 >= NN1 && NSOFT) {
          const real lo = p[o_lo + i * NN + j], hi = p[o_hi + i * NN + j];
          const real dl = y < lo ? (y - lo) * (y - lo) : 0, dh = y > hi ? (y - hi) * (y - hi) : 0;
          term = QW[j] * (1 + EPSW[j] * (dl + dh)) * (e * e);
        } else if (i + 1 >= NN1) {
          term = QW[j] * (e * e);
        }
        st[c] += term;
      }
    for (c = 0; c < NPOP; ++c) acc[c] += i + 1 > NN2 ? NU_TERM * st[c] : st[c];
  }
  for (j = 0; j < NN; ++j) /* the input applied before the first move, per candidate */
    for (c = 0; c < NPOP; ++c) uprev[j][c] = p[j * NUH];
  move_costs(NNU, NN, j0, j1, NPOP, U, uprev, RW, DMAXW, RHO, acc); /* (nnmpc_cost.c's text) */
  for (c = 0; c < NPOP; ++c) J[c] = acc[c];
}

/* f = cost of the population X (NPOP x D); NaN / +inf -> +inf (as symctl.optim's evaluate);
 * a -inf cost makes every comparison meaningless: 2 */
static int nn_evaluate(const real* p, const real* X, real* f, int joint, int D) {
  int j;
  nn_costs(p, X, f, joint, D);
  for (j = 0; j < NPOP; ++j) {
    if (f[j] == -HUGE_VAL) return 2;
    if (f[j] != f[j] || f[j] == HUGE_VAL) f[j] = HUGE_VAL;
  }
  return 0;
}

static int nn_argmin(const real* f) { /* np.argmin: the first minimum */
  int j, k = 0;
  for (j = 1; j < NPOP; ++j)
    if (f[j] < f[k]) k = j;
  return k;
}

static void nn_draw(sym_stream* g, real* out, int count) {
  int i;
  for (i = 0; i < count; ++i) out[i] = (real) sym_uniform(g);
}

/* RunStreams.integers(0, P - 1) + (r >= j): a random object other than j, per object j */
static void nn_draw_other(sym_stream* g, int* out) {
  int j;
  for (j = 0; j < NPOP; ++j) {
    int r = (int) floor(sym_uniform(g) * (double) (NPOP - 1));
    r = r < NPOP - 2 ? r : NPOP - 2;
    out[j] = r + (r >= j);
  }
}

/* the population's best when it beats the best so far (AOA._best: with density, volume and
 * acceleration; other solvers pass NULL for them) */
static void nn_keep_best(@NAME@_state* s, const real* f, const real* x, const real* den, const real* vol,
                         const real* acc, int D) {
  const int j = nn_argmin(f);
  int d;
  if (!(f[j] < s->bf[0])) return;
  s->bf[0] = f[j];
  for (d = 0; d < D; ++d) {
    s->best[d] = x[j * D + d];
    if (den) {
      s->best[NDMAX + d] = den[j * D + d];
      s->best[2 * NDMAX + d] = vol[j * D + d];
      s->best[3 * NDMAX + d] = acc[j * D + d];
    }
  }
}

#if NMETHOD == 0
/* AOA (eq. 2.14-2.23), kernels/metaheuristics.c's aoa_block for one problem; the stream's order:
 * r_x, den, vol, r_acc, then per iteration r_den, r_vol, the random object, r_pos, the random
 * partner, r_F */
static int nn_solve(@NAME@_state* s, sym_stream* g, const real* p, int joint, int D) {
  const int PD = NPOP * D;
  real *x = s->pop, *den = x + NPOP * NDMAX, *vol = den + NPOP * NDMAX, *acc = vol + NPOP * NDMAX;
  real *xn = acc + NPOP * NDMAX, *dn = xn + NPOP * NDMAX, *vn = dn + NPOP * NDMAX, *an = vn + NPOP * NDMAX, *t;
  real *rd = s->rnd, *rv = rd + NPOP * NDMAX, *rp = rv + NPOP * NDMAX, *rF = rp + NPOP * NDMAX;
  real *bx = s->best, *bden = bx + NDMAX, *bvol = bden + NDMAX, *bacc = bvol + NDMAX, *f = s->fit;
  const real *lo = s->lo, *hi = s->hi;
  int *mr = s->idx, *pr = mr + NPOP, i, j, d, it, rc;
  nn_draw(g, xn, PD); nn_draw(g, den, PD); nn_draw(g, vol, PD); nn_draw(g, an, PD);
  for (j = 0; j < NPOP; ++j)
    for (d = 0; d < D; ++d) { /* eq. 2.14 */
      i = j * D + d;
      x[i] = lo[d] + xn[i] * (hi[d] - lo[d]);
      acc[i] = lo[d] + an[i] * (hi[d] - lo[d]);
    }
  if ((rc = nn_evaluate(p, x, f, joint, D))) return rc;
  s->bf[0] = HUGE_VAL; /* best = object 0, then the population's best */
  for (d = 0; d < D; ++d) { bx[d] = x[d]; bden[d] = den[d]; bvol[d] = vol[d]; bacc[d] = acc[d]; }
  nn_keep_best(s, f, x, den, vol, acc, D);
  for (it = 0; it < NITER; ++it) {
    const real tf = AOA_TF[it], dl = AOA_DD[it];
    nn_draw(g, rd, PD); nn_draw(g, rv, PD); nn_draw_other(g, mr); nn_draw(g, rp, PD); nn_draw_other(g, pr);
    nn_draw(g, rF, NPOP);
    for (i = 0; i < PD; ++i) { /* eq. 2.15 */
      d = i % D;
      dn[i] = den[i] + rd[i] * (bden[d] - den[i]);
      vn[i] = vol[i] + rv[i] * (bvol[d] - vol[i]);
    }
    for (j = 0; j < NPOP; ++j)
      for (d = 0; d < D; ++d) {
        const int k = mr[j] * D + d;
        i = j * D + d;
        an[i] = AOA_EXPLORE[it] ? (den[k] + vol[k] * acc[k]) / (dn[i] * vn[i])  /* eq. 2.18 */
                                : (bden[d] + bvol[d] * bacc[d]) / (dn[i] * vn[i]); /* eq. 2.19 */
      }
    for (d = 0; d < D; ++d) { /* eq. 2.20, min / max over the population (NaN propagates) */
      real amin = an[d], amax = amin, span;
      for (j = 1; j < NPOP; ++j) {
        const real v = an[j * D + d];
        if (amin != amin || v != v) { amin = amax = (real) NAN; continue; }
        amin = v < amin ? v : amin;
        amax = v > amax ? v : amax;
      }
      span = amax > amin ? amax - amin : 1;
      for (j = 0; j < NPOP; ++j) an[j * D + d] = AOA_HYPER[5] * (an[j * D + d] - amin) / span + AOA_HYPER[4];
    }
    for (j = 0; j < NPOP; ++j)
      for (d = 0; d < D; ++d) {
        real v;
        i = j * D + d;
        if (AOA_EXPLORE[it]) { /* eq. 2.21 */
          v = x[i] + AOA_HYPER[0] * rp[i] * an[i] * dl * (x[pr[j] * D + d] - x[i]);
        } else { /* eq. 2.22 / 2.23 */
          const real F = 2 * rF[j] - AOA_HYPER[3] <= (real) 0.5 ? 1 : -1;
          v = bx[d] + F * AOA_HYPER[1] * rp[i] * an[i] * dl * (AOA_HYPER[2] * tf * bx[d] - x[i]);
        }
        xn[i] = nn_clip(v, lo[d], hi[d]);
      }
    t = x; x = xn; xn = t;
    t = den; den = dn; dn = t;
    t = vol; vol = vn; vn = t;
    t = acc; acc = an; an = t;
    if ((rc = nn_evaluate(p, x, f, joint, D))) return rc;
    nn_keep_best(s, f, x, den, vol, acc, D);
  }
  return 0;
}
#elif NMETHOD == 1
/* PSO, kernels/metaheuristics.c's pso_block for one problem; the stream: positions, then r1, r2
 * per iteration */
static int nn_solve(@NAME@_state* s, sym_stream* g, const real* p, int joint, int D) {
  const int PD = NPOP * D;
  real *x = s->pop, *v = x + NPOP * NDMAX, *pbx = v + NPOP * NDMAX, *r1 = s->rnd, *r2 = r1 + NPOP * NDMAX;
  real *f = s->fit, *pbf = f + NPOP, *bx = s->best;
  const real *lo = s->lo, *hi = s->hi;
  int i, j, d, it, rc;
  nn_draw(g, r1, PD);
  for (i = 0; i < PD; ++i) {
    d = i % D;
    x[i] = lo[d] + r1[i] * (hi[d] - lo[d]);
    v[i] = 0;
    pbx[i] = x[i];
  }
  if ((rc = nn_evaluate(p, x, f, joint, D))) return rc;
  j = nn_argmin(f);
  for (i = 0; i < NPOP; ++i) pbf[i] = f[i];
  s->bf[0] = f[j];
  for (d = 0; d < D; ++d) bx[d] = x[j * D + d];
  for (it = 0; it < NITER; ++it) {
    nn_draw(g, r1, PD);
    nn_draw(g, r2, PD);
    for (i = 0; i < PD; ++i) {
      real vv, vmax;
      d = i % D;
      vmax = PSO_HYPER[2] * (hi[d] - lo[d]);
      vv = PSO_W[it] * v[i] + PSO_HYPER[0] * r1[i] * (pbx[i] - x[i]) + PSO_HYPER[1] * r2[i] * (bx[d] - x[i]);
      vv = nn_clip(vv, -vmax, vmax);
      v[i] = vv;
      x[i] = nn_clip(x[i] + vv, lo[d], hi[d]);
    }
    if ((rc = nn_evaluate(p, x, f, joint, D))) return rc;
    for (j = 0; j < NPOP; ++j)
      if (f[j] < pbf[j]) {
        pbf[j] = f[j];
        for (d = 0; d < D; ++d) pbx[j * D + d] = x[j * D + d];
      }
    nn_keep_best(s, pbf, pbx, NULL, NULL, NULL, D);
  }
  return 0;
}
#else
/* TLBO, kernels/metaheuristics.c's tlbo_block for one problem; the stream: positions, then per
 * iteration T_F in {1, 2}, the teacher phase's r, the partners, the learner phase's r */
static void nn_accept(const real* xn, const real* fn, real* x, real* f, int D) {
  int j, d;
  for (j = 0; j < NPOP; ++j)
    if (fn[j] < f[j]) {
      f[j] = fn[j];
      for (d = 0; d < D; ++d) x[j * D + d] = xn[j * D + d];
    }
}

static int nn_solve(@NAME@_state* s, sym_stream* g, const real* p, int joint, int D) {
  const int PD = NPOP * D;
  real *x = s->pop, *xn = x + NPOP * NDMAX, *rt = s->rnd, *rl = rt + NPOP * NDMAX, *f = s->fit, *fn = f + NPOP;
  real *mean = s->best + NDMAX;
  const real *lo = s->lo, *hi = s->hi;
  int *TF = s->idx, *partner = TF + NPOP, i, j, d, it, rc;
  nn_draw(g, rt, PD);
  for (i = 0; i < PD; ++i) x[i] = lo[i % D] + rt[i] * (hi[i % D] - lo[i % D]);
  if ((rc = nn_evaluate(p, x, f, joint, D))) return rc;
  s->bf[0] = HUGE_VAL;
  for (d = 0; d < D; ++d) s->best[d] = x[d];
  nn_keep_best(s, f, x, NULL, NULL, NULL, D);
  for (it = 0; it < NITER; ++it) {
    int jt;
    for (j = 0; j < NPOP; ++j) { /* RunStreams.integers(1, 3) */
      const int v = 1 + (int) floor(sym_uniform(g) * 2.0);
      TF[j] = v < 2 ? v : 2;
    }
    nn_draw(g, rt, PD);
    nn_draw_other(g, partner);
    nn_draw(g, rl, PD);
    jt = nn_argmin(f); /* teacher phase */
    for (d = 0; d < D; ++d) { /* x.mean(axis=1): the rows added in order, then / P */
      real sum = x[d];
      for (j = 1; j < NPOP; ++j) sum += x[j * D + d];
      mean[d] = sum / (real) NPOP;
    }
    for (i = 0; i < PD; ++i) {
      const real tm = (real) TF[i / D] * mean[i % D];
      xn[i] = nn_clip(x[i] + rt[i] * (x[jt * D + i % D] - tm), lo[i % D], hi[i % D]);
    }
    if ((rc = nn_evaluate(p, xn, fn, joint, D))) return rc;
    nn_accept(xn, fn, x, f, D);
    for (j = 0; j < NPOP; ++j) { /* learner phase */
      const int k = partner[j], toward = f[j] < f[k];
      for (d = 0; d < D; ++d) {
        const real dir = toward ? x[j * D + d] - x[k * D + d] : x[k * D + d] - x[j * D + d];
        xn[j * D + d] = nn_clip(x[j * D + d] + rl[j * D + d] * dir, lo[d], hi[d]);
      }
    }
    if ((rc = nn_evaluate(p, xn, fn, joint, D))) return rc;
    nn_accept(xn, fn, x, f, D);
    nn_keep_best(s, f, x, NULL, NULL, NULL, D);
  }
  return 0;
}
#endif

#endif /* NMETHOD < 3 (the metaheuristics) */

/* the box of one problem (MPCProblem.box): the input bounds, |u(k) - u(k-1)| <= du_max on the
 * first move; an infeasible previous input collapses the box to the nearest bound */
static void nn_box(@NAME@_state* s, int joint, int D) {
  const int m = joint < 0 ? NN : 1;
  int d;
  for (d = 0; d < D; ++d) {
    const int j = joint < 0 ? d % NN : joint;
    s->lo[d] = UMIN[j];
    s->hi[d] = UMAX[j];
    if (d < m && DUMAX[j] != HUGE_VAL) {
      const real up = s->u_hist[j * NUH];
      const real a = up - DUMAX[j], b = up + DUMAX[j];
      s->lo[d] = a > s->lo[d] ? a : s->lo[d];
      s->hi[d] = b < s->hi[d] ? b : s->hi[d];
    }
    s->hi[d] = s->hi[d] >= s->lo[d] ? s->hi[d] : s->lo[d];
  }
}

/* NNMPC.step's first half: shift the histories and pack the problem parameters (MPCProblem.pack)
 * into s->par.  ref: q_ref(k+1 .. k+NHOR) (NHOR x NN), then with NBOUNDS the soft output bounds
 * y_lo, y_hi (k+1 .. k+NN2) (NN2 x NN each), then with NPRESCRIBED eta(k .. k+NN2)
 * ((NN2 + 1) x NN) and q_ref(k) (NN).  Returns 0 or 3 (the initial error outside the prescribed
 * funnel). */
static int nn_pack(@NAME@_state* s, const real* y, const real* ref) {
  const int o_y = NN * NUH, o_ref = o_y + NN * NYH, o_lo = o_ref + NHOR * NN, o_hi = o_lo + NN2 * NN;
  const int o_eta = o_hi + NN2 * NN, r_eta = NHOR * NN + (NBOUNDS ? 2 * NN2 * NN : 0);
  int i, j, d;
  for (j = 0; j < NN; ++j) {
    if (s->started[0])
      for (d = NYH - 1; d > 0; --d) s->y_hist[j * NYH + d] = s->y_hist[j * NYH + d - 1];
    else
      for (d = 1; d < NYH; ++d) s->y_hist[j * NYH + d] = y[j];
    s->y_hist[j * NYH] = y[j];
  }
  if (NPRESCRIBED && !s->started[0])
    for (j = 0; j < NN; ++j) {
      const real e = ref[r_eta + (NN2 + 1) * NN + j] - y[j];
      if (FABS(e) >= ref[r_eta + j]) return 3;
    }
  for (i = 0; i < NN * NUH; ++i) s->par[i] = s->u_hist[i];
  for (i = 0; i < NN * NYH; ++i) s->par[o_y + i] = s->y_hist[i];
  for (i = 0; i < NHOR * NN; ++i) s->par[o_ref + i] = ref[i];
  for (i = 0; i < NN2 * NN; ++i) { /* absent bounds are +-BIG; given ones clipped to it */
    s->par[o_lo + i] = NBOUNDS ? nn_clip(ref[NHOR * NN + i], -BIG, BIG) : -BIG;
    s->par[o_hi + i] = NBOUNDS ? nn_clip(ref[NHOR * NN + NN2 * NN + i], -BIG, BIG) : BIG;
    s->par[o_eta + i] = NPRESCRIBED ? ref[r_eta + NN + i] : 1;
  }
  return 0;
}

/* NNMPC.step's last line: u(k) enters the input history */
static void nn_push_input(@NAME@_state* s, const real* u) {
  int j, d;
  for (j = 0; j < NN; ++j) {
    for (d = NUH - 1; d > 0; --d) s->u_hist[j * NUH + d] = s->u_hist[j * NUH + d - 1];
    s->u_hist[j * NUH] = u[j];
  }
}

#if NMETHOD < 3
/* NNMPC.step with a metaheuristic: solve every problem (one coupled, or one per joint in order)
 * from the run's stream and apply u(k) = the first move.  Returns 0, 2 (a -inf cost) or 3. */
static int nn_step(@NAME@_state* s, const real* y, const real* ref, real* u) {
  sym_stream g;
  int i, j, rc = nn_pack(s, y, ref);
  if (rc) return rc;
  s->started[0] = 1;
  g.state.hi = s->stream[0]; g.state.lo = s->stream[1]; g.inc.hi = s->stream[2]; g.inc.lo = s->stream[3];
  for (i = 0; i < (NPERJOINT ? NN : 1) && !rc; ++i) {
    const int joint = NPERJOINT ? i : -1, D = NPERJOINT ? NNU : NNU * NN;
    nn_box(s, joint, D);
    rc = nn_solve(s, &g, s->par, joint, D);
    for (j = 0; j < (NPERJOINT ? 1 : NN); ++j) u[NPERJOINT ? i : j] = s->best[j];
  }
  s->stream[0] = g.state.hi; s->stream[1] = g.state.lo; s->stream[2] = g.inc.hi; s->stream[3] = g.inc.lo;
  if (rc) return rc;
  nn_push_input(s, u);
  return 0;
}
#else
/* the cost (MPCProblem.cost_function, the guarded graph GradientSolver checks with) of x */
static real nn_cost_at(@NAME@_state* s, const real* x) {
  const real* arg[SQP_NARG];
  real* res[SQP_NRES];
  real J = 0;
  arg[0] = x;
  arg[1] = s->par;
  res[0] = &J;
  if (COST_EVAL(arg, res, s->iw, s->w, 0)) return (real) NAN;
  return J;
}

/* NNMPC.step with CasADi's SQP (GradientSolver("sqp").solve for one problem): the warm start
 * (the previous solution shifted by one move, clipped into the box), the generated sqpmethod
 * with qrqp, and GradientSolver's acceptance: a converged, finite iterate within IPOPT-style
 * bound relaxation is clipped onto the box; otherwise the better (by the cost) of the warm start
 * and the clipped iterate.  Returns 0 or 3 (the funnel). */
static int nn_step(@NAME@_state* s, const real* y, const real* ref, real* u) {
  const int D = NNU * NN;
  const real* arg[SQP_NARG];
  real* res[SQP_NRES];
  real x[NNU * NN], lam_x[NNU * NN], lam_g[SQP_NG + 1], g[SQP_NG + 1], lam_p[NPAR], f = 0;
  int d, rc = nn_pack(s, y, ref), finite = 1, inside = 1, conv;
  if (rc) return rc;
  for (d = 0; d < D; ++d) /* the warm start: u(k-1) repeated, then the shifted previous solution */
    s->x0[d] = !s->started[0] ? s->u_hist[(d % NN) * NUH] : s->xprev[d + NN < D ? d + NN : d];
  s->started[0] = 1;
  nn_box(s, -1, D);
  for (d = 0; d < D; ++d) s->x0[d] = nn_clip(s->x0[d], s->lo[d], s->hi[d]);
  for (d = 0; d < SQP_NARG; ++d) arg[d] = 0;
  for (d = 0; d < SQP_NRES; ++d) res[d] = 0;
  arg[0] = s->x0; arg[1] = s->par; arg[2] = s->lo; arg[3] = s->hi;
#if SQP_NG > 0 /* the later moves' |du| limits (Nu > 1 with a finite du_max) */
  arg[4] = SQP_LBG; arg[5] = SQP_UBG;
#endif
  res[0] = x; res[1] = &f; res[2] = g; res[3] = lam_x; res[4] = lam_g; res[5] = lam_p;
  conv = SQP_SOLVE(arg, res, s->iw, s->w, 0) == 0;
  for (d = 0; d < D; ++d) {
    const real tl = 1e-8 * (FABS(s->lo[d]) > 1 ? FABS(s->lo[d]) : 1), th = 1e-8 * (FABS(s->hi[d]) > 1 ? FABS(s->hi[d]) : 1);
    finite = finite && x[d] == x[d] && FABS(x[d]) != HUGE_VAL;
    inside = inside && x[d] >= s->lo[d] - tl - 1e-12 && x[d] <= s->hi[d] + th + 1e-12;
  }
  if (conv && finite && inside) {
    for (d = 0; d < D; ++d) s->xprev[d] = nn_clip(x[d], s->lo[d], s->hi[d]);
  } else {
    real j0 = nn_cost_at(s, s->x0), j1 = 0;
    int take = 0;
    if (finite) {
      for (d = 0; d < D; ++d) x[d] = nn_clip(x[d], s->lo[d], s->hi[d]);
      j1 = nn_cost_at(s, x);
      take = j0 != j0 ? 0 : (j1 != j1 ? 1 : j1 < j0); /* np.argmin: the first minimum, NaN first */
    }
    for (d = 0; d < D; ++d) s->xprev[d] = take ? x[d] : s->x0[d];
  }
  for (d = 0; d < NN; ++d) u[d] = s->xprev[d];
  nn_push_input(s, u);
  return 0;
}
#endif
