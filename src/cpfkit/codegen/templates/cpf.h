/*
 * cpf.h - C API of the coordinated path-following controller (cpfkit).
 *
 * The controller of one robot is Proposition 1 (torque N, eq. 3, and virtual
 * target rate s_dot, eq. 4) driven by the force F of the coordination law
 * (eqs. 8, 9, 18). The functions below wrap the generated code in cpf_gen.c
 * and hide its work arrays; they allocate nothing on the heap and are
 * reentrant (all scratch memory is on the stack or supplied by the caller).
 *
 * Units: m, s, rad; mass and inertia are 1 (eq. 2). Conventions:
 *   - path frame {T}: x_e along the tangent, y_e to its left,
 *     psi_e = psi - psi_T wrapped to (-pi, pi];
 *   - cpf_path's fields are those of the package's path family (CPF_PATH_FIELDS
 *     in cpf_config.h). Lines and circles (CPF_PATH_ARC): a path of constant
 *     curvature starts at (x0, y0) with heading h0 and has curvature kappa
 *     (+1/R counter-clockwise circle, -1/R clockwise, 0 line); R = ds/dxi is the
 *     radius of a circle and 1 for a line. Curves (CPF_PATH_CURVE): the robot
 *     follows (ox, oy) + scale * q_curve(tau), a copy of template curve `curve`
 *     (0-based, CPF_PATH_CURVES of them, baked into cpf_gen.c), with R = ds/dxi;
 *   - the state holds the arc length s of the virtual target and its curve
 *     parameter tau, which moves at s_dot / |q'(tau)| (tau = s on lines and circles);
 *   - xi = s / R is the path parameter the robots exchange; v_L is its rate;
 *   - neighbours: j is in J_i when robot i receives xi_j from robot j, and
 *     lxi = (L xi)_i = sum over j in J_i of (xi_i - xi_j).
 *
 * Return codes: CPF_OK, or CPF_EARG for an invalid argument (see each function).
 * Gains are in the law's domain when they are finite, k1, k3, k4, eps0, a, b > 0,
 * 0 < k2 <= 1 and, for the smooth sigma (CPF_SIGMA_SMOOTH), CPF_SIGMA_DELTA < eps0;
 * the functions that take gains return CPF_EARG, and write no output, outside it.
 */
#ifndef CPF_H
#define CPF_H

#include "cpf_config.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CPF_OK 0
#define CPF_EARG 1

/**
 * State of one robot: pose (x, y, psi), speed v, yaw rate r, arc length s of the
 * virtual target and its curve parameter tau.
 */
typedef struct {
  cpf_real x, y, psi, v, r, s, tau;
} cpf_state;

#define CPF_REAL_FIELD(name) cpf_real name;
/** The path of one robot, in the fields of the package's family (see above). */
typedef struct {
  CPF_PATH_FIELDS(CPF_REAL_FIELD)
} cpf_path;
#undef CPF_REAL_FIELD

/** Gains of Proposition 1 (k1..k4, eps0) and of eq. 18 (a, b). */
typedef struct {
  cpf_real k1, k2, k3, k4, eps0, a, b;
} cpf_gains;

/** Leader speed v_L (rate of xi) and its time derivative. */
typedef struct {
  cpf_real v_L, v_L_dot;
} cpf_leader;

/** Commands: force F (eq. 9), torque N (eq. 3), virtual-target rate s_dot (eq. 4). */
typedef struct {
  cpf_real F, N, s_dot;
} cpf_control;

/** Diagnostics: path-frame errors, path parameter xi and speed error eta (eq. 8). */
typedef struct {
  cpf_real x_e, y_e, psi_e, xi, eta;
} cpf_diagnostics;

/**
 * A fleet of n robots. The neighbours of robot i (0-based) are
 * nbr[nbr_start[i]] .. nbr[nbr_start[i+1] - 1], each in 0..n-1
 * (compressed sparse rows of the adjacency matrix A of the paper).
 */
typedef struct {
  int n;
  const cpf_path *paths;  /* [n] */
  const int *nbr_start;   /* [n + 1], nbr_start[0] = 0, non-decreasing */
  const int *nbr;         /* [nbr_start[n]] */
  cpf_gains gains;
  cpf_leader leader;
} cpf_fleet;

/** Scratch memory of the fleet integrator: one element per robot. */
typedef struct {
  cpf_state stage, acc;
  cpf_real xi;
} cpf_work;

/** Version string of cpfkit that generated this package. */
const char *cpf_version(void);

/**
 * Controller of one robot. lxi is (L xi)_i, see cpf_laplacian_row().
 * diagnostics may be NULL. Returns CPF_OK, or CPF_EARG if a pointer is NULL or the
 * gains are outside the law's domain (see above).
 */
int cpf_controller(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                   const cpf_leader *leader, cpf_real lxi, cpf_control *control,
                   cpf_diagnostics *diagnostics);

/** Closed-loop time derivative of the state of one robot (eqs. 1, 2, 3, 4, 9). */
int cpf_rhs(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
            const cpf_leader *leader, cpf_real lxi, cpf_state *rate);

/**
 * One RK4 step of length h of one robot, with lxi held over the step (a robot
 * on board between two messages). The fleet integrator is cpf_fleet_step().
 */
int cpf_rk4_step(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                 const cpf_leader *leader, cpf_real lxi, cpf_real h, cpf_state *next);

/**
 * Lyapunov functions of one robot, for monitoring: out[0] = V of eq. (5) and
 * out[1] = V2 = V + (r - phi)^2 / 2, with the controller's sigma and phi. V2 is
 * non-increasing while sign(v) is constant. Returns CPF_OK or CPF_EARG, as
 * cpf_controller().
 */
int cpf_lyapunov(const cpf_state *state, const cpf_path *path, const cpf_gains *gains,
                 const cpf_leader *leader, cpf_real lxi, cpf_real out[2]);

/** Path parameter xi = s / R that robot i sends to the robots listening to it. */
cpf_real cpf_xi(const cpf_state *state, const cpf_path *path);

/** lxi = (L xi)_i = sum over the `count` received xi_j of (xi_i - xi_j). */
cpf_real cpf_laplacian_row(cpf_real xi_i, const cpf_real *xi_neighbours, int count);

/**
 * CPF_OK if the fleet is well formed (n >= 0, non-NULL arrays, indices in range,
 * gains in the law's domain; for curves, each path's curve a template index and
 * its scale and R finite and > 0).
 */
int cpf_fleet_check(const cpf_fleet *fleet);

/**
 * One classical RK4 step of the coupled fleet: each stage is evaluated for all
 * robots (their xi at that stage) before the next. states[n] is updated in
 * place; work[n] is scratch. No check of the fleet (see cpf_fleet_check()).
 */
int cpf_fleet_step(const cpf_fleet *fleet, cpf_real h, cpf_state *states, cpf_work *work);

/**
 * `steps` calls of cpf_fleet_step(). If trajectory is not NULL, the states
 * after step k (1-based) are stored in trajectory[(k - 1) * n .. k * n - 1].
 * Returns CPF_EARG if the fleet is malformed or steps < 0.
 */
int cpf_fleet_run(const cpf_fleet *fleet, cpf_real h, long steps, cpf_state *states,
                  cpf_work *work, cpf_state *trajectory);

/**
 * Controller outputs of every robot for `count` fleet states
 * states[c * n + i]; outputs go to control[c * n + i] and
 * diagnostics[c * n + i] (diagnostics may be NULL); work[n] is scratch.
 */
int cpf_fleet_outputs(const cpf_fleet *fleet, long count, const cpf_state *states,
                      cpf_work *work, cpf_control *control, cpf_diagnostics *diagnostics);

/**
 * V and V2 (see cpf_lyapunov()) of every robot for `count` fleet states
 * states[c * n + i], to values[2 * (c * n + i)] and values[2 * (c * n + i) + 1];
 * work[n] is scratch.
 */
int cpf_fleet_lyapunov(const cpf_fleet *fleet, long count, const cpf_state *states,
                       cpf_work *work, cpf_real *values);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* CPF_H */
