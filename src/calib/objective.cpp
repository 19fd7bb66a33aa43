#include "dem/calib/objective.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dem::calib {

double interp(const std::vector<double>& x, const std::vector<double>& y, double xq) {
  if (x.empty()) return 0.0;
  if (xq <= x.front()) return y.front();
  if (xq >= x.back()) return y.back();
  const auto it = std::upper_bound(x.begin(), x.end(), xq);
  const std::size_t i = static_cast<std::size_t>(it - x.begin());
  const double x0 = x[i - 1], x1 = x[i];
  if (x1 <= x0) return y[i];
  const double t = (xq - x0) / (x1 - x0);
  return y[i - 1] + t * (y[i] - y[i - 1]);
}

std::vector<SimResult> mean_curves(const std::vector<SimResult>& runs, std::size_t per_group) {
  if (per_group == 0 || runs.size() % per_group != 0)
    throw std::invalid_argument("mean_curves: " + std::to_string(runs.size()) + " results are not groups of " + std::to_string(per_group));
  if (per_group == 1) return runs;
  std::vector<SimResult> out;
  for (std::size_t g = 0; g < runs.size(); g += per_group) {
    SimResult m = runs[g];
    if (!m.ok) throw std::invalid_argument("mean_curves: a failed simulation (" + m.error + ")");
    const double n = static_cast<double>(per_group);
    for (std::size_t j = 1; j < per_group; ++j) {
      const SimResult& r = runs[g + j];
      if (!r.ok || r.kind != m.kind) throw std::invalid_argument("mean_curves: group members differ in kind or failed");
      for (std::size_t k = 0; k < m.x.size(); ++k) {
        m.y1[k] += interp(r.x, r.y1, m.x[k]);
        m.y2[k] += interp(r.x, r.y2, m.x[k]);
      }
      m.e_iso += r.e_iso;
      m.p_iso_kPa += r.p_iso_kPa;
      m.inertial_number += r.inertial_number;
    }
    for (std::size_t k = 0; k < m.x.size(); ++k) {
      m.y1[k] /= n;
      m.y2[k] /= n;
    }
    m.e_iso /= n;
    m.p_iso_kPa /= n;
    m.inertial_number /= n;
    m.key.clear();
    m.cached = false;
    out.push_back(std::move(m));
  }
  return out;
}

void loading_envelope(const std::vector<double>& p, const std::vector<double>& e, std::vector<double>& pe,
                      std::vector<double>& ee) {
  pe.clear();
  ee.clear();
  double pmax = -1e300;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p[i] > pmax) {
      pmax = p[i];
      pe.push_back(p[i]);
      ee.push_back(e[i]);
    }
  }
}

TestTarget make_target(const LabTest& t, const CalibConfig& c) {
  TestTarget tt;
  tt.lab = &t;
  tt.shear = t.is_shear();
  if (tt.shear) {
    const double hi = std::min(c.eps1_max_pct, t.eps1_pct.back());
    for (double e = c.eps1_min_pct; e <= hi + 1e-9; e += c.eps1_step_pct) tt.grid.push_back(e);
    if (tt.grid.empty()) tt.grid.push_back(std::min(c.eps1_min_pct, hi));
    for (double e : tt.grid) {
      tt.meas1.push_back(interp(t.eps1_pct, t.q_kPa, e) / t.sigma3_kPa);
      tt.meas2.push_back(interp(t.eps1_pct, t.epsv_pct, e));
    }
  } else {
    std::vector<double> pe, ee;
    loading_envelope(t.p_kPa, t.void_ratio, pe, ee);
    const double p0 = std::max(pe.front(), std::min(t.sigma3_kPa, pe.back() / 1.5));
    const double p1 = pe.back();
    const int n = c.iso_points;
    for (int k = 0; k < n; ++k) tt.grid.push_back(p0 * std::pow(p1 / p0, static_cast<double>(k) / (n - 1)));
    // interpolate e linearly in log p
    std::vector<double> lp(pe.size());
    for (std::size_t i = 0; i < pe.size(); ++i) lp[i] = std::log(pe[i]);
    tt.e_ref = interp(lp, ee, std::log(tt.grid.front()));
    for (double p : tt.grid) {
      const double e = interp(lp, ee, std::log(p));
      tt.meas1.push_back(100.0 * (tt.e_ref - e) / (1.0 + tt.e_ref));
    }
  }
  return tt;
}

Scales make_scales(const std::vector<TestTarget>& cal) {
  double sq = 0, sv = 0, se = 0;
  long nq = 0, ne = 0;
  for (const auto& t : cal) {
    if (t.shear) {
      for (std::size_t k = 0; k < t.grid.size(); ++k) {
        sq += t.meas1[k] * t.meas1[k];
        sv += t.meas2[k] * t.meas2[k];
        ++nq;
      }
    } else {
      for (double v : t.meas1) {
        se += v * v;
        ++ne;
      }
    }
  }
  Scales s;
  s.q = nq ? std::max(std::sqrt(sq / nq), 0.1) : 1.0;
  s.v = nq ? std::max(std::sqrt(sv / nq), 0.2) : 1.0;
  s.e = ne ? std::max(std::sqrt(se / ne), 0.2) : 1.0;
  return s;
}

TestResidual residual(const TestTarget& t, const std::vector<const SimResult*>& sims, const Scales& s,
                      const CalibConfig& c) {
  TestResidual r;
  const std::size_t n = t.grid.size();
  r.sim1.assign(n, 0.0);
  if (t.shear) r.sim2.assign(n, 0.0);
  int used = 0;
  for (const SimResult* sr : sims) {
    if (!sr->ok || sr->x.size() < 2) {
      r.failed = true;
      r.error = sr->error.empty() ? "simulation gave no curve" : sr->error;
      continue;
    }
    ++used;
    for (std::size_t k = 0; k < n; ++k) {
      r.sim1[k] += interp(sr->x, t.shear ? sr->y1 : sr->y2, t.grid[k]);
      if (t.shear) r.sim2[k] += interp(sr->x, sr->y2, t.grid[k]);
    }
  }
  if (used == 0) {
    r.failed = true;
    r.r1.assign(n, 3.0);
    if (t.shear) r.r2.assign(n, 3.0);
  } else {
    for (std::size_t k = 0; k < n; ++k) {
      r.sim1[k] /= used;
      if (t.shear) r.sim2[k] /= used;
      r.r1.push_back((r.sim1[k] - t.meas1[k]) / (t.shear ? s.q : s.e));
      if (t.shear) r.r2.push_back((r.sim2[k] - t.meas2[k]) / s.v);
    }
  }
  auto stats = [](const std::vector<double>& v, double& rmse, double& bias) {
    double a = 0, b = 0;
    for (double x : v) {
      a += x * x;
      b += x;
    }
    rmse = v.empty() ? 0 : std::sqrt(a / v.size());
    bias = v.empty() ? 0 : b / v.size();
  };
  stats(r.r1, r.rmse1, r.bias1);
  stats(r.r2, r.rmse2, r.bias2);
  if (t.shear) {
    const double wq = c.w_q, wv = c.w_v;
    r.err = std::sqrt((wq * r.rmse1 * r.rmse1 + wv * r.rmse2 * r.rmse2) / std::max(wq + wv, 1e-300));
  } else {
    r.err = r.rmse1;
  }
  return r;
}

double objective(const std::vector<TestResidual>& r) {
  if (r.empty()) return 0.0;
  double s = 0;
  for (const auto& t : r) s += t.err * t.err;
  return std::sqrt(s / r.size());
}

std::vector<double> stacked(const std::vector<TestResidual>& r, const CalibConfig& c) {
  std::vector<double> v;
  const double T = static_cast<double>(r.size());
  for (const auto& t : r) {
    const double N = static_cast<double>(t.r1.size());
    if (!t.r2.empty()) {
      const double a = std::sqrt(c.w_q / ((c.w_q + c.w_v) * N * T)), b = std::sqrt(c.w_v / ((c.w_q + c.w_v) * N * T));
      for (double x : t.r1) v.push_back(a * x);
      for (double x : t.r2) v.push_back(b * x);
    } else {
      const double a = std::sqrt(1.0 / (N * T));
      for (double x : t.r1) v.push_back(a * x);
    }
  }
  return v;
}

std::vector<int> stacked_blocks(const std::vector<TestResidual>& r) {
  std::vector<int> b;
  for (std::size_t t = 0; t < r.size(); ++t) {
    for (std::size_t k = 0; k < r[t].r1.size(); ++k) b.push_back(static_cast<int>(2 * t));
    for (std::size_t k = 0; k < r[t].r2.size(); ++k) b.push_back(static_cast<int>(2 * t + 1));
  }
  return b;
}

}  // namespace dem::calib
