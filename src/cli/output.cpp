#include "output.hpp"

#include <fmt/format.h>

namespace maghead::cli {

void write_json(std::ostream& out, const nlohmann::json& j) { out << j.dump(2) << '\n'; }

std::string round_trip(double x) { return fmt::format("{}", x); }

std::string fixed(double x, int decimals) {
  if (x == 0.0) x = 0.0;  // no "-0.000"
  std::string s = fmt::format("{:.{}f}", x, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

std::string vec_fixed(const Vec3& v, int decimals) {
  return "[" + fixed(v.x(), decimals) + ", " + fixed(v.y(), decimals) + ", " + fixed(v.z(), decimals) + "]";
}

}  // namespace maghead::cli
