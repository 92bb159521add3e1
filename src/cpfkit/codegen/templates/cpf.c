/*
 * cpf.c - wrapper API and fleet integrator around the generated cpf_gen.c.
 *
 * The equations live in the generated functions; this file only packs
 * structs into CasADi's argument arrays and runs the classical RK4 scheme
 * over the fleet, stage by stage, so that every robot sees the xi of its
 * neighbours at the same stage (true RK4 of the coupled ODE).
 */
#include <math.h>
#include <stddef.h>

#include "cpf.h"
#include "cpf_gen.h"

#define CPF_MAX(a, b) ((a) > (b) ? (a) : (b))
/* Work sizes of the generated functions (+1: C has no zero-length arrays). */
#define CPF_MAX5(f, w) CPF_MAX(CPF_MAX(CPF_MAX(f##controller_##w, f##rhs_##w), \
                                      CPF_MAX(f##rk4_##w, f##xi_##w)), f##lyapunov_##w)
#define CPF_SZ_ARG CPF_MAX5(cpf_gen_, SZ_ARG)
#define CPF_SZ_RES CPF_MAX5(cpf_gen_, SZ_RES)
#define CPF_SZ_IW (CPF_MAX5(cpf_gen_, SZ_IW) + 1)
#define CPF_SZ_W (CPF_MAX5(cpf_gen_, SZ_W) + 1)
/* Entries of the state and path vectors of the generated functions. */
#define CPF_NX 7
#define CPF_NP 5

typedef int (*cpf_gen_fn)(const casadi_real **arg, casadi_real **res, casadi_int *iw,
                          casadi_real *w, int mem);

static void cpf_pack_state(const cpf_state *s, casadi_real *out) {
  out[0] = s->x; out[1] = s->y; out[2] = s->psi; out[3] = s->v; out[4] = s->r; out[5] = s->s;
  out[6] = s->tau;
}

static void cpf_unpack_state(const casadi_real *in, cpf_state *s) {
  s->x = in[0]; s->y = in[1]; s->psi = in[2]; s->v = in[3]; s->r = in[4]; s->s = in[5];
  s->tau = in[6];
}

static void cpf_pack_path(const cpf_path *p, casadi_real *out) {
  int k = 0;
#define CPF_PACK_FIELD(name) out[k++] = p->name;
  CPF_PATH_FIELDS(CPF_PACK_FIELD)
#undef CPF_PACK_FIELD
}

static void cpf_pack_gains(const cpf_gains *g, casadi_real *out) {
  out[0] = g->k1; out[1] = g->k2; out[2] = g->k3; out[3] = g->k4; out[4] = g->eps0;
  out[5] = g->a; out[6] = g->b;
}

static void cpf_pack_leader(const cpf_leader *l, casadi_real *out) {
  out[0] = l->v_L; out[1] = l->v_L_dot;
}

/* Whether gains lie in the law's domain: all finite, k1, k3, k4, eps0, a, b > 0 and
 * 0 < k2 <= 1 (Proposition 1), and 0 < delta < eps0 for the smooth sigma. Outside it
 * the law takes square roots of negative numbers, so the calls refuse such gains. */
static int cpf_gains_valid(const cpf_gains *g) {
  const cpf_real pos[6] = {g->k1, g->k3, g->k4, g->eps0, g->a, g->b};
  int k;
  for (k = 0; k < 6; ++k) {
    if (!(isfinite(pos[k]) && pos[k] > 0)) return 0;
  }
  if (!(g->k2 > 0 && g->k2 <= 1)) return 0;
#ifdef CPF_SIGMA_SMOOTH
  if (!((cpf_real)CPF_SIGMA_DELTA < g->eps0)) return 0;
#endif
  return 1;
}

/* Evaluate generated function fn at (state, path, gains, leader, lxi[, h]). */
static int cpf_call(cpf_gen_fn fn, const cpf_state *state, const cpf_path *path,
                    const cpf_gains *gains, const cpf_leader *leader, cpf_real lxi,
                    const cpf_real *h, casadi_real *out0, casadi_real *out1) {
  const casadi_real *arg[CPF_SZ_ARG];
  casadi_real *res[CPF_SZ_RES];
  casadi_int iw[CPF_SZ_IW];
  casadi_real w[CPF_SZ_W];
  casadi_real st[CPF_NX], pa[CPF_NP], ga[7], le[2];
  int k;
  cpf_pack_state(state, st);
  cpf_pack_path(path, pa);
  cpf_pack_gains(gains, ga);
  cpf_pack_leader(leader, le);
  for (k = 0; k < CPF_SZ_ARG; ++k) arg[k] = NULL;
  for (k = 0; k < CPF_SZ_RES; ++k) res[k] = NULL;
  arg[0] = st; arg[1] = pa; arg[2] = ga; arg[3] = le; arg[4] = &lxi; arg[5] = h;
  res[0] = out0; res[1] = out1;
  return fn(arg, res, iw, w, 0) == 0 ? CPF_OK : CPF_EARG;
}

const char *cpf_version(void) { return CPF_GENERATOR; }

int cpf_controller(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                   const cpf_leader *leader, cpf_real lxi, cpf_control *control,
                   cpf_diagnostics *diagnostics) {
  casadi_real u[3], d[5];
  int rc;
  if (!state || !path || !gains || !leader || !control) return CPF_EARG;
  if (!cpf_gains_valid(gains)) return CPF_EARG;
  rc = cpf_call(cpf_gen_controller, state, path, gains, leader, lxi, NULL, u, d);
  control->F = u[0]; control->N = u[1]; control->s_dot = u[2];
  if (diagnostics) {
    diagnostics->x_e = d[0]; diagnostics->y_e = d[1]; diagnostics->psi_e = d[2];
    diagnostics->xi = d[3]; diagnostics->eta = d[4];
  }
  return rc;
}

int cpf_rhs(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
            const cpf_leader *leader, cpf_real lxi, cpf_state *rate) {
  casadi_real out[CPF_NX];
  int rc;
  if (!state || !path || !gains || !leader || !rate) return CPF_EARG;
  if (!cpf_gains_valid(gains)) return CPF_EARG;
  rc = cpf_call(cpf_gen_rhs, state, path, gains, leader, lxi, NULL, out, NULL);
  cpf_unpack_state(out, rate);
  return rc;
}

int cpf_rk4_step(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                 const cpf_leader *leader, cpf_real lxi, cpf_real h, cpf_state *next) {
  casadi_real out[CPF_NX];
  int rc;
  if (!state || !path || !gains || !leader || !next) return CPF_EARG;
  if (!cpf_gains_valid(gains)) return CPF_EARG;
  rc = cpf_call(cpf_gen_rk4, state, path, gains, leader, lxi, &h, out, NULL);
  cpf_unpack_state(out, next);
  return rc;
}

int cpf_lyapunov(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                 const cpf_leader *leader, cpf_real lxi, cpf_real out[2]) {
  casadi_real values[2];
  int rc;
  if (!state || !path || !gains || !leader || !out) return CPF_EARG;
  if (!cpf_gains_valid(gains)) return CPF_EARG;
  rc = cpf_call(cpf_gen_lyapunov, state, path, gains, leader, lxi, NULL, values, NULL);
  out[0] = values[0]; out[1] = values[1];
  return rc;
}

cpf_real cpf_xi(const cpf_state *state, const cpf_path *path) {
  const casadi_real *arg[CPF_SZ_ARG];
  casadi_real *res[CPF_SZ_RES];
  casadi_int iw[CPF_SZ_IW];
  casadi_real w[CPF_SZ_W];
  casadi_real st[CPF_NX], pa[CPF_NP], xi = 0;
  int k;
  cpf_pack_state(state, st);
  cpf_pack_path(path, pa);
  for (k = 0; k < CPF_SZ_ARG; ++k) arg[k] = NULL;
  for (k = 0; k < CPF_SZ_RES; ++k) res[k] = NULL;
  arg[0] = st; arg[1] = pa; res[0] = &xi;
  cpf_gen_xi(arg, res, iw, w, 0);
  return xi;
}

cpf_real cpf_laplacian_row(cpf_real xi_i, const cpf_real *xi_neighbours, int count) {
  cpf_real total = 0;
  int e;
  for (e = 0; e < count; ++e) total += xi_i - xi_neighbours[e];
  return total;
}

/* (L xi)_i from the xi stored in the fleet's work array (same sum as above). */
static cpf_real cpf_fleet_lxi(const cpf_fleet *fleet, int i, const cpf_work *work) {
  cpf_real total = 0;
  int e;
  for (e = fleet->nbr_start[i]; e < fleet->nbr_start[i + 1]; ++e) {
    total += work[i].xi - work[fleet->nbr[e]].xi;
  }
  return total;
}

#ifdef CPF_PATH_CURVE
/* A copy of a template: curve a whole template index, scale and R finite and > 0. */
static int cpf_path_valid(const cpf_path *p) {
  if (!(p->curve >= 0 && p->curve < CPF_PATH_CURVES)) return 0;
  if ((cpf_real)(int)p->curve != p->curve) return 0; /* a whole index (in range: no overflow) */
  return isfinite(p->scale) && p->scale > 0 && isfinite(p->R) && p->R > 0;
}
#endif

int cpf_fleet_check(const cpf_fleet *fleet) {
  int i, e;
  if (!fleet || fleet->n < 0) return CPF_EARG;
  if (fleet->n == 0) return CPF_OK;
  if (!cpf_gains_valid(&fleet->gains)) return CPF_EARG;
  if (!fleet->paths || !fleet->nbr_start || fleet->nbr_start[0] != 0) return CPF_EARG;
  for (i = 0; i < fleet->n; ++i) {
    if (fleet->nbr_start[i + 1] < fleet->nbr_start[i]) return CPF_EARG;
#ifdef CPF_PATH_CURVE
    if (!cpf_path_valid(&fleet->paths[i])) return CPF_EARG;
#endif
  }
  if (fleet->nbr_start[fleet->n] > 0 && !fleet->nbr) return CPF_EARG;
  for (e = 0; e < fleet->nbr_start[fleet->n]; ++e) {
    if (fleet->nbr[e] < 0 || fleet->nbr[e] >= fleet->n) return CPF_EARG;
  }
  return CPF_OK;
}

/* out = y + c * k, member by member. */
static void cpf_axpy(cpf_state *out, const cpf_state *y, cpf_real c, const cpf_state *k) {
  out->x = y->x + c * k->x; out->y = y->y + c * k->y; out->psi = y->psi + c * k->psi;
  out->v = y->v + c * k->v; out->r = y->r + c * k->r; out->s = y->s + c * k->s;
  out->tau = y->tau + c * k->tau;
}

/*
 * Argument arrays of the generated rhs and xi, set up once per cpf_fleet_run
 * (or cpf_fleet_step): the gains and the leader are packed once, the state
 * and the path of each robot are packed into st and pa before each call.
 */
typedef struct {
  const casadi_real *arg[CPF_SZ_ARG];
  casadi_real *res[CPF_SZ_RES], *res_xi[CPF_SZ_RES];
  casadi_int iw[CPF_SZ_IW];
  casadi_real w[CPF_SZ_W];
  casadi_real st[CPF_NX], pa[CPF_NP], ga[7], le[2], lxi, rate[CPF_NX], xi;
} cpf_frame;

static void cpf_frame_init(cpf_frame *f, const cpf_fleet *fleet) {
  int k;
  for (k = 0; k < CPF_SZ_ARG; ++k) f->arg[k] = NULL;
  for (k = 0; k < CPF_SZ_RES; ++k) f->res[k] = f->res_xi[k] = NULL;
  cpf_pack_gains(&fleet->gains, f->ga);
  cpf_pack_leader(&fleet->leader, f->le);
  f->arg[0] = f->st; f->arg[1] = f->pa; f->arg[2] = f->ga; f->arg[3] = f->le;
  f->arg[4] = &f->lxi;
  f->res[0] = f->rate; f->res_xi[0] = &f->xi;
}

/* xi of robot i at the stage state held in work[i]. */
static cpf_real cpf_frame_xi(cpf_frame *f, const cpf_fleet *fleet, int i, const cpf_work *work) {
  cpf_pack_state(&work[i].stage, f->st);
  cpf_pack_path(&fleet->paths[i], f->pa);
  cpf_gen_xi(f->arg, f->res_xi, f->iw, f->w, 0);
  return f->xi;
}

/* Closed-loop rate of robot i at its stage state; the xi of every robot are in work. */
static int cpf_frame_rate(cpf_frame *f, const cpf_fleet *fleet, int i, const cpf_work *work,
                          cpf_state *rate) {
  int rc;
  cpf_pack_state(&work[i].stage, f->st);
  cpf_pack_path(&fleet->paths[i], f->pa);
  f->lxi = cpf_fleet_lxi(fleet, i, work);
  rc = cpf_gen_rhs(f->arg, f->res, f->iw, f->w, 0) == 0 ? CPF_OK : CPF_EARG;
  cpf_unpack_state(f->rate, rate);
  return rc;
}

static int cpf_frame_step(cpf_frame *frame, const cpf_fleet *fleet, cpf_real h,
                          cpf_state *states, cpf_work *work) {
  /* Butcher tableau of classical RK4: stage offsets and weights of k1..k4. */
  const cpf_real half = h / 2;
  int i, stage, rc = CPF_OK;
  cpf_state rate;
  for (i = 0; i < fleet->n; ++i) work[i].stage = states[i];
  for (stage = 0; stage < 4; ++stage) {
    for (i = 0; i < fleet->n; ++i) work[i].xi = cpf_frame_xi(frame, fleet, i, work);
    for (i = 0; i < fleet->n; ++i) {
      rc |= cpf_frame_rate(frame, fleet, i, work, &rate);
      if (stage == 0) {
        work[i].acc = rate;
      } else {
        cpf_axpy(&work[i].acc, &work[i].acc, (stage == 3) ? 1 : 2, &rate);
      }
      if (stage < 3) cpf_axpy(&work[i].stage, &states[i], (stage < 2) ? half : h, &rate);
    }
  }
  for (i = 0; i < fleet->n; ++i) cpf_axpy(&states[i], &states[i], h / 6, &work[i].acc);
  return rc;
}

int cpf_fleet_step(const cpf_fleet *fleet, cpf_real h, cpf_state *states, cpf_work *work) {
  cpf_frame frame;
  cpf_frame_init(&frame, fleet);
  return cpf_frame_step(&frame, fleet, h, states, work);
}

int cpf_fleet_run(const cpf_fleet *fleet, cpf_real h, long steps, cpf_state *states,
                  cpf_work *work, cpf_state *trajectory) {
  long k;
  int i, rc = CPF_OK;
  cpf_frame frame;
  if (cpf_fleet_check(fleet) != CPF_OK || steps < 0 || !states || !work) return CPF_EARG;
  cpf_frame_init(&frame, fleet);
  for (k = 0; k < steps; ++k) {
    rc |= cpf_frame_step(&frame, fleet, h, states, work);
    if (trajectory) {
      for (i = 0; i < fleet->n; ++i) trajectory[k * fleet->n + i] = states[i];
    }
  }
  return rc;
}

int cpf_fleet_outputs(const cpf_fleet *fleet, long count, const cpf_state *states,
                      cpf_work *work, cpf_control *control, cpf_diagnostics *diagnostics) {
  long c;
  int i, rc = CPF_OK;
  if (cpf_fleet_check(fleet) != CPF_OK || count < 0 || !states || !work || !control) {
    return CPF_EARG;
  }
  for (c = 0; c < count; ++c) {
    const cpf_state *x = &states[c * fleet->n];
    for (i = 0; i < fleet->n; ++i) work[i].xi = cpf_xi(&x[i], &fleet->paths[i]);
    for (i = 0; i < fleet->n; ++i) {
      const cpf_real lxi = cpf_fleet_lxi(fleet, i, work);
      rc |= cpf_controller(&x[i], &fleet->paths[i], &fleet->gains, &fleet->leader, lxi,
                           &control[c * fleet->n + i],
                           diagnostics ? &diagnostics[c * fleet->n + i] : NULL);
    }
  }
  return rc;
}

int cpf_fleet_lyapunov(const cpf_fleet *fleet, long count, const cpf_state *states,
                       cpf_work *work, cpf_real *values) {
  long c;
  int i, rc = CPF_OK;
  if (cpf_fleet_check(fleet) != CPF_OK || count < 0 || !states || !work || !values) {
    return CPF_EARG;
  }
  for (c = 0; c < count; ++c) {
    const cpf_state *x = &states[c * fleet->n];
    for (i = 0; i < fleet->n; ++i) work[i].xi = cpf_xi(&x[i], &fleet->paths[i]);
    for (i = 0; i < fleet->n; ++i) {
      rc |= cpf_lyapunov(&x[i], &fleet->paths[i], &fleet->gains, &fleet->leader,
                         cpf_fleet_lxi(fleet, i, work), &values[2 * (c * fleet->n + i)]);
    }
  }
  return rc;
}
