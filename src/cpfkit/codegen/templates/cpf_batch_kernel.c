/*
 * W replicas of one fleet advanced in lockstep through the coupled RK4 of
 * cpf_fleet_step(): lane k of every value holds replica k, and the closed loop is
 * the vector translation of CasADi's code in cpf_batch_gen.h. This file is compiled
 * once per instruction set, with CPFV_ISA = 0 (generic: GCC vector extensions,
 * libm per lane; any machine), 1 (AVX2, libmvec) or 2 (AVX-512, libmvec).
 * Layout: structure of arrays, [robot][field][lane].
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cpf_batch.h"

#if CPFV_ISA == 2
#include <immintrin.h>
#define CPFV_W 8
typedef double cpfv __attribute__((vector_size(64)));
typedef long long cpfm __attribute__((vector_size(64)));
__m512d _ZGVeN8v_sin(__m512d x);
__m512d _ZGVeN8v_cos(__m512d x);
__m512d _ZGVeN8vv_atan2(__m512d y, __m512d x);
__m512d _ZGVeN8vv_hypot(__m512d x, __m512d y);
static inline cpfv cpfv_sin(cpfv x) { return (cpfv)_ZGVeN8v_sin((__m512d)x); }
static inline cpfv cpfv_cos(cpfv x) { return (cpfv)_ZGVeN8v_cos((__m512d)x); }
static inline cpfv cpfv_atan2(cpfv y, cpfv x) {
  return (cpfv)_ZGVeN8vv_atan2((__m512d)y, (__m512d)x);
}
static inline cpfv cpfv_hypot(cpfv x, cpfv y) {
  return (cpfv)_ZGVeN8vv_hypot((__m512d)x, (__m512d)y);
}
static inline cpfv cpfv_sqrt(cpfv x) { return (cpfv)_mm512_sqrt_pd((__m512d)x); }
static inline cpfv cpfv_ceil(cpfv x) {
  return (cpfv)_mm512_roundscale_pd((__m512d)x, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC);
}
#define CPFV_GROUP 2  /* robots per interleaved closed loop; see CPFV_RUN */
#define CPFV_RUN cpf_batch_run_avx512
#define CPFV_RHS cpf_batch_rhs_avx512
#define CPFV_OUT cpf_batch_outputs_avx512
#define CPFV_JUDGE cpf_batch_judge_avx512
#elif CPFV_ISA == 1
#include <immintrin.h>
#define CPFV_W 4
typedef double cpfv __attribute__((vector_size(32)));
typedef long long cpfm __attribute__((vector_size(32)));
__m256d _ZGVdN4v_sin(__m256d x);
__m256d _ZGVdN4v_cos(__m256d x);
__m256d _ZGVdN4vv_atan2(__m256d y, __m256d x);
__m256d _ZGVdN4vv_hypot(__m256d x, __m256d y);
static inline cpfv cpfv_sin(cpfv x) { return (cpfv)_ZGVdN4v_sin((__m256d)x); }
static inline cpfv cpfv_cos(cpfv x) { return (cpfv)_ZGVdN4v_cos((__m256d)x); }
static inline cpfv cpfv_atan2(cpfv y, cpfv x) {
  return (cpfv)_ZGVdN4vv_atan2((__m256d)y, (__m256d)x);
}
static inline cpfv cpfv_hypot(cpfv x, cpfv y) {
  return (cpfv)_ZGVdN4vv_hypot((__m256d)x, (__m256d)y);
}
static inline cpfv cpfv_sqrt(cpfv x) { return (cpfv)_mm256_sqrt_pd((__m256d)x); }
static inline cpfv cpfv_ceil(cpfv x) {
  return (cpfv)_mm256_round_pd((__m256d)x, _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC);
}
#define CPFV_GROUP 3  /* robots per interleaved closed loop; see CPFV_RUN */
#define CPFV_RUN cpf_batch_run_avx2
#define CPFV_RHS cpf_batch_rhs_avx2
#define CPFV_OUT cpf_batch_outputs_avx2
#define CPFV_JUDGE cpf_batch_judge_avx2
#else
#define CPFV_W 4
typedef double cpfv __attribute__((vector_size(32)));
typedef long long cpfm __attribute__((vector_size(32)));
static inline cpfv cpfv_sin(cpfv x) { int k; for (k = 0; k < CPFV_W; ++k) x[k] = sin(x[k]); return x; }
static inline cpfv cpfv_cos(cpfv x) { int k; for (k = 0; k < CPFV_W; ++k) x[k] = cos(x[k]); return x; }
static inline cpfv cpfv_sqrt(cpfv x) { int k; for (k = 0; k < CPFV_W; ++k) x[k] = sqrt(x[k]); return x; }
static inline cpfv cpfv_ceil(cpfv x) { int k; for (k = 0; k < CPFV_W; ++k) x[k] = ceil(x[k]); return x; }
static inline cpfv cpfv_atan2(cpfv y, cpfv x) {
  int k;
  for (k = 0; k < CPFV_W; ++k) y[k] = atan2(y[k], x[k]);
  return y;
}
static inline cpfv cpfv_hypot(cpfv x, cpfv y) {
  int k;
  for (k = 0; k < CPFV_W; ++k) x[k] = hypot(x[k], y[k]);
  return x;
}
#define CPFV_GROUP 2  /* robots per interleaved closed loop; see CPFV_RUN */
#define CPFV_RUN cpf_batch_run_generic
#define CPFV_RHS cpf_batch_rhs_generic
#define CPFV_OUT cpf_batch_outputs_generic
#define CPFV_JUDGE cpf_batch_judge_generic
#endif

static inline cpfv cpfv_set(double x) {
  cpfv v;
  int k;
  for (k = 0; k < CPFV_W; ++k) v[k] = x;
  return v;
}
/* Lanes of 1.0 where the mask is set, 0.0 elsewhere (a C comparison's 1 or 0). */
static inline cpfv cpfv_from_mask(cpfm m) { return (cpfv)(m & (cpfm)cpfv_set(1.0)); }
static inline cpfv cpfv_lt(cpfv a, cpfv b) { return cpfv_from_mask(a < b); }
static inline cpfv cpfv_le(cpfv a, cpfv b) { return cpfv_from_mask(a <= b); }
static inline cpfv cpfv_gt(cpfv a, cpfv b) { return cpfv_from_mask(a > b); }
static inline cpfv cpfv_ge(cpfv a, cpfv b) { return cpfv_from_mask(a >= b); }
static inline cpfv cpfv_eq(cpfv a, cpfv b) { return cpfv_from_mask(a == b); }
static inline cpfv cpfv_ne(cpfv a, cpfv b) { return cpfv_from_mask(a != b); }
static inline cpfv cpfv_not(cpfv a) { return cpfv_from_mask(a == cpfv_set(0.0)); }
static inline cpfv cpfv_and(cpfv a, cpfv b) {
  return cpfv_from_mask((a != cpfv_set(0.0)) & (b != cpfv_set(0.0)));
}
static inline cpfv cpfv_or(cpfv a, cpfv b) {
  return cpfv_from_mask((a != cpfv_set(0.0)) | (b != cpfv_set(0.0)));
}
/* c ? x : y, lane by lane; both sides are already computed, as in the scalar code. */
static inline cpfv cpfv_select(cpfv c, cpfv x, cpfv y) {
  const cpfm m = c != cpfv_set(0.0);
  return (cpfv)((m & (cpfm)x) | (~m & (cpfm)y));
}
static inline cpfv cpfv_fabs(cpfv x) { return (cpfv)((cpfm)x & ~(cpfm)cpfv_set(-0.0)); }
static inline cpfv cpfv_sq(cpfv x) { return x * x; }
/* casadi_sign: x < 0 ? -1 : x > 0 ? 1 : x (0 and NaN pass through). */
static inline cpfv cpfv_sign(cpfv x) {
  return cpfv_select(cpfv_lt(x, cpfv_set(0.0)), cpfv_set(-1.0),
                     cpfv_select(cpfv_gt(x, cpfv_set(0.0)), cpfv_set(1.0), x));
}

#include "cpf_batch_gen.h"

static cpfv cpfv_load(const double *p) { cpfv v; memcpy(&v, p, sizeof v); return v; }
static void cpfv_store(double *p, cpfv v) { memcpy(p, &v, sizeof v); }

/* What fn, a _fixed function of cpf_batch_gen.h, computes from each robot's path,
 * gains and leader alone (its count values, out + i * count for robot i): done once
 * per call, and read by the function proper from its arg[5]. */
static void cpfv_fixed(void (*fn)(const cpfv *const *, cpfv *const *), int n, int count,
                       const cpfv *pv, const cpfv *g, const cpfv *l, cpfv *out) {
  int i;
  for (i = 0; i < n; ++i) {
    const cpfv *arg[4];
    cpfv *res[1];
    arg[0] = NULL; arg[1] = pv + (size_t)i * CPF_BATCH_NP; arg[2] = g; arg[3] = l;
    res[0] = out + (size_t)i * count;
    fn(arg, res);
  }
}

int CPFV_RUN(const cpf_batch_fleet *f, double h, long steps, double *states,
             double *trajectory) {
  const int n = f->n, W = CPFV_W;
  const double half = h / 2, sixth = h / 6;
  cpfv *x, *st, *acc, *pv, *xi, *mask, *fx, g[7], l[2], rate[3][CPF_BATCH_NX], lxi[3];
  const cpfv *arg_xi[2], *arg[3][6];
  cpfv *res[3][1];
  long k;
  int i, j, e, q, m, stage, nnz;
  void *block = NULL;
  if (!f || n < 1 || !states || steps < 0 || !f->nbr_start) return CPF_BATCH_EARG;
  nnz = f->nbr_start[n];
  if (posix_memalign(&block, 64, sizeof(cpfv) * ((size_t)n * (3 * CPF_BATCH_NX + CPF_BATCH_NP
                                                              + 1 + CPFV_RHS_FIXED)
                                                 + (size_t)nnz + 1)) != 0) {
    return CPF_BATCH_ENOMEM;
  }
  x = (cpfv *)block;
  st = x + (size_t)n * CPF_BATCH_NX;
  acc = st + (size_t)n * CPF_BATCH_NX;
  pv = acc + (size_t)n * CPF_BATCH_NX;
  xi = pv + (size_t)n * CPF_BATCH_NP;
  mask = xi + n;
  fx = mask + nnz;
  for (i = 0; i < n * CPF_BATCH_NX; ++i) x[i] = cpfv_load(states + (size_t)i * W);
  for (i = 0; i < n * CPF_BATCH_NP; ++i) pv[i] = cpfv_load(f->paths + (size_t)i * W);
  for (j = 0; j < 7; ++j) g[j] = cpfv_load(f->gains + (size_t)j * W);
  for (j = 0; j < 2; ++j) l[j] = cpfv_load(f->leader + (size_t)j * W);
  for (e = 0; e < nnz; ++e) mask[e] = cpfv_load(f->mask + (size_t)e * W);
  cpfv_fixed(cpfv_rhs_fixed, n, CPFV_RHS_FIXED, pv, g, l, fx);
  for (q = 0; q < 3; ++q) {
    arg[q][2] = g; arg[q][3] = l; arg[q][4] = &lxi[q]; res[q][0] = rate[q];
  }
  for (k = 0; k < steps; ++k) {
    memcpy(st, x, sizeof(cpfv) * (size_t)n * CPF_BATCH_NX);
    for (stage = 0; stage < 4; ++stage) {
      for (i = 0; i < n; ++i) {
        cpfv *out[1];
        out[0] = &xi[i];
        arg_xi[0] = st + (size_t)i * CPF_BATCH_NX; arg_xi[1] = pv + (size_t)i * CPF_BATCH_NP;
        cpfv_xi(arg_xi, out);
      }
      /* Robots in groups of m = CPFV_GROUP (the last 4 in two groups of 2, the last 1
       * to 3 in one group), whose closed loops run interleaved (cpfv_rhs_x2, _x3): the
       * same statements, and so the same numbers, as cpfv_rhs robot by robot, but m
       * independent chains for the core to overlap. Measured on AVX-512 and AVX2
       * (benchmarks/bench_batch.py, n = 100): groups of 2 are fastest with AVX-512,
       * of 3 with AVX2. */
      for (i = 0; i < n; i += m) {
        m = (n - i <= 3) ? n - i : (n - i == 4) ? 2 : CPFV_GROUP;
        for (q = 0; q < m; ++q) {
          lxi[q] = cpfv_set(0.0);
          for (e = f->nbr_start[i + q]; e < f->nbr_start[i + q + 1]; ++e) {
            lxi[q] = lxi[q] + mask[e] * (xi[i + q] - xi[f->nbr[e]]);
          }
          arg[q][0] = st + (size_t)(i + q) * CPF_BATCH_NX;
          arg[q][1] = pv + (size_t)(i + q) * CPF_BATCH_NP;
          arg[q][5] = fx + (size_t)(i + q) * CPFV_RHS_FIXED;
        }
        if (m == 3) {
          cpfv_rhs_x3(arg[0], res[0], arg[1], res[1], arg[2], res[2]);
        } else if (m == 2) {
          cpfv_rhs_x2(arg[0], res[0], arg[1], res[1]);
        } else {
          cpfv_rhs(arg[0], res[0]);
        }
        for (q = 0; q < m; ++q) {
          cpfv *s = st + (size_t)(i + q) * CPF_BATCH_NX, *a = acc + (size_t)(i + q) * CPF_BATCH_NX;
          const cpfv *y = x + (size_t)(i + q) * CPF_BATCH_NX, *r = rate[q];
          for (j = 0; j < CPF_BATCH_NX; ++j) {
            a[j] = (stage == 0) ? r[j] : a[j] + ((stage == 3) ? 1.0 : 2.0) * r[j];
            if (stage < 3) s[j] = y[j] + ((stage < 2) ? half : h) * r[j];
          }
        }
      }
    }
    for (i = 0; i < n * CPF_BATCH_NX; ++i) x[i] = x[i] + sixth * acc[i];
    if (trajectory) {
      double *out = trajectory + (size_t)k * (size_t)n * CPF_BATCH_NX * W;
      for (i = 0; i < n * CPF_BATCH_NX; ++i) cpfv_store(out + (size_t)i * W, x[i]);
    }
  }
  for (i = 0; i < n * CPF_BATCH_NX; ++i) cpfv_store(states + (size_t)i * W, x[i]);
  free(block);
  return CPF_BATCH_OK;
}

int CPFV_RHS(long count, const double *states, const double *paths, const double *gains,
             const double *leader, const double *lxi, double *rates) {
  long c;
  int j;
  const int W = CPFV_W;
  for (c = 0; c < count; ++c) {
    cpfv s[CPF_BATCH_NX], p[CPF_BATCH_NP], g[7], l[2], q, rate[CPF_BATCH_NX];
    cpfv fx[CPFV_RHS_FIXED + 1];
    const cpfv *arg[6];
    cpfv *res[1];
    for (j = 0; j < CPF_BATCH_NX; ++j) s[j] = cpfv_load(states + ((size_t)c * CPF_BATCH_NX + j) * W);
    for (j = 0; j < CPF_BATCH_NP; ++j) p[j] = cpfv_load(paths + ((size_t)c * CPF_BATCH_NP + j) * W);
    for (j = 0; j < 7; ++j) g[j] = cpfv_load(gains + ((size_t)c * 7 + j) * W);
    for (j = 0; j < 2; ++j) l[j] = cpfv_load(leader + ((size_t)c * 2 + j) * W);
    q = cpfv_load(lxi + (size_t)c * W);
    cpfv_fixed(cpfv_rhs_fixed, 1, CPFV_RHS_FIXED, p, g, l, fx);
    arg[0] = s; arg[1] = p; arg[2] = g; arg[3] = l; arg[4] = &q; arg[5] = fx; res[0] = rate;
    cpfv_rhs(arg, res);
    for (j = 0; j < CPF_BATCH_NX; ++j) cpfv_store(rates + ((size_t)c * CPF_BATCH_NX + j) * W, rate[j]);
  }
  return CPF_BATCH_OK;
}

/* Lanes of all ones where x is finite (its exponent is not all ones), 0 elsewhere. */
static inline cpfm cpfv_finite(cpfv x) {
  const cpfm exponent = (cpfm)cpfv_set(INFINITY);
  return ((cpfm)x & exponent) != exponent;
}

int CPFV_OUT(const cpf_batch_fleet *f, long count, const double *states, double *control,
             double *diagnostics, double *lyapunov, double tolerance, unsigned char *finite,
             unsigned char *finite_v, unsigned char *below) {
  const int n = f ? f->n : 0, W = CPFV_W;
  const int flags = control && diagnostics && lyapunov && finite && finite_v && below;
  const cpfv tol = cpfv_set(tolerance), zero = cpfv_set(0.0);
  cpfv *st, *pv, *xi, *mask, *xi_d, *fx_c, *fx_l, g[7], l[2], lxi, u[3], d[5], v[2];
  const cpfv *arg[6], *arg_l[6], *arg_xi[2];
  cpfv *res_c[2], *res_l[1], *out[1];
  void *block = NULL;
  long c;
  int i, j, e, nnz;
  if (!f || n < 1 || !states || count < 0 || !f->nbr_start) return CPF_BATCH_EARG;
  nnz = f->nbr_start[n];
  if (posix_memalign(&block, 64, sizeof(cpfv) * ((size_t)n * (CPF_BATCH_NX + CPF_BATCH_NP + 2
                                                             + CPFV_CONTROLLER_FIXED
                                                             + CPFV_LYAPUNOV_FIXED)
                                                 + (size_t)nnz + 1)) != 0) {
    return CPF_BATCH_ENOMEM;
  }
  st = (cpfv *)block;
  pv = st + (size_t)n * CPF_BATCH_NX;
  xi = pv + (size_t)n * CPF_BATCH_NP;
  xi_d = xi + n;
  mask = xi_d + n;
  fx_c = mask + nnz;
  fx_l = fx_c + (size_t)n * CPFV_CONTROLLER_FIXED;
  for (i = 0; i < n * CPF_BATCH_NP; ++i) pv[i] = cpfv_load(f->paths + (size_t)i * W);
  for (j = 0; j < 7; ++j) g[j] = cpfv_load(f->gains + (size_t)j * W);
  for (j = 0; j < 2; ++j) l[j] = cpfv_load(f->leader + (size_t)j * W);
  for (e = 0; e < nnz; ++e) mask[e] = cpfv_load(f->mask + (size_t)e * W);
  if (control) cpfv_fixed(cpfv_controller_fixed, n, CPFV_CONTROLLER_FIXED, pv, g, l, fx_c);
  if (lyapunov) cpfv_fixed(cpfv_lyapunov_fixed, n, CPFV_LYAPUNOV_FIXED, pv, g, l, fx_l);
  arg[2] = arg_l[2] = g; arg[3] = arg_l[3] = l; arg[4] = arg_l[4] = &lxi;
  res_c[0] = u; res_c[1] = d; res_l[0] = v;
  for (c = 0; c < count; ++c) {
    const double *x = states + (size_t)c * (size_t)n * CPF_BATCH_NX * W;
    cpfm ok = zero == zero, ok_v = ok, low = ok;
    for (i = 0; i < n * CPF_BATCH_NX; ++i) {
      st[i] = cpfv_load(x + (size_t)i * W);
      ok &= cpfv_finite(st[i]);
    }
    for (i = 0; i < n; ++i) {
      out[0] = &xi[i];
      arg_xi[0] = st + (size_t)i * CPF_BATCH_NX; arg_xi[1] = pv + (size_t)i * CPF_BATCH_NP;
      cpfv_xi(arg_xi, out);
    }
    for (i = 0; i < n; ++i) {
      const size_t row = (size_t)c * (size_t)n + (size_t)i;
      lxi = cpfv_set(0.0);
      for (e = f->nbr_start[i]; e < f->nbr_start[i + 1]; ++e) {
        lxi = lxi + mask[e] * (xi[i] - xi[f->nbr[e]]);
      }
      arg[0] = arg_l[0] = st + (size_t)i * CPF_BATCH_NX;
      arg[1] = arg_l[1] = pv + (size_t)i * CPF_BATCH_NP;
      arg[5] = fx_c + (size_t)i * CPFV_CONTROLLER_FIXED;
      arg_l[5] = fx_l + (size_t)i * CPFV_LYAPUNOV_FIXED;
      if (control && lyapunov) {  /* the two interleaved: the same numbers as apart */
        cpfv_controller_lyapunov(arg, res_c, arg_l, res_l);
      } else if (control) {
        cpfv_controller(arg, res_c);
      } else if (lyapunov) {
        cpfv_lyapunov(arg_l, res_l);
      }
      if (control) {
        for (j = 0; j < 3; ++j) cpfv_store(control + (row * 3 + j) * W, u[j]);
        if (diagnostics) {
          for (j = 0; j < 5; ++j) cpfv_store(diagnostics + (row * 5 + j) * W, d[j]);
        }
        if (flags) {  /* x_e, y_e, psi_e and eta below the tolerance; xi for the links */
          for (j = 0; j < 3; ++j) ok &= cpfv_finite(u[j]);
          for (j = 0; j < 5; ++j) ok &= cpfv_finite(d[j]);
          low &= (cpfv_fabs(d[0]) < tol) & (cpfv_fabs(d[1]) < tol) & (cpfv_fabs(d[2]) < tol)
                 & (cpfv_fabs(d[4]) < tol);
          xi_d[i] = d[3];
        }
      }
      if (lyapunov) {
        for (j = 0; j < 2; ++j) cpfv_store(lyapunov + (row * 2 + j) * W, v[j]);
        ok_v &= cpfv_finite(v[0]) & cpfv_finite(v[1]);
      }
    }
    if (flags) {  /* each lane's links: |xi_i - xi_j| below the tolerance, or no such edge */
      for (i = 0; i < n; ++i) {
        for (e = f->nbr_start[i]; e < f->nbr_start[i + 1]; ++e) {
          low &= (cpfv_fabs(xi_d[i] - xi_d[f->nbr[e]]) < tol) | (mask[e] == zero);
        }
      }
      for (j = 0; j < W; ++j) {
        finite[(size_t)c * W + j] = ok[j] != 0;
        finite_v[(size_t)c * W + j] = ok_v[j] != 0;
        below[(size_t)c * W + j] = low[j] != 0;
      }
    }
  }
  free(block);
  return CPF_BATCH_OK;
}

/* Lanes of x where m is set, of y elsewhere. */
static inline cpfv cpfv_pick(cpfm m, cpfv x, cpfv y) {
  return (cpfv)((m & (cpfm)x) | (~m & (cpfm)y));
}

int CPFV_JUDGE(long count, int n, const double *states, const double *control,
               const double *diagnostics, const double *lyapunov, int paper, double atol,
               double rtol, double *rise, long long *crossings, long long *wraps,
               double *peaks) {
  const int W = CPFV_W;
  const cpfv zero = cpfv_set(0.0), inf = cpfv_set(INFINITY), none = cpfv_set(-INFINITY);
  const cpfv pi = cpfv_set(3.14159265358979323846), a_tol = cpfv_set(atol);
  const cpfv r_tol = cpfv_set(rtol);
  long c;
  int i, f;
  for (c = 0; c < count; ++c) {
    cpfv peak[2], up[2];
    cpfm crossed = zero != zero, wrapped = crossed;  /* minus the count: a set lane is -1 */
    peak[0] = peak[1] = up[0] = up[1] = none;
    for (i = 0; i < n; ++i) {
      const size_t now = (size_t)c * (size_t)n + (size_t)i;
      const cpfv b = cpfv_load(states + (now * CPF_BATCH_NX + 3) * W), sign_b = cpfv_sign(b);
      for (f = 0; f < 2; ++f) {
        const cpfv a = cpfv_fabs(cpfv_load(control + (now * 3 + f) * W));
        peak[f] = cpfv_pick((a < inf) & (a > peak[f]), a, peak[f]);
      }
      if (c == 0) {
        crossed += sign_b == zero;
      } else {
        const size_t was = now - (size_t)n;
        const cpfv a = cpfv_load(states + (was * CPF_BATCH_NX + 3) * W), sign_a = cpfv_sign(a);
        const cpfm wrap = cpfv_fabs(cpfv_load(diagnostics + (now * 5 + 2) * W)
                                    - cpfv_load(diagnostics + (was * 5 + 2) * W)) > pi;
        cpfm keep = (sign_b == sign_a) & (sign_b != zero) & ~wrap;
        if (paper) {
          keep &= cpfv_sign(cpfv_load(diagnostics + (now * 5 + 1) * W))
                  == cpfv_sign(cpfv_load(diagnostics + (was * 5 + 1) * W));
        }
        crossed += (sign_b != sign_a) & ((b == zero) | (a != zero));
        wrapped += wrap;
        for (f = 0; f < 2; ++f) {
          const cpfv p = cpfv_load(lyapunov + (was * 2 + f) * W);
          cpfv r = (cpfv_load(lyapunov + (now * 2 + f) * W) - p) / (a_tol + r_tol * cpfv_fabs(p));
          r = cpfv_pick(r != r, inf, r);
          up[f] = cpfv_pick(keep & (r > up[f]), r, up[f]);
        }
      }
    }
    crossed = -crossed;
    memcpy(crossings + (size_t)c * W, &crossed, sizeof crossed);
    for (f = 0; f < 2; ++f) cpfv_store(peaks + ((size_t)c * 2 + f) * W, peak[f]);
    if (c > 0) {
      wrapped = -wrapped;
      memcpy(wraps + (size_t)(c - 1) * W, &wrapped, sizeof wrapped);
      for (f = 0; f < 2; ++f) cpfv_store(rise + ((size_t)(c - 1) * 2 + f) * W, up[f]);
    }
  }
  return CPF_BATCH_OK;
}
