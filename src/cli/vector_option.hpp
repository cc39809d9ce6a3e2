#pragma once
// Internal: an option whose value is a fixed number of numbers "A,B,C" (--field-ned, simulate's --gyro-bias-deg-s,
// --disturbance-s ...).
#include <cstddef>
#include <string>
#include <vector>

#include "maghead/types.hpp"

namespace maghead::cli {

/// Parses `count` comma-separated numbers (spaces allowed around them). Throws InputError "OPTION: expected WHAT
/// (N numbers), got 'TEXT'" or naming the component that is not a finite number.
std::vector<double> parse_numbers_option(const std::string& text, const char* option, const char* what,
                                         std::size_t count);
/// "A,B,C" as a vector (parse_numbers_option with three).
Vec3 parse_vector_option(const std::string& text, const char* option, const char* what);

}  // namespace maghead::cli
