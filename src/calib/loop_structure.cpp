// The structure of a residual over tests (loop_report.hpp).
#include <algorithm>
#include <cmath>
#include <functional>
#include <numeric>

#include "loop_report.hpp"

namespace dem::calib::loop {

Json residual_structure(const std::vector<TestInfo>& tests, const std::vector<int>& idx, const std::vector<TestResidual>& res) {
  Json j = Json::object();
  // against sigma3, density and rubber content: correlation and slope of the per-test bias
  struct F {
    const char* name;
    std::function<double(const TestInfo&)> f;
  };
  const std::vector<F> factors = {{"sigma3_kPa", [](const TestInfo& t) { return t.lab->sigma3_kPa; }},
                                  {"Dr_pct", [](const TestInfo& t) { return t.Dr_lab; }},
                                  {"rubber_pct", [](const TestInfo& t) { return t.lab->rubber_pct; }}};
  for (const auto& fac : factors) {
    Json fj = Json::object();
    for (int q = 0; q < 2; ++q) {
      std::vector<double> xs, ys;
      for (std::size_t k = 0; k < idx.size(); ++k) {
        const TestResidual& r = res[k];
        if (q == 1 && r.r2.empty()) continue;
        xs.push_back(fac.f(tests[idx[k]]));
        ys.push_back(q == 0 ? r.bias1 : r.bias2);
      }
      if (xs.size() < 3) continue;
      const double mx = std::accumulate(xs.begin(), xs.end(), 0.0) / xs.size();
      const double my = std::accumulate(ys.begin(), ys.end(), 0.0) / ys.size();
      double sxx = 0, sxy = 0, syy = 0;
      for (std::size_t k = 0; k < xs.size(); ++k) {
        sxx += (xs[k] - mx) * (xs[k] - mx);
        sxy += (xs[k] - mx) * (ys[k] - my);
        syy += (ys[k] - my) * (ys[k] - my);
      }
      if (sxx <= 0) continue;
      Json e = Json::object();
      e["slope_per_unit"] = sxy / sxx;
      e["correlation"] = (syy > 0) ? sxy / std::sqrt(sxx * syy) : 0.0;
      e["n_tests"] = xs.size();
      fj[q == 0 ? "bias_1" : "bias_2"] = e;
    }
    j[fac.name] = fj;
  }
  // against strain (or stress for isotropic tests): mean signed residual in the thirds of each grid
  Json sj = Json::object();
  for (int q = 0; q < 2; ++q) {
    std::vector<double> third(3, 0.0);
    std::vector<int> cnt(3, 0);
    for (const auto& r : res) {
      const auto& v = q == 0 ? r.r1 : r.r2;
      for (std::size_t k = 0; k < v.size(); ++k) {
        const int b = std::min(2, static_cast<int>(3 * k / v.size()));
        third[b] += v[k];
        ++cnt[b];
      }
    }
    for (int b = 0; b < 3; ++b) third[b] = cnt[b] ? third[b] / cnt[b] : 0.0;
    sj[q == 0 ? "quantity_1_thirds" : "quantity_2_thirds"] = third;
  }
  j["along_the_grid"] = sj;
  return j;
}

}  // namespace dem::calib::loop
