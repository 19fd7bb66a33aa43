// Effect "platen": Coulomb friction on the two loading platens only (a boundary effect; the
// walls' parameters, src/contact/contact_table.cpp wall_params_from_config).
#include "effect_list.hpp"

namespace dem::calib::effects {
namespace {

class Platen final : public Effect {
 public:
  Platen() {
    name = "platen";
    title = "Platen (end) friction";
    physics = "Coulomb friction mu_w between particles and the two loading platens (x walls) only (docs/physics.md §8; lab end "
              "restraint, e.g. Tatsuoka et al. 1984)";
    kind = EffectKind::Boundary;
    params = {{"platen.mu", 0, 1.0, 0, 0.3, false, "-"}};
  }
  bool applicable(const EffectContext& c) const override { return c.has_shear; }
  std::vector<std::string> keys() const override { return {"effects.platen.mu"}; }

 protected:
  void set(Config& cfg, const std::vector<double>& v, const EffectContext&) const override {
    cfg.set("effects.platen.mu", v[0]);
  }
};

}  // namespace

const Effect& platen() {
  static const Platen e;
  return e;
}

}  // namespace dem::calib::effects
