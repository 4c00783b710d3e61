#include "runout/material/material_table.hpp"

#include <algorithm>
#include <cmath>

#include "runout/core/error.hpp"
#include "runout/core/options.hpp"

namespace runout::material {

using nlohmann::json;

std::vector<MaterialEntry> parse_material_table(const json& list, const std::string& where, const std::string& source) {
  ModelRegistry registry;
  register_models(registry);
  if (!list.is_array()) throw ConfigError(where + ": /materials: must be a list of materials");
  if (list.empty()) throw ConfigError(where + ": /materials: needs at least one entry");
  std::vector<MaterialEntry> materials;
  for (std::size_t k = 0; k < list.size(); ++k) {
    const std::string at = where + ": /materials/" + std::to_string(k);
    const json& entry = list[k];
    core::check_object_keys(entry, {"id", "model", "parameters", "density_floor_ratio"}, at);
    if (!entry.contains("id") || !entry["id"].is_number_integer())
      throw ConfigError(at + "/id: required integer (the particles' material id)");
    if (!entry.contains("model") || !entry["model"].is_string()) throw ConfigError(at + "/model: required string");
    MaterialEntry material;
    material.id = entry["id"].get<std::int32_t>();
    for (const auto& other : materials)
      if (other.id == material.id) throw ConfigError(at + "/id: material id " + std::to_string(material.id) + " given twice");
    material.model_name = entry["model"].get<std::string>();
    material.parameters = entry.value("parameters", json::object());
    if (entry.contains("density_floor_ratio")) {
      const json& floor = entry["density_floor_ratio"];
      if (!floor.is_number() || !(floor.get<double>() > 0.0 && floor.get<double>() <= 1.0))
        throw ConfigError(at + "/density_floor_ratio: must be a number in (0, 1] (got " + floor.dump() + ")");
      material.density_floor_ratio = floor.get<double>();
    }
    try {
      material.model = registry.create(material.model_name, material.parameters, source + ": /materials/" + std::to_string(k) + "/parameters");
    } catch (const ConfigError& e) {
      throw ConfigError(at + ": " + e.what());
    }
    materials.push_back(std::move(material));
  }
  return materials;
}

json material_table_json(const std::vector<MaterialEntry>& table) {
  json list = json::array();
  for (const MaterialEntry& material : table) {
    json entry = {{"id", material.id}, {"model", material.model_name}, {"parameters", material.parameters}};
    if (!std::isnan(material.density_floor_ratio)) entry["density_floor_ratio"] = material.density_floor_ratio;
    list.push_back(std::move(entry));
  }
  return list;
}

}  // namespace runout::material
