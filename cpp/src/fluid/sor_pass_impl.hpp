#pragma once
/// \file sor_pass_impl.hpp
/// The SOR colour pass as one template over a vector back end, included by each kernel
/// translation unit (sor_kernels.cpp, sor_kernels_avx.cpp) after it has defined
/// SKILLTRANSFER_SOR_TARGET: the function attribute (empty, or target("avx")) under which this
/// unit compiles the template. The template has internal linkage, so each unit's copy is its
/// own and no baseline code can end up calling an AVX-compiled copy.
///
/// A back end `Ops` provides: `V` (a vector of `width` doubles: 1, 2 or 4), `loadu`/`storeu`
/// (unaligned), `set1`, `zero`, `add`, `sub`, `mul`, `and_(mask, x)` (bitwise), `blend(a, b,
/// mask)` (mask ? b : a, per lane, the mask's lanes being all-ones or all-zeros bits) and
/// `leave()` (called once before returning; AVX clears the upper register halves).
#include <cstddef>
#include <cstdint>

#include "sor_kernels.hpp"

#ifndef SKILLTRANSFER_SOR_TARGET
#error "define SKILLTRANSFER_SOR_TARGET before including sor_pass_impl.hpp"
#endif

namespace skilltransfer::fluid::sor {
namespace {

/// A whole colour pass in one function so that constants and accumulators stay in registers
/// across the rows. A chunk is 4 packed cells, processed `Ops::width` at a time. Not inlined:
/// with both variants in one function GCC 12 runs out of registers in the row loop (+8 % of
/// instructions, measured with callgrind on the 64 x 64 cavity).
template <class Ops, bool Update>
[[gnu::noinline]] SKILLTRANSFER_SOR_TARGET double pass_kernel(const ColourPass& a,
                                                              const Constants& c) {
  using V = typename Ops::V;
  constexpr int L = Ops::width;
  static_assert(L == 1 || L == 2 || L == 4, "a chunk of 4 cells must split into whole vectors");
  const std::uint8_t* const kinds = a.kinds;
  const int ny = a.ny, pw = a.pw, colour = a.colour;
  double* const P = a.P;
  const double *const Q = a.Q, *const R = a.R, *const ce = a.ce, *const cw = a.cw,
               *const cn = a.cn, *const cs = a.cs, *const inv = a.inv, *const dg = a.dg,
               *const mask = a.mask;

  V acc = Ops::zero();
  const V vcx = Ops::set1(c.cx), vcy = Ops::set1(c.cy), vinv = Ops::set1(c.inv_u),
          vdg = Ops::set1(c.diag_u), vw = Ops::set1(c.w);
  const int chunks = pw / 4;
  for (int j = 1; j <= ny; ++j) {
    const std::uint8_t* kind = kinds + static_cast<std::size_t>(j) * chunks;
    const int row = j * pw, sh = (colour + j) & 1;
    double* Pr = P + row;
    const double *E = Q + row + sh, *W = E - 1, *N = Q + row + pw, *S = Q + row - pw,
                 *Rr = R + row;
    for (int q = 0; q < chunks; ++q) {
      const std::uint8_t kind_q = kind[q];  // read once: the stores below may alias it
      if (kind_q == 0) continue;
      for (int k = 4 * q; k < 4 * q + 4; k += L) {
        const V pe = Ops::loadu(E + k), pwv = Ops::loadu(W + k), pn = Ops::loadu(N + k),
                ps = Ops::loadu(S + k), rr = Ops::loadu(Rr + k), pc = Ops::loadu(Pr + k);
        if (kind_q == 1) {  // uniform chunk: constant coefficients
          if constexpr (Update) {
            V t = Ops::add(Ops::mul(vcx, pe), Ops::mul(vcx, pwv));
            t = Ops::add(t, Ops::mul(vcy, pn));
            t = Ops::add(t, Ops::mul(vcy, ps));
            t = Ops::mul(Ops::sub(t, rr), vinv);
            const V delta = Ops::sub(t, pc);
            const V ri = Ops::mul(vdg, delta);
            Ops::storeu(Pr + k, Ops::add(pc, Ops::mul(vw, delta)));
            acc = Ops::add(acc, Ops::mul(ri, ri));
          } else {
            V t = Ops::add(Ops::mul(vcx, Ops::sub(pe, pc)), Ops::mul(vcx, Ops::sub(pwv, pc)));
            t = Ops::add(t, Ops::mul(vcy, Ops::sub(pn, pc)));
            t = Ops::add(t, Ops::mul(vcy, Ops::sub(ps, pc)));
            t = Ops::sub(t, rr);
            acc = Ops::add(acc, Ops::mul(t, t));
          }
        } else {  // general chunk: per-cell coefficients, inactive lanes masked out
          const int o = row + k;
          const V Ce = Ops::loadu(ce + o), Cw = Ops::loadu(cw + o), Cn = Ops::loadu(cn + o),
                  Cs = Ops::loadu(cs + o), m = Ops::loadu(mask + o);
          if constexpr (Update) {
            V t = Ops::add(Ops::mul(Ce, pe), Ops::mul(Cw, pwv));
            t = Ops::add(t, Ops::mul(Cn, pn));
            t = Ops::add(t, Ops::mul(Cs, ps));
            t = Ops::mul(Ops::sub(t, rr), Ops::loadu(inv + o));
            const V delta = Ops::sub(t, pc);
            const V ri = Ops::and_(m, Ops::mul(Ops::loadu(dg + o), delta));
            Ops::storeu(Pr + k, Ops::blend(pc, Ops::add(pc, Ops::mul(vw, delta)), m));
            acc = Ops::add(acc, Ops::mul(ri, ri));
          } else {
            V t = Ops::add(Ops::mul(Ce, Ops::sub(pe, pc)), Ops::mul(Cw, Ops::sub(pwv, pc)));
            t = Ops::add(t, Ops::mul(Cn, Ops::sub(pn, pc)));
            t = Ops::add(t, Ops::mul(Cs, Ops::sub(ps, pc)));
            t = Ops::and_(m, Ops::sub(t, rr));
            acc = Ops::add(acc, Ops::mul(t, t));
          }
        }
      }
    }
  }
  double lanes[L];
  Ops::storeu(lanes, acc);
  double sum = 0.0;
  for (int l = 0; l < L; ++l) sum += lanes[l];
  Ops::leave();
  return sum;
}

/// Both variants of the pass for one back end.
template <class Ops>
SKILLTRANSFER_SOR_TARGET double run_pass(const ColourPass& a, const Constants& c, bool update) {
  return update ? pass_kernel<Ops, true>(a, c) : pass_kernel<Ops, false>(a, c);
}

}  // namespace
}  // namespace skilltransfer::fluid::sor
