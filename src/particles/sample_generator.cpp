#include "dem/particles/sample_generator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "dem/core/error.hpp"
#include "dem/particles/space_filling.hpp"

namespace dem {

Psd::Psd(const Table2D& rows, const std::string& name) {
  if (rows.size() < 2) throw InputError(name + ": needs at least two points");
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (rows[k].size() != 2) throw InputError(name + ": row " + std::to_string(k + 1) + " must be [d_mm, pct]");
    d_.push_back(rows[k][0] * 1e-3);
    P_.push_back(rows[k][1] / 100.0);
    if (k > 0 && (!(d_[k] > d_[k - 1]) || P_[k] < P_[k - 1]))
      throw InputError(name + ": not monotonic at row " + std::to_string(k + 1));
  }
  if (P_.front() != 0.0 || P_.back() != 1.0) throw InputError(name + ": must run from 0 % to 100 % passing");
  W_.assign(d_.size(), 0.0);
  c_.assign(d_.size() - 1, 0.0);
  for (std::size_t k = 0; k + 1 < d_.size(); ++k) {
    c_[k] = (P_[k + 1] - P_[k]) / (d_[k + 1] - d_[k]);
    // number weight of the segment: int c d^-3 dd = c/2 (d_k^-2 - d_{k+1}^-2)
    W_[k + 1] = W_[k] + 0.5 * c_[k] * (1.0 / (d_[k] * d_[k]) - 1.0 / (d_[k + 1] * d_[k + 1]));
  }
}

double Psd::sample_diameter(double u) const {
  const double target = u * W_.back();
  std::size_t k = 0;
  while (k + 2 < W_.size() && W_[k + 1] <= target) ++k;
  while (c_[k] == 0.0 && k + 1 < c_.size()) ++k;  // skip flat segments
  const double rem = std::max(0.0, target - W_[k]);
  const double inv2 = 1.0 / (d_[k] * d_[k]) - 2.0 * rem / c_[k];
  const double d = 1.0 / std::sqrt(std::max(inv2, 1.0 / (d_[k + 1] * d_[k + 1])));
  return std::clamp(d, d_[k], d_[k + 1]);
}

double Psd::mean_volume() const { return std::numbers::pi / 6.0 / W_.back(); }

double Psd::passing(double d) const {
  if (d <= d_.front()) return 0.0;
  if (d >= d_.back()) return 1.0;
  std::size_t k = 0;
  while (d_[k + 1] < d) ++k;
  return P_[k] + (d - d_[k]) * c_[k];
}

double Psd::quantile(double frac) const {
  for (std::size_t k = 0; k + 1 < d_.size(); ++k)
    if (P_[k + 1] >= frac && c_[k] > 0) return d_[k] + (frac - P_[k]) / c_[k];
  return d_.back();
}

double porosity_for_rc(const Table2D& t, double rc_pct) {
  if (rc_pct <= t.front()[0]) return t.front()[1];
  if (rc_pct >= t.back()[0]) return t.back()[1];
  for (std::size_t k = 0; k + 1 < t.size(); ++k)
    if (rc_pct <= t[k + 1][0]) {
      const double f = (rc_pct - t[k][0]) / (t[k + 1][0] - t[k][0]);
      return t[k][1] + f * (t[k + 1][1] - t[k][1]);
    }
  return t.back()[1];
}

SampleSpec SampleSpec::from_config(const Config& cfg) {
  SampleSpec s;
  const auto& b = cfg.get_list("sample.box_mm");
  s.scale = cfg.get_real("sample.scale");
  s.box.lo = Vec3::Zero();
  s.box.hi = Vec3(b[0], b[1], b[2]) * (1e-3 * s.scale);
  const double rc = cfg.get_real("sample.rubber_content_pct");
  s.rubber_content = rc / 100.0;
  s.porosity = porosity_for_rc(cfg.get_table("sample.porosity_table"), rc);
  s.rho_sand = cfg.get_real("sample.density_sand");
  s.rho_rubber = cfg.get_real("sample.density_rubber");
  s.placement_factor = cfg.get_real("sample.placement_radius_factor");
  s.seed = static_cast<std::uint64_t>(cfg.get_int("sample.seed"));
  s.sand_psd = cfg.get_table("sample.sand_psd");
  s.rubber_psd = cfg.get_table("sample.rubber_psd");
  return s;
}

std::string Sample::describe() const {
  std::ostringstream o;
  o << n_sand << " sand + " << n_rubber << " rubber particles, solid volume " << solid_volume * 1e9
    << " mm^3, rubber mass fraction " << rubber_mass_fraction * 100 << " %";
  return o.str();
}

Sample draw_sizes(const SampleSpec& spec) {
  const Psd sand(spec.sand_psd, "sample.sand_psd"), rubber(spec.rubber_psd, "sample.rubber_psd");
  const double V_solid = spec.box.volume() * (1.0 - spec.porosity);
  // Rubber content by mass -> solid volume fraction of rubber.
  const double rc = spec.rubber_content;
  const double phi_r = rc > 0 ? rc * spec.rho_sand / (rc * spec.rho_sand + (1.0 - rc) * spec.rho_rubber) : 0.0;
  std::mt19937_64 rng(spec.seed);
  Sample s;
  auto draw = [&](const Psd& psd, double V_target, Material m, std::vector<GeneratedParticle>& out) {
    double V = 0.0;
    while (true) {
      const double d = psd.sample_diameter(uniform01(rng));
      const double v = std::numbers::pi / 6.0 * d * d * d;
      // stop at the draw that brings the total closest to the target
      if (V + v > V_target && (V + v - V_target) > (V_target - V)) break;
      out.push_back({0, m, 0.5 * d, Vec3::Zero()});
      V += v;
      if (V >= V_target) break;
    }
    return V;
  };
  std::vector<GeneratedParticle> parts;
  const double Vr = phi_r > 0 ? draw(rubber, phi_r * V_solid, Material::Rubber, parts) : 0.0;
  const long nr = static_cast<long>(parts.size());
  const double Vs = draw(sand, V_solid - Vr, Material::Sand, parts);
  s.n_rubber = nr;
  s.n_sand = static_cast<long>(parts.size()) - nr;
  s.solid_volume = Vr + Vs;
  s.rubber_volume = Vr;
  s.rubber_mass_fraction = Vr * spec.rho_rubber / (Vr * spec.rho_rubber + Vs * spec.rho_sand);
  // largest first (easier placement); ids in that order
  std::stable_sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return a.radius > b.radius; });
  for (std::size_t k = 0; k < parts.size(); ++k) parts[k].id = static_cast<ParticleId>(k);
  s.particles = std::move(parts);
  return s;
}

Sample generate_sample(const SampleSpec& spec) {
  Sample s = draw_sizes(spec);
  if (s.particles.empty()) throw InputError("sample: the box holds no particle");
  const double f = spec.placement_factor;
  const Vec3 L = spec.box.size();
  double r_max = 0, r_small = 0;
  {
    std::vector<double> r;
    for (const auto& p : s.particles) { r.push_back(p.radius); r_max = std::max(r_max, p.radius); }
    std::nth_element(r.begin(), r.begin() + static_cast<long>(r.size() / 2), r.end());
    const double med = r[r.size() / 2];
    for (const auto& p : s.particles) if (p.radius <= 1.5 * med) r_small = std::max(r_small, p.radius);
  }
  if (2.0 * r_max >= L.minCoeff())
    throw InputError("sample: the box (smallest edge " + std::to_string(L.minCoeff() * 1e3) +
                     " mm) is not larger than the largest particle (" + std::to_string(2e3 * r_max) + " mm)");
  // Hash grid of placed particles (placement radii).
  const double h = 2.0 * f * r_small;
  int dim[3];
  for (int a = 0; a < 3; ++a) dim[a] = std::max(1, static_cast<int>(L[a] / h));
  std::vector<std::vector<std::int32_t>> cells(static_cast<std::size_t>(dim[0]) * dim[1] * dim[2]);
  auto cidx = [&](const Vec3& x, int a) {
    return std::clamp(static_cast<int>((x[a] - spec.box.lo[a]) / L[a] * dim[a]), 0, dim[a] - 1);
  };
  std::mt19937_64 rng(spec.seed ^ 0x5DEECE66DULL);
  const int max_attempts = 20000;
  for (std::size_t k = 0; k < s.particles.size(); ++k) {
    auto& p = s.particles[k];
    const double rp = f * p.radius;
    bool placed = false;
    for (int att = 0; att < max_attempts && !placed; ++att) {
      Vec3 x;
      for (int a = 0; a < 3; ++a) x[a] = spec.box.lo[a] + rp + uniform01(rng) * (L[a] - 2 * rp);
      const int range = static_cast<int>(std::ceil((rp + f * r_max) / h));
      const int cx = cidx(x, 0), cy = cidx(x, 1), cz = cidx(x, 2);
      bool ok = true;
      for (int z = std::max(0, cz - range); ok && z <= std::min(dim[2] - 1, cz + range); ++z)
        for (int y = std::max(0, cy - range); ok && y <= std::min(dim[1] - 1, cy + range); ++y)
          for (int xx = std::max(0, cx - range); ok && xx <= std::min(dim[0] - 1, cx + range); ++xx)
            for (std::int32_t q : cells[(static_cast<std::size_t>(z) * dim[1] + y) * dim[0] + xx]) {
              const double rs = rp + f * s.particles[q].radius;
              if ((s.particles[q].x - x).squaredNorm() < rs * rs) { ok = false; break; }
            }
      if (ok) {
        p.x = x;
        cells[(static_cast<std::size_t>(cz) * dim[1] + cy) * dim[0] + cx].push_back(static_cast<std::int32_t>(k));
        placed = true;
      }
    }
    if (!placed)
      throw InputError("sample: could not place particle " + std::to_string(k) + " of " +
                       std::to_string(s.particles.size()) + " without overlap after " + std::to_string(max_attempts) +
                       " attempts; lower 'sample.placement_radius_factor' (now " + std::to_string(f) +
                       ", valid range (0.1, 1]) or raise the generation porosity ('sample.porosity_table')");
  }
  // ids along a Morton curve of the placed positions (id order = spatial order)
  std::vector<Vec3> pos;
  pos.reserve(s.particles.size());
  for (const auto& p : s.particles) pos.push_back(p.x);
  const auto perm = morton_order(pos);
  std::vector<GeneratedParticle> out(s.particles.size());
  for (std::size_t k = 0; k < perm.size(); ++k) {
    out[k] = s.particles[perm[k]];
    out[k].id = static_cast<ParticleId>(k);
  }
  s.particles = std::move(out);
  return s;
}

}  // namespace dem
