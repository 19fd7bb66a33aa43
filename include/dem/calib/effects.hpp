#pragma once
/// The effect registry of the closed loop (issue 7, docs/physics.md §8): each candidate physical effect the
/// base model may lack is a model extension with its own parameter(s), off by default. The law of
/// a contact effect is its sub-model in contact/models/ (tests/unit/test_calib.cpp checks each
/// one's physics); each effect, one class in src/calib/effects/, says how its parameters map onto
/// solver config keys, their bounds, the "off" value and the finite-difference probe the diagnosis
/// uses.
///
/// Parameters are expressed in units that keep their meaning while the base parameters move:
///   hertz       switch (0/1); E_sand (E_rubber) MATCHED so that the Hertz tangent stiffness at the
///               reference contact force equals the linear kn of contact.ss.E_star (rr.E_star):
///               the base stiffness parameter keeps its meaning, Hertz adds the pressure dependence
///   platen      mu_w = effects.platen.mu on the x walls (lab end restraint)
///   viscous     beta = contact.<ss|rs|rr>.beta_n = beta_s (dashpots c = 2 beta sqrt(m* k))
///   stiffening  s = relative rise of the rubber contact stiffness at the reference overlap,
///               effects.stiffening.c = s / (g_ref/Rbar)^m (m = effects.stiffening.m)
///   cohesion    f = Fc / (sigma_ref d50^2): effects.cohesion.F = f sigma_ref d50^2 [N]
///   assembly    dn = rise of the generation porosity above sample.porosity_table: the sample is
///               assembled from a sparser cloud, with the preparation friction (isotropic.mu_ss,
///               isotropic.mu_r_ss) already acting while the grains grow (rearrange.mu, mu_r); the
///               box is scaled so that the particle count stays that of the base protocol
///
/// Kinds: a `contact` effect changes the contact law, a `boundary` effect the walls, a `state`
/// effect the preparation, i.e. the density state each test starts shearing from. A state effect's
/// density tables are measured again at every model point that carries it (the lab state ->
/// DEM state mapping of state_map.hpp is part of what it changes).
#include <string>
#include <vector>

#include "dem/config/config.hpp"

namespace dem::calib {

/// Scales the effects' parameters are expressed in.
struct EffectContext {
  double sigma_ref_kPa = 100;  ///< reference confining stress (median of the calibration tests)
  bool has_rubber = false;     ///< any test with rubber
  bool has_shear = true;       ///< any shear test (platen friction only acts there)
};

struct EffectParam {
  std::string name;   ///< e.g. "platen.mu" (what the report shows)
  double lo = 0, hi = 1;
  double off = 0;     ///< value with the effect off (the base model)
  double probe = 0.1; ///< finite-difference value of the screening
  bool discrete = false;  ///< a switch (0/1): screened, not optimised
  std::string unit;
};

enum class EffectKind { Contact, Boundary, State };
/// "contact", "boundary" or "state".
const char* effect_kind_name(EffectKind k);

/// One candidate effect: its registry entry (name, kind, title, physics, parameters) and its
/// mapping onto the solver's config keys. Each effect is one subclass in its own file
/// (src/calib/effects/<name>.cpp), listed once in the registry (src/calib/effects.cpp); the law of
/// a contact effect is its sub-model in include/dem/contact/models/.
class Effect {
 public:
  virtual ~Effect() = default;
  std::string name;    ///< registry name (config: diagnosis.candidates)
  EffectKind kind = EffectKind::Contact;
  std::string title;   ///< human name
  std::string physics; ///< the law, with its source
  std::vector<EffectParam> params;
  /// A contact effect: the sub-model of the contact law that is its law (a name of kContactParts,
  /// include/dem/contact/contact_parts.hpp); "" for boundary and state effects.
  std::string law;
  /// Whether the effect can act on this data (e.g. stiffening needs rubber, platen friction and
  /// the assembly shear tests). Default: always.
  virtual bool applicable(const EffectContext& c) const;
  /// Set the effect's config keys for parameter values `v` (same order as params; InputError on
  /// another count). Reads the base parameters already in cfg (Hertz matching, stiffening
  /// reference overlap): apply LAST.
  void apply(Config& cfg, const std::vector<double>& v, const EffectContext& c) const;
  /// The solver config keys this effect writes (for the report).
  virtual std::vector<std::string> keys() const = 0;

 protected:
  /// The mapping itself (v has params.size() values).
  virtual void set(Config& cfg, const std::vector<double>& v, const EffectContext& c) const = 0;
};

/// Whether the values `ev` (one per parameter of `params`) leave the effect off: every parameter
/// within 1e-9 of its range from its `off` value (a refit that drives the effect there is a point
/// of the base model). Sizes must agree (InputError).
bool effect_is_off(const std::vector<double>& ev, const std::vector<EffectParam>& params);

/// Every registered effect, in a fixed order.
const std::vector<const Effect*>& effect_registry();
/// The effect called `name`; InputError listing the valid names otherwise.
const Effect& find_effect(const std::string& name);

// ---- the scale relations (unit-tested)

/// Reference normal contact force of a particle of diameter d [m] under sigma [Pa]: F = sigma d^2.
inline double reference_force(double sigma_Pa, double d) { return sigma_Pa * d * d; }
/// Hertz effective modulus E_eff whose tangent stiffness (6 E_eff^2 Rbar F)^(1/3) at force F equals kn.
double hertz_matched_E_eff(double kn, double R_eff, double F);
/// Linear kn of two equal spheres of radius R with modulus E* (docs/physics.md §2: E* pi R^2 / 2R).
double linear_kn_equal(double E_star, double R);
/// Median diameter of the PSD table at config key `key` [m].
double d50_of(const Config& cfg, const char* key);

}  // namespace dem::calib
