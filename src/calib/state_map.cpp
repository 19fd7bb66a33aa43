#include "dem/calib/state_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dem/core/error.hpp"

namespace dem::calib {

namespace {
constexpr double kMuShift = 0.002;  // interpolation coordinate log(mu + kMuShift): mu = 0 allowed
}

DensityTable DensityTable::from_measurements(double rubber_pct, double sigma_kPa, const std::vector<double>& mu,
                                             const std::vector<double>& e) {
  if (mu.size() != e.size() || mu.size() < 2) throw InputError("density table needs at least two (mu, e) points");
  for (std::size_t i = 1; i < mu.size(); ++i)
    if (!(mu[i] > mu[i - 1])) throw InputError("density table: mu_prep must increase");
  DensityTable t;
  t.rubber_pct = rubber_pct;
  t.sigma_kPa = sigma_kPa;
  t.mu = mu;
  t.e_raw = e;
  t.e = e;
  // friction can only loosen the packing; seed noise may break that: running maximum
  for (std::size_t i = 1; i < t.e.size(); ++i) t.e[i] = std::max(t.e[i], t.e[i - 1]);
  if (!(t.e_max() > t.e_min()))
    throw InputError("density table at RC " + std::to_string(rubber_pct) +
                     " %: preparation friction does not change the void ratio (e_min = e_max = " +
                     std::to_string(t.e_min()) + "); the generation porosity is too dense for the protocol");
  return t;
}

double DensityTable::Dr_of(double e_dem) const { return 100.0 * (e_max() - e_dem) / (e_max() - e_min()); }

double DensityTable::mu_for(double Dr_pct, bool& clamped) const {
  const double et = e_max() - Dr_pct / 100.0 * (e_max() - e_min());
  clamped = false;
  if (et <= e.front()) {
    clamped = et < e.front() - 1e-12;
    return mu.front();
  }
  if (et >= e.back()) {
    clamped = et > e.back() + 1e-12;
    // the first mu that reaches e_max (the plateau of high friction)
    for (std::size_t i = 0; i < e.size(); ++i)
      if (e[i] >= e.back()) return mu[i];
    return mu.back();
  }
  for (std::size_t i = 0; i + 1 < e.size(); ++i) {
    if (et >= e[i] && et <= e[i + 1] && e[i + 1] > e[i]) {
      const double u0 = std::log(mu[i] + kMuShift), u1 = std::log(mu[i + 1] + kMuShift);
      const double u = u0 + (et - e[i]) / (e[i + 1] - e[i]) * (u1 - u0);
      return std::max(0.0, std::exp(u) - kMuShift);
    }
  }
  return mu.back();
}

double rate_reference(const std::vector<std::optional<double>>& rates, double ref) {
  double slowest = std::numeric_limits<double>::infinity();
  for (const auto& r : rates)
    if (r) slowest = std::min(slowest, *r);
  if (!std::isfinite(slowest)) return 0;
  return ref > 0 ? ref : slowest;
}

std::vector<double> rate_factors(const std::vector<std::optional<double>>& rates, double ref_in) {
  std::vector<double> f(rates.size(), 1.0);
  const double ref = rate_reference(rates, ref_in);
  if (!(ref > 0)) return f;
  for (std::size_t i = 0; i < rates.size(); ++i)
    if (rates[i]) f[i] = *rates[i] / ref;
  return f;
}

std::vector<double> box_for_slenderness(const std::vector<double>& box_mm, double h_over_d) {
  std::vector<double> b = box_mm;
  b.at(0) = h_over_d * 0.5 * (b.at(1) + b.at(2));
  return b;
}

}  // namespace dem::calib
