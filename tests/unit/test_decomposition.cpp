// Issue 3: both decompositions balance a realistic cell grid. The grid is the one of the standard
// benchmark (40k spheres of ~1.5 mm in 80 x 39.1 x 39.1 mm: 40 x 19 x 19 cells of one ghost
// reach) with a few particles per cell, and a mixture-like grid where a tenth of the cells carry
// five times the cost. Regression: METIS vertex weights scaled to 1e6 per cell summed past the
// 32-bit idx_t and METIS returned partitions 1.8-12x out of balance (decomp.sh, standard packing).
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "dem/parallel/decomposition.hpp"

using namespace dem;

namespace {

CellGrid grid(int nx, int ny, int nz) {
  Box b;
  b.lo = Vec3::Zero();
  b.hi = Vec3(0.080, 0.0391, 0.0391);
  CellGrid g = CellGrid::covering(b, 0.080 / nx);
  EXPECT_EQ(g.dim[0], nx);
  g.dim = {nx, ny, nz};
  g.cell = Vec3(0.080 / nx, 0.0391 / ny, 0.0391 / nz);
  return g;
}

void check(const Decomposition& d, const CellGrid& g, const std::vector<double>& w, int np, double max_imb) {
  SCOPED_TRACE(d.name() + " np " + std::to_string(np));
  const auto owner = d.partition(g, w, np);
  ASSERT_EQ(static_cast<int>(owner.size()), g.ncells());
  std::set<int> parts(owner.begin(), owner.end());
  EXPECT_EQ(static_cast<int>(parts.size()), np) << "every rank gets cells";
  EXPECT_GE(*parts.begin(), 0);
  EXPECT_LT(*parts.rbegin(), np);
  const double imb = imbalance(owner, w, np);
  std::printf("[decomp] %-9s np %2d: imbalance %.3f\n", d.name().c_str(), np, imb);
  EXPECT_LT(imb, max_imb);
}

}  // namespace

TEST(Decomposition, BalancesTheStandardBenchmarkGrid) {
  const CellGrid g = grid(40, 19, 19);  // 14,440 cells
  std::mt19937_64 rng(7);
  std::poisson_distribution<int> n(2.8);  // ~40k particles
  std::vector<double> w(g.ncells());
  for (auto& x : w) x = 5.0 * n(rng);  // cost ~ particles x (1 + pairs per particle)
  for (int np : {2, 3, 4, 8, 16}) {
    check(MetisDecomposition(), g, w, np, 1.035);  // METIS's own tolerance is 3 %
    check(RcbDecomposition(), g, w, np, 1.15);
  }
}

TEST(Decomposition, MetisBalancesUnevenCost) {
  const CellGrid g = grid(14, 7, 7);  // the mixture's coarse grid (reach set by the rubber)
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> w(g.ncells());
  for (auto& x : w) x = (u(rng) < 0.1 ? 5.0 : 1.0) * (20.0 + 10.0 * u(rng));
  for (int np : {2, 3, 4, 8}) check(MetisDecomposition(), g, w, np, 1.08);
}
