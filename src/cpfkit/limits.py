"""Every size limit of cpfkit in one place: how far each computation, and each report, goes.

A limit names what it bounds and why it has its value; the modules that
apply it import it from here (and re-export it where it was defined before),
so a test may still ``monkeypatch`` the name in the module that uses it.
Timings are on the development machine.

This module imports nothing, so any layer may use it.
"""

from __future__ import annotations

__all__ = [
    "CHUNK",
    "CROSSINGS_LISTED",
    "CROSSINGS_TABLE_ROWS",
    "DENSE_CHECK_MAX_VEHICLES",
    "DENSE_LAPLACIAN_MAX",
    "DENSE_MAX_VEHICLES",
    "DIRECT_BIT_LIMIT",
    "DIRECT_MAX_VEHICLES",
    "EDGES_LISTED_MAX",
    "EXACT_MAX_VEHICLES",
    "LAW_CACHE_SIZE",
    "LINK_FAILURE_WORK_LIMIT",
    "MAX_LEGEND_ROBOTS",
    "MAX_POINTS",
    "MAX_STEPS",
    "POLYNOMIAL_SHOWN_MAX",
    "REACHABLE_LISTED_MAX",
    "REPR_EDGES",
    "ROUTH_BIT_LIMIT",
    "SHOWN_ROWS",
    "SHOW_ALL_MAX",
    "SINK_MEMBERS_LISTED",
    "SINK_SETS_LISTED",
    "SPECTRUM_MAX_VEHICLES",
]

# --------------------------------------------------------------------------- dense linear algebra
#: Largest n for which the dense n x n matrices of (12)-(14) (L, F, F^-1, F1, F2, L11) and
#: the (2n - 1) x (2n - 1) A_cl of (20) are formed: at n = 2000 they take about 200 MB and the
#: decomposition about 4 s; beyond, only the block spectrum (no dense matrix) is used.
DENSE_MAX_VEHICLES = 2000
#: Largest n for which the eigen report also assembles F, L11 and A_cl and cross-checks them
#: (eig of A_cl, its matching with the mu-roots, the SVD rank of L): at n = 200 the report takes
#: about 2 s with these checks and 0.2 s without, so larger fleets skip them.
DENSE_CHECK_MAX_VEHICLES = 200
#: Largest sum over the edges inside SCCs of k^3 (k = size of the block of the removed edge's
#: tail) that the single-link-failure analysis attempts: one k x k eigen-decomposition per
#: edge, about 10 s at this work.
LINK_FAILURE_WORK_LIMIT = 5e9

# --------------------------------------------------------------------------- exact arithmetic
#: Largest fleet for which the exact certificate is attempted: above the largest fleets it
#: certifies in practice (about n = 48 with small integer weights) before ROUTH_BIT_LIMIT stops it.
EXACT_MAX_VEHICLES = 64
#: Largest fleet for which the right-hand side of (17) is also settled from the 30-digit roots
#: of p_L11 (Sturm counts and mpmath; about 0.2 s at n = 16, growing with the degree).
SPECTRUM_MAX_VEHICLES = 16
#: Bits of numerators and denominators after which the Routh array gives up: a deterministic
#: work measure (about 2 s), so the verdict does not depend on the machine's speed.
ROUTH_BIT_LIMIT = 20_000_000
#: The direct exact check (charpoly of the assembled A_cl, the identities (13)-(14)) runs for n up
#: to this size (the whole certificate takes about 0.2 s at n = 24 with integer weights) ...
DIRECT_MAX_VEHICLES = 24
#: ... and only when (2n - 1) times the bit length of the common denominator of A_cl's entries is
#: at most this (float weights bring 52-bit denominators, and the exact charpoly's cost grows
#: with the bit length of the entries).
DIRECT_BIT_LIMIT = 30_000

# --------------------------------------------------------------------------- simulation
#: Upper bound on duration / dt: a sanity bound that catches a mistyped dt (the trajectory holds
#: (steps + 1) x n x 6 doubles, 4.8 GB per robot at this bound).
MAX_STEPS = 100_000_000
#: Steps per call into the integrator: progress is reported, and the states checked for inf/NaN,
#: between chunks; 2000 steps keep a call short (well under a second for small fleets).
CHUNK = 2000

# --------------------------------------------------------------------------- figures
#: Up to this many robots every robot has a legend entry: the colour cycle has 10 colours,
#: so beyond it colours repeat and a legend could not tell the robots apart.
MAX_LEGEND_ROBOTS = 10
#: At most this many points are drawn per axes; longer runs are drawn at a stride (far more
#: points than a figure has pixels, so the stride is invisible).
MAX_POINTS = 400_000

# --------------------------------------------------------------------------- reports
#: Up to this n, JSON gives L as a dense list of rows (n^2 = 250,000 numbers at most, a few MB);
#: beyond, as 1-based COO triplets.
DENSE_LAPLACIAN_MAX = 500
#: Up to this n the text shows L and every eigenvalue row (L still fits an 80-column terminal).
SHOW_ALL_MAX = 12
#: Rows of the eigenvalue table shown for larger fleets (the largest Im^2/Re first): one screen.
SHOWN_ROWS = 12
#: Up to this many edges the report lists them; beyond, it gives their number (one line).
EDGES_LISTED_MAX = 20
#: Sink components listed by name in a sentence; the others are counted ("and 3 more").
SINK_SETS_LISTED = 8
#: Vertices listed per sink component; larger ones end with their size.
SINK_MEMBERS_LISTED = 12
#: Up to this many coefficients (a characteristic polynomial of degree 15) or Routh entries are
#: written out in the text report; longer ones are summarised (all of them are in the JSON).
POLYNOMIAL_SHOWN_MAX = 16
#: Up to this many globally reachable vertices are named in the verdict of ``cpfkit run``.
REACHABLE_LISTED_MAX = 8
#: Crossings of v = 0 named in the simulation summary text; the others are counted.
CROSSINGS_LISTED = 10
#: Rows of the crossings table in the run report.
CROSSINGS_TABLE_ROWS = 20
#: Edges shown in the repr of a Digraph (one line).
REPR_EDGES = 8

#: Laws (paper, smooth, with their parameters) whose CasADi Functions and C sources are
#: kept per process: a run uses one or two, a test session a handful.
LAW_CACHE_SIZE = 16
