#include "dem/particles/particle_store.hpp"

#include <cmath>
#include <numbers>

#include "dem/core/error.hpp"

namespace dem {

double sphere_mass(double density, double r) { return density * 4.0 / 3.0 * std::numbers::pi * r * r * r; }
double sphere_inertia(double mass, double r) { return 0.4 * mass * r * r; }

void ParticleStore::add_owned(ParticleId gid, Material m, double r, double density, const Vec3& pos,
                              const Vec3& vel, const Vec3& omega) {
  const double ms = sphere_mass(density, r);
  add_owned_raw(gid, m, r, r, ms, sphere_inertia(ms, r), pos, vel, omega);
}

void ParticleStore::add_owned_raw(ParticleId gid, Material m, double r, double r0, double ms, double in,
                                  const Vec3& pos, const Vec3& vel, const Vec3& omega) {
  if (n_ghost() != 0) throw Error("internal: add_owned with ghosts present");
  id.push_back(gid);
  mat.push_back(m);
  radius.push_back(r);
  radius0.push_back(r0);
  mass.push_back(ms);
  inertia.push_back(in);
  x.push_back(pos);
  v.push_back(vel);
  w.push_back(omega);
  f.push_back(Vec3::Zero());
  t.push_back(Vec3::Zero());
  x_ref.push_back(pos);
  ++n_owned_;
}

void ParticleStore::add_ghost(ParticleId gid, Material m, double r, double r0, double ms, const Vec3& pos,
                              const Vec3& vel, const Vec3& omega) {
  id.push_back(gid);
  mat.push_back(m);
  radius.push_back(r);
  radius0.push_back(r0);
  mass.push_back(ms);
  inertia.push_back(0.0);
  x.push_back(pos);
  v.push_back(vel);
  w.push_back(omega);
  f.push_back(Vec3::Zero());
  t.push_back(Vec3::Zero());
  x_ref.push_back(pos);
}

void ParticleStore::resize_all(std::size_t n) {
  id.resize(n);
  mat.resize(n);
  radius.resize(n);
  radius0.resize(n);
  mass.resize(n);
  inertia.resize(n);
  x.resize(n);
  v.resize(n);
  w.resize(n);
  f.resize(n);
  t.resize(n);
  x_ref.resize(n);
}

void ParticleStore::clear_ghosts() { resize_all(n_owned_); }

void ParticleStore::compact_owned(const std::vector<char>& keep) {
  if (n_ghost() != 0) throw Error("internal: compact_owned with ghosts present");
  std::size_t k = 0;
  for (std::size_t i = 0; i < n_owned_; ++i) {
    if (!keep[i]) continue;
    if (k != i) {
      id[k] = id[i]; mat[k] = mat[i]; radius[k] = radius[i]; radius0[k] = radius0[i]; mass[k] = mass[i]; inertia[k] = inertia[i];
      x[k] = x[i]; v[k] = v[i]; w[k] = w[i]; f[k] = f[i]; t[k] = t[i]; x_ref[k] = x_ref[i];
    }
    ++k;
  }
  n_owned_ = k;
  resize_all(k);
}

template <class T>
static void apply_perm(std::vector<T>& a, const std::vector<std::int32_t>& perm) {
  std::vector<T> b(perm.size());
  for (std::size_t k = 0; k < perm.size(); ++k) b[k] = a[perm[k]];
  a.swap(b);
}

void ParticleStore::permute_owned(const std::vector<std::int32_t>& perm) {
  if (n_ghost() != 0 || perm.size() != n_owned_) throw Error("internal: permute_owned needs a full permutation, no ghosts");
  apply_perm(id, perm); apply_perm(mat, perm); apply_perm(radius, perm); apply_perm(radius0, perm); apply_perm(mass, perm);
  apply_perm(inertia, perm); apply_perm(x, perm); apply_perm(v, perm); apply_perm(w, perm);
  apply_perm(f, perm); apply_perm(t, perm); apply_perm(x_ref, perm);
}

void ParticleStore::clear() {
  n_owned_ = 0;
  resize_all(0);
}

void ParticleStore::reserve(std::size_t n) {
  id.reserve(n); mat.reserve(n); radius.reserve(n); radius0.reserve(n); mass.reserve(n); inertia.reserve(n);
  x.reserve(n); v.reserve(n); w.reserve(n); f.reserve(n); t.reserve(n); x_ref.reserve(n);
}

}  // namespace dem
