/// \file sor_kernels.cpp
/// The baseline SOR kernel (SSE2, or scalar without it) and the run-time choice of kernel.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#if defined(__SSE2__) && !defined(SKILLTRANSFER_SOR_SCALAR)
#include <emmintrin.h>
#endif

#include "sor_kernels.hpp"

#define SKILLTRANSFER_SOR_TARGET  // the baseline instruction set of the build
#include "sor_pass_impl.hpp"

namespace skilltransfer::fluid::sor {
namespace {

// Without SSE2 (or with SKILLTRANSFER_SOR_SCALAR defined, to test this path) the same pass
// runs one cell at a time; the lane mask is a double whose bits are all set or all clear.
struct ScalarOps {
  using V = double;
  static constexpr int width = 1;
  static V loadu(const double* p) { return *p; }
  static void storeu(double* p, V x) { *p = x; }
  static V set1(double x) { return x; }
  static V zero() { return 0.0; }
  static V add(V a, V b) { return a + b; }
  static V sub(V a, V b) { return a - b; }
  static V mul(V a, V b) { return a * b; }
  static V and_(V m, V x) {
    std::uint64_t bm, bx;
    std::memcpy(&bm, &m, sizeof bm);
    std::memcpy(&bx, &x, sizeof bx);
    bx &= bm;
    std::memcpy(&x, &bx, sizeof bx);
    return x;
  }
  static V blend(V a, V b, V m) { return and_(m, 1.0) != 0.0 ? b : a; }
  static void leave() {}
};

#if defined(__SSE2__) && !defined(SKILLTRANSFER_SOR_SCALAR)
struct Sse2Ops {
  using V = __m128d;
  static constexpr int width = 2;
  static V loadu(const double* p) { return _mm_loadu_pd(p); }
  static void storeu(double* p, V x) { _mm_storeu_pd(p, x); }
  static V set1(double x) { return _mm_set1_pd(x); }
  static V zero() { return _mm_setzero_pd(); }
  static V add(V a, V b) { return _mm_add_pd(a, b); }
  static V sub(V a, V b) { return _mm_sub_pd(a, b); }
  static V mul(V a, V b) { return _mm_mul_pd(a, b); }
  static V and_(V m, V x) { return _mm_and_pd(m, x); }
  static V blend(V a, V b, V m) { return _mm_or_pd(_mm_and_pd(m, b), _mm_andnot_pd(m, a)); }
  static void leave() {}
};
using BaselineOps = Sse2Ops;
#else
using BaselineOps = ScalarOps;
#endif

#if defined(SKILLTRANSFER_SOR_AVX)
bool cpu_has_avx() {
  static const bool has = __builtin_cpu_supports("avx") && !std::getenv("SKILLTRANSFER_NO_AVX");
  return has;
}
#endif

}  // namespace

double colour_pass_baseline(const ColourPass& pass, const Constants& c, bool update) {
  return run_pass<BaselineOps>(pass, c, update);
}

double colour_pass(const ColourPass& pass, const Constants& c, bool update) {
#if defined(SKILLTRANSFER_SOR_AVX)
  if (cpu_has_avx()) return colour_pass_avx(pass, c, update);
#endif
  return colour_pass_baseline(pass, c, update);
}

}  // namespace skilltransfer::fluid::sor
