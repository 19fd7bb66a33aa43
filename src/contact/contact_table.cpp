#include "dem/config/config.hpp"
#include "dem/contact/contact_law.hpp"

namespace dem {

ContactTable ContactTable::from_config(const Config& cfg) {
  ContactTable t;
  const char* names[kNumContactTypes] = {"ss", "rs", "rr", "wall"};
  for (int c = 0; c < kNumContactTypes; ++c) {
    const std::string p = std::string("contact.") + names[c] + ".";
    ContactParams& q = t.type[c];
    q.E_star = cfg.get_real(p + "E_star");
    q.kappa = cfg.get_real(p + "kappa");
    q.mu = cfg.get_real(p + "mu");
    q.mu_r = cfg.get_real(p + "mu_r");
    q.beta_n = cfg.get_real(p + "beta_n");
    q.beta_s = cfg.get_real(p + "beta_s");
  }
  return t;
}

}  // namespace dem
