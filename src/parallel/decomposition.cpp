#include "dem/parallel/decomposition.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "dem/core/error.hpp"

namespace dem {

CellGrid CellGrid::covering(const Box& region, double reach) {
  CellGrid g;
  g.lo = region.lo;
  const Vec3 ext = region.size();
  for (int a = 0; a < 3; ++a) {
    g.dim[a] = std::max(1, static_cast<int>(std::floor(ext[a] / reach)));
    g.cell[a] = ext[a] / g.dim[a];
  }
  return g;
}

std::array<int, 3> CellGrid::coord(const Vec3& x) const {
  std::array<int, 3> c;
  for (int a = 0; a < 3; ++a) {
    const int k = static_cast<int>(std::floor((x[a] - lo[a]) / cell[a]));
    c[a] = std::clamp(k, 0, dim[a] - 1);
  }
  return c;
}

Box CellGrid::cell_box(int c) const {
  const auto k = coord_of(c);
  Box b;
  for (int a = 0; a < 3; ++a) {
    // Boundary cells extend to infinity (particles outside the grid are clamped into them).
    b.lo[a] = k[a] == 0 ? -1e300 : lo[a] + k[a] * cell[a];
    b.hi[a] = k[a] == dim[a] - 1 ? 1e300 : lo[a] + (k[a] + 1) * cell[a];
  }
  return b;
}

std::vector<int> RcbDecomposition::partition(const CellGrid& grid, const std::vector<double>& weights,
                                             int nparts) const {
  std::vector<int> owner(grid.ncells(), 0);
  // Recursive bisection of the brick [lo, hi) of cell coordinates among parts [p0, p0 + np).
  std::function<void(std::array<int, 3>, std::array<int, 3>, int, int)> rec =
      [&](std::array<int, 3> lo, std::array<int, 3> hi, int p0, int np) {
        if (np == 1) {
          for (int z = lo[2]; z < hi[2]; ++z)
            for (int y = lo[1]; y < hi[1]; ++y)
              for (int x = lo[0]; x < hi[0]; ++x) owner[grid.index(x, y, z)] = p0;
          return;
        }
        // Cut the longest axis (in physical length) that has at least 2 cells.
        int axis = -1;
        double best = -1;
        for (int a = 0; a < 3; ++a) {
          const double len = (hi[a] - lo[a]) * grid.cell[a];
          if (hi[a] - lo[a] >= 2 && len > best) { best = len; axis = a; }
        }
        if (axis < 0) throw InputError("decomposition: " + std::to_string(np) + " ranks but a brick of one cell; "
                                       "use fewer ranks or a larger sample");
        const int nl = np / 2;
        std::vector<double> slab(hi[axis] - lo[axis], 0.0);
        for (int z = lo[2]; z < hi[2]; ++z)
          for (int y = lo[1]; y < hi[1]; ++y)
            for (int x = lo[0]; x < hi[0]; ++x) {
              const int c[3] = {x, y, z};
              slab[c[axis] - lo[axis]] += weights[grid.index(x, y, z)] + 1e-9;
            }
        const double total = std::accumulate(slab.begin(), slab.end(), 0.0);
        const double target = total * nl / np;
        double acc = 0.0;
        int cut = 1;
        double best_err = 1e300;
        for (int k = 1; k < static_cast<int>(slab.size()); ++k) {
          acc += slab[k - 1];
          const double err = std::fabs(acc - target);
          if (err < best_err) { best_err = err; cut = k; }
        }
        auto hl = hi; hl[axis] = lo[axis] + cut;
        auto lr = lo; lr[axis] = lo[axis] + cut;
        rec(lo, hl, p0, nl);
        rec(lr, hi, p0 + nl, np - nl);
      };
  if (nparts > grid.ncells())
    throw InputError("decomposition: " + std::to_string(nparts) + " ranks for only " + std::to_string(grid.ncells()) +
                     " cells; use fewer ranks or a larger sample");
  rec({0, 0, 0}, grid.dim, 0, nparts);
  return owner;
}

std::vector<int> MetisDecomposition::partition(const CellGrid& grid, const std::vector<double>& weights,
                                               int nparts) const {
  const int n = grid.ncells();
  if (nparts == 1) return std::vector<int>(n, 0);
  if (nparts > n)
    throw InputError("decomposition: " + std::to_string(nparts) + " ranks for only " + std::to_string(n) +
                     " cells; use fewer ranks or a larger sample");
  std::vector<idx_t> xadj(n + 1, 0), adj, adjw, vw(n);
  double wmax = 0, wsum = 0;
  for (double w : weights) {
    wmax = std::max(wmax, w);
    wsum += w;
  }
  // METIS weights are integers (idx_t: 32 bits in Debian's build) and METIS sums them: resolve the
  // largest cell to 1e6 but keep the total below 5e8 (a 14k-cell grid at 1e6 per cell overflowed
  // and METIS returned partitions 2-12x out of balance)
  const double scale = wmax > 0 ? std::min(1e6 / wmax, 5e8 / wsum) : 1.0;
  for (int c = 0; c < n; ++c) vw[c] = 1 + static_cast<idx_t>(std::llround(weights[c] * scale));
  for (int c = 0; c < n; ++c) {
    const auto k = grid.coord_of(c);
    for (int a = 0; a < 3; ++a)
      for (int s = -1; s <= 1; s += 2) {
        auto q = k;
        q[a] += s;
        if (q[a] < 0 || q[a] >= grid.dim[a]) continue;
        const int d = grid.index(q[0], q[1], q[2]);
        adj.push_back(d);
        // Ghost traffic across the face grows with the particles on both sides.
        adjw.push_back(1 + static_cast<idx_t>(std::llround(0.5 * (weights[c] + weights[d]) * scale * 0.1)));
      }
    xadj[c + 1] = static_cast<idx_t>(adj.size());
  }
  idx_t nv = n, ncon = 1, np = nparts, objval = 0;
  std::vector<idx_t> part(n);
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_CONTIG] = 1;
  options[METIS_OPTION_SEED] = 12345;
  options[METIS_OPTION_NUMBERING] = 0;
  const int rc = METIS_PartGraphKway(&nv, &ncon, xadj.data(), adj.data(), vw.data(), nullptr, adjw.data(), &np,
                                     nullptr, nullptr, options, &objval, part.data());
  if (rc != METIS_OK) throw Error("METIS_PartGraphKway failed with code " + std::to_string(rc));
  std::vector<int> owner(part.begin(), part.end());
  // METIS may leave a part empty on tiny graphs; fall back to bisection then.
  std::vector<int> count(nparts, 0);
  for (int o : owner) ++count[o];
  for (int c : count)
    if (c == 0) return RcbDecomposition().partition(grid, weights, nparts);
  return owner;
}

std::unique_ptr<Decomposition> make_decomposition(const std::string& method) {
  if (method == "cartesian") return std::make_unique<RcbDecomposition>();
  if (method == "metis") return std::make_unique<MetisDecomposition>();
  throw InputError("decomposition.method '" + method + "' is not 'cartesian' or 'metis'");
}

double imbalance(const std::vector<int>& owner, const std::vector<double>& weights, int nparts) {
  std::vector<double> w(nparts, 0.0);
  for (std::size_t c = 0; c < owner.size(); ++c) w[owner[c]] += weights[c];
  const double tot = std::accumulate(w.begin(), w.end(), 0.0);
  if (tot <= 0) return 1.0;
  return *std::max_element(w.begin(), w.end()) / (tot / nparts);
}

}  // namespace dem
