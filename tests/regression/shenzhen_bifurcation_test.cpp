// The seed's bifurcation on the Shenzhen-like site (docs/shenzhen.md, "The
// m0 sweep past m_crit"). The reference is the paper's contrast (Liang et al. 2017, Figs. 8-9):
// a fill looser than m_crit = 0.64 runs out, a denser one stops near its source, with L_M
// falling from about 810 m to 114 m (7x) and the peak kinetic energy tenfold. In our model the
// threshold m0* lies in (0.640, 0.645] at dx = 20 m, so the test takes a case on each side with
// a margin of 0.01 of m0: 0.63, which must run out, and 0.65, which must arrest. It runs the
// repository's own pipeline (pipelines/shenzhen_m0_threshold.json, dx 20 m) with those two cases
// and the fluid and grain stiffness a hundredth of Table 1's, which keeps the threshold where it
// is at this spacing (docs/shenzhen.md, "Sensitivity of m0*") and lets CI afford it.
//
// Fails if: the dense case's main deposit reaches beyond a quarter of the loose case's (the
// definition of arrest in docs/shenzhen.md), or its peak kinetic energy is not a tenth of the loose case's or
// less (the paper's contrast), or the loose case stops (its main deposit short of 400 m, where
// every loose case of the sweeps reaches 650 m or more).

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

TEST(ShenzhenBifurcation, TheDenseFillArrestsAndTheLooseOneRunsOut) {
  const fs::path folder = runout::test::temp_path("shenzhen_bifurcation");
  json pipeline = json::parse(std::ifstream(runout::test::source_path("pipelines/shenzhen_m0_threshold.json")));
  pipeline["output"] = (folder / "run").string();
  const std::string material = runout::test::data_path("materials/shenzhen_landfill.json").string();
  for (auto& stage : pipeline["stages"]) {
    // The base case is the loose one (run once); the stiffness of the fluid and grains / 100.
    if (stage["name"] == "fill")
      stage["options"]["materials"] = {
          {{"$include", material},
           {"$patch", {{"parameters", {{"initial_solid_fraction", 0.63}, {"water_bulk_modulus_pa", 2.15e7}, {"grain_bulk_modulus_pa", 2.15e9}}}}}}};
    if (stage["stage"] == "sweep") {
      stage["options"]["values"] = {0.63, 0.65};
      stage["options"].erase("published");
    }
  }
  const fs::path file = folder / "bifurcation.json";
  std::ofstream(file) << pipeline.dump(2);
  const auto result = runout::test::run_runout({"--threads", "1", "pipeline", "run", file.string()});
  ASSERT_EQ(result.exit_code, 0) << result.errors;

  const json sweep = json::parse(std::ifstream(folder / "run" / "m0_threshold" / "sweep.json"));
  ASSERT_EQ(sweep["rows"].size(), 2u);
  const json& loose = sweep["rows"][0];
  const json& dense = sweep["rows"][1];
  ASSERT_EQ(loose["value"], 0.63);
  ASSERT_EQ(dense["value"], 0.65);
  const double loose_runout = loose["L_M_deposit"].get<double>(), dense_runout = dense["L_M_deposit"].get<double>();
  const double loose_energy = loose["peak_kinetic_energy"].get<double>(), dense_energy = dense["peak_kinetic_energy"].get<double>();
  std::cout << "Shenzhen site, dx 20 m, K_w and K_s / 100: m0 = 0.63 main-deposit L_M " << loose_runout << " m, peak E_k "
            << loose_energy << " J; m0 = 0.65 L_M " << dense_runout << " m, peak E_k " << dense_energy << " J (L_M ratio "
            << loose_runout / dense_runout << ", E_k ratio " << loose_energy / dense_energy << "; paper 0.63 -> 0.64: 7.1 and 10)\n";
  EXPECT_GT(loose_runout, 400.0) << "the loose fill must run out";
  EXPECT_LT(dense_runout, 0.25 * loose_runout) << "the dense fill must arrest (docs/shenzhen.md's definition of m0*)";
  EXPECT_LT(dense_energy, 0.1 * loose_energy) << "the paper's tenfold drop of the peak kinetic energy";
}

}  // namespace
