#pragma once
/// @file option_style.hpp
/// How a message that names the fix spells the option: the CLI's (--gyro-unit deg/s) or Python's keyword
/// arguments (gyro_unit='deg/s'). The checks that explain a wrong input (sensor_check.hpp, plausibility.hpp) serve
/// both front ends with one text.
#include <string>
#include <string_view>

namespace maghead {

enum class OptionStyle { cli, python };

/// The option `name` (the Python keyword's spelling, e.g. "sensor_axes") as `style` spells it: "--sensor-axes" or
/// "sensor_axes".
std::string option_name(OptionStyle style, std::string_view name);
/// The option set to `value`: "--sensor-axes x,-y,-z" or "sensor_axes='x,-y,-z'".
std::string option_text(OptionStyle style, std::string_view name, std::string_view value);

}  // namespace maghead
