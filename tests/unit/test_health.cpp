// Numerical fault detectors (issue 9, dem/sim/health.hpp) and the hardened readers: unit tests of
// the rank-local kernels, the deterministic merge, the KE and servo rules.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dem/calib/calib_config.hpp"
#include "dem/config/config.hpp"
#include "dem/core/error.hpp"
#include "dem/io/timeseries.hpp"
#include "dem/neighbor/pair_list.hpp"
#include "dem/particles/particle_store.hpp"
#include "dem/sim/health.hpp"

using namespace dem;

namespace {
Walls unit_box() {
  Box b;
  b.lo = Vec3::Zero();
  b.hi = Vec3::Constant(1.0);
  return Walls::from_box(b);
}
}  // namespace

TEST(Health, CleanStateReportsNothing) {
  ParticleStore ps;
  ps.add_owned(3, Material::Sand, 0.1, 1000, Vec3(0.5, 0.5, 0.5), Vec3(0.1, 0, 0));
  ps.add_owned(7, Material::Sand, 0.1, 1000, Vec3(0.2, 0.5, 0.5));
  HealthReport r;
  scan_particles(ps, unit_box(), true, r);
  scan_walls(unit_box(), r);
  EXPECT_EQ(r.faults(), 0);
  EXPECT_EQ(r.describe(), "");
  EXPECT_GT(r.kinetic_energy.value(), 0.0);
  EXPECT_EQ(r.max_ke_id, 3);
}

TEST(Health, NonFiniteNamesSmallestIdAndField) {
  ParticleStore ps;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ps.add_owned(9, Material::Sand, 0.1, 1000, Vec3(0.5, 0.5, 0.5), Vec3(nan, 0, 0));
  ps.add_owned(4, Material::Rubber, 0.1, 1000, Vec3(0.5, 0.2, 0.5), Vec3::Zero(), Vec3(0, std::numeric_limits<double>::infinity(), 0));
  HealthReport r;
  scan_particles(ps, unit_box(), true, r);
  const auto& rec = r.rec[static_cast<int>(FaultKind::NonFinite)];
  EXPECT_EQ(rec.count, 2);
  EXPECT_NE(rec.text.find("particle 4 has a non-finite angular velocity w = (0, inf, 0) rad/s"), std::string::npos)
      << rec.text;
  // the non-finite particles are left out of the kinetic energy (no throw from the exact sum)
  EXPECT_EQ(r.kinetic_energy.value(), 0.0);
}

TEST(Health, OutsideNamesTheWall) {
  ParticleStore ps;
  ps.add_owned(5, Material::Sand, 0.1, 1000, Vec3(0.5, 1.25, 0.5));
  HealthReport r;
  scan_particles(ps, unit_box(), false, r);
  const auto& rec = r.rec[static_cast<int>(FaultKind::Outside)];
  ASSERT_EQ(rec.count, 1);
  EXPECT_NE(rec.text.find("particle 5 at x = (0.5, 1.25, 0.5) m"), std::string::npos) << rec.text;
  EXPECT_NE(rec.text.find("beyond wall y+ (at 1 m) by 0.25 m"), std::string::npos) << rec.text;
}

TEST(Health, WallsCrossedOrNaN) {
  Walls w = unit_box();
  w.pos[3] = -0.5;                                        // y+ below y-
  w.vel[4] = std::numeric_limits<double>::infinity();     // z-
  HealthReport r;
  scan_walls(w, r);
  const auto& rec = r.rec[static_cast<int>(FaultKind::Wall)];
  EXPECT_EQ(rec.count, 2);
  EXPECT_NE(rec.text.find("wall y+ (at -0.5 m) is not above wall y-"), std::string::npos) << rec.text;
}

TEST(Health, OverlapOncePerPairAndWall) {
  ParticleStore ps;
  ps.add_owned(1, Material::Sand, 0.1, 1000, Vec3(0.5, 0.5, 0.5));
  ps.add_owned(2, Material::Sand, 0.1, 1000, Vec3(0.62, 0.5, 0.5));   // overlap 0.08 = 0.8 R
  ps.add_owned(3, Material::Sand, 0.1, 1000, Vec3(0.5, 0.5, 0.95));   // wall z+ overlap 0.05 = 0.5 R
  PairList pl;
  pl.add(1, 0, ps.id);
  WallContactList wl;
  wl.p = {2};
  wl.wall = {5};
  HealthReport r;
  scan_contacts(ps, pl, wl, unit_box(), 0.4, r);
  const auto& rec = r.rec[static_cast<int>(FaultKind::Overlap)];
  ASSERT_EQ(rec.count, 2);
  EXPECT_NE(rec.text.find("contact 1-2 (ss) overlaps by 0.08 m = 0.8 of the smaller radius 0.1 m"), std::string::npos)
      << rec.text;
  HealthReport off;
  scan_contacts(ps, pl, wl, unit_box(), 0.0, off);
  EXPECT_EQ(off.faults(), 0);
  HealthReport pair_only;
  scan_contacts(ps, pl, wl, unit_box(), 0.6, pair_only);
  EXPECT_EQ(pair_only.rec[static_cast<int>(FaultKind::Overlap)].count, 1);
  HealthReport wall_only;
  scan_contacts(ps, PairList{}, wl, unit_box(), 0.4, wall_only);
  EXPECT_EQ(wall_only.rec[static_cast<int>(FaultKind::Overlap)].count, 1);
  EXPECT_NE(wall_only.rec[3].text.find("contact 3-wall z+ overlaps by 0.05 m = 0.5 of the radius 0.1 m"),
            std::string::npos) << wall_only.rec[3].text;
}

TEST(Health, MergeIsOrderIndependentAndSerialises) {
  HealthReport a, b;
  a.rec[0].offer(12, 1, "twelve");
  a.rec[0].offer(30, 0, "thirty");
  b.rec[0].offer(8, 2, "eight");
  a.kinetic_energy.add(1.5);
  b.kinetic_energy.add(2.25);
  b.max_ke = 2.0;
  b.max_ke_id = 44;
  HealthReport ab = a, ba = b;
  ab.merge(HealthReport::from_bytes(b.to_bytes()));
  ba.merge(HealthReport::from_bytes(a.to_bytes()));
  EXPECT_EQ(ab.rec[0].count, 3);
  EXPECT_EQ(ab.rec[0].text, "eight");
  EXPECT_EQ(ab.describe(), ba.describe());
  EXPECT_EQ(ab.kinetic_energy.value(), 3.75);
  EXPECT_EQ(ba.max_ke_id, 44);
  EXPECT_EQ(ab.max_ke_id, 44);
}

TEST(Health, KineticEnergyRule) {
  HealthSettings s;  // growth 100, floor speed 1 m/s
  const double M = 2.0;  // floor 1/2 M v^2 = 1 J
  EXPECT_EQ(kinetic_energy_fault(s, 99.0, M, -1), "");     // below 100 x the floor
  EXPECT_NE(kinetic_energy_fault(s, 101.0, M, -1), "");    // above, no previous check
  EXPECT_EQ(kinetic_energy_fault(s, 900.0, M, 10.0), "");  // 90 x the previous check
  const std::string m = kinetic_energy_fault(s, 2000.0, M, 10.0);
  EXPECT_NE(m.find("kinetic energy 2000 J is 200 x its running reference 10 J"), std::string::npos) << m;
  s.ke_growth = 0;
  EXPECT_EQ(kinetic_energy_fault(s, 1e30, M, 1.0), "");
}

TEST(Health, ServoWatchBudget) {
  ServoWatch w(0.1, 100);
  for (long s = 0; s < 100; ++s) w.update(s, 2, 100e3, 80e3);  // 20 % off for 100 steps: still within budget
  EXPECT_EQ(w.out_since(2), 0);
  w.update(99, 1, 100e3, 95e3);  // another axis in tolerance
  EXPECT_EQ(w.out_since(1), -1);
  try {
    w.update(100, 2, 100e3, 80e3);
    FAIL() << "no fault after the budget";
  } catch (const NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("servo of the z walls (sigma3) did not reach its target 100 kPa within "
                     "faults.servo_max_steps = 100 steps: measured 80 kPa"), std::string::npos) << m;
  }
  ServoWatch back(0.1, 100);
  back.update(0, 2, 100e3, 80e3);
  back.update(50, 2, 100e3, 100e3);  // back in tolerance resets the count
  EXPECT_EQ(back.out_since(2), -1);
  EXPECT_NO_THROW(back.update(120, 2, 100e3, 80e3));
}

TEST(Health, TimeSeriesRecordRejectsBadSizes) {
  TimeSeries t;
  t.add({{"step", 1.0}, {"eps1", 0.5}}, {0.1, 0.2}, {0.3, 0.4});
  t.add({{"step", 2.0}, {"eps1", 0.7}}, {0.5, 0.6}, {0.7, 0.8});
  const auto b = t.to_bytes();
  EXPECT_EQ(TimeSeries::from_bytes(b).to_bytes(), b);
  for (std::size_t cut = 1; cut < b.size(); cut += 7) {
    std::vector<char> c(b.begin(), b.begin() + static_cast<long>(cut));
    EXPECT_THROW(TimeSeries::from_bytes(c), InputError) << "cut at " << cut;
  }
  std::vector<char> huge = b;
  huge[0] = static_cast<char>(0xff);  // column count 2^8 - 1 + ...
  huge[7] = static_cast<char>(0x7f);
  EXPECT_THROW(TimeSeries::from_bytes(huge), InputError);
  std::vector<char> trailing = b;
  trailing.push_back(0);
  EXPECT_THROW(TimeSeries::from_bytes(trailing), InputError);
}

TEST(Health, ConfigTextMustBeUtf8) {
  // toml11 3.7 read past the end of its buffer on these (fuzz_config_toml): a truncated two-byte
  // sequence in a literal string, and the same at the very end of the text
  for (const std::string bad : {std::string("'\xd7'"), std::string("[output]\ndir = '\xd7'\n"), std::string("a = 1 # \xe2\x82"),
                                std::string("x = \"\xc0\xaf\""), std::string("x = \"\xed\xa0\x80\""), std::string("x = \"\xf4\x90\x80\x80\"")}) {
    try {
      (void)Config::from_string(bad, "t.toml");
      ADD_FAILURE() << "accepted non-UTF-8 text of " << bad.size() << " bytes";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("UTF-8"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("t.toml: line "), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(calib::CalibConfig::from_string("'\xd7'", "c.toml"), InputError);
  Config c;
  EXPECT_THROW(c.set_override("output.dir='\xd7'"), InputError);
  // well-formed UTF-8 of every length is read: 2 (σ), 3 (€) and 4 bytes (U+1F600)
  const Config ok = Config::from_string("# σ3 = 100 kPa\n[output]\ndir = \"σ€\xf0\x9f\x98\x80\"\n");
  EXPECT_EQ(ok.get_string("output.dir"), "σ€\xf0\x9f\x98\x80");
}

TEST(Health, ConfigNestingAndStringRoundTrip) {
  EXPECT_THROW(Config::from_string("[sample]\nsand_psd = " + std::string(40, '[') + std::string(40, ']') + "\n"),
               InputError);
  Config c;
  EXPECT_THROW(c.set_override("sample.sand_psd=" + std::string(30, '[') + std::string(30, ']')), InputError);
  // brackets inside strings and comments do not count
  const Config s = Config::from_string("# [[[[[[[[[[[[[[[[[[[[\n[output]\ndir = \"[[[[[[[[[[[[[[[[[[[[[[\"\n");
  EXPECT_EQ(s.get_string("output.dir"), std::string(22, '['));
  Config q;
  q.set("output.dir", std::string("a\x01" "b\"c\\d\te"));
  const Config back = Config::from_string(q.to_toml());
  EXPECT_EQ(back.get_string("output.dir"), q.get_string("output.dir"));
}
