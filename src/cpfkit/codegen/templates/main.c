/*
 * main.c - example: simulate the scenario of cpf_scenario.c with the fleet
 * integrator and write the trajectory as CSV (to stdout, or to the file named
 * by the only argument).
 *
 * Columns: t, then for each robot i (1-based)
 *   x_i, y_i, psi_i, v_i, r_i, s_i, tau_i, xi_i, xe_i, ye_i, psie_i, F_i, N_i.
 *
 * Build with -D_GNU_SOURCE -DCPF_TRAP_FE to trap the floating-point
 * exceptions FE_INVALID, FE_DIVBYZERO and FE_OVERFLOW (glibc's
 * feenableexcept); the run then stops with SIGFPE at the first one.
 */
#ifdef CPF_TRAP_FE
#include <fenv.h>
#endif
#include <stdio.h>

#include "cpf.h"
#include "cpf_scenario.h"

static cpf_state states[CPF_SCENARIO_N];
static cpf_work work[CPF_SCENARIO_N];
static cpf_control control[CPF_SCENARIO_N];
static cpf_diagnostics diagnostics[CPF_SCENARIO_N];

static void write_header(FILE *out) {
  static const char *const names[] = {"x", "y", "psi", "v", "r", "s", "tau", "xi",
                                      "xe", "ye", "psie", "F", "N"};
  int i, c;
  fputs("t", out);
  for (i = 0; i < CPF_SCENARIO_N; ++i) {
    for (c = 0; c < 13; ++c) fprintf(out, ",%s_%d", names[c], i + 1);
  }
  fputc('\n', out);
}

static void write_row(FILE *out, double t) {
  int i;
  fprintf(out, "%.17g", t);
  for (i = 0; i < CPF_SCENARIO_N; ++i) {
    const cpf_state *s = &states[i];
    const cpf_diagnostics *d = &diagnostics[i];
    fprintf(out, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", (double)s->x, (double)s->y,
            (double)s->psi, (double)s->v, (double)s->r, (double)s->s);
    fprintf(out, ",%.17g", (double)s->tau);
    fprintf(out, ",%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", (double)d->xi, (double)d->x_e,
            (double)d->y_e, (double)d->psi_e, (double)control[i].F, (double)control[i].N);
  }
  fputc('\n', out);
}

int main(int argc, char **argv) {
  FILE *out = stdout;
  long k;
  int i, rc = CPF_OK;
#ifdef CPF_TRAP_FE
  feenableexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
#endif
  if (argc > 2) {
    fprintf(stderr, "usage: %s [OUTPUT.csv]\n", argv[0]);
    return 2;
  }
  if (cpf_fleet_check(&cpf_scenario_fleet) != CPF_OK) {
    fputs("malformed fleet in cpf_scenario.c\n", stderr);
    return 2;
  }
  if (argc == 2) {
    out = fopen(argv[1], "w");
    if (!out) {
      perror(argv[1]);
      return 1;
    }
  }
  for (i = 0; i < CPF_SCENARIO_N; ++i) states[i] = cpf_scenario_initial[i];
  write_header(out);
  for (k = 0; k <= CPF_SCENARIO_STEPS; ++k) {
    rc |= cpf_fleet_outputs(&cpf_scenario_fleet, 1, states, work, control, diagnostics);
    write_row(out, (double)k * (double)CPF_SCENARIO_DT);
    if (k < CPF_SCENARIO_STEPS) rc |= cpf_fleet_step(&cpf_scenario_fleet, CPF_SCENARIO_DT,
                                                     states, work);
  }
  if (out != stdout && fclose(out) != 0) rc = 1;
  return rc == CPF_OK ? 0 : 1;
}
