// The sub-models of the contact law own every parameter field (dem/contact/contact_parts.hpp), and
// every field of a sub-model that is on reaches the forces through the path the kernel takes for
// it: a field that the routing (uses_options) sends to the SIMD kernel, which does not read it, or
// that no evaluator reads at all, fails here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <map>
#include <random>
#include <string>

#include "../test_util.hpp"
#include "dem/contact/contact_kernel.hpp"
#include "dem/contact/contact_parts.hpp"
#include "dem/integrate/integrator.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;

namespace {

bool is_part(std::string_view name) {
  return std::any_of(kContactParts.begin(), kContactParts.end(), [&](const ContactPart& p) { return p.name == name; });
}

/// A parameter set with every base sub-model acting (sliding and rolling limits reached).
ContactParams base_params() {
  ContactParams p;
  p.E_star = 1e8;
  p.kappa = 1.5;
  p.mu = 0.05;
  p.mu_r = 0.01;
  return p;
}

/// Each sub-model switched on at a size that acts on the test packing. A sub-model without an
/// entry here fails EveryPartHasAnExample.
const std::map<std::string, std::function<void(ContactParams&)>>& switch_on() {
  static const std::map<std::string, std::function<void(ContactParams&)>> m = {
      {"linear", [](ContactParams&) {}},
      {"sliding", [](ContactParams&) {}},
      {"rolling", [](ContactParams&) {}},
      {"hertz", [](ContactParams& p) { p.normal = NormalModel::HertzMindlin, p.hz_E_eff = 3e8, p.hz_G_eff = 1e8; }},
      {"stiffening", [](ContactParams& p) { p.stiff_c = 20.0, p.stiff_m = 1.3; }},
      {"cohesion", [](ContactParams& p) { p.cohesion_F = 0.05, p.cohesion_gamma = 20.0; }},
      {"dashpots", [](ContactParams& p) { p.beta_n = 0.3, p.beta_s = 0.3; }},
  };
  return m;
}

/// The field at `f` changed to another value that keeps the sub-model on.
ContactParams perturbed(ContactParams p, const ContactParamField& f) {
  auto* bytes = reinterpret_cast<unsigned char*>(&p) + f.offset;
  if (f.size == sizeof(double)) {
    double v;
    std::memcpy(&v, bytes, sizeof v);
    v = v != 0.0 ? 1.37 * v : 0.01;
    std::memcpy(bytes, &v, sizeof v);
  } else {
    // the normal model: the other one
    ContactParams q;
    std::memcpy(&q.normal, bytes, sizeof q.normal);
    q.normal = q.normal == NormalModel::Linear ? NormalModel::HertzMindlin : NormalModel::Linear;
    std::memcpy(bytes, &q.normal, sizeof q.normal);
  }
  return p;
}

/// Positions, velocities, spins, forces and torques after 80 steps of a dense sand-rubber packing with
/// random velocities and spins, every contact type on `p`; and the time step of the rule.
struct PackingRun {
  std::vector<double> state;
  double dt_rule = 0;
};

PackingRun run_with(const ContactParams& p) {
  const SampleSpec spec = test::sample_spec(Vec3(16e-3, 10e-3, 10e-3), 0.2, 0.40, 3);
  std::vector<Simulation::InitialParticle> parts = test::initial_particles(generate_sample(spec));
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& q : parts) {
    q.v = Vec3(u(g), u(g), u(g)) * 0.05;
    q.w = Vec3(u(g), u(g), u(g)) * (0.05 / q.radius0);
  }
  SimSettings s = test::settings(1.0, 1e-4, 0.0);
  for (auto& t : s.table.type) t = p;
  s.wall_params = test::wall_params(test::table2());  // the walls keep the base law
  PackingRun r;
  r.dt_rule = test::rule_time_step(Comm::self(), s, parts, spec.box, 0.2);
  s.dt = 1e-7;  // one step for all parameter sets, below every rule step here
  Simulation sim(Comm::self(), s);
  sim.initialize(parts, Walls::from_box(spec.box));
  test::FixedWalls c;
  for (int k = 0; k < 80; ++k) sim.step(c);
  const auto& ps = sim.particles();
  for (std::size_t a = 0; a < ps.n_owned(); ++a)
    for (const Vec3* v : {&ps.x[a], &ps.v[a], &ps.w[a], &ps.f[a], &ps.t[a]})
      r.state.insert(r.state.end(), v->data(), v->data() + 3);
  return r;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(ContactParts, FieldsTileContactParams) {
  std::vector<ContactParamField> f(kContactParamFields.begin(), kContactParamFields.end());
  std::sort(f.begin(), f.end(), [](const auto& a, const auto& b) { return a.offset < b.offset; });
  std::size_t end = 0;
  for (const auto& x : f) {
    const std::size_t aligned = (end + x.size - 1) / x.size * x.size;  // scalars align on their size
    EXPECT_EQ(x.offset, aligned) << "ContactParams has a field before '" << x.name
                                 << "' that contact_parts.hpp does not list";
    end = x.offset + x.size;
    EXPECT_TRUE(is_part(x.part)) << x.name << ": unknown sub-model '" << x.part << "'";
  }
  const std::size_t total = (end + alignof(ContactParams) - 1) / alignof(ContactParams) * alignof(ContactParams);
  EXPECT_EQ(total, sizeof(ContactParams)) << "ContactParams has a field after the last one listed";
}

TEST(ContactParts, EveryPartHasAnExampleAndAField) {
  for (const ContactPart& p : kContactParts) {
    EXPECT_TRUE(switch_on().count(std::string(p.name))) << p.name;
    EXPECT_TRUE(std::any_of(kContactParamFields.begin(), kContactParamFields.end(),
                            [&](const ContactParamField& f) { return f.part == p.name; }))
        << p.name << " owns no field";
  }
}

TEST(ContactParts, AnOptionalPartSwitchedOnTakesTheFullLaw) {
  EXPECT_FALSE(uses_options(base_params()));
  for (const ContactPart& part : kContactParts) {
    ContactParams p = base_params();
    switch_on().at(std::string(part.name))(p);
    EXPECT_TRUE(part.used(p)) << part.name;
    EXPECT_EQ(uses_options(p), !part.simd) << part.name;
  }
}

TEST(ContactParts, EveryFieldOfAnActivePartChangesTheForces) {
  // with the SIMD kernel where the CPU has it: a field routed there but not read by it fails
  for (const ContactPart& part : kContactParts) {
    ContactParams on = base_params();
    switch_on().at(std::string(part.name))(on);
    const PackingRun ref = run_with(on);
    for (const ContactParamField& f : kContactParamFields) {
      if (f.part != part.name) continue;
      const PackingRun other = run_with(perturbed(on, f));
      EXPECT_FALSE(same_bits(ref.state, other.state))
          << part.name << "." << f.name << " is on but does not change the contact forces (simd level "
          << simd_level_name(simd_level()) << ")";
    }
  }
}

TEST(ContactParts, StiffeningAndDampingPartsSetTheirOwnTimeStep) {
  // the sub-models that stiffen or damp a contact shorten the critical step
  const double base = run_with(base_params()).dt_rule;
  for (const char* name : {"hertz", "stiffening", "dashpots"}) {
    ContactParams p = base_params();
    switch_on().at(name)(p);
    EXPECT_NE(run_with(p).dt_rule, base) << name;
  }
}
