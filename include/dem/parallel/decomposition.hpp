#pragma once
/// Domain decomposition behind one interface: a regular grid of cells (edge >= the ghost reach)
/// covering the sample, and a map cell -> rank. Two implementations (issue 3 item 1):
///  - "cartesian": recursive coordinate bisection of the cell grid into bricks, cut where the
///    cell weights balance;
///  - "metis": METIS k-way partition of the cell graph (vertex weight = cell cost, edge weight =
///    ghost traffic across the shared face).
/// The partition functions are pure (no MPI): rank 0 computes, the Domain broadcasts.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "dem/core/types.hpp"

namespace dem {

struct CellGrid {
  Vec3 lo = Vec3::Zero();
  Vec3 cell = Vec3::Ones();  ///< cell edge per axis
  std::array<int, 3> dim{1, 1, 1};

  /// Grid over `region` with cells of edge >= reach.
  static CellGrid covering(const Box& region, double reach);
  int ncells() const { return dim[0] * dim[1] * dim[2]; }
  std::array<int, 3> coord(const Vec3& x) const;  ///< clamped into the grid
  int index(int ix, int iy, int iz) const { return (iz * dim[1] + iy) * dim[0] + ix; }
  int cell_of(const Vec3& x) const { const auto c = coord(x); return index(c[0], c[1], c[2]); }
  std::array<int, 3> coord_of(int c) const { return {c % dim[0], (c / dim[0]) % dim[1], c / (dim[0] * dim[1])}; }
  Box cell_box(int c) const;
  Box region() const { Box b; b.lo = lo; b.hi = lo + Vec3(cell.x() * dim[0], cell.y() * dim[1], cell.z() * dim[2]); return b; }
  bool operator==(const CellGrid& o) const { return lo == o.lo && cell == o.cell && dim == o.dim; }
};

class Decomposition {
 public:
  virtual ~Decomposition() = default;
  /// Map every cell to a part in [0, nparts), balancing `weights` (one per cell, >= 0).
  virtual std::vector<int> partition(const CellGrid& grid, const std::vector<double>& weights, int nparts) const = 0;
  virtual std::string name() const = 0;
};

class RcbDecomposition : public Decomposition {
 public:
  std::vector<int> partition(const CellGrid& grid, const std::vector<double>& weights, int nparts) const override;
  std::string name() const override { return "cartesian"; }
};

class MetisDecomposition : public Decomposition {
 public:
  std::vector<int> partition(const CellGrid& grid, const std::vector<double>& weights, int nparts) const override;
  std::string name() const override { return "metis"; }
};

/// "cartesian" or "metis" (config decomposition.method).
std::unique_ptr<Decomposition> make_decomposition(const std::string& method);

/// max part weight / mean part weight of a map.
double imbalance(const std::vector<int>& owner, const std::vector<double>& weights, int nparts);

/// Distance from a point to a box (0 inside).
inline double distance_to_box(const Vec3& x, const Box& b) {
  const Vec3 d = (b.lo - x).cwiseMax(x - b.hi).cwiseMax(Vec3::Zero());
  return d.norm();
}

}  // namespace dem
