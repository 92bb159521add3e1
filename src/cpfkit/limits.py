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
    "GAIN_RANGE",
    "LAW_CACHE_SIZE",
    "LINK_FAILURE_WORK_LIMIT",
    "MAX_ANGLE",
    "MAX_DECIMAL_EXPONENT",
    "MAX_DIGITS",
    "MAX_INPUT_BYTES",
    "MAX_LEGEND_ROBOTS",
    "MAX_LENGTH",
    "MAX_POINTS",
    "MAX_RATE",
    "MAX_RUNS",
    "MAX_STEPS",
    "MAX_VEHICLES",
    "POLYNOMIAL_SHOWN_MAX",
    "RADIUS_RANGE",
    "REACHABLE_LISTED_MAX",
    "REPR_EDGES",
    "ROUTH_BIT_LIMIT",
    "SHOWN_ROWS",
    "SHOW_ALL_MAX",
    "SINK_MEMBERS_LISTED",
    "SINK_SETS_LISTED",
    "SPECTRUM_MAX_VEHICLES",
    "SPEED_RANGE",
    "TIME_RANGE",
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
#: tail) that the single-link-failure analysis attempts: one k x k eigen-decomposition with
#: eigenvectors and an enclosure per edge (cpfkit.graph.certified), about 15 s at this work
#: (a strongly connected fleet of 200 with 400 links is 3.2e9: 34 s).
LINK_FAILURE_WORK_LIMIT = 1.5e9

# --------------------------------------------------------------------------- exact arithmetic
#: Largest fleet for which the exact certificate is attempted: above the largest fleets it
#: certifies in practice (about n = 48 with small integer weights) before ROUTH_BIT_LIMIT stops it.
EXACT_MAX_VEHICLES = 64
#: Largest strongly connected block of L whose eigenvalues are decided exactly by default (its
#: characteristic polynomial over the rationals, squarefree factorisation, certified root
#: isolation; cpfkit.graph.certified): 0.1 s at 16 vehicles, about 1 s at 24, here.
#: Larger blocks get a floating-point enclosure of each eigenvalue instead.
EXACT_BLOCK_MAX = 24
#: Largest (block size) x (bits of its nonzero entries) for which that exact path runs: float
#: weights bring 52-bit denominators, and the cost of the exact characteristic polynomial grows
#: with the size of the entries.
EXACT_BLOCK_BITS = 400_000
#: Significant digits to which the roots of each squarefree factor are first isolated (doubled, then
#: doubled again, when the inclusion disks do not yet separate them).
ISOLATION_DIGITS = 30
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

# --------------------------------------------------------------------------- input files and values
#: Largest scenario or graph file read (bytes): the largest real input is a few kB; the limit is
#: checked before reading (and by reading at most one byte more), so /dev/zero or a 1 GB file is
#: refused at once instead of filling the memory.
MAX_INPUT_BYTES = 16 * 2**20
#: Largest number of vehicles (robots) and largest vehicle label of a graph or scenario: beyond
#: DENSE_MAX_VEHICLES only the block spectrum is computed, and at this n its O(n) arrays are a few
#: MB; a label such as 10**20 (a typo) would otherwise ask for n = 10**20 vehicles.
MAX_VEHICLES = 100_000
#: Most significant digits of a number read exactly (decimal text, p/q or an integer): float64
#: needs 17; a bound keeps the exact arithmetic (Fractions, the Routh array) cheap.
MAX_DIGITS = 1000
#: Largest |decimal exponent| of a number read exactly: float64 spans about 4.9e-324 to 1.8e308,
#: and Fraction("1e999999999") would build a billion-digit integer (a hang) before any check.
MAX_DECIMAL_EXPONENT = 400
#: Range of the gains k1..k4, eps0, a, b and the width delta of a scenario, and of ``-a``/``-b``:
#: wide for a control engineer, yet products of three gains (1e18) and their reciprocals stay far
#: inside float32 (about 1.2e-38 to 3.4e38), so the float C package compiles and runs; k1 = 1e-320
#: (subnormal) or 1e300 would underflow or overflow it.
GAIN_RANGE = (1e-6, 1e6)
#: Largest |coordinate| [m] of a scenario (positions, path centres and points, abscissae s): 1000
#: km; squared distances (1e12) still fit float32, 1e300 would overflow in the first step.
MAX_LENGTH = 1e6
#: Range [m] of a circle's radius and of the path radii R_i = ds_i/dxi_i (``--radii``): the
#: curvature 1/R stays <= 1e6 and R <= MAX_LENGTH.
RADIUS_RANGE = (1e-6, 1e6)
#: Largest |angle| [rad] (psi, heading, start_angle): float32 still resolves 1e-4 rad at 1e3 rad.
MAX_ANGLE = 1e3
#: Range of the leader's speed v_L (m/s or rad/s); a robot's |v| is at most the upper bound.
SPEED_RANGE = (1e-6, 1e3)
#: Largest |yaw rate| r [rad/s] of an initial state.
MAX_RATE = 1e3
#: Range [s] of the step dt and of the duration (duration / dt is also bounded by MAX_STEPS).
TIME_RANGE = (1e-6, 1e8)

# --------------------------------------------------------------------------- simulation
#: Upper bound on duration / dt: a sanity bound that catches a mistyped dt (the trajectory holds
#: (steps + 1) x n x 6 doubles, 4.8 GB per robot at this bound).
MAX_STEPS = 100_000_000
#: Steps per call into the integrator: progress is reported, and the states checked for inf/NaN,
#: between chunks; 2000 steps keep a call short (well under a second for small fleets).
CHUNK = 2000

#: Most runs of one Monte Carlo campaign: the client holds every run's draws and record (about
#: 2 KB each), so 10^6 runs need about 2 GB; a larger study is several campaigns (other seeds).
MAX_RUNS = 1_000_000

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

# --------------------------------------------------------------------------- large sparse blocks
# Used by cpfkit.coordination.large_block: the eigenvalues of one strongly connected block of L that
# decide (17) and the Hurwitz verdict, found without any dense k x k matrix. Timings are
# benchmarks/bench_eigen_large.py on the development machine (one BLAS thread).
#: Smallest block a caller should hand to the sparse method: below, the dense eigenvalues of
#: the block are about as fast (numpy.linalg.eigvals takes 0.5-1.3 s at k = 1000 and grows as
#: k^3, about 87 s at k = 3000), and they are all of them.
LARGE_BLOCK_MIN_VEHICLES = 2000
#: Largest block the sparse method attempts at all (the fleet limit, MAX_VEHICLES): a
#: circulant block of this size takes under a second, a banded one (a weighted ring,
#: bandwidth 1) about 35-70 s and 350 MB.
LARGE_BLOCK_MAX_VEHICLES = 100_000
#: Shift-invert route: most entries that the L and U factors of one shifted block may hold, as
#: bounded before factorizing by k (3 beta + 2), beta the bandwidth after reverse Cuthill-McKee
#: (SuperLU, in that order without column permutation, keeps its fill inside that band): 3e7
#: complex entries take about 0.5 GB.
LARGE_BLOCK_LU_MAX_ENTRIES = 30_000_000
#: Shift-invert route: largest k beta^2 (the work of one banded factorization, up to a constant)
#: attempted; the analysis factorizes 25-45 shifted matrices, about 0.2 s each at this work.
LARGE_BLOCK_LU_MAX_WORK = 3e9
#: Matrix-vector (Arnoldi) route, for blocks whose factorization exceeds the two limits above
#: (random graphs have no narrow band and fill an LU almost completely): largest block
#: attempted. Its cost is ARPACK's restarts: about 2 s at k = 1000 and 40 s at this size,
#: growing faster than k, so a random block of 100,000 vehicles is refused.
LARGE_BLOCK_KRYLOV_MAX_VEHICLES = 10_000
#: Most restarts of one ARPACK run (shift-invert runs converge in a few; a matrix-vector run
#: on a dense part of the spectrum may not): the pairs converged by then are used, and a block
#: for which no eigenvalue converges is stopped with a LimitError.
LARGE_BLOCK_ARNOLDI_MAXITER = 1000

__all__ += [
    "LARGE_BLOCK_ARNOLDI_MAXITER",
    "LARGE_BLOCK_KRYLOV_MAX_VEHICLES",
    "LARGE_BLOCK_LU_MAX_ENTRIES",
    "LARGE_BLOCK_LU_MAX_WORK",
    "LARGE_BLOCK_MAX_VEHICLES",
    "LARGE_BLOCK_MIN_VEHICLES",
]
