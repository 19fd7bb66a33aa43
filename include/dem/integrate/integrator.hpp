#pragma once
/// Central-difference time integration (SPEC §3), PFC local damping (SPEC §2 Decision) and the
/// time-step rule. Velocities live at half steps: v(t+dt/2) = v(t-dt/2) + F(t)/m dt,
/// x(t+dt) = x(t) + v(t+dt/2) dt, and the same for rotation with I = 2/5 m R^2.
#include "dem/contact/contact_law.hpp"
#include "dem/neighbor/pair_list.hpp"

namespace dem {

class ParticleStore;

/// PFC local damping per degree of freedom, F_i <- F_i - alpha |F_i| sign(v_i) and the same for
/// torques with w (SPEC §2), then the central-difference update of the owned particles (SPEC §3).
/// ps.f and ps.t (the contact sums) are left untouched.
void damp_and_integrate(ParticleStore& ps, double alpha, double dt);

/// Largest normal stiffness a particle of radius R and material m can see: its own material
/// (partner of the same radius, the maximiser of kn = E* pi min(R1,R2)^2/(R1+R2)), the other
/// material at the nearest available radius, or a wall (SPEC §3).
double max_normal_stiffness(double R, Material m, const ContactTable& table, double r_min_other, double r_max_other,
                            double r_min_same, double r_max_same, bool other_present);

/// Kinetic energy (translational + rotational) of the owned particles [J].
double kinetic_energy(const ParticleStore& ps);

}  // namespace dem
