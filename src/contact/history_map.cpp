#include "dem/contact/history_map.hpp"

#include <algorithm>

#include "dem/particles/particle_store.hpp"

namespace dem {

const ContactHistory* HistoryMap::find_pair(ParticleId a, ParticleId b) const {
  auto it = pairs_.find(Key{std::min(a, b), std::max(a, b)});
  return it == pairs_.end() ? nullptr : &it->second;
}

const ContactHistory* HistoryMap::find_wall(ParticleId id, int wall) const {
  auto it = walls_.find(Key{id, wall});
  return it == walls_.end() ? nullptr : &it->second;
}

void HistoryMap::collect(const ParticleStore& ps, const PairList& pairs, const WallContactList& walls) {
  for (std::size_t k = 0; k < pairs.size(); ++k)
    if (pairs.active[k]) pairs_.emplace(Key{ps.id[pairs.i[k]], ps.id[pairs.j[k]]}, pairs.hist[k]);
  for (std::size_t k = 0; k < walls.size(); ++k)
    if (walls.active[k]) walls_.emplace(Key{ps.id[walls.p[k]], walls.wall[k]}, walls.hist[k]);
}

void HistoryMap::attach(const ParticleStore& ps, PairList& pairs, WallContactList& walls) const {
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

std::vector<PairHistoryEntry> HistoryMap::pair_entries() const {
  std::vector<PairHistoryEntry> v;
  v.reserve(pairs_.size());
  for (const auto& [k, h] : pairs_) v.push_back({k.a, k.b, h});
  std::sort(v.begin(), v.end(), [](const auto& x, const auto& y) { return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi; });
  return v;
}

std::vector<WallHistoryEntry> HistoryMap::wall_entries() const {
  std::vector<WallHistoryEntry> v;
  v.reserve(walls_.size());
  for (const auto& [k, h] : walls_) v.push_back({k.a, k.b, h});
  std::sort(v.begin(), v.end(), [](const auto& x, const auto& y) { return x.id != y.id ? x.id < y.id : x.wall < y.wall; });
  return v;
}

}  // namespace dem
