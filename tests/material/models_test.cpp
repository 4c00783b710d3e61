// Constitutive models at one material point, driven by prescribed velocity gradients and
// compared with closed-form solutions.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "runout/core/error.hpp"
#include "runout/material/constitutive_model.hpp"
#include "runout/material/drucker_prager.hpp"
#include "runout/material/linear_elastic.hpp"
#include "runout/material/newtonian_fluid.hpp"

namespace {

using runout::material::Matrix3;
using runout::material::MaterialPoint;

constexpr double kYoung = 10e6, kPoisson = 0.3, kDensity = 2000.0;
const double kBulk = kYoung / (3 * (1 - 2 * kPoisson));   // 8.333 MPa
const double kShear = kYoung / (2 * (1 + kPoisson));      // 3.846 MPa

void drive(const runout::material::ConstitutiveModel& model, MaterialPoint& point, const Matrix3& gradient, double duration,
           int steps) {
  const double dt = duration / steps;
  for (int i = 0; i < steps; ++i) model.update(point, gradient, dt);
}

double invariant_j2(const Matrix3& s) {
  const Matrix3 dev = s - s.trace() / 3.0 * Matrix3::Identity();
  return 0.5 * dev.squaredNorm();
}

TEST(ModelRegistry, CreatesByNameAndRejectsBadParameters) {
  runout::material::ModelRegistry registry;
  runout::material::register_models(registry);
  const nlohmann::json elastic = {{"young_modulus_pa", kYoung}, {"poisson_ratio", kPoisson}, {"density_kg_m3", kDensity}};
  EXPECT_EQ(registry.create("linear_elastic", elastic, "scene.json")->method_name(), "linear_elastic");
  try {
    registry.create("mohr_coulomb", elastic, "scene.json");
    FAIL();
  } catch (const runout::ConfigError& error) {
    EXPECT_NE(std::string(error.what()).find("known: linear_elastic, drucker_prager, newtonian_fluid"), std::string::npos);
  }
  EXPECT_THROW(registry.create("drucker_prager", elastic, "scene.json"), runout::ConfigError);  // friction angle missing
  auto bad = elastic;
  bad["poisson_ratio"] = 0.6;
  EXPECT_THROW(registry.create("linear_elastic", bad, "scene.json"), runout::ConfigError);
  // Drucker-Prager's documented defaults E = 1e8 Pa, nu = 0.3: K = E / (3 (1 - 2 nu)) = 8.333e7,
  // G = E / (2 (1 + nu)) = 3.846e7, P-wave speed sqrt((K + 4 G / 3) / rho) = 259.4 m/s at
  // 2000 kg/m^3; a dry sand's bulk density rho_s m0 = 2650 x 0.6 = 1590 kg/m^3.
  const auto soil = registry.create("drucker_prager", {{"density_kg_m3", 2000.0}, {"friction_angle_deg", 30.0}}, "scene.json");
  MaterialPoint at_rest;
  at_rest.density = 2000.0;
  EXPECT_NEAR(soil->wave_speed(at_rest), std::sqrt((1e8 / 1.2 + 4.0 / 3.0 * 1e8 / 2.6) / 2000.0), 1e-9);
  EXPECT_NEAR(soil->wave_speed(at_rest), 259.4, 0.05);
  const auto sand =
      registry.create("drucker_prager", {{"grain_density_kg_m3", 2650.0}, {"solid_fraction", 0.6}, {"friction_angle_deg", 32.0}}, "scene.json");
  EXPECT_DOUBLE_EQ(sand->reference_density(), 1590.0);
}

TEST(LinearElastic, UniaxialStrainMatchesHookesLaw) {
  const runout::material::LinearElastic model(kBulk, kShear, kDensity);
  MaterialPoint point;
  point.density = kDensity;
  Matrix3 gradient = Matrix3::Zero();
  gradient(0, 0) = -1e-3;  // compression at 1e-3 /s for 1 s: strain -1e-3
  drive(model, point, gradient, 1.0, 1000);
  const double strain = -1e-3;
  EXPECT_NEAR(point.stress(0, 0), (kBulk + 4.0 * kShear / 3.0) * strain, 1e-6 * kBulk * 1e-3);
  EXPECT_NEAR(point.stress(1, 1), (kBulk - 2.0 * kShear / 3.0) * strain, 1e-6 * kBulk * 1e-3);
  EXPECT_NEAR(point.stress(0, 1), 0.0, 1e-9);
  EXPECT_NEAR(model.wave_speed(point), std::sqrt((kBulk + 4.0 * kShear / 3.0) / kDensity), 1e-12);
}

TEST(LinearElastic, RigidRotationKeepsInvariantsAndTurnsTheStress) {
  // A quarter turn about z by pure spin: the Jaumann rate rotates the stress with the body.
  // Forward Euler grows the norm by (1 + (omega dt)^2 / 2) per step: 1.2e-4 over 1e4 steps.
  const runout::material::LinearElastic model(kBulk, kShear, kDensity);
  MaterialPoint point;
  point.density = kDensity;
  point.stress.diagonal() << -100e3, -50e3, -10e3;
  const double i1 = point.stress.trace(), j2 = invariant_j2(point.stress), j3 = point.stress.determinant();
  const double omega = 1.0;  // [rad/s]
  Matrix3 gradient = Matrix3::Zero();
  gradient(0, 1) = -omega;
  gradient(1, 0) = omega;
  drive(model, point, gradient, std::numbers::pi / 2 / omega, 10000);
  EXPECT_NEAR(point.stress.trace(), i1, 1e-3 * std::abs(i1));
  EXPECT_NEAR(invariant_j2(point.stress), j2, 1e-3 * j2);
  EXPECT_NEAR(point.stress.determinant(), j3, 1e-3 * std::abs(j3));
  EXPECT_NEAR(point.stress(0, 0), -50e3, 1e-3 * 100e3);
  EXPECT_NEAR(point.stress(1, 1), -100e3, 1e-3 * 100e3);
}

TEST(DruckerPrager, ConeConstantsMatchMohrCoulombInPlaneStrain) {
  const double phi = 30.0 * std::numbers::pi / 180.0, c = 10e3;
  const runout::material::DruckerPrager model(kBulk, kShear, kDensity, phi, c);
  // alpha = tan 30 / sqrt(9 + 12 tan^2 30) = 0.57735 / sqrt(13); k_c = 3 c / sqrt(13).
  EXPECT_NEAR(model.alpha(), std::tan(phi) / std::sqrt(13.0), 1e-12);
  EXPECT_NEAR(model.k_c(), 3.0 * c / std::sqrt(13.0), 1e-9);
}

TEST(DruckerPrager, ReturnMappingLandsOnTheConeFromAnyState) {
  const runout::material::DruckerPrager model(kBulk, kShear, kDensity, 30.0 * std::numbers::pi / 180.0, 5e3);
  std::mt19937 random(12345);
  std::uniform_real_distribution<double> component(-200e3, 100e3);
  for (int trial = 0; trial < 5000; ++trial) {
    Matrix3 stress;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b) stress(a, b) = stress(b, a) = component(random);
    const double before = model.yield_function(stress);
    const Matrix3 original = stress;
    const bool changed = model.return_to_cone(stress);
    EXPECT_EQ(changed, before > 0.0);
    EXPECT_LE(model.yield_function(stress), 1e-9 * 200e3);
    if (!changed) {
      EXPECT_EQ(stress, original);
    }
    // Tension cracking never leaves I1 above the apex.
    EXPECT_LE(stress.trace(), model.k_c() / model.alpha() * (1 + 1e-12));
  }
}

TEST(DruckerPrager, DilatantReturnFollowsThePlasticPotential) {
  // psi = phi (associated): the correction is -d_lambda C : dg/dsigma, so the mean stress
  // moves by 9 K alpha_psi per G in sqrt(J2) (de Souza Neto et al. 2008, Box 8.9), and the
  // state lands on the cone.
  const double phi = 30.0 * std::numbers::pi / 180.0;
  const runout::material::DruckerPrager model(kBulk, kShear, kDensity, phi, 5e3, phi);
  const double alpha_psi = std::tan(phi) / std::sqrt(9.0 + 12.0 * std::tan(phi) * std::tan(phi));
  std::mt19937 random(777);
  std::uniform_real_distribution<double> component(-200e3, 20e3);
  int checked = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Matrix3 stress;
    for (int a = 0; a < 3; ++a)
      for (int b = a; b < 3; ++b) stress(a, b) = stress(b, a) = component(random);
    const Matrix3 before = stress;
    if (!model.return_to_cone(stress)) continue;
    EXPECT_NEAR(model.yield_function(stress), 0.0, 1e-9 * 200e3);
    const double d_i1 = stress.trace() - before.trace();
    const double d_root_j2 = std::sqrt(invariant_j2(stress)) - std::sqrt(invariant_j2(before));
    if (std::sqrt(invariant_j2(stress)) < 1.0) continue;  // the apex
    EXPECT_NEAR(d_i1 / d_root_j2, 9.0 * kBulk * alpha_psi / kShear, 1e-6 * 9.0 * kBulk * alpha_psi / kShear);
    EXPECT_LT(d_i1, 0.0);  // dilation under constraint raises the confinement
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(DruckerPrager, TensileStateGoesToTheApex) {
  const runout::material::DruckerPrager model(kBulk, kShear, kDensity, 30.0 * std::numbers::pi / 180.0, 10e3);
  Matrix3 stress = 50e3 * Matrix3::Identity();
  stress(0, 1) = stress(1, 0) = 20e3;
  model.return_to_cone(stress);
  EXPECT_NEAR(stress.trace(), model.k_c() / model.alpha(), 1e-6);
  EXPECT_NEAR(invariant_j2(stress), 0.0, 1e-6);  // at the apex the cone has no deviatoric room
}

TEST(DruckerPrager, SimpleShearReachesTheYieldStressAndStaysThere) {
  // Under 100 kPa confinement, shearing at a constant rate loads elastically at G until
  // sqrt(J2) = k_c - alpha I1, then flows at that stress (perfect plasticity, no dilatancy:
  // the mean stress stays at -100 kPa).
  const double phi = 30.0 * std::numbers::pi / 180.0;
  const runout::material::DruckerPrager model(kBulk, kShear, kDensity, phi, 0.0);
  MaterialPoint point;
  point.density = kDensity;
  point.stress = -100e3 * Matrix3::Identity();
  Matrix3 gradient = Matrix3::Zero();
  gradient(0, 1) = 0.02;  // d v_x / d y [1/s]
  const double yield = model.k_c() - model.alpha() * (-300e3);
  // Elastic until tau = sqrt(J2) reaches the yield stress; gamma = tau / G.
  drive(model, point, gradient, 0.5 * yield / kShear / 0.02, 2000);
  EXPECT_NEAR(std::sqrt(invariant_j2(point.stress)), 0.5 * yield, 1e-3 * yield);
  drive(model, point, gradient, 5.0, 20000);
  EXPECT_NEAR(std::sqrt(invariant_j2(point.stress)), yield, 1e-6 * yield);
  EXPECT_NEAR(point.stress.trace(), -300e3, 1e-3 * 300e3);
}

TEST(NewtonianFluid, TaitPressureAndViscousStress) {
  const runout::material::NewtonianFluid model(1000.0, 20.0, 1e-3, 7.0);
  MaterialPoint point;
  point.density = 1010.0;
  Matrix3 gradient = Matrix3::Zero();
  gradient(0, 1) = 3.0;
  model.update(point, gradient, 1e-4);
  const double pressure = 1000.0 * 400.0 / 7.0 * (std::pow(1.01, 7.0) - 1.0);
  EXPECT_NEAR(model.pressure(1010.0), pressure, 1e-9 * pressure);
  EXPECT_NEAR(point.stress(0, 0), -pressure, 1e-9 * pressure);
  EXPECT_NEAR(point.stress(0, 1), 2.0 * 1e-3 * 1.5, 1e-15);  // 2 mu D_xy, D_xy = 3 / 2
  MaterialPoint rest;
  rest.density = 1000.0;
  EXPECT_DOUBLE_EQ(model.wave_speed(rest), 20.0);
}

// Bingham (Papanastasiou-regularised): in simple shear v_x = g y the shear stress is
// tau_y (1 - exp(-m g)) + mu g; well above 1/m it is the Bingham law tau_y + mu g.
TEST(NewtonianFluid, BinghamShearStressFollowsTheRegularisedLaw) {
  const double yield = 500.0, viscosity = 2.0, regularisation = 100.0;
  const runout::material::NewtonianFluid model(1000.0, 20.0, viscosity, 7.0, yield, regularisation);
  for (const double rate : {1e-4, 1e-2, 0.1, 10.0}) {
    MaterialPoint point;
    point.density = 1000.0;
    Matrix3 gradient = Matrix3::Zero();
    gradient(0, 1) = rate;
    model.update(point, gradient, 1e-4);
    const double expected = yield * (1.0 - std::exp(-regularisation * rate)) + viscosity * rate;
    EXPECT_NEAR(point.stress(0, 1), expected, 1e-9 * expected) << rate;
  }
  MaterialPoint fast;
  fast.density = 1000.0;
  Matrix3 gradient = Matrix3::Zero();
  gradient(0, 1) = 10.0;
  model.update(fast, gradient, 1e-4);
  EXPECT_NEAR(fast.stress(0, 1), yield + viscosity * 10.0, 1e-9 * yield) << "exp(-1000) is 0: the Bingham law";
  EXPECT_DOUBLE_EQ(model.dynamic_viscosity(), viscosity + yield * regularisation);
}

}  // namespace
