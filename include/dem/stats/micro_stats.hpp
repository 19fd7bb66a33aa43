#pragma once
/// Micro-statistics of the contact network (docs/physics.md §6 microscopic part, paper §3.2) and the
/// contact (Love-Weber) stress. Particle-particle contacts only for the network measures
/// (wall contacts excluded, docs/physics.md §6.2 Decision); the stress includes the wall contacts.
///
/// Every contact is visited once across all ranks (by the owner of its lower id); the global
/// mean normal force is reduced first, then contacts are classified strong/weak, the fabric
/// sums and integer histograms are accumulated locally and reduced once (ARCHITECTURE principle
/// 8). All sums are exact (FixedSum), so the result is identical on any rank count.
#include <array>
#include <string>
#include <vector>

#include "dem/core/types.hpp"
#include "dem/parallel/comm.hpp"

namespace dem {

class Simulation;

/// One particle-particle contact as the statistics see it (from the lower id's side).
struct ContactRecord {
  ParticleId lo = 0, hi = 0;
  ContactType type = ContactType::SandSand;
  double fn = 0;           ///< normal force [N] (elastic part, >= 0 without cohesion)
  Vec3 ft = Vec3::Zero();  ///< shear force on hi [N]
  Vec3 n = Vec3::UnitX();  ///< unit normal lo -> hi
  Vec3 branch = Vec3::Zero();  ///< x_hi - x_lo [m]
  Vec3 f = Vec3::Zero();   ///< total force on hi [N]
};

/// A wall contact, for the Love-Weber stress.
struct WallContactRecord {
  Vec3 f;       ///< force on the particle [N]
  Vec3 branch;  ///< contact point - particle centre [m]
};

/// This rank's share of the network: contacts it counts and the particles it owns.
struct LocalNetwork {
  std::vector<ContactRecord> contacts;        ///< each contact on exactly one rank
  std::vector<WallContactRecord> wall_contacts;
  std::vector<Material> particle_material;    ///< owned particles
  std::vector<int> particle_contacts;         ///< pp contacts of each owned particle
};

struct StatsSettings {
  int pdf_bins = 60;
  double pdf_max = 6.0;  ///< PDF range [0, pdf_max] in units of the mean force
};

/// Symmetric 3x3 tensor summary.
struct TensorSummary {
  std::array<double, 9> t{};      ///< row-major
  std::array<double, 3> diag{};   ///< xx, yy, zz (phi1, phi2, phi3 on the principal-stress axes)
  std::array<double, 3> eig{};    ///< eigenvalues, descending
  double deviatoric = 0;          ///< sqrt(((d1-d2)^2 + (d2-d3)^2 + (d3-d1)^2)/2) of the diagonal (docs/physics.md §6)
};

struct MicroStats {
  // counts
  double Nc = 0, Nc_ss = 0, Nc_rs = 0, Nc_rr = 0;  ///< particle-particle contacts
  double Nb = 0, Nb_s = 0, Nb_r = 0, N0 = 0, N1 = 0;
  // coordination (eqs 10-13)
  double Zm = 0, Zss = 0, Zrs = 0, Zrr = 0;
  // forces
  double mean_fn = 0, mean_ft = 0;  ///< <fn>, <|ft|> over all pp contacts [N]
  // strong contacts: fn > <fn>, <fn> over ALL pp contacts (docs/physics.md §6, paper §3.2.2), decided exactly
  double strong_ratio = 0, strong_ratio_ss = 0, strong_ratio_rs = 0, strong_ratio_rr = 0;
  // fabric (eqs 14-16)
  TensorSummary fabric_all, fabric_strong, fabric_weak;
  // normal- and shear-force PDFs of x = f/<f> (fn and |ft|): bins [k dx, (k+1) dx), dx = pdf_max/bins,
  // density = count / (Nc dx); x >= pdf_max is counted in the overflow FRACTION, so that
  // sum(pdf dx) + overflow = 1 exactly in the integer counts (x < 0, cohesion only, goes to bin 0)
  std::vector<double> pdf_fn, pdf_ft, pdf_x;  ///< pdf_x = bin centres
  double pdf_fn_overflow = 0, pdf_ft_overflow = 0;  ///< fraction with x >= pdf_max
  /// eq 17 fit of the fn PDF (see fit_eq17): P = kA exp(-A x) for x > 1, P = kB x^B for x <= 1
  double fit_A = 0, fit_B = 0, fit_kA = 0, fit_kB = 0;
  // contact (Love-Weber) stress, compression positive [Pa]
  std::array<double, 9> lw_stress{};
  double volume = 0;

  /// Scalar columns for the time series (name, value), in a fixed order: counts, Z*, forces, strong
  /// ratios, pdf_fit_A/B/kA/kB, pdf_fn/ft_overflow, fabric*_1..3/_eig1..3/_dev, lw_xx..lw_xz.
  std::vector<std::pair<std::string, double>> columns() const;
};

/// The pure statistics: from every rank's local network (collective over comm), result on all
/// ranks. `volume` is the sample volume for the stress [m^3].
MicroStats compute_micro_stats(const Comm& comm, const LocalNetwork& net, double volume, const StatsSettings& s);
/// The same statistics read from the simulation's contact lists as they are visited, with no copy
/// of the network (after a contact-kernel call that stored the per-pair results). Equal, bit for
/// bit, to compute_micro_stats(comm, local_network(sim), ...).
MicroStats compute_micro_stats(const Comm& comm, const Simulation& sim, double volume, const StatsSettings& s);

/// Extract this rank's network from a simulation (after the contact kernel of a step).
LocalNetwork local_network(const Simulation& sim);

/// Result of the eq 17 fit.
struct Eq17Fit {
  double A = 0, B = 0;    ///< shape parameters of eq 17
  double kA = 0, kB = 0;  ///< prefactors: P = kA exp(-A x) (x > 1), P = kB x^B (x <= 1)
  int bins_A = 0, bins_B = 0;  ///< non-empty bins used on each side
};

/// Fit of eq 17 to a PDF given on bin centres x (paper §3.2.4): the strong part (x > 1) as
/// ln P = ln kA - A x, the weak part (0 < x <= 1) as ln P = ln kB + B ln x.
///
/// Decision (the paper gives eq 17 without prefactors and does not say how it was fitted):
/// - the prefactors kA, kB are free. Eq 17 as printed forces P(1) = 1 on both sides, which no
///   normalised density with <x> = 1 satisfies in general (e.g. P = exp(-x) has P(1) = 0.37);
///   fitting the printed form through the origin biases A and B by ln P(1) / x and ln P / ln x.
/// - weighted least squares with weights proportional to the bin probability (= counts / N):
///   the variance of ln(count) of a Poisson bin is 1/count, so the sparse tail bins do not
///   dominate.
/// - empty bins are skipped; with fewer than two usable bins a side gives A (or B) = k = 0.
/// With exact bin probabilities of an exponential tail the fitted A is exact (the bin average
/// of exp(-A x) is exp(-A x_centre) times a constant, absorbed by kA).
Eq17Fit fit_eq17(const std::vector<double>& x, const std::vector<double>& pdf);

TensorSummary summarize_tensor(const std::array<double, 9>& t);

}  // namespace dem
