/// \file sor_kernels_avx.cpp
/// The SOR kernel with 4-wide AVX (no FMA, so the same arithmetic as the baseline), chosen at
/// run time by colour_pass when the CPU has AVX. Only this unit's functions carry the AVX
/// target attribute; the build flags stay baseline.
#include "sor_kernels.hpp"

#if defined(SKILLTRANSFER_SOR_AVX)
#include <immintrin.h>

#define SKILLTRANSFER_SOR_TARGET __attribute__((target("avx")))
#include "sor_pass_impl.hpp"

namespace skilltransfer::fluid::sor {
namespace {

struct AvxOps {
  using V = __m256d;
  static constexpr int width = 4;
  SKILLTRANSFER_SOR_TARGET static V loadu(const double* p) { return _mm256_loadu_pd(p); }
  SKILLTRANSFER_SOR_TARGET static void storeu(double* p, V x) { _mm256_storeu_pd(p, x); }
  SKILLTRANSFER_SOR_TARGET static V set1(double x) { return _mm256_set1_pd(x); }
  SKILLTRANSFER_SOR_TARGET static V zero() { return _mm256_setzero_pd(); }
  SKILLTRANSFER_SOR_TARGET static V add(V a, V b) { return _mm256_add_pd(a, b); }
  SKILLTRANSFER_SOR_TARGET static V sub(V a, V b) { return _mm256_sub_pd(a, b); }
  SKILLTRANSFER_SOR_TARGET static V mul(V a, V b) { return _mm256_mul_pd(a, b); }
  SKILLTRANSFER_SOR_TARGET static V and_(V m, V x) { return _mm256_and_pd(m, x); }
  SKILLTRANSFER_SOR_TARGET static V blend(V a, V b, V m) { return _mm256_blendv_pd(a, b, m); }
  // No AVX-SSE transition penalty in the baseline code that follows.
  SKILLTRANSFER_SOR_TARGET static void leave() { _mm256_zeroupper(); }
};

}  // namespace

// Declared without the attribute (a plain function, not a multiversioned one); the AVX code is
// run_pass<AvxOps> and everything it inlines.
double colour_pass_avx(const ColourPass& pass, const Constants& c, bool update) {
  return run_pass<AvxOps>(pass, c, update);
}

}  // namespace skilltransfer::fluid::sor
#endif  // SKILLTRANSFER_SOR_AVX
