/*
 * cpf_board_check.c - the self-check of the controller on the board.
 *
 * cpf_controller() is called at each of the CPF_CHECK_COUNT inputs of
 * cpf_check_data.c, and its outputs F, N and s_dot are compared with the
 * references there: the same controller, the CasADi Function it was generated
 * from, evaluated in double at the same inputs when the package was generated.
 * The error of an output is |c - ref| / max(|ref|, 1) (relative above 1,
 * absolute below). The program prints, for each output, the largest error and
 * the input where it occurs, then the worst input in full, then PASS if every
 * error is at most CPF_CHECK_BOUND and every call returned CPF_OK with finite
 * outputs, FAIL otherwise; it exits with status 0 on PASS and 1 on FAIL. Where
 * the board measures it, it also prints the stack the calls used.
 *
 * The comparison runs in double (software double on a single-precision FPU);
 * only the controller runs in the package's own arithmetic.
 */
#include <math.h>
#include <stddef.h>

#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "cpf_board_check.c tells NaN and infinity from numbers: build it without -ffast-math"
#endif

#include "cpf.h"
#include "cpf_board.h"
#include "cpf_board_io.h"
#include "cpf_check_data.h"

#define CPF_OUTPUTS 3
static const char *const cpf_output_names[CPF_OUTPUTS] = {"F    ", "N    ", "s_dot"};

/* Appends text to a line buffer; returns the new end. */
static char *cpf_check_put_text(char *at, const char *text) {
  while (*text) *at++ = *text++;
  *at = '\0';
  return at;
}

static char *cpf_check_put_long(char *at, long value) {
  char digits[24];
  int k = 0;
  unsigned long u = value < 0 ? 0ul - (unsigned long)value : (unsigned long)value;
  if (value < 0) *at++ = '-';
  do {
    digits[k++] = (char)('0' + (int)(u % 10ul));
    u /= 10ul;
  } while (u);
  while (k) *at++ = digits[--k];
  *at = '\0';
  return at;
}

/* value in scientific notation with `digits` significant digits (1.234e-05). */
static char *cpf_check_put_real(char *at, double value, int digits) {
  long mantissa, scale = 1;
  int k, exponent = 0;
  if (value != value) return cpf_check_put_text(at, "nan");
  if (value < 0.0) {
    *at++ = '-';
    value = -value;
  }
  if (value > 1.7976931348623157e308) return cpf_check_put_text(at, "inf");
  if (value == 0.0) return cpf_check_put_text(at, "0");
  for (k = 1; k < digits; ++k) scale *= 10;
  while (value >= 10.0) {
    value /= 10.0;
    ++exponent;
  }
  while (value < 1.0) {
    value *= 10.0;
    --exponent;
  }
  mantissa = (long)(value * (double)scale + 0.5);
  if (mantissa >= 10 * scale) {
    mantissa /= 10;
    ++exponent;
  }
  at = cpf_check_put_long(at, mantissa / scale);
  if (digits > 1) {
    long rest = mantissa % scale, place = scale / 10;
    *at++ = '.';
    for (; place > 0; place /= 10) *at++ = (char)('0' + (int)(rest / place % 10));
  }
  *at++ = 'e';
  *at++ = exponent < 0 ? '-' : '+';
  if (exponent < 0) exponent = -exponent;
  if (exponent < 10) *at++ = '0';
  return cpf_check_put_long(at, exponent);
}

static char *cpf_check_put_list(char *at, const char *name, const cpf_real *values, int count) {
  int k;
  at = cpf_check_put_text(at, name);
  at = cpf_check_put_text(at, " {");
  for (k = 0; k < count; ++k) {
    if (k) at = cpf_check_put_text(at, ", ");
    at = cpf_check_put_real(at, (double)values[k], 9);
  }
  return cpf_check_put_text(at, "}");
}

/* |c - ref| / max(|ref|, 1); a non-finite c is an infinite error. */
static double cpf_check_error(cpf_real c, double reference) {
  double value = (double)c, scale = reference < 0.0 ? -reference : reference;
  double difference = value - reference;
  if (value != value || value - value != 0.0) return HUGE_VAL;
  if (difference < 0.0) difference = -difference;
  return difference / (scale > 1.0 ? scale : 1.0);
}

int main(void) {
  char line[640], *at;
  double worst[CPF_OUTPUTS] = {0.0, 0.0, 0.0}, worst_any = -1.0;
  long where[CPF_OUTPUTS] = {0, 0, 0}, worst_input = 0, k, failed_calls = 0;
  long stack_call, stack_used, stack_reserved = cpf_board_stack_reserved();
  int j, pass;
  for (k = 0; k < CPF_CHECK_COUNT; ++k) {
    const cpf_check_case *c = &cpf_check_cases[k];
    cpf_control u;
    cpf_real out[CPF_OUTPUTS];
    double largest = 0.0;
    int rc;
    cpf_board_begin();
    rc = cpf_controller(&c->state, &c->path, &c->gains, &c->leader, c->lxi, &u, NULL);
    cpf_board_end();
    out[0] = u.F;
    out[1] = u.N;
    out[2] = u.s_dot;
    if (rc != CPF_OK) ++failed_calls;
    for (j = 0; j < CPF_OUTPUTS; ++j) {
      double e = rc == CPF_OK ? cpf_check_error(out[j], c->reference[j]) : HUGE_VAL;
      if (e > worst[j]) {
        worst[j] = e;
        where[j] = k;
      }
      if (e > largest) largest = e;
    }
    if (largest > worst_any) {
      worst_any = largest;
      worst_input = k;
    }
  }
  stack_call = cpf_board_call_stack();
  stack_used = cpf_board_stack_used();
  at = cpf_check_put_text(line, "cpf_board_check: " CPF_BOARD_NAME ", precision " CPF_CHECK_PRECISION
                ", ");
  at = cpf_check_put_long(at, CPF_CHECK_COUNT);
  at = cpf_check_put_text(at, " inputs; error = |c - ref| / max(|ref|, 1), ref = double CasADi; bound ");
  at = cpf_check_put_real(at, CPF_CHECK_BOUND, 2);
  cpf_check_put_text(at, "\n");
  cpf_board_write(line);
  for (j = 0; j < CPF_OUTPUTS; ++j) {
    at = cpf_check_put_text(line, cpf_output_names[j]);
    at = cpf_check_put_text(at, " max error ");
    at = cpf_check_put_real(at, worst[j], 3);
    at = cpf_check_put_text(at, " at input ");
    at = cpf_check_put_long(at, where[j]);
    cpf_check_put_text(at, "\n");
    cpf_board_write(line);
  }
  {
    const cpf_check_case *c = &cpf_check_cases[worst_input];
    const cpf_real state[7] = {c->state.x, c->state.y, c->state.psi, c->state.v, c->state.r,
                               c->state.s, c->state.tau};
    const cpf_real gains[7] = {c->gains.k1, c->gains.k2, c->gains.k3, c->gains.k4,
                               c->gains.eps0, c->gains.a, c->gains.b};
    const cpf_real leader[2] = {c->leader.v_L, c->leader.v_L_dot};
    const cpf_real path[CPF_CHECK_PATH_FIELDS] = CPF_CHECK_PATH_VALUES(c->path);
    at = cpf_check_put_text(line, "worst input ");
    at = cpf_check_put_long(at, worst_input);
    at = cpf_check_put_text(at, " (");
    at = cpf_check_put_text(at, cpf_check_kinds[c->kind]);
    at = cpf_check_put_text(at, "): ");
    at = cpf_check_put_list(at, "state", state, 7);
    cpf_check_put_text(at, "\n");
    cpf_board_write(line);
    at = cpf_check_put_list(cpf_check_put_text(line, "  "), "path", path, CPF_CHECK_PATH_FIELDS);
    at = cpf_check_put_list(cpf_check_put_text(at, " "), "gains", gains, 7);
    at = cpf_check_put_list(cpf_check_put_text(at, " "), "leader", leader, 2);
    at = cpf_check_put_list(cpf_check_put_text(at, " "), "lxi", &c->lxi, 1);
    cpf_check_put_text(at, "\n");
    cpf_board_write(line);
  }
  if (stack_reserved >= 0) {
    at = cpf_check_put_text(line, "stack: cpf_controller() used at most ");
    at = cpf_check_put_long(at, stack_call);
    at = cpf_check_put_text(at, " bytes below its caller's stack pointer; the firmware ");
    at = cpf_check_put_long(at, stack_used);
    at = cpf_check_put_text(at, " of its ");
    at = cpf_check_put_long(at, stack_reserved);
    cpf_check_put_text(at, stack_used < stack_reserved ? " reserved\n"
                                                       : " reserved: it may have overflowed\n");
    cpf_board_write(line);
  }
  pass = failed_calls == 0 && (stack_reserved < 0 || stack_used < stack_reserved);
  for (j = 0; j < CPF_OUTPUTS; ++j) pass = pass && worst[j] <= CPF_CHECK_BOUND;
  if (failed_calls) {
    at = cpf_check_put_text(line, "calls that did not return CPF_OK: ");
    at = cpf_check_put_long(at, failed_calls);
    cpf_check_put_text(at, "\n");
    cpf_board_write(line);
  }
  cpf_board_write(pass ? "PASS\n" : "FAIL\n");
  return pass ? 0 : 1;
}
