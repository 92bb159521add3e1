/*
 * Batched fleet kernels: W replicas of one fleet, advanced together (see
 * cpf_batch_kernel.c). Every array is [item][field][lane] with W lanes, W the
 * kernel's width (cpf_batch_width); a lane is one replica.
 */
#ifndef CPF_BATCH_H
#define CPF_BATCH_H

#include "cpf_batch_config.h"

#define CPF_BATCH_OK 0
#define CPF_BATCH_EARG 1
#define CPF_BATCH_ENOMEM 2
#define CPF_BATCH_EKERNEL 3

#define CPF_BATCH_GENERIC 0
#define CPF_BATCH_AVX2 1
#define CPF_BATCH_AVX512 2

typedef struct {
  int n;                 /* robots */
  const double *paths;   /* [n][CPF_BATCH_NP][W] */
  const double *gains;   /* [7][W]: k1, k2, k3, k4, eps0, a, b */
  const double *leader;  /* [2][W]: v_L, v_L_dot */
  const int *nbr_start;  /* [n + 1]: CSR rows of the union of the replicas' graphs */
  const int *nbr;        /* [nnz]: 0-based neighbours j of robot i (i receives xi_j) */
  const double *mask;    /* [nnz][W]: 1 where the replica has the edge, 0 where not */
} cpf_batch_fleet;

/* Whether this CPU runs the kernel (1) or not (0); the generic one always runs. */
int cpf_batch_supported(int kernel);
/* Lanes of a kernel (0 for an unknown one). */
int cpf_batch_width(int kernel);
/* steps RK4 steps of h; states [n][CPF_BATCH_NX][W] in and out; trajectory, if not NULL,
 * [steps][n][CPF_BATCH_NX][W]. */
int cpf_batch_run(int kernel, const cpf_batch_fleet *fleet, double h, long steps,
                  double *states, double *trajectory);
/* The closed-loop rate at count x W points: states [count][NX][W], paths [count][NP][W],
 * gains [count][7][W], leader [count][2][W], lxi [count][W]; rates [count][NX][W]. */
int cpf_batch_rhs(int kernel, long count, const double *states, const double *paths,
                  const double *gains, const double *leader, const double *lxi,
                  double *rates);

/* At count samples states [count][n][NX][W]: the controls F, N, s_dot
 * [count][n][3][W], the diagnostics x_e, y_e, psi_e, xi, eta [count][n][5][W] and
 * V, V2 [count][n][2][W], as cpf_fleet_outputs and cpf_fleet_lyapunov give them; any
 * of the three may be NULL (the diagnostics only with the controls). */
int cpf_batch_outputs(int kernel, const cpf_batch_fleet *fleet, long count,
                      const double *states, double *control, double *diagnostics,
                      double *lyapunov);
/* cpf_batch_outputs with all three outputs, and per sample and lane [count][W]:
 * finite, 1 where every state, control and diagnostic of the sample is finite;
 * finite_v, 1 where every V and V2 is; below, 1 where |x_e|, |y_e|, |psi_e| and |eta| of
 * every robot and |xi_i - xi_j| of every edge of the lane are < tolerance (NaN is not). */
int cpf_batch_outputs_checked(int kernel, const cpf_batch_fleet *fleet, long count,
                              const double *states, double *control, double *diagnostics,
                              double *lyapunov, double tolerance, unsigned char *finite,
                              unsigned char *finite_v, unsigned char *below);

/* What judges the runs of count samples of a batch (states, control, diagnostics and
 * lyapunov as cpf_batch_outputs gives them), reduced over the robots per step (from
 * sample c - 1 to c) and lane:
 * rise [count-1][2][W], the largest rise of V and V2 from p to q, (q - p) / (atol + rtol |p|),
 *   over the robots on which the step is judged (sign(v) the same and not 0, psi_e not
 *   stepping by more than pi, and with paper sign(y_e) the same): -inf with none, inf for
 *   a NaN rise;
 * crossings [count][W], at sample 0 the robots with sign(v) = 0, then per step those whose
 *   sign(v) changes with v from a to b, b = 0 or a != 0;
 * wraps [count-1][W], the robots whose psi_e steps by more than pi;
 * peaks [count][2][W], per sample the largest finite |F| and |N| (-inf with none). */
int cpf_batch_judge(int kernel, long count, int n, const double *states, const double *control,
                    const double *diagnostics, const double *lyapunov, int paper, double atol,
                    double rtol, double *rise, long long *crossings, long long *wraps,
                    double *peaks);

#endif
