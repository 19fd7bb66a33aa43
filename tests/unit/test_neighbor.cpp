// Neighbour list = brute-force pair set on random polydisperse packings (size ratio ~3),
// including ghosts, and contact detection stays exact as particles move (skin trigger).
#include <gtest/gtest.h>

#include <set>

#include "../test_util.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;

namespace {
std::set<std::pair<ParticleId, ParticleId>> pair_set(const ParticleStore& ps, const PairList& l) {
  std::set<std::pair<ParticleId, ParticleId>> s;
  for (std::size_t k = 0; k < l.size(); ++k) {
    EXPECT_LT(ps.id[l.i[k]], ps.id[l.j[k]]) << "pairs ordered by id";
    const bool fresh = s.insert({ps.id[l.i[k]], ps.id[l.j[k]]}).second;
    EXPECT_TRUE(fresh) << "pair listed twice";
  }
  return s;
}

ParticleStore store_from(const std::vector<Simulation::InitialParticle>& v, std::size_t n_owned) {
  ParticleStore ps;
  for (std::size_t k = 0; k < n_owned; ++k)
    ps.add_owned_raw(v[k].id, v[k].mat, v[k].radius0, v[k].radius0, v[k].mass, v[k].inertia, v[k].x, v[k].v, v[k].w);
  for (std::size_t k = n_owned; k < v.size(); ++k)
    ps.add_ghost(v[k].id, v[k].mat, v[k].radius0, v[k].radius0, v[k].mass, v[k].x, v[k].v, v[k].w);
  return ps;
}
}  // namespace

TEST(NeighborList, MatchesBruteForceWithRubberAndGhosts) {
  const Box box{Vec3::Zero(), Vec3(30e-3, 15e-3, 15e-3)};
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    auto parts = test::random_packing(box, 900, 12, 0.5e-3, 0.93e-3, 2.0e-3, 2.5e-3, seed);
    // jitter to create overlaps and near-contacts
    std::mt19937_64 g(seed);
    for (auto& p : parts) p.x += Vec3(uniform01(g) - 0.5, uniform01(g) - 0.5, uniform01(g) - 0.5) * 4e-4;
    for (std::size_t n_owned : {parts.size(), parts.size() * 2 / 3}) {
      ParticleStore ps = store_from(parts, n_owned);
      for (double skin : {0.0, 1e-4, 5e-4}) {
        PairList fast, brute;
        NeighborStats st;
        build_pair_list(ps, skin, fast, &st);
        build_pair_list_brute(ps, skin, brute);
        EXPECT_EQ(pair_set(ps, fast), pair_set(ps, brute)) << "seed " << seed << " skin " << skin;
        EXPECT_GT(st.n_large, 0u);
        for (std::size_t k = 0; k < fast.size(); ++k)
          EXPECT_TRUE(static_cast<std::size_t>(fast.i[k]) < n_owned || static_cast<std::size_t>(fast.j[k]) < n_owned)
              << "ghost-ghost pair listed";
      }
    }
  }
}

TEST(NeighborList, ContactsExactWhileParticlesMove) {
  // Every step, the active contacts must be exactly the overlapping pairs (brute force over all
  // particles), whether particles moved less or more than half the skin since the last rebuild.
  const Box box{Vec3::Zero(), Vec3(12e-3, 8e-3, 8e-3)};
  auto parts = test::random_packing(box, 300, 4, 0.5e-3, 0.9e-3, 1.8e-3, 2.2e-3, 11, 0.5);
  const double skin = 1e-4;
  Simulation sim(Comm::self(), test::settings(2e-7, skin, 0.0));
  sim.initialize(parts, Walls::from_box(box));
  test::FixedWalls c;
  long checked = 0;
  for (int s = 0; s < 1500; ++s) {
    sim.step(c);
    const auto& ps = sim.particles();
    std::set<std::pair<ParticleId, ParticleId>> touching, active;
    for (std::size_t a = 0; a < ps.n_owned(); ++a)
      for (std::size_t b = a + 1; b < ps.n_owned(); ++b)
        if ((ps.x[a] - ps.x[b]).norm() < ps.radius[a] + ps.radius[b])
          touching.insert({std::min(ps.id[a], ps.id[b]), std::max(ps.id[a], ps.id[b])});
    // positions moved after the kernel: recompute activity from the stored pairs at current x
    PairList l = sim.pairs();
    for (std::size_t k = 0; k < l.size(); ++k) {
      const int a = l.i[k], b = l.j[k];
      if ((ps.x[a] - ps.x[b]).norm() < ps.radius[a] + ps.radius[b]) active.insert({ps.id[a], ps.id[b]});
    }
    ASSERT_EQ(touching, active) << "step " << s;
    checked += static_cast<long>(touching.size());
  }
  EXPECT_GT(sim.rebuilds(), 3) << "particles moved more than half the skin";
  EXPECT_GT(checked, 1000);
}
