// The shearing stage's controller (dem/sim/stages.hpp) under a restart: a stage rebuilt from its
// saved state on the walls of a later step steers the walls exactly as the uninterrupted stage.
#include <gtest/gtest.h>

#include <array>

#include "dem/sim/simulation.hpp"
#include "dem/sim/stages.hpp"

using namespace dem;

namespace {
Walls box(double lx) {
  Box b;
  b.lo = Vec3::Zero();
  b.hi = Vec3(lx, 1.0, 1.0);
  return Walls::from_box(b);
}

constexpr double kRate = 0.4;         // axial strain rate [1/s]
constexpr double kVmaxBase = 1e-6;    // servo.v_max [m/s]
constexpr double kPlatenFactor = 2.0; // servo.v_max_platen_factor

ShearStage stage_on(const Walls& w) {
  return ShearStage(0, w, 1e5, 1.0, kRate, 10.0, 0.5, {}, 0.5, kVmaxBase, kPlatenFactor, 0.0, Cadence{});
}
}  // namespace

TEST(ShearStage, ServoCapFollowsThePlatenSpeedAtTheStartOfShearing) {
  const ShearStage s = stage_on(box(1.0));
  EXPECT_EQ(s.servo_cap(), kPlatenFactor * (0.5 * kRate * 1.0));
}

TEST(ShearStage, RestartedStageKeepsTheCapOfTheStageStart) {
  const ShearStage first = stage_on(box(1.0));
  // a restart at 8 % axial strain: the stage is made on the shortened sample, then loaded
  ShearStage resumed = stage_on(box(0.92));
  ASSERT_NE(resumed.servo_cap(), first.servo_cap());
  resumed.load(first.save());
  EXPECT_EQ(resumed.servo_cap(), first.servo_cap());
}

TEST(ShearStage, RestartedStageSteersTheWallsAsTheUninterruptedOne) {
  // no wall contacts: every lateral servo asks for its cap (the walls close in on the sample)
  const Walls now = box(0.92);
  ShearStage first = stage_on(box(1.0));
  ShearStage resumed = stage_on(now);
  resumed.load(first.save());
  SyncData d;
  std::array<double, kNumWalls> v1{}, v2{};
  StepFlags f1, f2;
  first.control(d, now, 1000, 1e-6, v1, f1);
  resumed.control(d, now, 1000, 1e-6, v2, f2);
  for (int k = 0; k < kNumWalls; ++k) EXPECT_EQ(v1[k], v2[k]) << "wall " << k;
  EXPECT_EQ(v1[4], first.servo_cap());
}
