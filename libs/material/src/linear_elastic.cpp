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

void declare_bulk_density(core::OptionSet& options) {
  options.add("density_kg_m3", core::OptionType::number, "Reference (bulk) density rho0; or give grain_density_kg_m3 and solid_fraction")
      .set_minimum(0.0, true);
  options.add("grain_density_kg_m3", core::OptionType::number, "Density of the grains rho_s, for a dry mass of bulk density rho_s m0")
      .set_minimum(0.0, true);
  options.add("solid_fraction", core::OptionType::number, "Solid volume fraction m0 of a dry mass (1 - porosity)")
      .set_minimum(0.0, true)
      .set_maximum(1.0);
}

double bulk_density_from(const nlohmann::json& p, const char* model) {
  const bool density = p.contains("density_kg_m3"), grains = p.contains("grain_density_kg_m3"), fraction = p.contains("solid_fraction");
  if (density && (grains || fraction))
    throw ConfigError(std::string(model) + ": give density_kg_m3, or grain_density_kg_m3 with solid_fraction, not both");
  if (density) return p.at("density_kg_m3").get<double>();
  if (!grains || !fraction)
    throw ConfigError(std::string(model) + ": needs density_kg_m3, or grain_density_kg_m3 and solid_fraction (a dry mass of bulk density rho_s m0)");
  return p.at("grain_density_kg_m3").get<double>() * p.at("solid_fraction").get<double>();
}

core::OptionSet LinearElastic::declare_parameters() {
  core::OptionSet options(kMethodName);
  options.add("young_modulus_pa", core::OptionType::number, "Young's modulus E").set_required().set_minimum(0.0, true);
  options.add("poisson_ratio", core::OptionType::number, "Poisson's ratio nu").set_required().set_minimum(-1.0, true).set_maximum(0.5, true);
  declare_bulk_density(options);
  return options;
}

LinearElastic LinearElastic::from_parameters(const nlohmann::json& p) {
  const double young = p.at("young_modulus_pa").get<double>(), poisson = p.at("poisson_ratio").get<double>();
  return LinearElastic(bulk_from_young(young, poisson), shear_from_young(young, poisson), bulk_density_from(p, kMethodName));
}

void LinearElastic::update(MaterialPoint& point, const Matrix3& velocity_gradient, double dt) const {
  hypoelastic_predictor(point.stress, velocity_gradient, dt, bulk_modulus_, shear_modulus_);
}

double LinearElastic::wave_speed(const MaterialPoint& point) const {
  const double density = point.density > 0 ? point.density : density_;
  return std::sqrt((bulk_modulus_ + 4.0 * shear_modulus_ / 3.0) / density);
}

}  // namespace runout::material
