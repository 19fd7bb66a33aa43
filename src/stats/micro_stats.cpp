#include "dem/stats/micro_stats.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

#include "dem/core/fixed_sum.hpp"
#include "dem/particles/particle_store.hpp"
#include "dem/sim/simulation.hpp"

namespace dem {

TensorSummary summarize_tensor(const std::array<double, 9>& t) {
  TensorSummary s;
  s.t = t;
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = 0.5 * (t[3 * i + j] + t[3 * j + i]);
  for (int i = 0; i < 3; ++i) s.diag[i] = m(i, i);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = es.eigenvalues();  // ascending
  s.eig = {ev[2], ev[1], ev[0]};
  const double a = s.diag[0], b = s.diag[1], c = s.diag[2];
  s.deviatoric = std::sqrt(0.5 * ((a - b) * (a - b) + (b - c) * (b - c) + (c - a) * (c - a)));
  return s;
}

namespace {
/// Weighted least squares y = a + s t over the points with w > 0; false with < 2 distinct t.
bool weighted_line(const std::vector<double>& t, const std::vector<double>& y, const std::vector<double>& w,
                   double& a, double& slope) {
  double sw = 0, st = 0, sy = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    sw += w[k];
    st += w[k] * t[k];
    sy += w[k] * y[k];
  }
  if (t.size() < 2 || !(sw > 0)) return false;
  const double tm = st / sw, ym = sy / sw;
  double stt = 0, sty = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    stt += w[k] * (t[k] - tm) * (t[k] - tm);
    sty += w[k] * (t[k] - tm) * (y[k] - ym);
  }
  if (!(stt > 0)) return false;
  slope = sty / stt;
  a = ym - slope * tm;
  return true;
}
}  // namespace

Eq17Fit fit_eq17(const std::vector<double>& x, const std::vector<double>& pdf) {
  // eq 17: strong part (x > 1) ln P = ln kA - A x; weak part (0 < x <= 1) ln P = ln kB + B ln x.
  std::vector<double> ta, ya, wa, tb, yb, wb;
  for (std::size_t k = 0; k < x.size() && k < pdf.size(); ++k) {
    if (!(pdf[k] > 0) || !(x[k] > 0) || !std::isfinite(pdf[k])) continue;
    const double lp = std::log(pdf[k]);
    if (x[k] > 1.0) {
      ta.push_back(x[k]);
      ya.push_back(lp);
      wa.push_back(pdf[k]);  // weight ~ counts (Poisson variance of ln count = 1/count)
    } else {
      tb.push_back(std::log(x[k]));
      yb.push_back(lp);
      wb.push_back(pdf[k]);
    }
  }
  Eq17Fit f;
  double a = 0, s = 0;
  if (weighted_line(ta, ya, wa, a, s)) {
    f.A = -s;
    f.kA = std::exp(a);
    f.bins_A = static_cast<int>(ta.size());
  }
  if (weighted_line(tb, yb, wb, a, s)) {
    f.B = s;
    f.kB = std::exp(a);
    f.bins_B = static_cast<int>(tb.size());
  }
  return f;
}

namespace {
// Pass-1 sums.
enum { P1_N, P1_NSS, P1_NRS, P1_NRR, P1_SFN, P1_SFT, P1_NB, P1_NBS, P1_NBR, P1_N0, P1_N1, P1_COUNT };
}

/// The statistics over a network source: net.contacts(f) calls f(ContactRecord) for every
/// contact this rank counts, net.walls(f) f(WallContactRecord) for its wall contacts,
/// net.particles(f) f(material, particle-particle contacts) for every owned particle. The sums are
/// exact, so the order of the visits does not matter.
template <class Net>
MicroStats micro_stats_of(const Comm& comm, const Net& net, double volume, const StatsSettings& s) {
  MicroStats out;
  out.volume = volume;
  // ---- pass 1: counts and force sums (exact)
  std::vector<FixedSum> p1(P1_COUNT + 9);
  net.contacts([&](const ContactRecord& c) {
    p1[P1_N].add(1.0);
    p1[c.type == ContactType::SandSand ? P1_NSS : (c.type == ContactType::RubberSand ? P1_NRS : P1_NRR)].add(1.0);
    p1[P1_SFN].add(c.fn);
    p1[P1_SFT].add(c.ft.norm());
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) p1[P1_COUNT + 3 * i + j].add(c.f[i] * c.branch[j]);
  });
  net.walls([&](const WallContactRecord& w) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) p1[P1_COUNT + 3 * i + j].add(-w.f[i] * w.branch[j]);
  });
  net.particles([&](Material m, int n_contacts) {
    p1[P1_NB].add(1.0);
    p1[m == Material::Sand ? P1_NBS : P1_NBR].add(1.0);
    if (n_contacts == 0) p1[P1_N0].add(1.0);
    if (n_contacts == 1) p1[P1_N1].add(1.0);
  });
  const auto g1 = comm.sum(p1);
  out.Nc = g1[P1_N].value();
  out.Nc_ss = g1[P1_NSS].value();
  out.Nc_rs = g1[P1_NRS].value();
  out.Nc_rr = g1[P1_NRR].value();
  out.Nb = g1[P1_NB].value();
  out.Nb_s = g1[P1_NBS].value();
  out.Nb_r = g1[P1_NBR].value();
  out.N0 = g1[P1_N0].value();
  out.N1 = g1[P1_N1].value();
  const double denom = out.Nb - out.N1 - out.N0;
  out.Zm = denom > 0 ? (2.0 * out.Nc - out.N1) / denom : 0.0;  // eq 10
  out.Zss = out.Nb_s > 0 ? 2.0 * out.Nc_ss / out.Nb_s : 0.0;      // eq 11
  out.Zrs = out.Nb > 0 ? 2.0 * out.Nc_rs / out.Nb : 0.0;          // eq 12 (over all particles)
  out.Zrr = out.Nb_r > 0 ? 2.0 * out.Nc_rr / out.Nb_r : 0.0;      // eq 13
  out.mean_fn = out.Nc > 0 ? g1[P1_SFN].value() / out.Nc : 0.0;
  out.mean_ft = out.Nc > 0 ? g1[P1_SFT].value() / out.Nc : 0.0;
  for (int k = 0; k < 9; ++k) out.lw_stress[k] = volume > 0 ? g1[P1_COUNT + k].value() / volume : 0.0;

  // Strong contact (docs/physics.md §6, paper §3.2.2): fn > <fn> over all contacts, decided exactly in the
  // fixed-point representation: fn > S/N  <=>  fn_fix > floor(S_fix / N) (N > 0, integers), so
  // equal forces are never "above their mean" through a rounding of S/N, on any rank count.
  const FixedSum::Int n_contacts = g1[P1_N].raw() >> FixedSum::kFracBits;
  FixedSum::Int fn_floor_mean = 0;
  if (n_contacts > 0) {
    const FixedSum::Int sfn = g1[P1_SFN].raw();
    fn_floor_mean = sfn / n_contacts;
    if (sfn % n_contacts != 0 && sfn < 0) --fn_floor_mean;  // floor, not truncation
  }
  auto is_strong = [&](double fn) { return n_contacts > 0 && FixedSum(fn).raw() > fn_floor_mean; };
  // PDF bin of x = f/<f>: [k dx, (k+1) dx), nb = overflow (x >= pdf_max), x < 0 -> bin 0
  auto bin_of = [](double x, double dx, int nb) {
    const double u = std::floor(x / dx);
    if (!(u >= 0)) return 0;
    return u >= nb ? nb : static_cast<int>(u);
  };

  // ---- pass 2: strong/weak classification, fabric sums, histograms (exact / integer)
  const int nb = s.pdf_bins;
  const double dx = s.pdf_max / nb;
  enum { S_N, S_NSS, S_NRS, S_NRR, S_COUNT };
  const int off_fab = S_COUNT, off_hn = off_fab + 27, off_ht = off_hn + nb + 1;
  std::vector<FixedSum> p2(off_ht + nb + 1);
  net.contacts([&](const ContactRecord& c) {
    const bool strong = is_strong(c.fn);
    if (strong) {
      p2[S_N].add(1.0);
      p2[c.type == ContactType::SandSand ? S_NSS : (c.type == ContactType::RubberSand ? S_NRS : S_NRR)].add(1.0);
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double nn = c.n[i] * c.n[j];
        p2[off_fab + 3 * i + j].add(nn);                        // all
        p2[off_fab + (strong ? 9 : 18) + 3 * i + j].add(nn);    // strong / weak
      }
    if (out.mean_fn > 0) p2[off_hn + bin_of(c.fn / out.mean_fn, dx, nb)].add(1.0);  // bin nb = overflow
    if (out.mean_ft > 0) p2[off_ht + bin_of(c.ft.norm() / out.mean_ft, dx, nb)].add(1.0);
  });
  const auto g2 = comm.sum(p2);
  const double ns = g2[S_N].value();
  out.strong_ratio = out.Nc > 0 ? ns / out.Nc : 0.0;
  out.strong_ratio_ss = out.Nc_ss > 0 ? g2[S_NSS].value() / out.Nc_ss : 0.0;
  out.strong_ratio_rs = out.Nc_rs > 0 ? g2[S_NRS].value() / out.Nc_rs : 0.0;
  out.strong_ratio_rr = out.Nc_rr > 0 ? g2[S_NRR].value() / out.Nc_rr : 0.0;
  std::array<double, 9> fa{}, fs{}, fw{};
  const double nw = out.Nc - ns;
  for (int k = 0; k < 9; ++k) {
    fa[k] = out.Nc > 0 ? g2[off_fab + k].value() / out.Nc : 0.0;   // eq 14
    fs[k] = ns > 0 ? g2[off_fab + 9 + k].value() / ns : 0.0;       // eq 15
    fw[k] = nw > 0 ? g2[off_fab + 18 + k].value() / nw : 0.0;      // eq 16
  }
  out.fabric_all = summarize_tensor(fa);
  out.fabric_strong = summarize_tensor(fs);
  out.fabric_weak = summarize_tensor(fw);
  out.pdf_x.resize(nb);
  out.pdf_fn.resize(nb);
  out.pdf_ft.resize(nb);
  for (int b = 0; b < nb; ++b) {
    out.pdf_x[b] = (b + 0.5) * dx;
    out.pdf_fn[b] = out.Nc > 0 ? g2[off_hn + b].value() / (out.Nc * dx) : 0.0;
    out.pdf_ft[b] = out.Nc > 0 ? g2[off_ht + b].value() / (out.Nc * dx) : 0.0;
  }
  out.pdf_fn_overflow = out.Nc > 0 ? g2[off_hn + nb].value() / out.Nc : 0.0;
  out.pdf_ft_overflow = out.Nc > 0 ? g2[off_ht + nb].value() / out.Nc : 0.0;
  const Eq17Fit fit = fit_eq17(out.pdf_x, out.pdf_fn);  // eq 17
  out.fit_A = fit.A;
  out.fit_B = fit.B;
  out.fit_kA = fit.kA;
  out.fit_kB = fit.kB;
  return out;
}

std::vector<std::pair<std::string, double>> MicroStats::columns() const {
  std::vector<std::pair<std::string, double>> c = {
      {"Nc", Nc}, {"Nc_ss", Nc_ss}, {"Nc_rs", Nc_rs}, {"Nc_rr", Nc_rr}, {"N0", N0}, {"N1", N1},
      {"Zm", Zm}, {"Zss", Zss}, {"Zrs", Zrs}, {"Zrr", Zrr}, {"mean_fn", mean_fn}, {"mean_ft", mean_ft},
      {"strong_ratio", strong_ratio}, {"strong_ratio_ss", strong_ratio_ss}, {"strong_ratio_rs", strong_ratio_rs},
      {"strong_ratio_rr", strong_ratio_rr}, {"pdf_fit_A", fit_A}, {"pdf_fit_B", fit_B},
      {"pdf_fit_kA", fit_kA}, {"pdf_fit_kB", fit_kB}, {"pdf_fn_overflow", pdf_fn_overflow},
      {"pdf_ft_overflow", pdf_ft_overflow}};
  auto tens = [&](const std::string& p, const TensorSummary& t) {
    c.push_back({p + "_1", t.diag[0]});
    c.push_back({p + "_2", t.diag[1]});
    c.push_back({p + "_3", t.diag[2]});
    c.push_back({p + "_eig1", t.eig[0]});
    c.push_back({p + "_eig2", t.eig[1]});
    c.push_back({p + "_eig3", t.eig[2]});
    c.push_back({p + "_dev", t.deviatoric});
  };
  tens("fabric", fabric_all);
  tens("fabric_strong", fabric_strong);
  tens("fabric_weak", fabric_weak);
  const char* lw[6] = {"lw_xx", "lw_yy", "lw_zz", "lw_xy", "lw_yz", "lw_xz"};
  const int idx[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {1, 2}, {0, 2}};
  for (int k = 0; k < 6; ++k)
    c.push_back({lw[k], 0.5 * (lw_stress[3 * idx[k][0] + idx[k][1]] + lw_stress[3 * idx[k][1] + idx[k][0]])});
  return c;
}

namespace {

/// The network of a LocalNetwork (tests, snapshots).
struct StoredNetwork {
  const LocalNetwork& n;
  template <class F> void contacts(F&& f) const { for (const auto& c : n.contacts) f(c); }
  template <class F> void walls(F&& f) const { for (const auto& w : n.wall_contacts) f(w); }
  template <class F> void particles(F&& f) const {
    for (std::size_t a = 0; a < n.particle_material.size(); ++a) f(n.particle_material[a], n.particle_contacts[a]);
  }
};

/// The network read from the simulation's lists as it is visited: no copy of the contacts (the
/// statistics run at every output step).
class LiveNetwork {
 public:
  explicit LiveNetwork(const Simulation& sim)
      : ps_(sim.particles()), pl_(sim.pairs()), wl_(sim.wall_contacts()), walls_(sim.walls()), nown_(ps_.n_owned()) {
    pl_.require_results("the contact statistics");
    counts_.assign(nown_, 0);
    for (std::size_t k = 0; k < pl_.size(); ++k) {
      if (!pl_.active[k]) continue;
      if (static_cast<std::size_t>(pl_.i[k]) < nown_) ++counts_[pl_.i[k]];
      if (static_cast<std::size_t>(pl_.j[k]) < nown_) ++counts_[pl_.j[k]];
    }
  }
  /// Pair k as the statistics see it, or false when this rank does not count it (inactive, or
  /// its lower id is a ghost: counted by its owner).
  bool record(std::size_t k, ContactRecord& c) const {
    const std::int32_t a = pl_.i[k], b = pl_.j[k];
    if (!pl_.active[k] || static_cast<std::size_t>(a) >= nown_) return false;
    c.lo = ps_.id[a];
    c.hi = ps_.id[b];
    c.type = pair_type(ps_.mat[a], ps_.mat[b]);
    c.branch = ps_.x[b] - ps_.x[a];
    c.n = c.branch.normalized();
    c.fn = pl_.Fn[k];
    c.ft = pl_.hist[k].Fs;
    c.f = pl_.F[k];
    return true;
  }
  bool wall_record(std::size_t k, WallContactRecord& w) const {
    if (!wl_.active[k]) return false;
    const int a = wl_.p[k], wk = wl_.wall[k];
    const Vec3 n = Walls::normal(wk);
    const double gap = n[wk / 2] * (ps_.x[a][wk / 2] - walls_.pos[wk]);
    const double g = ps_.radius[a] - gap;
    w = {wl_.F[k], -(ps_.radius[a] - 0.5 * g) * n};
    return true;
  }
  template <class F> void contacts(F&& f) const {
    ContactRecord c;
    for (std::size_t k = 0; k < pl_.size(); ++k)
      if (record(k, c)) f(c);
  }
  template <class F> void walls(F&& f) const {
    WallContactRecord w;
    for (std::size_t k = 0; k < wl_.size(); ++k)
      if (wall_record(k, w)) f(w);
  }
  template <class F> void particles(F&& f) const {
    for (std::size_t a = 0; a < nown_; ++a) f(ps_.mat[a], counts_[a]);
  }
  const std::vector<int>& counts() const { return counts_; }
  std::size_t n_pairs() const { return pl_.size(); }
  std::size_t n_walls() const { return wl_.size(); }

 private:
  const ParticleStore& ps_;
  const PairList& pl_;
  const WallContactList& wl_;
  const Walls& walls_;
  std::size_t nown_;
  std::vector<int> counts_;
};

}  // namespace

MicroStats compute_micro_stats(const Comm& comm, const LocalNetwork& net, double volume, const StatsSettings& s) {
  return micro_stats_of(comm, StoredNetwork{net}, volume, s);
}

MicroStats compute_micro_stats(const Comm& comm, const Simulation& sim, double volume, const StatsSettings& s) {
  return micro_stats_of(comm, LiveNetwork(sim), volume, s);
}

LocalNetwork local_network(const Simulation& sim) {
  const LiveNetwork live(sim);
  LocalNetwork net;
  const auto& ps = sim.particles();
  net.particle_material.assign(ps.mat.begin(), ps.mat.begin() + static_cast<long>(ps.n_owned()));
  net.particle_contacts = live.counts();
  std::size_t n = 0, nw = 0;  // exact sizes: no growth copies of the largest array
  ContactRecord c;
  WallContactRecord w;
  for (std::size_t k = 0; k < live.n_pairs(); ++k) n += live.record(k, c);
  for (std::size_t k = 0; k < live.n_walls(); ++k) nw += live.wall_record(k, w);
  net.contacts.reserve(n);
  net.wall_contacts.reserve(nw);
  live.contacts([&](const ContactRecord& r) { net.contacts.push_back(r); });
  live.walls([&](const WallContactRecord& r) { net.wall_contacts.push_back(r); });
  return net;
}

}  // namespace dem
