#include "dem/neighbor/pair_list.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "dem/core/error.hpp"
#include "dem/particles/particle_store.hpp"

namespace dem {

void PairList::clear() {
  i.clear(); j.clear(); hist.clear(); active.clear(); type.clear();
  F.clear(); Fn.clear();
  results_current = false;
}

namespace {
/// Grow v to n elements with 1/16 headroom, not the doubling of resize (the lists change by a few
/// per cent between rebuilds).
template <class T>
void fit(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) v.reserve(n + n / 16);
  v.resize(n);
}
}  // namespace

void PairList::resize_results() {
  const std::size_t n = i.size();
  fit(hist, n);
  fit(active, n);
  fit(F, n);
  fit(Fn, n);
  results_current = false;
}

void PairList::require_results(const char* reader) const {
  if (!results_current)
    throw std::logic_error(std::string(reader) +
                           ": the per-pair forces were not stored by the last contact-kernel call (the kernel "
                           "stores them only on steps that read them: measure, observe, health; "
                           "SimSettings::store_pair_results for every step)");
}

void WallContactList::clear() {
  p.clear(); wall.clear(); hist.clear(); active.clear(); F.clear(); T.clear(); Fn.clear(); kn.clear();
}

void WallContactList::resize_results() {
  const std::size_t n = p.size();
  hist.resize(n);
  active.resize(n, 0);
  F.resize(n); T.resize(n); Fn.resize(n); kn.resize(n);
}

namespace {

double split_radius(const ParticleStore& ps) {
  std::vector<double> r(ps.radius.begin(), ps.radius.end());
  if (r.empty()) return 0.0;
  auto mid = r.begin() + static_cast<long>(r.size() / 2);
  std::nth_element(r.begin(), mid, r.end());
  const double limit = 1.5 * *mid;
  double rs = 0.0;
  for (double x : ps.radius)
    if (x <= limit) rs = std::max(rs, x);
  return rs;
}

}  // namespace

void build_pair_list(const ParticleStore& ps, double skin, PairList& out, NeighborStats* stats) {
  const std::size_t before = out.size();
  out.clear();
  out.i.reserve(before + before / 16);  // about the last list's size, not a doubling
  out.j.reserve(before + before / 16);
  const std::size_t n = ps.size();
  const std::size_t nown = ps.n_owned();
  if (n == 0) return;
  const double r_split = split_radius(ps);
  double r_max = 0.0;
  Vec3 lo = ps.x[0], hi = ps.x[0];
  for (std::size_t a = 0; a < n; ++a) {
    r_max = std::max(r_max, ps.radius[a]);
    lo = lo.cwiseMin(ps.x[a]);
    hi = hi.cwiseMax(ps.x[a]);
  }
  // Bin size: the small-small reach, enlarged if the grid would hold far more bins than particles.
  double h = 2.0 * r_split + skin;
  const Vec3 ext = (hi - lo).cwiseMax(Vec3::Constant(1e-12));
  while ((std::floor(ext.x() / h) + 1) * (std::floor(ext.y() / h) + 1) * (std::floor(ext.z() / h) + 1) >
         8.0 * static_cast<double>(n) + 64.0)
    h *= 1.25;
  int dim[3];
  double inv[3];
  for (int a = 0; a < 3; ++a) {
    dim[a] = std::max(1, static_cast<int>(std::floor(ext[a] / h)));
    inv[a] = dim[a] / ext[a];  // bin edge = ext/dim >= h
  }
  auto bin_coord = [&](const Vec3& x, int a) {
    int c = static_cast<int>((x[a] - lo[a]) * inv[a]);
    return std::clamp(c, 0, dim[a] - 1);
  };
  const std::size_t nbins = static_cast<std::size_t>(dim[0]) * dim[1] * dim[2];
  std::vector<std::int32_t> bin_of(n), bin_start(nbins + 1, 0), items(n);
  for (std::size_t a = 0; a < n; ++a) {
    const int b = (bin_coord(ps.x[a], 2) * dim[1] + bin_coord(ps.x[a], 1)) * dim[0] + bin_coord(ps.x[a], 0);
    bin_of[a] = b;
    ++bin_start[b + 1];
  }
  for (std::size_t b = 0; b < nbins; ++b) bin_start[b + 1] += bin_start[b];
  {
    std::vector<std::int32_t> fill(bin_start.begin(), bin_start.end() - 1);
    for (std::size_t a = 0; a < n; ++a) items[fill[bin_of[a]]++] = static_cast<std::int32_t>(a);
  }
  std::size_t cand = 0, n_large = 0;
  auto is_large = [&](std::size_t a) { return ps.radius[a] > r_split; };
  auto scan = [&](std::size_t a, int range, bool small_only_partner) {
    const int cx = bin_coord(ps.x[a], 0), cy = bin_coord(ps.x[a], 1), cz = bin_coord(ps.x[a], 2);
    const Vec3& xa = ps.x[a];
    const double ra = ps.radius[a];
    const bool a_owned = a < nown;
    for (int z = std::max(0, cz - range); z <= std::min(dim[2] - 1, cz + range); ++z)
      for (int y = std::max(0, cy - range); y <= std::min(dim[1] - 1, cy + range); ++y) {
        const int row = (z * dim[1] + y) * dim[0];
        const int b0 = bin_start[row + std::max(0, cx - range)];
        const int b1 = bin_start[row + std::min(dim[0] - 1, cx + range) + 1];
        for (int q = b0; q < b1; ++q) {
          const std::size_t b = static_cast<std::size_t>(items[q]);
          if (b == a) continue;
          const bool b_owned = b < nown;
          const bool b_large = is_large(b);
          if (small_only_partner) {
            // a is small and owned: small partners only (large ones find a themselves);
            // owned-owned pairs once (b > a), owned-ghost always.
            if (b_large || (b_owned && b < a)) continue;
          } else {
            // a is large (owned or ghost): at least one owned; large-large once (b > a).
            if (!a_owned && !b_owned) continue;
            if (b_large && b < a) continue;
          }
          ++cand;
          const double rc = ra + ps.radius[b] + skin;
          if ((ps.x[b] - xa).squaredNorm() < rc * rc) out.add(static_cast<std::int32_t>(a), static_cast<std::int32_t>(b), ps.id);
        }
      }
  };
  const double bin_edge = std::min({ext.x() / dim[0], ext.y() / dim[1], ext.z() / dim[2]});
  for (std::size_t a = 0; a < n; ++a) {
    if (is_large(a)) {
      ++n_large;
      const int range = static_cast<int>(std::ceil((ps.radius[a] + r_max + skin) / bin_edge));
      scan(a, range, false);
    } else if (a < nown) {
      scan(a, 1, true);
    }
  }
  out.resize_results();
  if (stats) {
    stats->candidates = cand;
    stats->pairs = out.size();
    stats->n_large = n_large;
    stats->bin_size = bin_edge;
  }
}

void build_pair_list_brute(const ParticleStore& ps, double skin, PairList& out) {
  out.clear();
  const std::size_t n = ps.size(), nown = ps.n_owned();
  for (std::size_t a = 0; a < nown; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (b == a || (b < nown && b < a)) continue;
      const double rc = ps.radius[a] + ps.radius[b] + skin;
      if ((ps.x[b] - ps.x[a]).squaredNorm() < rc * rc)
        out.add(static_cast<std::int32_t>(a), static_cast<std::int32_t>(b), ps.id);
    }
  out.resize_results();
}

void sort_pairs_by_id(const ParticleStore& ps, PairList& pairs) {
  const std::size_t n = ps.size(), np = pairs.size();
  if (np == 0) {
    pairs.type.clear();
    return;
  }
  // rank of every local particle in global-id order
  std::vector<std::int32_t> by_id(n), rank(n);
  std::iota(by_id.begin(), by_id.end(), 0);
  std::sort(by_id.begin(), by_id.end(), [&](std::int32_t a, std::int32_t b) { return ps.id[a] < ps.id[b]; });
  for (std::size_t r = 0; r < n; ++r) rank[by_id[r]] = static_cast<std::int32_t>(r);
  // counting sort by rank of i, then sort each bucket by rank of j
  std::vector<std::int32_t> start(n + 1, 0), order(np);
  for (std::size_t k = 0; k < np; ++k) ++start[rank[pairs.i[k]] + 1];
  for (std::size_t r = 0; r < n; ++r) start[r + 1] += start[r];
  {
    std::vector<std::int32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < np; ++k) order[fill[rank[pairs.i[k]]]++] = static_cast<std::int32_t>(k);
  }
  for (std::size_t r = 0; r < n; ++r)
    if (start[r + 1] - start[r] > 1)
      std::sort(order.begin() + start[r], order.begin() + start[r + 1],
                [&](std::int32_t a, std::int32_t b) { return rank[pairs.j[a]] < rank[pairs.j[b]]; });
  {
    std::vector<std::int32_t> tmp(np);
    for (std::size_t k = 0; k < np; ++k) tmp[k] = pairs.i[order[k]];
    pairs.i.swap(tmp);
    for (std::size_t k = 0; k < np; ++k) tmp[k] = pairs.j[order[k]];
    pairs.j.swap(tmp);
  }
  // no history yet: the rebuild attaches it after this sort (HistoryMap::attach)
  std::fill(pairs.hist.begin(), pairs.hist.end(), ContactHistory{});
  std::fill(pairs.active.begin(), pairs.active.end(), std::uint8_t{0});
  pairs.type.resize(np);
  for (std::size_t k = 0; k < np; ++k)
    pairs.type[k] = static_cast<std::uint8_t>(pair_type(ps.mat[pairs.i[k]], ps.mat[pairs.j[k]]));
}

double max_displacement(const ParticleStore& ps) {
  double m2 = 0.0;
  for (std::size_t a = 0; a < ps.n_owned(); ++a) m2 = std::max(m2, (ps.x[a] - ps.x_ref[a]).squaredNorm());
  return std::sqrt(m2);
}

}  // namespace dem
