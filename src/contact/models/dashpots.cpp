// Dashpot sub-model: its config keys (contact.<ss|rs|rr|wall>.beta_n / beta_s) onto the table.
#include "dem/contact/models/dashpots.hpp"

#include "dem/config/config.hpp"
#include "dem/contact/contact_kernel.hpp"

namespace dem::models::dashpots {

void configure(ContactTable& t, const Config& cfg) {
  for (int c = 0; c < kNumContactTypes; ++c) {
    const std::string p = contact_key_prefix(static_cast<ContactType>(c));
    t.type[c].beta_n = cfg.get_real(p + "beta_n");
    t.type[c].beta_s = cfg.get_real(p + "beta_s");
  }
}

}  // namespace dem::models::dashpots
