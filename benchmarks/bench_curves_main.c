/*
 * bench_curves_main.c - timing harness of bench_curves.py, for any path family.
 *   bench_curves_main call FILE : ns per cpf_controller call (median of 101 blocks)
 *   bench_curves_main fleet FILE STEPS : robot-steps/s of cpf_fleet_run on the rows of FILE
 *                                        as one fleet on a ring graph (median of 101 blocks)
 * Inputs per row: state[7] path[5] (the fields of CPF_PATH_FIELDS) gains[7] leader[2] lxi.
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bench_util.h"
#include "cpf.h"

#define MAX_ROWS 4096
#define NCOL 22
#define ROUNDS 101

static double rows[MAX_ROWS][NCOL];
static cpf_state states[MAX_ROWS];
static cpf_path paths[MAX_ROWS];
static cpf_gains gains;
static cpf_leader leader;
static cpf_work work[MAX_ROWS];
static int nbr_start[MAX_ROWS + 1], nbr[MAX_ROWS];
static double blocks[ROUNDS];

static int load(const char *file) {
  FILE *f = fopen(file, "r");
  int n = 0, k;
  if (!f) return -1;
  while (n < MAX_ROWS) {
    for (k = 0; k < NCOL; ++k) {
      if (fscanf(f, "%lf", &rows[n][k]) != 1) break;
    }
    if (k < NCOL) break;
    states[n] = (cpf_state){rows[n][0], rows[n][1], rows[n][2], rows[n][3], rows[n][4],
                            rows[n][5], rows[n][6]};
    k = 7;
#define CPF_FILL(name) paths[n].name = rows[n][k++];
    CPF_PATH_FIELDS(CPF_FILL)
#undef CPF_FILL
    ++n;
  }
  fclose(f);
  gains = (cpf_gains){rows[0][12], rows[0][13], rows[0][14], rows[0][15], rows[0][16],
                      rows[0][17], rows[0][18]};
  leader = (cpf_leader){rows[0][19], rows[0][20]};
  return n;
}

static double time_calls(int n, long reps) {
  volatile double sink = 0;
  cpf_control u;
  double t0 = now();
  long r;
  int i;
  for (r = 0; r < reps; ++r) {
    for (i = 0; i < n; ++i) {
      cpf_controller(&states[i], &paths[i], &gains, &leader, rows[i][21], &u, NULL);
      sink += u.N;
    }
  }
  (void)sink;
  return (now() - t0) / ((double)reps * n) * 1e9;
}

int main(int argc, char **argv) {
  int n, k, i;
  if (argc < 3) return 2;
  n = load(argv[2]);
  if (n <= 0) return 2;
  if (argv[1][0] == 'c') {
    time_calls(n, 20); /* warm up */
    for (k = 0; k < ROUNDS; ++k) blocks[k] = time_calls(n, 4);
    printf("%.3f\n", median(blocks, ROUNDS));
    return 0;
  }
  if (argv[1][0] == 'f' && argc == 4) {
    long steps = atol(argv[3]), block = steps / ROUNDS > 0 ? steps / ROUNDS : 1;
    cpf_fleet fleet;
    for (i = 0; i < n; ++i) {
      nbr_start[i] = i;
      nbr[i] = (i + 1) % n;
    }
    nbr_start[n] = n;
    fleet.n = n; fleet.paths = paths; fleet.nbr_start = nbr_start; fleet.nbr = nbr;
    fleet.gains = gains; fleet.leader = leader;
    for (k = 0; k < ROUNDS; ++k) {
      double t0 = now();
      if (cpf_fleet_run(&fleet, 0.01, block, states, work, NULL) != CPF_OK) return 1;
      blocks[k] = (double)n * (double)block / (now() - t0);
    }
    printf("%.6e\n", median(blocks, ROUNDS));
    return 0;
  }
  return 2;
}
