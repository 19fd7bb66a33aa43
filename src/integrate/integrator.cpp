#include "dem/integrate/integrator.hpp"

#include <algorithm>
#include <cmath>

#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {
inline double damp(double f, double v, double alpha) {
  // sign(v) without branches: the signs of the velocity components are random, and a branch
  // per component mispredicted half the time cost more than the rest of the integrator (perf)
  const double s = static_cast<double>(static_cast<int>(v > 0.0) - static_cast<int>(v < 0.0));
  return f - alpha * std::fabs(f) * s;
}
}  // namespace

void damp_and_integrate(ParticleStore& ps, double alpha, double dt) {
  const std::size_t n = ps.n_owned();
  for (std::size_t a = 0; a < n; ++a) {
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
  // Hertz-Mindlin (effect): tangent stiffness 2 E_eff sqrt(Rbar g) at a reference overlap of 1 % of
  // Rbar; stiffening (effect): tangent kn (1 + (m+1) c (g/Rbar)^m) at an overlap of 10 % of Rbar.
  auto kn_of = [&](const ContactParams& p, double R1, double R2, bool wall) {
    const double rb = wall ? R1 : R1 * R2 / (R1 + R2);
    if (p.normal == NormalModel::HertzMindlin) return 2.0 * p.hz_E_eff * rb * 0.1;
    const double k = wall ? linear_kn(p.E_star, R1, R1) : linear_kn(p.E_star, std::min(R1, R2), R1 + R2);
    return k * (1.0 + (p.stiff_m + 1.0) * p.stiff_c * std::pow(0.1, p.stiff_m));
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
  auto zeta = [&](const ContactParams& p) { return std::max(p.beta_n, p.beta_s * st); };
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
