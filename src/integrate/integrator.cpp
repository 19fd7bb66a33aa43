#include "dem/integrate/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <immintrin.h>

#include "dem/contact/contact_kernel.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {
inline double damp(double f, double v, double alpha) {
  // sign(v) without branches: the signs of the velocity components are random, and a branch
  // per component mispredicted half the time cost more than the rest of the integrator (perf)
  const double s = static_cast<double>(static_cast<int>(v > 0.0) - static_cast<int>(v < 0.0));
  return f - alpha * std::fabs(f) * s;
}

/// f - alpha |f| sign(v) on four lanes, sign(v) = (v > 0) - (v < 0) as in damp().
__attribute__((target("avx2"), always_inline)) inline __m256d damp4(__m256d f, __m256d v, __m256d al) {
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0);
  const __m256d abs_f = _mm256_andnot_pd(_mm256_set1_pd(-0.0), f);
  const __m256d s = _mm256_sub_pd(_mm256_and_pd(_mm256_cmp_pd(v, zero, _CMP_GT_OQ), one),
                                  _mm256_and_pd(_mm256_cmp_pd(v, zero, _CMP_LT_OQ), one));
  return _mm256_sub_pd(f, _mm256_mul_pd(_mm256_mul_pd(al, abs_f), s));
}

// The integrator four particles at a time (AVX2). The Vec3 rows of four consecutive particles are
// 12 consecutive doubles, three lane vectors; per component the operations are the scalar loop's,
// in its order (damp, then v += F (dt/m), w += T (dt/I), x += v dt), and dt/m, dt/I are the same
// IEEE divisions, four at a time, spread onto the components by lane permutes: the results are the
// scalar loop's bit for bit (tests/unit/test_kernel_simd.cpp compares them over many steps).
// Returns the number of particles done (a multiple of 4).
__attribute__((target("avx2"))) std::size_t integrate_avx2(ParticleStore& ps, double alpha, double dt) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  const std::size_t n4 = ps.n_owned() & ~static_cast<std::size_t>(3);
  const double* __restrict F = ps.f.data()->data();
  const double* __restrict T = ps.t.data()->data();
  double* __restrict V = ps.v.data()->data();
  double* __restrict W = ps.w.data()->data();
  double* __restrict X = ps.x.data()->data();
  const double* __restrict M = ps.mass.data();
  const double* __restrict I = ps.inertia.data();
  const __m256d dt_v = _mm256_set1_pd(dt), al = _mm256_set1_pd(alpha);
  const bool damped = alpha != 0.0;
  for (std::size_t a = 0; a < n4; a += 4) {
    const __m256d km = _mm256_div_pd(dt_v, _mm256_loadu_pd(M + a));
    const __m256d ki = _mm256_div_pd(dt_v, _mm256_loadu_pd(I + a));
    // lane factors of the 12 components: (k0 k0 k0 k1) (k1 k1 k2 k2) (k2 k3 k3 k3)
    const __m256d kmc[3] = {_mm256_permute4x64_pd(km, 0x40), _mm256_permute4x64_pd(km, 0xA5),
                            _mm256_permute4x64_pd(km, 0xFE)};
    const __m256d kic[3] = {_mm256_permute4x64_pd(ki, 0x40), _mm256_permute4x64_pd(ki, 0xA5),
                            _mm256_permute4x64_pd(ki, 0xFE)};
    for (int c = 0; c < 3; ++c) {
      const std::size_t e = 3 * a + 4 * static_cast<std::size_t>(c);
      __m256d f = _mm256_loadu_pd(F + e), t = _mm256_loadu_pd(T + e);
      __m256d v = _mm256_loadu_pd(V + e), w = _mm256_loadu_pd(W + e);
      if (damped) {
        f = damp4(f, v, al);
        t = damp4(t, w, al);
      }
      v = _mm256_add_pd(v, _mm256_mul_pd(f, kmc[c]));
      w = _mm256_add_pd(w, _mm256_mul_pd(t, kic[c]));
      _mm256_storeu_pd(V + e, v);
      _mm256_storeu_pd(W + e, w);
      _mm256_storeu_pd(X + e, _mm256_add_pd(_mm256_loadu_pd(X + e), _mm256_mul_pd(v, dt_v)));
    }
  }
  return n4;
}
}  // namespace

void damp_and_integrate(ParticleStore& ps, double alpha, double dt) {
  const std::size_t n = ps.n_owned();
  const std::size_t first = simd_level() == SimdLevel::Scalar ? 0 : integrate_avx2(ps, alpha, dt);
  for (std::size_t a = first; a < n; ++a) {
    Vec3 F = ps.f[a], T = ps.t[a];
    if (alpha != 0.0) {
      for (int c = 0; c < 3; ++c) {
        F[c] = damp(F[c], ps.v[a][c], alpha);
        T[c] = damp(T[c], ps.w[a][c], alpha);
      }
    }
    ps.v[a] += F * (dt / ps.mass[a]);
    ps.w[a] += T * (dt / ps.inertia[a]);
    ps.x[a] += ps.v[a] * dt;
  }
}

double max_normal_stiffness(double R, Material m, const ContactTable& table, double r_min_other, double r_max_other,
                            double r_min_same, double r_max_same, bool other_present) {
  // each normal sub-model's own step stiffness (contact/models/): Hertz-Mindlin's tangent
  // stiffness at g = 1 % of Rbar, or the linear kn times the stiffening's tangent factor at 10 %
  auto kn_of = [&](const ContactParams& p, double R1, double R2, bool wall) {
    if (models::hertz::used(p)) return models::hertz::step_stiffness(p, R1, R2, wall);
    return models::linear_normal::step_stiffness(p, R1, R2, wall) * models::stiffening::step_factor(p);
  };
  // Over partner radii in [lo, hi], the linear kn(R, Rj) peaks at Rj = R (clamped into the range);
  // the Hertz one grows with Rj, so take the largest partner then.
  auto best = [&](const ContactParams& p, double lo, double hi) {
    return std::max(kn_of(p, R, std::clamp(R, lo, hi), false), kn_of(p, R, hi, false));
  };
  const Material other = m == Material::Sand ? Material::Rubber : Material::Sand;
  double k = best(table[pair_type(m, m)], r_min_same, r_max_same);
  if (other_present) k = std::max(k, best(table[pair_type(m, other)], r_min_other, r_max_other));
  k = std::max(k, kn_of(table[ContactType::Wall], R, R, true));
  return k;
}

double max_damping_ratio(Material m, const ContactTable& table, bool other_present, double rot) {
  const double st = std::sqrt(rot);
  auto zeta = [&](const ContactParams& p) { return models::dashpots::damping_ratio(p, st); };
  const Material other = m == Material::Sand ? Material::Rubber : Material::Sand;
  double z = std::max(zeta(table[pair_type(m, m)]), zeta(table[ContactType::Wall]));
  if (other_present) z = std::max(z, zeta(table[pair_type(m, other)]));
  return z;
}

double kinetic_energy(const ParticleStore& ps) {
  double e = 0.0;
  for (std::size_t a = 0; a < ps.n_owned(); ++a)
    e += 0.5 * ps.mass[a] * ps.v[a].squaredNorm() + 0.5 * ps.inertia[a] * ps.w[a].squaredNorm();
  return e;
}

}  // namespace dem
