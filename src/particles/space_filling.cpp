#include "dem/particles/space_filling.hpp"

#include <algorithm>
#include <numeric>

namespace dem {

namespace {
std::uint64_t spread(std::uint64_t v) {  // 21 bits -> every third bit
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffull;
  v = (v | v << 16) & 0x1f0000ff0000ffull;
  v = (v | v << 8) & 0x100f00f00f00f00full;
  v = (v | v << 4) & 0x10c30c30c30c30c3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}
}  // namespace

std::vector<std::int32_t> morton_order(const std::vector<Vec3>& x) {
  std::vector<std::int32_t> perm(x.size());
  std::iota(perm.begin(), perm.end(), 0);
  if (x.empty()) return perm;
  Vec3 lo = x[0], hi = x[0];
  for (const auto& p : x) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(1e-300));
  const double scale = static_cast<double>((1u << 21) - 1);
  std::vector<std::uint64_t> key(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) {
    std::uint64_t c[3];
    for (int a = 0; a < 3; ++a) c[a] = static_cast<std::uint64_t>((x[k][a] - lo[a]) / ext[a] * scale);
    key[k] = spread(c[0]) | (spread(c[1]) << 1) | (spread(c[2]) << 2);
  }
  std::stable_sort(perm.begin(), perm.end(), [&](std::int32_t a, std::int32_t b) { return key[a] < key[b]; });
  return perm;
}

}  // namespace dem
