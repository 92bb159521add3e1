/* The batched kernels' dispatcher: which instruction sets this CPU has. */
#include <stddef.h>

#include "cpf_batch.h"

/* The entry points of one instruction set's kernel (cpf_batch_kernel.c, CPFV_ISA). */
#define CPF_BATCH_KERNEL(isa)                                                                \
  int cpf_batch_run_##isa(const cpf_batch_fleet *f, double h, long steps, double *states,   \
                          double *trajectory);                                             \
  int cpf_batch_outputs_##isa(const cpf_batch_fleet *f, long count, const double *states,   \
                              double *control, double *diagnostics, double *lyapunov,       \
                              double tolerance, unsigned char *finite,                      \
                              unsigned char *finite_v, unsigned char *below);               \
  int cpf_batch_judge_##isa(long count, int n, const double *states, const double *control, \
                            const double *diagnostics, const double *lyapunov, int paper,   \
                            double atol, double rtol, double *rise, long long *crossings,   \
                            long long *wraps, double *peaks);                               \
  int cpf_batch_rhs_##isa(long count, const double *states, const double *paths,            \
                          const double *gains, const double *leader, const double *lxi,     \
                          double *rates);

CPF_BATCH_KERNEL(generic)
#if CPF_BATCH_X86
CPF_BATCH_KERNEL(avx2)
CPF_BATCH_KERNEL(avx512)
#endif

int cpf_batch_supported(int kernel) {
  switch (kernel) {
    case CPF_BATCH_GENERIC: return 1;
#if CPF_BATCH_X86
    case CPF_BATCH_AVX2: return __builtin_cpu_supports("avx2") ? 1 : 0;
    case CPF_BATCH_AVX512:
      return (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq")) ? 1 : 0;
#endif
    default: return 0;
  }
}

int cpf_batch_width(int kernel) {
  switch (kernel) {
    case CPF_BATCH_GENERIC: return 4;
    case CPF_BATCH_AVX2: return 4;
    case CPF_BATCH_AVX512: return 8;
    default: return 0;
  }
}

int cpf_batch_run(int kernel, const cpf_batch_fleet *fleet, double h, long steps,
                  double *states, double *trajectory) {
  if (!cpf_batch_supported(kernel)) return CPF_BATCH_EKERNEL;
  switch (kernel) {
#if CPF_BATCH_X86
    case CPF_BATCH_AVX2: return cpf_batch_run_avx2(fleet, h, steps, states, trajectory);
    case CPF_BATCH_AVX512: return cpf_batch_run_avx512(fleet, h, steps, states, trajectory);
#endif
    default: return cpf_batch_run_generic(fleet, h, steps, states, trajectory);
  }
}

int cpf_batch_rhs(int kernel, long count, const double *states, const double *paths,
                  const double *gains, const double *leader, const double *lxi,
                  double *rates) {
  if (!cpf_batch_supported(kernel)) return CPF_BATCH_EKERNEL;
  if (count < 0 || !states || !paths || !gains || !leader || !lxi || !rates) {
    return CPF_BATCH_EARG;
  }
  switch (kernel) {
#if CPF_BATCH_X86
    case CPF_BATCH_AVX2:
      return cpf_batch_rhs_avx2(count, states, paths, gains, leader, lxi, rates);
    case CPF_BATCH_AVX512:
      return cpf_batch_rhs_avx512(count, states, paths, gains, leader, lxi, rates);
#endif
    default: return cpf_batch_rhs_generic(count, states, paths, gains, leader, lxi, rates);
  }
}

static int outputs(int kernel, const cpf_batch_fleet *fleet, long count, const double *states,
                   double *control, double *diagnostics, double *lyapunov, double tolerance,
                   unsigned char *finite, unsigned char *finite_v, unsigned char *below) {
  if (!cpf_batch_supported(kernel)) return CPF_BATCH_EKERNEL;
  switch (kernel) {
#if CPF_BATCH_X86
    case CPF_BATCH_AVX2:
      return cpf_batch_outputs_avx2(fleet, count, states, control, diagnostics, lyapunov,
                                    tolerance, finite, finite_v, below);
    case CPF_BATCH_AVX512:
      return cpf_batch_outputs_avx512(fleet, count, states, control, diagnostics, lyapunov,
                                      tolerance, finite, finite_v, below);
#endif
    default:
      return cpf_batch_outputs_generic(fleet, count, states, control, diagnostics, lyapunov,
                                       tolerance, finite, finite_v, below);
  }
}

int cpf_batch_outputs(int kernel, const cpf_batch_fleet *fleet, long count,
                      const double *states, double *control, double *diagnostics,
                      double *lyapunov) {
  return outputs(kernel, fleet, count, states, control, diagnostics, lyapunov, 0.0, NULL, NULL,
                 NULL);
}

int cpf_batch_outputs_checked(int kernel, const cpf_batch_fleet *fleet, long count,
                              const double *states, double *control, double *diagnostics,
                              double *lyapunov, double tolerance, unsigned char *finite,
                              unsigned char *finite_v, unsigned char *below) {
  if (!control || !diagnostics || !lyapunov || !finite || !finite_v || !below) {
    return CPF_BATCH_EARG;
  }
  return outputs(kernel, fleet, count, states, control, diagnostics, lyapunov, tolerance,
                 finite, finite_v, below);
}

int cpf_batch_judge(int kernel, long count, int n, const double *states, const double *control,
                    const double *diagnostics, const double *lyapunov, int paper, double atol,
                    double rtol, double *rise, long long *crossings, long long *wraps,
                    double *peaks) {
  if (!cpf_batch_supported(kernel)) return CPF_BATCH_EKERNEL;
  if (count < 1 || n < 1 || !states || !control || !diagnostics || !lyapunov || !rise
      || !crossings || !wraps || !peaks) {
    return CPF_BATCH_EARG;
  }
  switch (kernel) {
#if CPF_BATCH_X86
    case CPF_BATCH_AVX2:
      return cpf_batch_judge_avx2(count, n, states, control, diagnostics, lyapunov, paper,
                                  atol, rtol, rise, crossings, wraps, peaks);
    case CPF_BATCH_AVX512:
      return cpf_batch_judge_avx512(count, n, states, control, diagnostics, lyapunov, paper,
                                    atol, rtol, rise, crossings, wraps, peaks);
#endif
    default:
      return cpf_batch_judge_generic(count, n, states, control, diagnostics, lyapunov, paper,
                                     atol, rtol, rise, crossings, wraps, peaks);
  }
}
