// Built-in job specs, each a JSON overlay on the defaults of core/spec.hpp.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace magalign {

struct Preset {
  std::string name;
  std::string description;  // one line
  nlohmann::json overlay;   // keys as in a spec file; parse_spec(overlay) gives the spec
};

// All presets, in the order they are listed to users.
const std::vector<Preset>& presets();

// Thrown by find_preset for a name that is not a preset; names() are the valid ones.
class UnknownPreset : public std::invalid_argument {
 public:
  UnknownPreset(const std::string& name, std::vector<std::string> valid);
  const std::vector<std::string>& names() const noexcept { return valid_; }

 private:
  std::vector<std::string> valid_;
};

const Preset& find_preset(const std::string& name);

}  // namespace magalign
