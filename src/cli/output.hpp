#pragma once
// Internal: output helpers shared by the subcommands.
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>

#include "maghead/types.hpp"

namespace maghead::cli {

/// Writes one JSON document (2-space indent; doubles in shortest round-trip form) and a newline.
void write_json(std::ostream& out, const nlohmann::json& j);

/// Shortest decimal form of x that reads back to the same double ("nan"/"inf" never reach here).
std::string round_trip(double x);

/// x with a fixed number of decimals.
std::string fixed(double x, int decimals);

/// Writes x with `decimals` digits after the point at `p` (room for 400 chars) and returns the end: the CLI's fast
/// number output (millions of rows). Integer arithmetic for |x| < 1e9 and decimals <= 9, rounding half away from
/// zero; std::to_chars beyond. Never "-0.000".
char* put_fixed(char* p, double x, int decimals) noexcept;
/// "[a, b, c]" with fixed decimals.
std::string vec_fixed(const Vec3& v, int decimals);

}  // namespace maghead::cli
