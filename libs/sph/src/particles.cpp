#include "runout/sph/particles.hpp"

namespace runout::sph {

void Particles::add_soil(const Vec3& x, double m, double rho, const material::Matrix3& sigma, std::uint16_t material_index,
                         double u) {
  position.push_back(x);
  velocity.push_back({0, 0, 0});
  acceleration.push_back({0, 0, 0});
  mass.push_back(m);
  density.push_back(rho);
  density_rate.push_back(0.0);
  stress.push_back(sigma);
  pore_pressure.push_back(u);
  velocity_gradient.push_back(material::Matrix3::Zero());
  material.push_back(material_index);
  kind.push_back(ParticleKind::soil);
  wall.push_back(0);
  id.push_back(static_cast<std::uint32_t>(id.size()));
}

void Particles::add_wall(const Vec3& x, double m, double rho, std::uint32_t wall_index) {
  add_soil(x, m, rho, material::Matrix3::Zero(), 0);
  kind.back() = ParticleKind::wall;
  wall.back() = wall_index;
}

namespace {
template <typename T>
void apply(std::vector<T>& values, const std::vector<std::uint32_t>& order) {
  std::vector<T> sorted(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) sorted[i] = values[order[i]];
  values.swap(sorted);
}
}  // namespace

void Particles::permute(const std::vector<std::uint32_t>& order) {
  apply(position, order);
  apply(velocity, order);
  apply(acceleration, order);
  apply(mass, order);
  apply(density, order);
  apply(density_rate, order);
  apply(stress, order);
  apply(pore_pressure, order);
  apply(velocity_gradient, order);
  apply(material, order);
  apply(kind, order);
  apply(wall, order);
  apply(id, order);
}

}  // namespace runout::sph
