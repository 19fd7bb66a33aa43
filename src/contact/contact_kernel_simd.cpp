// The SIMD pair kernels for the paper's law (no optional parts): four pairs at a time, one body
// (pair_loop_simd.inc) compiled for two instruction-set targets and chosen at run time
// (compute_pair_contacts, simd_level()):
//   avx2      AVX2, 16 vector registers;
//   avx512vl  the same 256-bit operations with AVX-512VL/F/DQ enabled: EVEX encoding and 32 vector
//             registers, so the ~40 live lane vectors of the law stay in registers instead of
//             being spilled to the stack (perf annotate of the avx2 build: the hottest
//             instructions were spill reloads).
// Both are bit-identical to the scalar kernel (tests/unit/test_kernel_simd.cpp runs every level
// the CPU has).
#include <immintrin.h>

// GCC 12 warns about the unused source operand inside its own gather intrinsics.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <cmath>
#include <cstdint>
#include <numbers>

#include "dem/contact/contact_kernel.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem::detail {

namespace avx2 {
#define DEM_SIMD_TARGET __attribute__((target("avx2")))
#include "pair_loop_simd.inc"
#undef DEM_SIMD_TARGET
}  // namespace avx2

namespace avx512vl {
#define DEM_SIMD_TARGET __attribute__((target("avx2,avx512f,avx512vl,avx512dq")))
#include "pair_loop_simd.inc"
#undef DEM_SIMD_TARGET
}  // namespace avx512vl

SimdLevel cpu_simd_level() {
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
    return SimdLevel::Avx512vl;
  if (__builtin_cpu_supports("avx2")) return SimdLevel::Avx2;
  return SimdLevel::Scalar;
}

std::size_t pair_loop_simd(SimdLevel level, ParticleStore& ps, const ContactTable& table, double dt, PairList& pairs,
                           bool store) {
  switch (level) {
    case SimdLevel::Avx512vl: return avx512vl::pair_loop(ps, table, dt, pairs, store);
    case SimdLevel::Avx2: return avx2::pair_loop(ps, table, dt, pairs, store);
    case SimdLevel::Scalar: break;
  }
  return 0;
}

}  // namespace dem::detail
