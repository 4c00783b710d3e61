#include "runout/material/linear_elastic.hpp"

#include <cstdio>

#include <cmath>

#include "runout/core/error.hpp"

namespace runout::material {

RestState LinearElastic::rest_state() const {
  const double poisson = (3.0 * bulk_modulus_ - 2.0 * shear_modulus_) / (2.0 * (3.0 * bulk_modulus_ + shear_modulus_));
  RestState state;
  state.k0 = poisson / (1.0 - poisson);
  char rule[96];
  std::snprintf(rule, sizeof rule, "elastic, laterally confined: nu / (1 - nu), nu = %.6g", poisson);
  state.k0_rule = rule;
  return state;
}

LinearElastic::LinearElastic(double bulk_modulus, double shear_modulus, double density)
    : bulk_modulus_(bulk_modulus), shear_modulus_(shear_modulus), density_(density) {
  if (!(bulk_modulus > 0) || !(shear_modulus > 0) || !(density > 0))
    throw ConfigError("linear_elastic: moduli and density must be positive");
}

core::OptionSet LinearElastic::declare_parameters() {
  core::OptionSet options(kMethodName);
  options.add("young_modulus_pa", core::OptionType::number, "Young's modulus E").set_required().set_minimum(0.0, true);
  options.add("poisson_ratio", core::OptionType::number, "Poisson's ratio nu").set_required().set_minimum(-1.0, true).set_maximum(0.5, true);
  options.add("density_kg_m3", core::OptionType::number, "Reference density rho0").set_required().set_minimum(0.0, true);
  return options;
}

LinearElastic LinearElastic::from_parameters(const nlohmann::json& p) {
  const double young = p.at("young_modulus_pa").get<double>(), poisson = p.at("poisson_ratio").get<double>();
  return LinearElastic(bulk_from_young(young, poisson), shear_from_young(young, poisson), p.at("density_kg_m3").get<double>());
}

void LinearElastic::update(MaterialPoint& point, const Matrix3& velocity_gradient, double dt) const {
  hypoelastic_predictor(point.stress, velocity_gradient, dt, bulk_modulus_, shear_modulus_);
}

double LinearElastic::wave_speed(const MaterialPoint& point) const {
  const double density = point.density > 0 ? point.density : density_;
  return std::sqrt((bulk_modulus_ + 4.0 * shear_modulus_ / 3.0) / density);
}

}  // namespace runout::material
