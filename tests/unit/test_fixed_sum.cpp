// FixedSum::to_fixed is the library's exact conversion static_cast<Int128>(ldexp(x, 64)) without
// the library calls: the two must agree on every term, including signs, tiny and huge magnitudes,
// integers at the 2^53 and 2^64 boundaries, and random terms over the whole exponent range.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "dem/core/fixed_sum.hpp"

using dem::FixedSum;

namespace {
FixedSum::Int reference(double x) { return static_cast<FixedSum::Int>(std::ldexp(x, FixedSum::kFracBits)); }
}  // namespace

TEST(FixedSum, ConversionEqualsLdexpCast) {
  std::vector<double> xs = {0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1.5, -1.5, 0x1p-64, -0x1p-64, 0x1p-65, -0x1p-65,
                            0x1.8p-64, -0x1.8p-64, std::numeric_limits<double>::denorm_min(),
                            -std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                            0x1p53, 0x1p53 + 2, -0x1p53, 0x1p63, -0x1p63, 0x1p62 + 1024, 8.99e18, -8.99e18,
                            1.0 - 0x1p-53, -(1.0 - 0x1p-53), 3.14159, -2.71828e-7, 123456789.123, -1e-19};
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> mant(-1.0, 1.0);
  std::uniform_int_distribution<int> ex(-80, 62);
  for (int k = 0; k < 200000; ++k) xs.push_back(std::ldexp(mant(rng), ex(rng)));
  for (double x : xs) {
    ASSERT_TRUE(FixedSum::to_fixed(x) == reference(x)) << "x = " << x;
  }
}

TEST(FixedSum, OrderIndependentSum) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::vector<double> t(10000);
  for (auto& v : t) v = u(rng) * std::pow(10.0, static_cast<int>(u(rng)) % 9);
  FixedSum a, b;
  for (double v : t) a.add(v);
  for (auto it = t.rbegin(); it != t.rend(); ++it) b.add(*it);
  EXPECT_TRUE(a == b);
  EXPECT_THROW(a.add(std::nan("")), dem::NumericalError);
  EXPECT_THROW(a.add(1e19), dem::NumericalError);
}
