#pragma once
/// \file
/// The material table of a scene: one entry per material id, `{"id": 0, "model": "...",
/// "parameters": {...}, "density_floor_ratio": ...}`, each with its model created. The fill stage
/// takes its densities, K0 and m0 from it and records it in particles.h5; simulate runs the
/// particles with the table they carry. One table, so a parameter has one home.

#include <cstdint>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runout/material/constitutive_model.hpp"

namespace runout::material {

/// One material of the table.
struct MaterialEntry {
  std::int32_t id = 0;
  std::string model_name;
  nlohmann::json parameters;  ///< as given (the model's defaults are not filled in)
  std::unique_ptr<ConstitutiveModel> model;
  double density_floor_ratio = std::numeric_limits<double>::quiet_NaN();  ///< NaN: the solver's default
};

/// Parses a material table. \param[in] where prefix of messages ("file: fill").
/// \param[in] source the configuration's source, for the model's parameter messages.
/// \throws ConfigError naming the entry and key: not a list of objects, an unknown key, an id
/// given twice, an unknown model or a bad parameter.
std::vector<MaterialEntry> parse_material_table(const nlohmann::json& list, const std::string& where, const std::string& source);

/// The table as JSON, as parse_material_table reads it (for particles.h5 and summaries).
nlohmann::json material_table_json(const std::vector<MaterialEntry>& table);

}  // namespace runout::material
