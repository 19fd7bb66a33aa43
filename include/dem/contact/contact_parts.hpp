#pragma once
/// The sub-models of the contact law (include/dem/contact/models/) and the ContactParams fields
/// each one owns. Two facts follow from this table and nowhere else:
///   - which parameter sets need the full scalar law: uses_options is true when any sub-model the
///     SIMD kernel does not evaluate is on;
///   - that every field has an owner: tests/unit/test_contact_parts.cpp checks that the fields
///     below tile ContactParams, and that changing any field of a sub-model that is on changes the
///     forces the kernel computes (a field no evaluating path reads fails that test).
/// Adding a sub-model: its header in models/, its `used` predicate and its fields here, its step
/// in contact_law.hpp, its time-step part in the integrator if it stiffens or damps.
#include <array>
#include <cstddef>
#include <string_view>

#include "dem/contact/contact_types.hpp"
#include "dem/contact/models/cohesion.hpp"
#include "dem/contact/models/dashpots.hpp"
#include "dem/contact/models/hertz.hpp"
#include "dem/contact/models/rolling.hpp"
#include "dem/contact/models/stiffening.hpp"

namespace dem {

/// One sub-model of the law.
struct ContactPart {
  std::string_view name;
  bool (*used)(const ContactParams&);  ///< whether it acts with these parameters
  bool simd;                           ///< evaluated by the SIMD kernel too (the paper's law)
};

namespace detail {
inline bool always(const ContactParams&) { return true; }
}  // namespace detail

/// Every sub-model, in the order the law applies them.
inline constexpr std::array<ContactPart, 7> kContactParts = {{
    {"linear", detail::always, true},
    {"hertz", models::hertz::used, false},
    {"stiffening", models::stiffening::used, false},
    {"cohesion", models::cohesion::used, false},
    {"dashpots", models::dashpots::used, false},
    {"sliding", detail::always, true},
    {"rolling", models::rolling::used, true},
}};

/// One field of ContactParams and the sub-model that owns it.
struct ContactParamField {
  std::string_view name;
  std::string_view part;  ///< a name of kContactParts
  std::size_t offset, size;
};

#define DEM_CONTACT_FIELD(f, part) {#f, part, offsetof(ContactParams, f), sizeof(ContactParams::f)}
inline constexpr std::array<ContactParamField, 13> kContactParamFields = {{
    DEM_CONTACT_FIELD(E_star, "linear"),
    DEM_CONTACT_FIELD(kappa, "linear"),
    DEM_CONTACT_FIELD(mu, "sliding"),
    DEM_CONTACT_FIELD(mu_r, "rolling"),
    DEM_CONTACT_FIELD(beta_n, "dashpots"),
    DEM_CONTACT_FIELD(beta_s, "dashpots"),
    DEM_CONTACT_FIELD(normal, "hertz"),
    DEM_CONTACT_FIELD(hz_E_eff, "hertz"),
    DEM_CONTACT_FIELD(hz_G_eff, "hertz"),
    DEM_CONTACT_FIELD(stiff_c, "stiffening"),
    DEM_CONTACT_FIELD(stiff_m, "stiffening"),
    DEM_CONTACT_FIELD(cohesion_F, "cohesion"),
    DEM_CONTACT_FIELD(cohesion_gamma, "cohesion"),
}};
#undef DEM_CONTACT_FIELD

/// Whether a parameter set uses a sub-model the SIMD kernel does not evaluate; the kernels run the
/// plain paper law without those branches otherwise.
inline bool uses_options(const ContactParams& p) {
  for (const ContactPart& m : kContactParts)
    if (!m.simd && m.used(p)) return true;
  return false;
}

}  // namespace dem
