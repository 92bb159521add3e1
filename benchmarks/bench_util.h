/* bench_util.h - wall clock and median of the C timing harnesses (bench_*main.c). */
#ifndef BENCH_UTIL_H
#define BENCH_UTIL_H

#include <stdlib.h>
#include <time.h>

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int compare(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* The median of v[0..n-1] (v is sorted in place). */
static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof v[0], compare);
  return v[n / 2];
}

#endif /* BENCH_UTIL_H */
