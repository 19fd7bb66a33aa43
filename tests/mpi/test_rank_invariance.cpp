// Issue 3: ghosts, migration with history, repartitioning, and the result bit-identical on any
// rank count. This binary runs under mpiexec -n 1, 2 and 3; inside, the same simulation is also
// run on one rank (and at np = 3 on two ranks) through sub-communicators and compared bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <cstdio>
#include <set>

#include "../test_util.hpp"
#include "dem/core/bytes.hpp"
#include "dem/config/config.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;

namespace {

struct State {
  std::map<ParticleId, std::array<double, 9>> p;  // x, v, w
  std::map<std::pair<ParticleId, ParticleId>, std::array<double, 6>> h;  // Fs, Mr
  WallSums walls;
  bool operator==(const State& o) const {
    if (p.size() != o.p.size() || h.size() != o.h.size()) return false;
    for (const auto& [id, a] : p) {
      auto it = o.p.find(id);
      if (it == o.p.end() || std::memcmp(a.data(), it->second.data(), sizeof a) != 0) return false;
    }
    for (const auto& [k, a] : h) {
      auto it = o.h.find(k);
      if (it == o.h.end() || std::memcmp(a.data(), it->second.data(), sizeof a) != 0) return false;
    }
    for (int w = 0; w < kNumWalls; ++w) {
      if (!(walls.kn[w] == o.walls.kn[w])) return false;
      for (int c = 0; c < 3; ++c)
        if (!(walls.force[w][c] == o.walls.force[w][c])) return false;
    }
    return true;
  }
};

/// Gather the owned particles and the active contact histories to rank 0 of sim's communicator.
State gather_state(const Simulation& sim) {
  std::vector<char> buf;
  ByteWriter w(buf);
  const auto& ps = sim.particles();
  w.put(static_cast<std::uint64_t>(ps.n_owned()));
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    w.put(ps.id[a]);
    w.put(ps.x[a]);
    w.put(ps.v[a]);
    w.put(ps.w[a]);
  }
  std::vector<PairHistoryEntry> ph;
  std::vector<WallHistoryEntry> wh;
  sim.collect_history(ph, wh);
  w.put(static_cast<std::uint64_t>(ph.size()));
  for (const auto& e : ph) {
    w.put(e.lo);
    w.put(e.hi);
    w.put(e.h.Fs);
    w.put(e.h.Mr);
  }
  State s;
  const auto all = sim.comm().gather_bytes(buf, 0);
  for (const auto& b : all) {
    ByteReader r(b);
    const auto n = r.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < n; ++k) {
      const auto id = r.get<ParticleId>();
      std::array<double, 9> v;
      for (int q = 0; q < 3; ++q) {
        const Vec3 x = r.get<Vec3>();
        for (int c = 0; c < 3; ++c) v[3 * q + c] = x[c];
      }
      EXPECT_TRUE(s.p.emplace(id, v).second) << "particle " << id << " owned twice";
    }
    const auto nh = r.get<std::uint64_t>();
    for (std::uint64_t k = 0; k < nh; ++k) {
      const auto lo = r.get<ParticleId>(), hi = r.get<ParticleId>();
      const Vec3 Fs = r.get<Vec3>(), Mr = r.get<Vec3>();
      EXPECT_TRUE(s.h.emplace(std::make_pair(lo, hi), std::array<double, 6>{Fs[0], Fs[1], Fs[2], Mr[0], Mr[1], Mr[2]})
                      .second)
          << "contact counted twice";
    }
  }
  s.walls = sim.last_sync().walls;
  return s;
}

/// The three lower walls move inward at a constant speed for `squeeze` steps (the sample is
/// compressed and pushed across the rank boundaries), then every wall stands still.
class SqueezeRelax : public Controller {
 public:
  SqueezeRelax(long squeeze, double speed) : squeeze_(squeeze), speed_(speed) {}
  void control(const SyncData&, const Walls&, long step, double, std::array<double, kNumWalls>& vel,
               StepFlags& f) override {
    for (int k = 0; k < kNumWalls; ++k) vel[k] = (step < squeeze_ && k % 2 == 0) ? speed_ : 0.0;
    f.measure = step % 50 == 0;
  }
 private:
  long squeeze_;
  double speed_;
};

struct Scenario {
  std::vector<Simulation::InitialParticle> parts;
  Box box;
  SimSettings s;
};

/// A generated sand-rubber sample (10 % rubber by mass) placed at 0.9 x its radii and started at
/// full size: it is overlapped, so it expands, rearranges and stays loaded while the walls squeeze.
Scenario make_scenario(double scale, std::uint64_t seed) {
  Scenario sc;
  const SampleSpec spec = test::sample_spec(Vec3(24e-3, 12e-3, 12e-3) * scale, 0.10, 0.42, seed);
  const Sample smp = generate_sample(spec);
  sc.box = spec.box;
  sc.parts = test::initial_particles(smp, 3, 11);  // non-contiguous ids
  sc.s = test::settings(1.0, 1e-4, 0.7);
  sc.s.dt = test::rule_time_step(Comm::self(), sc.s, sc.parts, sc.box, 0.2);
  return sc;
}

State run_scenario(const Comm& comm, const Scenario& sc, const std::string& method, long steps, double threshold,
                   long* rebuilds = nullptr, long* migrated = nullptr, long* repartitions = nullptr) {
  SimSettings s = sc.s;
  s.decomposition = method;
  s.imbalance_threshold = threshold;
  s.check_every = 1;
  Simulation sim(comm, s);
  sim.initialize(sc.parts, Walls::from_box(sc.box));
  SqueezeRelax ctrl(steps / 2, 1.0);
  long mig = 0;
  for (long k = 0; k < steps; ++k) {
    const long before = sim.rebuilds();
    sim.step(ctrl);
    if (sim.rebuilds() != before) mig += sim.domain().stats().migrated;
  }
  if (rebuilds) *rebuilds = sim.rebuilds();
  if (migrated) *migrated = comm.sum(mig);
  if (repartitions) *repartitions = sim.domain().stats().repartitions;
  return gather_state(sim);
}

}  // namespace

TEST(RankInvariance, GhostsGiveEveryPairOncePerOwner) {
  const Comm world = Comm::world();
  const Scenario sc = make_scenario(0.8, 5);
  Simulation sim(world, sc.s);
  sim.initialize(sc.parts, Walls::from_box(sc.box));
  test::FixedWalls c;
  sim.step(c);
  // brute-force pairs within the cut-off from the global set
  const double skin = sc.s.skin;
  std::set<std::pair<ParticleId, ParticleId>> brute;
  for (std::size_t a = 0; a < sc.parts.size(); ++a)
    for (std::size_t b = a + 1; b < sc.parts.size(); ++b) {
      const auto& p = sc.parts[a];
      const auto& q = sc.parts[b];
      if ((p.x - q.x).norm() < p.radius0 + q.radius0 + skin) brute.insert({std::min(p.id, q.id), std::max(p.id, q.id)});
    }
  // every rank: its pairs == brute-force pairs with at least one owned particle, each once
  const auto& ps = sim.particles();
  std::set<ParticleId> owned(ps.id.begin(), ps.id.begin() + static_cast<long>(ps.n_owned()));
  std::set<std::pair<ParticleId, ParticleId>> mine, expect;
  for (std::size_t k = 0; k < sim.pairs().size(); ++k)
    EXPECT_TRUE(mine.insert({ps.id[sim.pairs().i[k]], ps.id[sim.pairs().j[k]]}).second);
  for (const auto& pr : brute)
    if (owned.count(pr.first) || owned.count(pr.second)) expect.insert(pr);
  EXPECT_EQ(mine, expect) << "rank " << world.rank();
  EXPECT_EQ(world.sum(static_cast<long>(ps.n_owned())), static_cast<long>(sc.parts.size()));
}

TEST(RankInvariance, BitIdenticalAtAnyRankCountWithMigrationAndRepartition) {
  const Comm world = Comm::world();
  const Scenario sc = make_scenario(1.0, 7);
  const long steps = 3000;
  long rebuilds = 0, migrated = 0, reparts = 0;
  // METIS, repartitioning whenever imbalance exceeds 1 % (so it happens during the run)
  const State par = run_scenario(world, sc, "metis", steps, 1.01, &rebuilds, &migrated, &reparts);
  // the same on one rank
  const Comm solo = world.split(world.rank() == 0 ? 0 : 1, world.rank());
  State ref;
  if (world.rank() == 0) ref = run_scenario(solo, sc, "cartesian", steps, 1.10);
  if (world.size() >= 3) {
    const Comm two = world.split(world.rank() < 2 ? 0 : 1, world.rank());
    State s2;
    if (world.rank() < 2) s2 = run_scenario(two, sc, "cartesian", steps, 1.05);
    if (world.rank() == 0) EXPECT_TRUE(s2 == ref) << "np=2 (cartesian) differs from np=1";
  }
  if (world.rank() == 0) {
    EXPECT_EQ(par.p.size(), sc.parts.size());
    EXPECT_GT(par.h.size(), 1000u) << "the packing must be loaded (many contacts)";
    EXPECT_TRUE(par == ref) << "np=" << world.size() << " (metis) differs from np=1";
    std::printf("[ info ] %zu particles, %zu contacts, %ld rebuilds, %ld migrated, %ld partitions\n", par.p.size(),
                par.h.size(), rebuilds, migrated, reparts);
    EXPECT_GT(rebuilds, 5);
    if (world.size() > 1) {
      EXPECT_GT(migrated, 0) << "particles must cross rank boundaries";
      EXPECT_GT(reparts, 1) << "the test must exercise repartitioning";
    }
  }
}

TEST(RankInvariance, BitIdenticalWithViscousDashpots) {
  // The viscous effect (issue 7): dashpots on every particle-particle type (the optional law, its
  // velocity terms read ghost velocities) and the damped time step (a global min over the ranks).
  const Comm world = Comm::world();
  Scenario sc = make_scenario(0.8, 11);
  for (ContactType c : {ContactType::SandSand, ContactType::RubberSand, ContactType::RubberRubber}) {
    sc.s.table[c].beta_n = 0.6;
    sc.s.table[c].beta_s = 0.6;
  }
  const double dt_undamped = sc.s.dt;
  sc.s.dt = test::rule_time_step(world, sc.s, sc.parts, sc.box, 0.2);  // on all ranks: the same value
  EXPECT_EQ(sc.s.dt, test::rule_time_step(Comm::self(), sc.s, sc.parts, sc.box, 0.2));
  EXPECT_LT(sc.s.dt, 0.5 * dt_undamped);  // zeta_t = 1.87 x 0.6: factor 0.38
  const long steps = 2000;
  const State par = run_scenario(world, sc, "metis", steps, 1.01);
  const Comm solo = world.split(world.rank() == 0 ? 0 : 1, world.rank());
  State ref;
  if (world.rank() == 0) ref = run_scenario(solo, sc, "cartesian", steps, 1.10);
  if (world.rank() == 0) {
    EXPECT_GT(par.h.size(), 500u) << "the packing must be loaded (many contacts)";
    EXPECT_TRUE(par == ref) << "np=" << world.size() << " (metis) with dashpots differs from np=1";
  }
}

TEST(RankInvariance, ContactCrossingRankBoundaryKeepsItsHistory) {
  // Two spheres pressed between the z walls slide past each other along x, across the middle of
  // the box (the rank boundary at np = 2); Fs and Mr of their contact are compared each step
  // with the same run on one rank.
  const Comm world = Comm::world();
  const double R1 = 0.9e-3, R2 = 0.8e-3;
  const Box box{Vec3(0, -3e-3, -R1 + 2e-6), Vec3(20e-3, 3e-3, R1 + 2 * R2 - 4e-6)};
  auto make = [&](ParticleId id, double R, const Vec3& x, const Vec3& v, const Vec3& w) {
    Simulation::InitialParticle p;
    p.id = id; p.mat = Material::Sand; p.radius0 = R;
    p.mass = sphere_mass(2620, R); p.inertia = sphere_inertia(p.mass, R);
    p.x = x; p.v = v; p.w = w;
    return p;
  };
  std::vector<Simulation::InitialParticle> parts = {
      make(3, R1, Vec3(9.2e-3, 0, 0), Vec3(2.0, 0, 0), Vec3(0, 50, 0)),
      make(8, R2, Vec3(9.2e-3, 0, R1 + R2 - 4e-6), Vec3(2.0, 0, 0), Vec3(0, -80, 0))};
  // filler particles away from the pair so that every rank has something: 3 on the left, 5 on the
  // right, so that the first partition (weighted by particles per cell) puts the cut just ahead
  // of particle 3 (x = 9.2 mm, moving +x) at np = 2
  for (int k = 0; k < 8; ++k) {
    const double x = k < 3 ? 1e-3 + 3.2e-3 * k : 12.6e-3 + 1.6e-3 * (k - 3);
    parts.push_back(make(100 + k, 0.5e-3, Vec3(x, 2.2e-3, 0.8e-3), Vec3::Zero(), Vec3::Zero()));
  }
  SimSettings s = test::settings(1e-8, 1e-4, 0.0);
  s.decomposition = "cartesian";  // the cut across x in the middle of the box at np = 2
  s.table[ContactType::SandSand].mu = 0.3;
  const double dt = 0.2 * std::sqrt(sphere_mass(2620, 0.5e-3) / linear_kn(1e8, 0.5e-3, 0.5e-3));
  s.dt = dt;
  auto trace = [&](const Comm& comm) {
    Simulation sim(comm, s);
    sim.initialize(parts, Walls::from_box(box));
    test::FixedWalls c;
    std::vector<std::array<double, 6>> out;
    std::vector<int> owner_of_3;
    for (int k = 0; k < 4000; ++k) {
      sim.step(c);
      std::vector<PairHistoryEntry> ph;
      std::vector<WallHistoryEntry> wh;
      sim.collect_history(ph, wh);
      std::array<double, 6> v{};
      double found = 0;
      for (const auto& e : ph)
        if (e.lo == 3 && e.hi == 8) { v = {e.h.Fs[0], e.h.Fs[1], e.h.Fs[2], e.h.Mr[0], e.h.Mr[1], e.h.Mr[2]}; found = 1; }
      const auto all = comm.max(std::vector<double>{found > 0 ? static_cast<double>(comm.rank()) : -1.0});
      std::vector<double> vv(v.begin(), v.end());
      // send the values from the rank that has the contact
      std::vector<char> b(reinterpret_cast<char*>(vv.data()), reinterpret_cast<char*>(vv.data()) + 48);
      const auto g = comm.gather_bytes(found > 0 ? b : std::vector<char>{}, 0);
      if (comm.rank() == 0) {
        for (const auto& x : g)
          if (!x.empty()) { std::memcpy(v.data(), x.data(), 48); }
        out.push_back(v);
      }
      bool owns3 = false;
      for (std::size_t a = 0; a < sim.particles().n_owned(); ++a) owns3 |= sim.particles().id[a] == 3;
      owner_of_3.push_back(static_cast<int>(comm.max(owns3 ? static_cast<double>(comm.rank()) : -1.0)));
      (void)all;
    }
    return std::make_pair(out, owner_of_3);
  };
  const auto par = trace(world);
  const Comm solo = world.split(world.rank() == 0 ? 0 : 1, world.rank());
  if (world.rank() == 0) {
    const auto ref = trace(solo);
    ASSERT_EQ(par.first.size(), ref.first.size());
    int crossings = 0;
    for (std::size_t k = 1; k < par.second.size(); ++k) crossings += par.second[k] != par.second[k - 1];
    // the layout puts a cut in particle 3's path at np = 2; at other rank counts the cuts fall
    // where they fall (the history comparison below holds either way)
    std::printf("[ info ] np %d: particle 3 changed owner %d times\n", world.size(), crossings);
    if (world.size() == 2) EXPECT_GE(crossings, 1) << "particle 3 must change owner";
    double fs_max = 0, mr_max = 0;
    for (std::size_t k = 0; k < ref.first.size(); ++k) {
      for (int c = 0; c < 6; ++c) ASSERT_EQ(par.first[k][c], ref.first[k][c]) << "step " << k << " component " << c;
      fs_max = std::max(fs_max, Vec3(ref.first[k][0], ref.first[k][1], ref.first[k][2]).norm());
      mr_max = std::max(mr_max, Vec3(ref.first[k][3], ref.first[k][4], ref.first[k][5]).norm());
    }
    EXPECT_GT(fs_max, 0.0) << "the contact must carry shear force";
    EXPECT_GT(mr_max, 0.0) << "and a rolling moment";
  }
}

TEST(RankInvariance, MetisAndCartesianGiveIdenticalPhysics) {
  const Comm world = Comm::world();
  const Scenario sc = make_scenario(0.8, 9);
  const State a = run_scenario(world, sc, "metis", 800, 1.10);
  const State b = run_scenario(world, sc, "cartesian", 800, 1.10);
  if (world.rank() == 0) EXPECT_TRUE(a == b);
}
