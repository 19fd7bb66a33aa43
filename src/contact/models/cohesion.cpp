// Cohesion sub-model: its config keys (effects.cohesion.*) onto the particle-particle contacts.
#include "dem/contact/models/cohesion.hpp"

#include "dem/config/config.hpp"

namespace dem::models::cohesion {

void configure(ContactTable& t, const Config& cfg) {
  for (ContactType ct : {ContactType::SandSand, ContactType::RubberSand, ContactType::RubberRubber}) {
    t[ct].cohesion_F = cfg.get_real("effects.cohesion.F");
    t[ct].cohesion_gamma = cfg.get_real("effects.cohesion.gamma");
  }
}

}  // namespace dem::models::cohesion
