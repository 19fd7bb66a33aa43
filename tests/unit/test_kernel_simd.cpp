// Every SIMD level of the pair kernel and the integrator the CPU has (AVX2, AVX-512VL) gives exactly the scalar
// kernel's bits (forces, torques, histories), on a loaded sand-rubber packing with sliding and
// rolling contacts, over many steps.
#include <gtest/gtest.h>

#include <cstring>

#include "../test_util.hpp"
#include "dem/contact/contact_kernel.hpp"
#include "dem/particles/sample_generator.hpp"

using namespace dem;

TEST(KernelSimd, SameBitsAsScalar) {
  if (simd_level() == SimdLevel::Scalar)
    GTEST_SKIP() << "no AVX2 on this CPU (or DEM_SIMD=scalar / DEM_NO_SIMD set): only the scalar kernel runs";
  const SampleSpec spec = test::sample_spec(Vec3(16e-3, 10e-3, 10e-3), 0.2, 0.40, 3);
  const Sample smp = generate_sample(spec);
  const std::vector<Simulation::InitialParticle> parts = test::initial_particles(smp);
  auto run = [&](SimdLevel level) {
    set_simd_level(level);
    SimSettings s = test::settings(1.0, 1e-4, 0.7);
    s.dt = test::rule_time_step(Comm::self(), s, parts, spec.box, 0.2);
    Simulation sim(Comm::self(), s);
    sim.initialize(parts, Walls::from_box(spec.box));
    test::FixedWalls c;
    long sliding = 0;
    for (int k = 0; k < 400; ++k) sim.step(c);
    const auto& ps = sim.particles();
    std::vector<double> out;
    for (std::size_t a = 0; a < ps.n_owned(); ++a)
      for (const Vec3* v : {&ps.x[a], &ps.v[a], &ps.w[a], &ps.f[a], &ps.t[a]}) out.insert(out.end(), v->data(), v->data() + 3);
    for (std::size_t k = 0; k < sim.pairs().size(); ++k) {
      const auto& h = sim.pairs().hist[k];
      out.insert(out.end(), h.Fs.data(), h.Fs.data() + 3);
      out.insert(out.end(), h.Mr.data(), h.Mr.data() + 3);
      sliding += sim.pairs().active[k];
    }
    set_simd_level(SimdLevel::Avx512vl);
    EXPECT_GT(sliding, 500);
    return out;
  };
  const auto ref = run(SimdLevel::Scalar);
  const SimdLevel best = simd_level();
  for (SimdLevel l : {SimdLevel::Avx2, SimdLevel::Avx512vl}) {
    if (l > best) break;
    const auto a = run(l);
    ASSERT_EQ(a.size(), ref.size());
    EXPECT_EQ(std::memcmp(a.data(), ref.data(), a.size() * sizeof(double)), 0)
        << simd_level_name(l) << " and scalar kernels differ";
  }
}
