#include "dem/calib/diagnosis.hpp"

#include <Eigen/Dense>
#include <boost/math/distributions/students_t.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "dem/core/error.hpp"

namespace dem::calib {

double NoiseModel::noise_ssr() const {
  double s = 0;
  for (double x : sd) s += x * x;
  return s;
}

NoiseModel estimate_noise(const std::vector<std::vector<double>>& per_seed, const std::vector<int>& blocks, int k_mean) {
  NoiseModel m;
  const std::size_t S = per_seed.size();
  if (S < 2) throw InputError("noise estimate needs residuals of at least two seeds");
  const std::size_t n = per_seed.front().size();
  for (const auto& v : per_seed)
    if (v.size() != n) throw InputError("noise estimate: residual vectors differ in length");
  if (blocks.size() != n) throw InputError("noise estimate: block list does not match the residual");
  m.n = static_cast<int>(n);
  m.n_seeds = static_cast<int>(S);
  // per element: deviation from the seed mean
  std::vector<std::vector<double>> dev(S, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i) {
    double mean = 0;
    for (std::size_t s = 0; s < S; ++s) mean += per_seed[s][i];
    mean /= S;
    for (std::size_t s = 0; s < S; ++s) dev[s][i] = per_seed[s][i] - mean;
  }
  const int nb = blocks.empty() ? 0 : *std::max_element(blocks.begin(), blocks.end()) + 1;
  m.block_sd.assign(nb, 0.0);
  m.block_rho.assign(nb, 0.0);
  std::vector<double> var(nb, 0.0), c1(nb, 0.0);
  std::vector<long> cnt(nb, 0), cnt1(nb, 0);
  for (std::size_t s = 0; s < S; ++s) {
    for (std::size_t i = 0; i < n; ++i) {
      const int b = blocks[i];
      var[b] += dev[s][i] * dev[s][i];
      ++cnt[b];
      if (i + 1 < n && blocks[i + 1] == b) {
        c1[b] += dev[s][i] * dev[s][i + 1];
        ++cnt1[b];
      }
    }
  }
  std::vector<long> nblock(nb, 0);
  for (int b : blocks) ++nblock[b];
  double n_eff = 0;
  std::vector<double> sds;
  for (int b = 0; b < nb; ++b) {
    if (cnt[b] == 0) continue;
    // unbiased over seeds: sum of squared deviations / (S - 1) per element
    const double v = var[b] / (static_cast<double>(nblock[b]) * (S - 1));
    m.block_sd[b] = std::sqrt(v);
    const double v0 = var[b] / cnt[b], v1 = cnt1[b] ? c1[b] / cnt1[b] : 0.0;
    const double rho = v0 > 0 ? std::clamp(v1 / v0, 0.0, 0.99) : 0.0;
    m.block_rho[b] = rho;
    n_eff += std::clamp(nblock[b] * (1.0 - rho) / (1.0 + rho), 1.0, static_cast<double>(nblock[b]));
    if (m.block_sd[b] > 0) sds.push_back(m.block_sd[b]);
  }
  // floor: a block without scatter (identical seeds) gets 10 % of the median block scatter
  double floor = 1e-12;
  if (!sds.empty()) {
    std::nth_element(sds.begin(), sds.begin() + sds.size() / 2, sds.end());
    floor = std::max(floor, 0.1 * sds[sds.size() / 2]);
  }
  m.sd.resize(n);
  const double km = std::max(1, k_mean);
  for (std::size_t i = 0; i < n; ++i) m.sd[i] = std::max(m.block_sd[blocks[i]], floor) / std::sqrt(km);
  m.n_eff = std::max(1.0, n_eff);
  return m;
}

double whitened_ssr(const std::vector<double>& r, const NoiseModel& noise) {
  double s = 0;
  for (std::size_t i = 0; i < r.size(); ++i) s += (r[i] / noise.sd[i]) * (r[i] / noise.sd[i]);
  return s;
}

double explained_share(double J, double J_null, double J_noise) {
  const double sys = J_null * J_null - J_noise * J_noise;
  return sys > 0 ? (J_null * J_null - J * J) / sys : 0.0;
}

int select_winner(const std::vector<ConfirmedCandidate>& c, double J_null, double J_noise, double min_explained) {
  if (!(J_null > J_noise)) return -1;
  int w = -1;
  for (std::size_t k = 0; k < c.size(); ++k) {
    const ConfirmedCandidate& x = c[k];
    if (x.confirmed && !x.at_off && x.penalised > 0 && x.J < J_null &&
        explained_share(x.J, J_null, J_noise) >= min_explained && (w < 0 || x.penalised > c[w].penalised))
      w = static_cast<int>(k);
  }
  return w;
}

double SeedFloor::J(int K) const { return std::sqrt(std::max(0.0, B + A / std::max(K, 1))); }

double SeedFloor::lab_draw(int n_lab, double noise2) const {
  return A > 0 ? std::max(0.0, B - noise2) / (A / std::max(n_lab, 1)) : 0.0;
}

double SeedFloor::J_average_draw(int K, int n_lab, double noise2) const {
  SeedFloor avg = *this;
  avg.B = noise2 + A / std::max(n_lab, 1);  // the B an average draw of n_lab specimens would leave
  return avg.J(K);
}

SeedFloor seed_floor(const std::vector<std::vector<double>>& per_seed) {
  const std::size_t S = per_seed.size();
  if (S < 2) throw InputError("seed floor needs residuals of at least two seeds");
  const std::size_t n = per_seed.front().size();
  for (const auto& v : per_seed)
    if (v.size() != n) throw InputError("seed floor: residual vectors differ in length");
  SeedFloor f;
  f.n_seeds = static_cast<int>(S);
  double mean2 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    double m = 0;
    for (std::size_t s = 0; s < S; ++s) m += per_seed[s][i];
    m /= static_cast<double>(S);
    double v = 0;
    for (std::size_t s = 0; s < S; ++s) v += (per_seed[s][i] - m) * (per_seed[s][i] - m);
    f.A += v / static_cast<double>(S - 1);
    mean2 += m * m;
  }
  f.B = std::max(0.0, mean2 - f.A / static_cast<double>(S));
  return f;
}

double best_ratio(double U, double F) {
  const double b = std::sqrt(U * U + F * F);
  return b > 0 ? F / b : 1.0;
}

int seeds_needed(const SeedFloor& f, double U, double target, int k_max) {
  for (int K = 1; K <= k_max; ++K)
    if (best_ratio(U, f.J(K)) <= target) return K;
  return 0;
}

PairedGain paired_gain(const std::vector<double>& J_null, const std::vector<double>& J_cand, double confidence) {
  if (J_null.size() != J_cand.size()) throw InputError("paired_gain: the two models were evaluated at different seeds");
  PairedGain g;
  g.n = static_cast<int>(J_null.size());
  g.confidence = confidence;
  g.lower = -std::numeric_limits<double>::infinity();
  if (g.n == 0) return g;
  for (std::size_t s = 0; s < J_null.size(); ++s) g.mean += (J_null[s] - J_cand[s]) / g.n;
  if (g.n < 2) return g;
  double ss = 0;
  for (std::size_t s = 0; s < J_null.size(); ++s) ss += std::pow(J_null[s] - J_cand[s] - g.mean, 2);
  g.sd = std::sqrt(ss / (g.n - 1));
  const boost::math::students_t t(g.n - 1);
  g.lower = g.mean - boost::math::quantile(t, confidence) * g.sd / std::sqrt(static_cast<double>(g.n));
  return g;
}

double penalty(int k, const NoiseModel& noise, const std::string& criterion) {
  return criterion == "bic" ? k * std::log(std::max(noise.n_eff, 1.0)) : 2.0 * k;
}

ScreenResult screen_effect(const std::vector<double>& r0, const std::vector<std::vector<double>>& Jb,
                           const std::vector<double>& s, double lo, double hi, bool discrete, const NoiseModel& noise,
                           int k, const std::string& criterion) {
  const Eigen::Index n = static_cast<Eigen::Index>(r0.size());
  const Eigen::Index nb = static_cast<Eigen::Index>(Jb.size());
  if (static_cast<Eigen::Index>(s.size()) != n || static_cast<Eigen::Index>(noise.sd.size()) != n)
    throw InputError("screen_effect: vector sizes differ");
  Eigen::VectorXd w(n), r(n), se(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    w[i] = 1.0 / noise.sd[i];
    r[i] = r0[i] * w[i];
    se[i] = s[i] * w[i];
  }
  Eigen::MatrixXd J(n, nb);
  for (Eigen::Index j = 0; j < nb; ++j) {
    if (static_cast<Eigen::Index>(Jb[j].size()) != n) throw InputError("screen_effect: Jacobian column size differs");
    for (Eigen::Index i = 0; i < n; ++i) J(i, j) = Jb[j][i] * w[i];
  }
  // projection onto the complement of span(J) (rank-revealing QR)
  Eigen::VectorXd pr = r, ps = se;
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr;
  if (nb > 0) {
    qr.compute(J);
    qr.setThreshold(1e-10);
    const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(n, std::min(n, nb));
    const Eigen::MatrixXd Qr = Q.leftCols(qr.rank());
    pr = r - Qr * (Qr.transpose() * r);
    ps = se - Qr * (Qr.transpose() * se);
  }
  ScreenResult out;
  out.base_ssr = pr.squaredNorm();
  const double ss = ps.squaredNorm();
  double de = 0;
  if (discrete) {
    de = hi;
  } else if (ss > 0) {
    de = -ps.dot(pr) / ss;
    if (de < lo) out.wrong_sign = de < 0 && lo >= 0;
    de = std::clamp(de, lo, hi);
  }
  out.delta_e = de;
  out.gain = out.base_ssr - (pr + de * ps).squaredNorm();
  out.frac_explained = out.base_ssr > 0 ? out.gain / out.base_ssr : 0.0;
  // accompanying base step: least squares of J db = -(r + de se)
  out.delta_b.assign(nb, 0.0);
  if (nb > 0) {
    const Eigen::VectorXd db = qr.solve(-(r + de * se));
    for (Eigen::Index j = 0; j < nb; ++j) out.delta_b[j] = std::isfinite(db[j]) ? db[j] : 0.0;
  }
  out.dchi2 = out.gain * noise.n_eff / std::max(1, noise.n);
  out.penalised = out.dchi2 - penalty(k, noise, criterion);
  out.signal_ssr = se.squaredNorm();
  out.free_ssr = ss;
  return out;
}

Separability separability(const ScreenResult& s, double delta, const NoiseModel& noise, int k, const std::string& criterion) {
  Separability out;
  out.share = s.signal_ssr > 0 ? s.free_ssr / s.signal_ssr : 0.0;
  out.dchi2 = delta * delta * s.free_ssr * noise.n_eff / std::max(1, noise.n);
  const double pen = penalty(k, noise, criterion);
  out.verdict = out.dchi2 > pen + kSeparableMargin ? "separable" : (out.dchi2 > pen ? "weakly separable" : "not separable");
  return out;
}

}  // namespace dem::calib
