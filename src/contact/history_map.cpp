#include "dem/contact/history_map.hpp"

#include <algorithm>
#include <stdexcept>

#include "dem/particles/particle_store.hpp"

namespace dem {

namespace {

bool less_pair(const PairHistoryEntry& x, const PairHistoryEntry& y) {
  return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi;
}
bool same_pair(const PairHistoryEntry& x, const PairHistoryEntry& y) { return x.lo == y.lo && x.hi == y.hi; }
bool less_wall(const WallHistoryEntry& x, const WallHistoryEntry& y) {
  return x.id != y.id ? x.id < y.id : x.wall < y.wall;
}
bool same_wall(const WallHistoryEntry& x, const WallHistoryEntry& y) { return x.id == y.id && x.wall == y.wall; }

/// v[0, n) is sorted and duplicate-free; v[n, end) was appended in arrival order. Afterwards v is
/// sorted and duplicate-free, and a key present in both keeps the entry of the prefix (the first
/// added), one within the tail its first arrival. In place: the tail is sorted stably, its new keys
/// merged into the prefix from the back (no second copy of the array).
template <class E, class Less, class Same>
void seal_entries(std::vector<E>& v, std::size_t n, Less less, Same same) {
  if (n == v.size()) return;
  if (!std::is_sorted(v.begin() + static_cast<long>(n), v.end(), less))  // collect adds in list order: sorted
    std::stable_sort(v.begin() + static_cast<long>(n), v.end(), less);
  // drop tail keys already in the prefix or repeated in the tail
  std::size_t w = n;
  for (std::size_t k = n; k < v.size(); ++k) {
    if (w > n && same(v[w - 1], v[k])) continue;
    if (std::binary_search(v.begin(), v.begin() + static_cast<long>(n), v[k], less)) continue;
    v[w++] = v[k];
  }
  v.resize(w);
  std::inplace_merge(v.begin(), v.begin() + static_cast<long>(n), v.end(), less);
}

}  // namespace

void HistoryMap::release() {
  clear();
  std::vector<PairHistoryEntry>().swap(pairs_);
  std::vector<WallHistoryEntry>().swap(walls_);
}

void HistoryMap::insert(const PairHistoryEntry& e) {
  pairs_.push_back({std::min(e.lo, e.hi), std::max(e.lo, e.hi), e.h});
  sealed_ = false;
}

void HistoryMap::insert(const WallHistoryEntry& e) {
  walls_.push_back(e);
  sealed_ = false;
}

void HistoryMap::seal() const {
  if (sealed_) return;
  seal_entries(pairs_, n_sorted_pairs_, less_pair, same_pair);
  seal_entries(walls_, n_sorted_walls_, less_wall, same_wall);
  n_sorted_pairs_ = pairs_.size();
  n_sorted_walls_ = walls_.size();
  sealed_ = true;
}

const ContactHistory* HistoryMap::find_pair(ParticleId a, ParticleId b) const {
  seal();
  const PairHistoryEntry key{std::min(a, b), std::max(a, b), {}};
  auto it = std::lower_bound(pairs_.begin(), pairs_.end(), key, less_pair);
  return it != pairs_.end() && same_pair(*it, key) ? &it->h : nullptr;
}

const ContactHistory* HistoryMap::find_wall(ParticleId id, int wall) const {
  seal();
  const WallHistoryEntry key{id, wall, {}};
  auto it = std::lower_bound(walls_.begin(), walls_.end(), key, less_wall);
  return it != walls_.end() && same_wall(*it, key) ? &it->h : nullptr;
}

void HistoryMap::collect(const ParticleStore& ps, const PairList& pairs, const WallContactList& walls) {
  for (std::size_t k = 0; k < pairs.size(); ++k)
    if (pairs.active[k]) insert(PairHistoryEntry{ps.id[pairs.i[k]], ps.id[pairs.j[k]], pairs.hist[k]});
  for (std::size_t k = 0; k < walls.size(); ++k)
    if (walls.active[k]) insert(WallHistoryEntry{ps.id[walls.p[k]], walls.wall[k], walls.hist[k]});
}

void HistoryMap::attach(const ParticleStore& ps, PairList& pairs, WallContactList& walls) const {
  seal();
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const ContactHistory* h = find_pair(ps.id[pairs.i[k]], ps.id[pairs.j[k]]);
    pairs.active[k] = h != nullptr;
    pairs.hist[k] = h ? *h : ContactHistory{};
  }
  for (std::size_t k = 0; k < walls.size(); ++k) {
    const ContactHistory* h = find_wall(ps.id[walls.p[k]], walls.wall[k]);
    walls.active[k] = h != nullptr;
    walls.hist[k] = h ? *h : ContactHistory{};
  }
}

}  // namespace dem
