#include "runout/core/stage.hpp"

#include <stdexcept>

#include "runout/core/error.hpp"

namespace runout::core {

void StageRegistry::add(std::unique_ptr<Stage> stage) {
  for (const auto& existing : stages_)
    if (existing->name() == stage->name()) throw std::logic_error("stage '" + stage->name() + "' registered twice");
  stages_.push_back(std::move(stage));
}

const Stage& StageRegistry::get(std::string_view name) const {
  std::string known;
  for (const auto& stage : stages_) {
    if (stage->name() == name) return *stage;
    known += (known.empty() ? "" : ", ") + stage->name();
  }
  throw ConfigError("stage '" + std::string(name) + "' not recognized (known: " + known + ")");
}

std::vector<const Stage*> StageRegistry::stages() const {
  std::vector<const Stage*> result;
  for (const auto& stage : stages_) result.push_back(stage.get());
  return result;
}

}  // namespace runout::core
