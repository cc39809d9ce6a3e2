#pragma once
// Internal: registry of the built-in models (created on first use, then shared).
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "maghead/geomag/model.hpp"

namespace maghead::geomag {

/// "igrf14", "wmm2025", "wmmhr2025".
std::vector<std::string> builtin_names();
/// The built-in model, or nullptr when `name` is not built in.
std::shared_ptr<const Model> builtin_model(std::string_view name);

}  // namespace maghead::geomag
