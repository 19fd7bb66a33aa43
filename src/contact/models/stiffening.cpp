// Strain-stiffening sub-model: its config keys (effects.stiffening.*) onto the contacts with rubber.
#include "dem/contact/models/stiffening.hpp"

#include "dem/config/config.hpp"

namespace dem::models::stiffening {

void configure(ContactTable& t, const Config& cfg) {
  const double c = cfg.get_real("effects.stiffening.c");
  if (!(c > 0)) return;
  for (ContactType ct : {ContactType::RubberSand, ContactType::RubberRubber}) {
    t[ct].stiff_c = c;
    t[ct].stiff_m = cfg.get_real("effects.stiffening.m");
  }
}

}  // namespace dem::models::stiffening
