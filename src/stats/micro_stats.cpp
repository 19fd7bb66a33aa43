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

std::pair<double, double> fit_eq17(const std::vector<double>& x, const std::vector<double>& pdf) {
  double sxa = 0, sxx = 0, slb = 0, sll = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!(pdf[k] > 0) || !(x[k] > 0)) continue;
    const double lp = std::log(pdf[k]);
    if (x[k] > 1.0) {
      sxa += x[k] * lp;
      sxx += x[k] * x[k];
    } else {
      const double lx = std::log(x[k]);
      slb += lx * lp;
      sll += lx * lx;
    }
  }
  const double A = sxx > 0 ? -sxa / sxx : 0.0;
  const double B = sll > 0 ? slb / sll : 0.0;
  return {A, B};
}

namespace {
// Pass-1 sums.
enum { P1_N, P1_NSS, P1_NRS, P1_NRR, P1_SFN, P1_SFT, P1_NB, P1_NBS, P1_NBR, P1_N0, P1_N1, P1_COUNT };
}

MicroStats compute_micro_stats(const Comm& comm, const LocalNetwork& net, double volume, const StatsSettings& s) {
  MicroStats out;
  out.volume = volume;
  // ---- pass 1: counts and force sums (exact)
  std::vector<FixedSum> p1(P1_COUNT + 9);
  for (const auto& c : net.contacts) {
    p1[P1_N].add(1.0);
    p1[c.type == ContactType::SandSand ? P1_NSS : (c.type == ContactType::RubberSand ? P1_NRS : P1_NRR)].add(1.0);
    p1[P1_SFN].add(c.fn);
    p1[P1_SFT].add(c.ft.norm());
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) p1[P1_COUNT + 3 * i + j].add(c.f[i] * c.branch[j]);
  }
  for (const auto& w : net.wall_contacts)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) p1[P1_COUNT + 3 * i + j].add(-w.f[i] * w.branch[j]);
  for (std::size_t a = 0; a < net.particle_material.size(); ++a) {
    p1[P1_NB].add(1.0);
    p1[net.particle_material[a] == Material::Sand ? P1_NBS : P1_NBR].add(1.0);
    if (net.particle_contacts[a] == 0) p1[P1_N0].add(1.0);
    if (net.particle_contacts[a] == 1) p1[P1_N1].add(1.0);
  }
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

  // ---- pass 2: strong/weak classification, fabric sums, histograms (exact / integer)
  const int nb = s.pdf_bins;
  const double dx = s.pdf_max / nb;
  enum { S_N, S_NSS, S_NRS, S_NRR, S_COUNT };
  const int off_fab = S_COUNT, off_hn = off_fab + 27, off_ht = off_hn + nb + 1;
  std::vector<FixedSum> p2(off_ht + nb + 1);
  for (const auto& c : net.contacts) {
    const bool strong = c.fn > out.mean_fn;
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
    if (out.mean_fn > 0) {
      const int b = static_cast<int>(std::floor(c.fn / out.mean_fn / dx));
      p2[off_hn + std::clamp(b, 0, nb)].add(1.0);  // bin nb = overflow
    }
    if (out.mean_ft > 0) {
      const int b = static_cast<int>(std::floor(c.ft.norm() / out.mean_ft / dx));
      p2[off_ht + std::clamp(b, 0, nb)].add(1.0);
    }
  }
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
  const auto [A, B] = fit_eq17(out.pdf_x, out.pdf_fn);
  out.fit_A = A;
  out.fit_B = B;
  return out;
}

std::vector<std::pair<std::string, double>> MicroStats::columns() const {
  std::vector<std::pair<std::string, double>> c = {
      {"Nc", Nc}, {"Nc_ss", Nc_ss}, {"Nc_rs", Nc_rs}, {"Nc_rr", Nc_rr}, {"N0", N0}, {"N1", N1},
      {"Zm", Zm}, {"Zss", Zss}, {"Zrs", Zrs}, {"Zrr", Zrr}, {"mean_fn", mean_fn}, {"mean_ft", mean_ft},
      {"strong_ratio", strong_ratio}, {"strong_ratio_ss", strong_ratio_ss}, {"strong_ratio_rs", strong_ratio_rs},
      {"strong_ratio_rr", strong_ratio_rr}, {"pdf_fit_A", fit_A}, {"pdf_fit_B", fit_B}};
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

LocalNetwork local_network(const Simulation& sim) {
  LocalNetwork net;
  const auto& ps = sim.particles();
  const auto& pl = sim.pairs();
  const std::size_t nown = ps.n_owned();
  net.particle_material.assign(ps.mat.begin(), ps.mat.begin() + static_cast<long>(nown));
  net.particle_contacts.assign(nown, 0);
  for (std::size_t k = 0; k < pl.size(); ++k) {
    if (!pl.active[k]) continue;
    const std::int32_t a = pl.i[k], b = pl.j[k];
    if (static_cast<std::size_t>(a) < nown) ++net.particle_contacts[a];
    if (static_cast<std::size_t>(b) < nown) ++net.particle_contacts[b];
    if (static_cast<std::size_t>(a) >= nown) continue;  // counted by the owner of the lower id
    ContactRecord c;
    c.lo = ps.id[a];
    c.hi = ps.id[b];
    c.type = pair_type(ps.mat[a], ps.mat[b]);
    c.branch = ps.x[b] - ps.x[a];
    c.n = c.branch.normalized();
    c.fn = pl.Fn[k];
    c.ft = pl.hist[k].Fs;
    c.f = pl.F[k];
    net.contacts.push_back(c);
  }
  const auto& wl = sim.wall_contacts();
  for (std::size_t k = 0; k < wl.size(); ++k) {
    if (!wl.active[k]) continue;
    const int a = wl.p[k], wk = wl.wall[k];
    const Vec3 n = Walls::normal(wk);
    const double gap = n[wk / 2] * (ps.x[a][wk / 2] - sim.walls().pos[wk]);
    const double g = ps.radius[a] - gap;
    net.wall_contacts.push_back({wl.F[k], -(ps.radius[a] - 0.5 * g) * n});
  }
  return net;
}

}  // namespace dem
