// Issue 6 (found by the job-script restart test): a checkpoint written by N ranks must read back
// (its checksum included) on any rank count. It failed for N > 1: every rank added the hash of its
// time-series bytes to the checksum, but only rank 0 holds the time series, so N - 1 hashes of an
// empty buffer went into the written checksum and none into the one recomputed on reading.
// Runs under mpiexec -n 1, 2, 3 with the other mpi tests.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>

#include "../test_util.hpp"
#include "dem/config/config.hpp"
#include "dem/io/checkpoint.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;

TEST(Checkpoint, WrittenOnAnyRankCountReadsBackWithItsChecksum) {
  const Comm world = Comm::world();
  const SampleSpec spec = test::sample_spec(Vec3(16e-3, 8e-3, 8e-3), 0.10, 0.42, 7);
  const Sample smp = generate_sample(spec);
  const std::vector<Simulation::InitialParticle> parts = test::initial_particles(smp);
  SimSettings s = test::settings(1.0, 1e-4, 0.7);
  Simulation sim(world, s);
  sim.initialize(parts, Walls::from_box(spec.box));
  sim.set_dt(stable_time_step(world, sim.particles(), s.table, 0.2));
  test::FixedWalls c;
  for (int k = 0; k < 300; ++k) sim.step(c);  // contacts with shear history

  TimeSeries series;
  if (world.is_master()) series.add({{"step", 300.0}, {"eps1", 0.25}});
  CheckpointMeta m;
  m.step = sim.step_count();
  m.time = sim.time();
  m.dt = sim.dt();
  m.wall_pos = sim.walls().pos;
  m.stage = "shear";
  m.stage_state = {1.0, 2.0};  // (a stage always saves some state)
  m.config_toml = "";
  m.code_version = "test";
  const std::string path = "checkpoint_rank_count_np" + std::to_string(world.size()) + ".h5";
  write_checkpoint(sim, m, series, path);

  std::vector<PairHistoryEntry> ph;
  std::vector<WallHistoryEntry> wh;
  sim.collect_history(ph, wh);
  const long n_pairs = world.sum(static_cast<long>(ph.size()));
  ASSERT_GT(n_pairs, 0) << "the scenario should have contacts with history";

  CheckpointData d;
  ASSERT_NO_THROW(d = read_checkpoint(path)) << "written on " << world.size() << " rank(s)";
  EXPECT_EQ(static_cast<long>(d.particles.size()), static_cast<long>(parts.size()));
  EXPECT_EQ(static_cast<long>(d.pairs.size()), n_pairs);
  EXPECT_EQ(d.meta.step, 300);
  ASSERT_EQ(d.series.rows(), 1u);
  EXPECT_EQ(d.series.column("eps1").back(), 0.25);
  // the particles read back are the ones this rank owns, bit for bit
  std::map<ParticleId, Vec3> x;
  for (const auto& p : d.particles) x[p.id] = p.x;
  const auto& ps = sim.particles();
  for (std::size_t a = 0; a < ps.n_owned(); ++a) {
    ASSERT_TRUE(x.count(ps.id[a]));
    EXPECT_TRUE(x[ps.id[a]] == ps.x[a]) << "particle " << ps.id[a];
  }
  world.barrier();
  if (world.is_master()) std::filesystem::remove(path);
}
