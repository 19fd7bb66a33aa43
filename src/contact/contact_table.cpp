// The parameter table of the contact law from the config: the base keys contact.<ss|rs|rr|wall>.*
// here, each optional sub-model's keys in its own file (src/contact/models/).
#include "dem/config/config.hpp"
#include "dem/contact/contact_law.hpp"
#include "dem/contact/contact_kernel.hpp"
#include "dem/walls/walls.hpp"

namespace dem {

ContactTable ContactTable::from_config(const Config& cfg) {
  ContactTable t;
  for (int c = 0; c < kNumContactTypes; ++c) {
    const std::string p = contact_key_prefix(static_cast<ContactType>(c));
    ContactParams& q = t.type[c];
    q.E_star = cfg.get_real(p + "E_star");
    q.kappa = cfg.get_real(p + "kappa");
    q.mu = cfg.get_real(p + "mu");
    q.mu_r = cfg.get_real(p + "mu_r");
  }
  models::dashpots::configure(t, cfg);
  models::hertz::configure(t, cfg);
  models::stiffening::configure(t, cfg);
  models::cohesion::configure(t, cfg);
  return t;
}

std::string contact_key_prefix(ContactType c) {
  static const char* names[kNumContactTypes] = {"ss", "rs", "rr", "wall"};
  return std::string("contact.") + names[static_cast<int>(c)] + ".";
}

}  // namespace dem

namespace dem {

WallParams wall_params_from_config(const Config& cfg) {
  const ContactTable t = ContactTable::from_config(cfg);
  WallParams w;
  w.fill(t[ContactType::Wall]);
  // Platen friction (docs/physics.md §8): the two loading platens (x walls) get their own friction.
  const double mu = cfg.get_real("effects.platen.mu");
  w[0].mu = w[1].mu = mu > 0 ? mu : w[0].mu;
  return w;
}

}  // namespace dem
