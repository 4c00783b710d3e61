#pragma once
/// \file
/// The interface every constitutive model implements, and the registry that creates them by
/// name from a JSON parameter object. Models are point-level: they see one material point's
/// state and its velocity gradient, never particles or neighbours. Sign convention of
/// docs/model.md: tension positive, compression negative.

#include <Eigen/Dense>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runout/core/options.hpp"

namespace runout::material {

using Matrix3 = Eigen::Matrix3d;

/// State of one material point that a model reads and updates.
struct MaterialPoint {
  Matrix3 stress = Matrix3::Zero();  ///< total Cauchy stress [Pa]
  double density = 0.0;              ///< current density [kg/m^3] (the solver integrates it)
  double pore_pressure = 0.0;        ///< u_f [Pa] (models without pore fluid leave it alone)
};

/// What the fill stage takes from a material for the geostatic state at rest (docs/model.md,
/// "Initial state"); the density is the model's reference_density().
struct RestState {
  double k0 = 1.0;  ///< earth pressure coefficient at rest sigma'_h / sigma'_v [-]
  std::string k0_rule = "isotropic: a fluid at rest";  ///< how k0 follows from the parameters, for fill.json
  std::optional<double> solid_fraction;  ///< m0 [-], where the model carries one
  std::optional<double> water_density;   ///< [kg/m^3] of the model's own pore water, where it has one
};

/// One constitutive law.
class ConstitutiveModel {
 public:
  virtual ~ConstitutiveModel() = default;
  /// Registry key, e.g. "linear_elastic".
  virtual std::string method_name() const = 0;
  /// Advances `point.stress` over `dt` [s] for the velocity gradient L = grad v [1/s]
  /// (L_ab = d v_a / d x_b), with an objective (Jaumann) rate where the model is rate-based.
  virtual void update(MaterialPoint& point, const Matrix3& velocity_gradient, double dt) const = 0;
  /// Speed of the fastest wave at this state [m/s], for the time-step limit.
  virtual double wave_speed(const MaterialPoint& point) const = 0;
  /// Reference density rho0 [kg/m^3].
  virtual double reference_density() const = 0;
  /// Largest dynamic viscosity the model applies [Pa s], for the viscous time-step limit;
  /// 0 for rate-independent solids.
  virtual double dynamic_viscosity() const { return 0.0; }
  /// K0, m0 and the pore water the fill stage builds the state at rest with.
  virtual RestState rest_state() const { return {}; }
  /// True if update() advances `pore_pressure` (models without pore fluid leave it alone).
  virtual bool evolves_pore_pressure() const { return false; }
  /// The model dynamic relaxation uses before t = 0 (docs/model.md, "Initial state"), or nullptr
  /// when it is this model itself.
  virtual std::unique_ptr<ConstitutiveModel> for_relaxation() const { return nullptr; }
  /// Names of the per-point quantities the model derives (for output); empty if none.
  virtual std::vector<std::string> derived_field_names() const { return {}; }
  /// Their values at `point` for the velocity gradient L, in the order of derived_field_names().
  virtual std::vector<double> derived_fields(const MaterialPoint& /*point*/, const Matrix3& /*velocity_gradient*/) const {
    return {};
  }
};

/// Jaky's K0 = 1 - sin(phi) for the friction angle `phi` [rad], with the rule for fill.json.
RestState jaky_rest_state(double friction_angle_rad);

/// Splits L into the strain rate D = sym(L) and the spin W = skew(L).
inline void split_velocity_gradient(const Matrix3& velocity_gradient, Matrix3& strain_rate, Matrix3& spin) {
  strain_rate = 0.5 * (velocity_gradient + velocity_gradient.transpose());
  spin = 0.5 * (velocity_gradient - velocity_gradient.transpose());
}

/// Jaumann corotational term of the stress rate: W sigma - sigma W (= sigma W^T + W sigma).
inline Matrix3 jaumann_spin_term(const Matrix3& stress, const Matrix3& spin) { return spin * stress - stress * spin; }

/// Hypoelastic predictor with the Jaumann rate, in place:
///   sigma += dt ((W sigma - sigma W) + K tr(D) I + 2 G dev(D)).
inline void hypoelastic_predictor(Matrix3& stress, const Matrix3& velocity_gradient, double dt, double bulk_modulus,
                                  double shear_modulus) {
  Matrix3 strain_rate, spin;
  split_velocity_gradient(velocity_gradient, strain_rate, spin);
  const double volumetric = strain_rate.trace();
  const Matrix3 deviatoric = strain_rate - volumetric / 3.0 * Matrix3::Identity();
  stress += dt * (jaumann_spin_term(stress, spin) + bulk_modulus * volumetric * Matrix3::Identity() +
                  2.0 * shear_modulus * deviatoric);
}

/// Creates models by name. Each entry declares its parameters, so an unknown parameter or a
/// value out of bounds is a ConfigError before any model is built.
class ModelRegistry {
 public:
  using Creator = std::function<std::unique_ptr<ConstitutiveModel>(const nlohmann::json& parameters)>;
  /// Registers `name` with its parameter declarations and creator.
  void add(const std::string& name, core::OptionSet parameters, Creator creator);
  /// Validates `parameters` against the declarations of `name` and creates the model.
  /// \throws ConfigError for an unknown name (listing the known ones) or bad parameters.
  std::unique_ptr<ConstitutiveModel> create(const std::string& name, const nlohmann::json& parameters,
                                            const std::string& source) const;
  std::vector<std::string> names() const;
  const core::OptionSet& parameters(const std::string& name) const;

 private:
  struct Entry {
    std::string name;
    core::OptionSet parameters;
    Creator creator;
  };
  const Entry& find(const std::string& name) const;
  std::vector<Entry> entries_;
};

/// Registers linear_elastic, drucker_prager, newtonian_fluid and liang2017_dilatancy.
void register_models(ModelRegistry& registry);

}  // namespace runout::material
