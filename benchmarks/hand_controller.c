/*
 * hand_controller.c - a hand-written C port of the same controller, for the
 * benchmark only (the floor against which the generated code is timed).
 *
 * Coordination law (eqs. 8, 9, 18), Serret-Frenet errors of a constant-
 * curvature path, and Proposition 1 with sigma_dot and phi_dot differentiated
 * by hand. Same formulas as cpfkit's symbolic core (sigma as atan2 with the
 * two-square-root w; Delta = cos(m) sinc(h) with cos m from cos psi_e and
 * cos h; sinc by its series below 0.05).
 * The benchmark checks it against the generated code before timing it.
 */
#include <math.h>

#include "hand_controller.h"

#define SERIES_RADIUS 0.05

/* Taylor coefficients (-1)^k / (2k+1)!, k = 1..4, as in the core. */
#define C1 (-1.0 / 6)
#define C2 (1.0 / 120)
#define C3 (-1.0 / 5040)
#define C4 (1.0 / 362880)

/* sinc(h), given sin h: its series below SERIES_RADIUS, else sin h / h. */
static double sinc(double h, double sin_h) {
  const double h2 = h * h;
  if (fabs(h) < SERIES_RADIUS) return 1 + h2 * (C1 + h2 * (C2 + h2 * (C3 + h2 * C4)));
  return sin_h / h;
}

/* d sinc / dh: derivative of the same series, or (cos h - sinc h) / h. */
static double sinc_prime(double h, double cos_h, double sinc_h) {
  const double h2 = h * h;
  if (fabs(h) < SERIES_RADIUS) {
    return h * (2 * C1 + h2 * (4 * C2 + h2 * (6 * C3 + h2 * (8 * C4))));
  }
  return (cos_h - sinc_h) / h;
}

static double sign(double x) { return x < 0 ? -1 : x > 0 ? 1 : 0; }

void hand_controller(const double st[6], const double pa[5], const double ga[7],
                     const double le[2], double lxi, double out[8]) {
  const double x = st[0], y = st[1], psi = st[2], v = st[3], r = st[4], s = st[5];
  const double x0 = pa[0], y0 = pa[1], h0 = pa[2], c = pa[3], R = pa[4];
  const double k1 = ga[0], k2 = ga[1], k3 = ga[2], k4 = ga[3], e = ga[4];
  const double a = ga[5], b = ga[6];
  const double two_pi = 6.283185307179586, pi = 3.141592653589793;
  /* coordination: eta (8), u (18), F (9) */
  const double eta = v - R * le[0];
  const double F = (-a * eta - b * R * lxi) + R * le[1];
  /* Serret-Frenet errors in the chord form of the core: p(s) - p0 turned by -psi_T */
  const double half = c * s / 2, sin_half = sin(half), cos_half = cos(half);
  const double chord = s * sinc(half, sin_half);
  const double psiT = h0 + c * s, cT = cos(psiT), sT = sin(psiT);
  const double dx = x - x0, dy = y - y0;
  const double xe = cT * dx + sT * dy - chord * cos_half;
  const double ye = -sT * dx + cT * dy + chord * sin_half;
  const double pe = (psi - psiT) - two_pi * ceil(((psi - psiT) - pi) / two_pi);
  /* Proposition 1 */
  const double cpe = cos(pe), spe = sin(pe);
  const double sdot = v * cpe + k3 * xe;
  const double xe_d = (ye * c - 1) * sdot + v * cpe;
  const double ye_d = -xe * c * sdot + v * spe;
  const double pe_d = r - c * sdot;
  const double sv = sign(v), sy = sign(ye), A = fabs(ye);
  /* w = (|y_e| + eps0) cos sigma, three square roots as in the core (no overflow) */
  const double w = sqrt((1 - k2) * A + e) * sqrt(1 + k2) * sqrt(A + e / (1 + k2));
  const double sigma = -sv * atan2(k2 * ye, w);
  /* sigma' and sigma'' in the closed forms of the core (two divisions) */
  const double inv_q = 1 / (A + e), inv_w = 1 / w;
  const double sig1 = -sv * k2 * e * (inv_q * inv_w);
  const double sig2 = -sig1 * sy * (inv_q + (A + e - k2 * k2 * A) * (inv_w * inv_w));
  const double sigma_d = sig1 * ye_d;
  const double h = (pe - sigma) / 2, sin_h = sin(h), cos_h = cos(h);
  /* m = (pe + sigma) / 2 = pe - h */
  const double cm = cpe * cos_h + spe * sin_h, sm = spe * cos_h - cpe * sin_h;
  const double sh = sinc(h, sin_h), dsh = sinc_prime(h, cos_h, sh);
  const double delta = cm * sh;
  const double dD_dpe = (-sm * sh + cm * dsh) / 2, dD_dsig = (-sm * sh - cm * dsh) / 2;
  const double phi = c * sdot + sigma_d - k1 * (pe - sigma) - v * ye * delta;
  const double sdot_d = F * cpe - v * spe * pe_d + k3 * xe_d;
  const double ye_dd = -c * (xe_d * sdot + xe * sdot_d) + F * spe + v * cpe * pe_d;
  const double sigma_dd = sig2 * ye_d * ye_d + sig1 * ye_dd;
  const double delta_d = dD_dpe * pe_d + dD_dsig * sigma_d;
  const double phi_d = c * sdot_d + sigma_dd - k1 * (pe_d - sigma_d) - F * ye * delta
                       - v * ye_d * delta - v * ye * delta_d;
  out[0] = F;
  out[1] = phi_d - k4 * (r - phi) - (pe - sigma);
  out[2] = sdot;
  out[3] = xe;
  out[4] = ye;
  out[5] = pe;
  out[6] = s / R;
  out[7] = eta;
}
