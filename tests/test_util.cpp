#include "test_util.hpp"

#include "dem/config/config.hpp"
#include "dem/particles/sample_generator.hpp"

namespace dem::test {

ContactTable table2() { return ContactTable::from_config(Config()); }

WallParams wall_params(const ContactTable& t) {
  WallParams w;
  w.fill(t[ContactType::Wall]);
  return w;
}

std::vector<Simulation::InitialParticle> random_packing(const Box& box, int n_sand, int n_rubber, double r_sand_min,
                                                        double r_sand_max, double r_rub_min, double r_rub_max,
                                                        std::uint64_t seed, double max_speed) {
  std::mt19937_64 g(seed);
  std::vector<Simulation::InitialParticle> out;
  const int n = n_sand + n_rubber;
  for (int k = 0; k < n; ++k) {
    const bool rub = k < n_rubber;
    const double r = rub ? r_rub_min + (r_rub_max - r_rub_min) * uniform01(g)
                         : r_sand_min + (r_sand_max - r_sand_min) * uniform01(g);
    const double rho = rub ? 1330.0 : 2620.0;
    for (int att = 0; att < 100000; ++att) {
      Vec3 x;
      for (int a = 0; a < 3; ++a) x[a] = box.lo[a] + r + uniform01(g) * (box.size()[a] - 2 * r);
      bool ok = true;
      for (const auto& p : out)
        if ((p.x - x).norm() < p.radius0 + r) { ok = false; break; }
      if (!ok) continue;
      Simulation::InitialParticle p;
      p.id = 1000 + 7 * k;  // non-contiguous ids
      p.mat = rub ? Material::Rubber : Material::Sand;
      p.radius0 = r;
      p.mass = sphere_mass(rho, r);
      p.inertia = sphere_inertia(p.mass, r);
      p.x = x;
      p.v = Vec3(uniform01(g) - 0.5, uniform01(g) - 0.5, uniform01(g) - 0.5) * 2 * max_speed;
      p.w = Vec3(uniform01(g) - 0.5, uniform01(g) - 0.5, uniform01(g) - 0.5) * 2 * max_speed / r;
      out.push_back(p);
      break;
    }
  }
  return out;
}

SampleSpec sample_spec(const Vec3& hi, double rubber_content, double porosity, std::uint64_t seed) {
  SampleSpec spec = SampleSpec::from_config(Config());
  spec.box.hi = hi;
  spec.rubber_content = rubber_content;
  spec.porosity = porosity;
  spec.placement_factor = 0.9;
  spec.seed = seed;
  return spec;
}

std::vector<Simulation::InitialParticle> initial_particles(const Sample& smp, std::int64_t id_mul, std::int64_t id_add) {
  std::vector<Simulation::InitialParticle> parts;
  parts.reserve(smp.particles.size());
  for (const auto& g : smp.particles) {
    Simulation::InitialParticle p;
    p.id = id_mul * g.id + id_add;
    p.mat = g.mat;
    p.radius0 = g.radius;
    p.mass = sphere_mass(g.mat == Material::Sand ? 2620.0 : 1330.0, g.radius);
    p.inertia = sphere_inertia(p.mass, g.radius);
    p.x = g.x;
    p.v = p.w = Vec3::Zero();
    parts.push_back(p);
  }
  return parts;
}

double rule_time_step(const Comm& comm, const SimSettings& s, const std::vector<Simulation::InitialParticle>& parts,
                      const Box& box, double safety) {
  Simulation probe(comm, s);
  probe.initialize(parts, Walls::from_box(box));
  return stable_time_step(comm, probe.particles(), s.table, safety);
}

}  // namespace dem::test
