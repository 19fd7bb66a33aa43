// The per-pair results (PairList::F, Fn) are written only on the steps that read them (issue 8:
// statistics only at output steps). Checked here: the dynamics are the same bits either way; every
// step that reads them (observer, measure, health) sees the current ones; a reader on a step that did
// not store them fails loudly instead of reading stale forces.
#include <gtest/gtest.h>

#include <cstring>
#include <stdexcept>

#include "../test_util.hpp"
#include "dem/contact/contact_kernel.hpp"
#include "dem/particles/sample_generator.hpp"
#include "dem/stats/micro_stats.hpp"

using namespace dem;

namespace {

struct Outcome {
  std::vector<double> state;     ///< x, v, w, f, t of every particle, then every pair history
  std::vector<double> observed;  ///< per observe step: every active contact's fn and f, in list order
  std::vector<double> contact_force_sums;  ///< measure steps: the reduced sum of |F|
  long observe_calls = 0;
  bool current_at_end = false;
  bool reader_threw_at_end = false;
  bool live_reader_threw_at_end = false;
  long live_differs = 0;  ///< observe steps where the statistics read live differ from those of the copied network
};

/// Every statistic and both PDFs as one vector of doubles.
std::vector<double> flat(const MicroStats& m) {
  std::vector<double> v;
  for (const auto& [name, x] : m.columns()) v.push_back(x);
  v.insert(v.end(), m.pdf_fn.begin(), m.pdf_fn.end());
  v.insert(v.end(), m.pdf_ft.begin(), m.pdf_ft.end());
  return v;
}

Outcome simulate(bool store_always, SimdLevel level) {
  const SampleSpec spec = test::sample_spec(Vec3(12e-3, 8e-3, 8e-3), 0.2, 0.40, 5);
  const Sample smp = generate_sample(spec);
  const std::vector<Simulation::InitialParticle> parts = test::initial_particles(smp);
  set_simd_level(level);
  SimSettings s = test::settings(1.0, 1e-4, 0.7);
  s.dt = test::rule_time_step(Comm::self(), s, parts, spec.box, 0.2);
  s.health.check_every = 37;  // health steps that are not observe steps
  s.store_pair_results = store_always;
  Simulation sim(Comm::self(), s);
  sim.initialize(parts, Walls::from_box(spec.box));
  Outcome r;
  sim.set_observer([&](Simulation& sm) {
    ++r.observe_calls;
    const LocalNetwork net = local_network(sm);  // throws if the results were not stored this step
    const std::vector<double> stored = flat(compute_micro_stats(Comm::self(), net, 1e-6, StatsSettings{}));
    const std::vector<double> live = flat(compute_micro_stats(Comm::self(), sm, 1e-6, StatsSettings{}));
    if (stored.size() != live.size() || std::memcmp(stored.data(), live.data(), live.size() * sizeof(double)) != 0)
      ++r.live_differs;
    for (const auto& c : net.contacts) {
      r.observed.push_back(c.fn);
      r.observed.insert(r.observed.end(), c.f.data(), c.f.data() + 3);
    }
  });
  test::FixedWalls c(25);  // measure + observe every 25 steps
  for (int k = 0; k < 302; ++k) {
    sim.step(c);
    if (sim.last_sync().measured) r.contact_force_sums.push_back(sim.last_sync().sum_contact_force.value());
  }
  const auto& ps = sim.particles();
  for (std::size_t a = 0; a < ps.n_owned(); ++a)
    for (const Vec3* v : {&ps.x[a], &ps.v[a], &ps.w[a], &ps.f[a], &ps.t[a]}) r.state.insert(r.state.end(), v->data(), v->data() + 3);
  for (std::size_t k = 0; k < sim.pairs().size(); ++k) {
    const auto& h = sim.pairs().hist[k];
    r.state.insert(r.state.end(), h.Fs.data(), h.Fs.data() + 3);
    r.state.insert(r.state.end(), h.Mr.data(), h.Mr.data() + 3);
  }
  r.current_at_end = sim.pairs().results_current;
  try {
    (void)local_network(sim);
  } catch (const std::logic_error&) {
    r.reader_threw_at_end = true;
  }
  try {
    (void)compute_micro_stats(Comm::self(), sim, 1e-6, StatsSettings{});
  } catch (const std::logic_error&) {
    r.live_reader_threw_at_end = true;
  }
  set_simd_level(SimdLevel::Avx512vl);
  return r;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST(PairResults, StoredOnlyOnReadingStepsWithTheSameDynamicsAndTheSameObservations) {
  for (SimdLevel level : {SimdLevel::Scalar, SimdLevel::Avx2}) {
    if (level > simd_cpu_level()) continue;
    SCOPED_TRACE(simd_level_name(level));
    const Outcome always = simulate(true, level);
    const Outcome lazy = simulate(false, level);
    ASSERT_EQ(always.observe_calls, 12);  // steps 25, 50, ..., 300
    EXPECT_EQ(lazy.observe_calls, always.observe_calls);
    ASSERT_GT(always.observed.size(), 12u * 4u * 100u);  // a loaded packing: > 100 contacts observed each time
    EXPECT_TRUE(same_bits(lazy.state, always.state)) << "storing the results changed the dynamics";
    EXPECT_TRUE(same_bits(lazy.observed, always.observed)) << "an observe step saw other forces";
    ASSERT_EQ(always.contact_force_sums.size(), 12u);
    EXPECT_EQ(lazy.contact_force_sums, always.contact_force_sums) << "a measure step saw other forces";
    // step 301 ends the loop: neither a health (37 k) nor an observe step (25 k)
    EXPECT_TRUE(always.current_at_end);
    EXPECT_FALSE(always.reader_threw_at_end);
    EXPECT_FALSE(lazy.current_at_end);
    EXPECT_TRUE(lazy.reader_threw_at_end) << "a reader after a non-storing step must not get stale forces";
    EXPECT_TRUE(lazy.live_reader_threw_at_end) << "the live statistics after a non-storing step read stale forces";
    EXPECT_FALSE(always.live_reader_threw_at_end);
    EXPECT_EQ(always.live_differs, 0) << "statistics read live differ from those of the copied network";
    EXPECT_EQ(lazy.live_differs, 0);
  }
}
