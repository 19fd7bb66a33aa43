#include "dem/integrate/integrator.hpp"

#include <algorithm>
#include <cmath>

#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {
inline double damp(double f, double v, double alpha) {
  const double s = v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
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
  auto kn_pp = [](double E, double R1, double R2) { return linear_kn(E, std::min(R1, R2), R1 + R2); };
  // Over partner radii in [lo, hi], kn(R, Rj) peaks at Rj = R (clamped into the range).
  auto best = [&](double E, double lo, double hi) { return kn_pp(E, R, std::clamp(R, lo, hi)); };
  const Material other = m == Material::Sand ? Material::Rubber : Material::Sand;
  double k = best(table[pair_type(m, m)].E_star, r_min_same, r_max_same);
  if (other_present) k = std::max(k, best(table[pair_type(m, other)].E_star, r_min_other, r_max_other));
  k = std::max(k, linear_kn(table[ContactType::Wall].E_star, R, R));
  return k;
}

double kinetic_energy(const ParticleStore& ps) {
  double e = 0.0;
  for (std::size_t a = 0; a < ps.n_owned(); ++a)
    e += 0.5 * ps.mass[a] * ps.v[a].squaredNorm() + 0.5 * ps.inertia[a] * ps.w[a].squaredNorm();
  return e;
}

}  // namespace dem
