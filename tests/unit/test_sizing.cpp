// The loop's budget from its seed scatter (dem/calib/sizing.hpp): the floor of a mean, the samples
// a resolve asks for, the pooling over tests, and the caps.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/calib/sizing.hpp"

using namespace dem::calib;

TEST(Sizing, SampleSdIsTheUnbiasedOne) {
  EXPECT_DOUBLE_EQ(sample_sd({1.0, 3.0}), std::sqrt(2.0));
  EXPECT_EQ(sample_sd({2.0}), 0.0);
}

TEST(Sizing, FloorOfAMeanFallsAsOneOverRootK) {
  EXPECT_DOUBLE_EQ(resolve_floor(4.0, 1), 8.0);
  EXPECT_DOUBLE_EQ(resolve_floor(4.0, 4), 4.0);
  // (2 x 4 / 5)^2 = 2.56: three samples, not two
  EXPECT_EQ(samples_for(4.0, 5.0), 3);
  EXPECT_LE(resolve_floor(4.0, 3), 5.0);
  EXPECT_GT(resolve_floor(4.0, 2), 5.0);
  EXPECT_EQ(samples_for(0.0, 5.0), 1);
}

TEST(Sizing, PoolsTheTestsAndTakesTheStricterQuantity) {
  // q: sqrt((3^2 + 5^2)/2) = 4.12 % -> (2 x 4.12 / 5)^2 = 2.72 -> 3; eps_v: 0.1 -> (2 x 0.1 / 0.2)^2 = 1
  std::vector<TestScatter> t = {{"A", 3.0, 0.1, true}, {"B", 5.0, 0.1, true}};
  Sizing s = choose_samples(t, 3, 5.0, 0.2, 1, 16, 100, 40, 0);
  EXPECT_NEAR(s.sd_q_pct, std::sqrt(17.0), 1e-12);
  EXPECT_EQ(s.samples, 3);
  EXPECT_TRUE(s.resolvable);
  EXPECT_EQ(s.simulations, 40 + 3 * 100);
  EXPECT_LE(s.floor_q_pct, 5.0);
  // eps_v stricter: 0.3 % scatter, 0.2 % resolve -> (3)^2 = 9
  t[0].sd_v_pct = t[1].sd_v_pct = 0.3;
  EXPECT_EQ(choose_samples(t, 3, 5.0, 0.2, 1, 16, 100, 40, 0).samples, 9);
  // never fewer than the configured seeds
  EXPECT_EQ(choose_samples({{"A", 0.1, 0.01, true}}, 3, 5.0, 0.2, 4, 16, 100, 40, 0).samples, 4);
}

TEST(Sizing, ACapBelowTheNeedIsNotResolvable) {
  const std::vector<TestScatter> t = {{"A", 10.0, 0.1, true}};  // (2 x 10 / 5)^2 = 16 samples
  Sizing s = choose_samples(t, 3, 5.0, 0.2, 1, 8, 100, 40, 0);
  EXPECT_FALSE(s.resolvable);
  EXPECT_EQ(s.samples_needed, 16);
  EXPECT_NE(s.why.find("diagnosis.max_samples = 8"), std::string::npos) << s.why;
  EXPECT_NE(s.why.find("not resolvable at this budget"), std::string::npos);
  // the simulation cap: (1000 - 40) / 100 = 9 samples at most
  s = choose_samples(t, 3, 5.0, 0.2, 1, 32, 100, 40, 1000);
  EXPECT_FALSE(s.resolvable);
  EXPECT_NE(s.why.find("run.max_simulations = 1000"), std::string::npos) << s.why;
  EXPECT_EQ(s.simulations_needed, 40 + 16 * 100);
  EXPECT_TRUE(choose_samples(t, 3, 5.0, 0.2, 1, 32, 100, 40, 1640).resolvable);
}

TEST(Sizing, IsotropicTestsCountForEpsvOnly) {
  Sizing s = choose_samples({{"S", 4.0, 0.1, true}, {"I", 0.0, 0.5, false}}, 3, 5.0, 0.2, 1, 64, 10, 0, 0);
  EXPECT_DOUBLE_EQ(s.sd_q_pct, 4.0);
  EXPECT_NEAR(s.sd_v_pct, std::sqrt((0.01 + 0.25) / 2), 1e-12);
}
