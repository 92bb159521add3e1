/*
 * bench_main.c - timing harness of bench_codegen.py.
 *   bench_main check FILE   : rows of 21 inputs -> max |gen - hand| / max(1, |gen|)
 *   bench_main call FILE    : ns per call of cpf_controller and hand_controller
 *                             (medians of 101 interleaved blocks)
 *   bench_main fleet N K    : robot-steps per second of cpf_fleet_run, ring graph
 *                             (median of 101 blocks of K/101 steps)
 * Inputs per row: state[6] path[5] gains[7] leader[2] lxi.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "bench_util.h"
#include "cpf.h"
#include "hand_controller.h"

#define MAX_ROWS 4096
#define MAX_ROBOTS 1000

static double rows[MAX_ROWS][21];
static cpf_state states[MAX_ROWS];
static cpf_path paths[MAX_ROWS];
static cpf_gains gains[MAX_ROWS];
static cpf_leader leaders[MAX_ROWS];

static int load(const char *file) {
  FILE *f = fopen(file, "r");
  int n = 0, k;
  if (!f) return -1;
  while (n < MAX_ROWS) {
    for (k = 0; k < 21; ++k) {
      if (fscanf(f, "%lf", &rows[n][k]) != 1) break;
    }
    if (k < 21) break;
    states[n] = (cpf_state){rows[n][0], rows[n][1], rows[n][2], rows[n][3], rows[n][4],
                            rows[n][5], rows[n][5]}; /* tau = s on lines and circles */
    paths[n] = (cpf_path){rows[n][6], rows[n][7], rows[n][8], rows[n][9], rows[n][10]};
    gains[n] = (cpf_gains){rows[n][11], rows[n][12], rows[n][13], rows[n][14], rows[n][15],
                           rows[n][16], rows[n][17]};
    leaders[n] = (cpf_leader){rows[n][18], rows[n][19]};
    ++n;
  }
  fclose(f);
  return n;
}

static void generated(int i, double out[8]) {
  cpf_control u;
  cpf_diagnostics d;
  cpf_controller(&states[i], &paths[i], &gains[i], &leaders[i], rows[i][20], &u, &d);
  out[0] = u.F; out[1] = u.N; out[2] = u.s_dot; out[3] = d.x_e; out[4] = d.y_e;
  out[5] = d.psi_e; out[6] = d.xi; out[7] = d.eta;
}

static void hand(int i, double out[8]) {
  hand_controller(&rows[i][0], &rows[i][6], &rows[i][11], &rows[i][18], rows[i][20], out);
}

static double time_calls(void (*fn)(int, double *), int n, long reps) {
  volatile double sink = 0;
  double out[8], t0;
  long r;
  int i;
  t0 = now();
  for (r = 0; r < reps; ++r) {
    for (i = 0; i < n; ++i) {
      fn(i, out);
      sink += out[1];
    }
  }
  (void)sink;
  return (now() - t0) / ((double)reps * n) * 1e9;
}

#define ROUNDS 101
/* per-block figures: generated / hand ns (call), robot-steps/s (fleet) */
static double blocks_a[ROUNDS], blocks_b[ROUNDS];

static cpf_state fleet_states[MAX_ROBOTS];
static cpf_work fleet_work[MAX_ROBOTS];
static cpf_path fleet_paths[MAX_ROBOTS];
static int nbr_start[MAX_ROBOTS + 1], nbr[MAX_ROBOTS];

int main(int argc, char **argv) {
  if (argc == 3 && argv[1][0] == 'c' && argv[1][1] == 'h') {
    int n = load(argv[2]), i, k;
    double worst = 0, g[8], h[8];
    if (n <= 0) return 2;
    for (i = 0; i < n; ++i) {
      generated(i, g);
      hand(i, h);
      for (k = 0; k < 8; ++k) {
        double d = fabs(g[k] - h[k]) / (fabs(g[k]) > 1 ? fabs(g[k]) : 1);
        if (!(d <= worst)) worst = d;
      }
    }
    printf("%d %.3e\n", n, worst);
    return 0;
  }
  if (argc == 3 && argv[1][0] == 'c') {
    /* Short blocks of each, interleaved (alternating which goes first), so that a
     * slow spell of the machine hits both; the medians of the blocks are printed. */
    int n = load(argv[2]), k;
    if (n <= 0) return 2;
    time_calls(generated, n, 20); /* warm up */
    time_calls(hand, n, 20);
    for (k = 0; k < ROUNDS; ++k) {
      if (k % 2) {
        blocks_a[k] = time_calls(generated, n, 4);
        blocks_b[k] = time_calls(hand, n, 4);
      } else {
        blocks_b[k] = time_calls(hand, n, 4);
        blocks_a[k] = time_calls(generated, n, 4);
      }
    }
    printf("%.3f %.3f\n", median(blocks_a, ROUNDS), median(blocks_b, ROUNDS));
    return 0;
  }
  if (argc == 4 && argv[1][0] == 'f') {
    int n = atoi(argv[2]), i, k;
    long steps = atol(argv[3]), block;
    double t0, t;
    cpf_fleet fleet;
    if (n < 1 || n > MAX_ROBOTS || steps < 1) return 2;
    for (i = 0; i < n; ++i) {
      double R = 2.0 + i * 0.01;
      fleet_paths[i] = (cpf_path){0.0, -R, 0.0, 1.0 / R, R};
      fleet_states[i] = (cpf_state){0.0, -R - 1.0, 0.0, 0.2, 0.0, 0.0, 0.0};
      nbr_start[i] = i;
      nbr[i] = (i + 1) % n;
    }
    nbr_start[n] = n;
    fleet.n = n; fleet.paths = fleet_paths; fleet.nbr_start = nbr_start; fleet.nbr = nbr;
    fleet.gains = (cpf_gains){1.0, 0.8, 1.0, 2.0, 0.5, 2.0, 1.0};
    fleet.leader = (cpf_leader){0.1, 0.0};
    /* ROUNDS blocks of steps / ROUNDS steps each; the median block rate is printed. */
    block = steps / ROUNDS > 0 ? steps / ROUNDS : 1;
    for (k = 0; k < ROUNDS; ++k) {
      t0 = now();
      if (cpf_fleet_run(&fleet, 0.01, block, fleet_states, fleet_work, NULL) != CPF_OK) return 1;
      t = now() - t0;
      blocks_a[k] = (double)n * (double)block / t;
    }
    printf("%.6e %.17g\n", median(blocks_a, ROUNDS), fleet_states[0].x);
    return 0;
  }
  fputs("usage: bench_main check|call FILE | fleet N STEPS\n", stderr);
  return 2;
}
