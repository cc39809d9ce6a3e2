#pragma once
// Internal: an option whose value is three numbers "A,B,C" (--field-ned, simulate's --gyro-bias-deg-s ...).
#include <string>

#include "maghead/types.hpp"

namespace maghead::cli {

/// Parses "A,B,C" (spaces allowed around the numbers). Throws InputError "OPTION: expected WHAT (three numbers),
/// got 'TEXT'" or naming the component that is not a finite number.
Vec3 parse_vector_option(const std::string& text, const char* option, const char* what);

}  // namespace maghead::cli
