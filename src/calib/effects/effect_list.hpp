#pragma once
// The effects of the registry, one per file of this folder (src/calib/effects.cpp lists them).
#include "dem/calib/effects.hpp"

namespace dem::calib::effects {

const Effect& hertz();
const Effect& platen();
const Effect& viscous();
const Effect& stiffening();
const Effect& cohesion();
const Effect& assembly();

}  // namespace dem::calib::effects
