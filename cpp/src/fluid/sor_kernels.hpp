#pragma once
/// \file sor_kernels.hpp
/// Private to the MAC solver: the red-black SOR pass over one colour of the split pressure
/// layout (see MacSolver's members pp_, pr_, ... for the layout, GDN eq. 3.44 for the update).
///
/// Per cell: the SOR update gs = (ce pE + cw pW + cn pN + cs pS - rhs) / diag,
/// p += omega (gs - p), whose squared residual diag (gs - p) is summed (GDN eq. 3.44 with the
/// eps weights), or only the squared residual ce (pE - p) + ... - rhs of the current state.
/// The vector kernels do these operations in this order with no FMA, so every cell gets the
/// values of the scalar formulas bit for bit, whichever kernel runs; only the sums of squares
/// are accumulated in lanes.
///
/// One template (sor_pass_impl.hpp) is compiled for three instruction sets: SSE2 (the x86-64
/// baseline), AVX (sor_kernels_avx.cpp, chosen at run time when the CPU has it) and plain
/// scalar code (targets without SSE2, or any target built with -DSKILLTRANSFER_SOR_SCALAR,
/// which is how that path is tested).
#include <cstdint>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(SKILLTRANSFER_SOR_SCALAR)
#define SKILLTRANSFER_SOR_AVX 1  // an AVX variant chosen at run time (the build stays baseline)
#endif

namespace skilltransfer::fluid::sor {

/// Coefficients shared by every uniform chunk (4 active cells with the plain interior
/// coefficients): 1/dx^2, 1/dy^2, 1/diag, diag, and the relaxation factor omega.
struct Constants {
  double cx, cy, inv_u, diag_u, w;
};

/// The packed arrays of one colour's pass, each (ny + 2) rows of pw doubles (cell (i, j) of
/// colour (i + j) & 1 at j * pw + i / 2): P this colour's pressure (updated in place), Q the
/// other colour's pressure (the neighbours: east at the same index shifted by (colour + j) & 1,
/// west one before it, north/south one row up/down), R the right-hand side, the per-cell
/// coefficients ce, cw, cn, cs, inv (1/diag), dg (diag) and mask (all bits set for an active
/// cell), read only by general chunks. kinds: (ny + 2) x pw / 4 chunk kinds, 0 skip (no active
/// cell), 1 uniform, 2 general.
struct ColourPass {
  const std::uint8_t* kinds;
  int ny, pw, colour;
  double* P;
  const double *Q, *R, *ce, *cw, *cn, *cs, *inv, *dg, *mask;
};

/// One colour's pass: with update, an SOR sweep returning the sum of squared residuals taken
/// before each cell's update; without, only the sum of squared residuals of the current state.
/// Runs the AVX kernel when the CPU has AVX, unless the environment variable
/// SKILLTRANSFER_NO_AVX is set (read once per process; selects the baseline, for comparisons).
double colour_pass(const ColourPass& pass, const Constants& c, bool update);

/// The kernels behind colour_pass, one per instruction set.
double colour_pass_baseline(const ColourPass& pass, const Constants& c, bool update);
#if defined(SKILLTRANSFER_SOR_AVX)
double colour_pass_avx(const ColourPass& pass, const Constants& c, bool update);
#endif

}  // namespace skilltransfer::fluid::sor
