#include "maghead/axes.hpp"

#include <cctype>

#include "maghead/error.hpp"

namespace maghead {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

struct AxisItem {
  int axis;     // 0, 1, 2 for x, y, z
  double sign;  // +1 or -1
};

AxisItem parse_item(std::string_view item, const std::string& where) {
  item = trim(item);
  double sign = 1.0;
  if (!item.empty() && (item.front() == '-' || item.front() == '+')) {
    sign = item.front() == '-' ? -1.0 : 1.0;
    item = trim(item.substr(1));
  }
  if (item.size() == 1) {
    const char c = static_cast<char>(std::tolower(static_cast<unsigned char>(item.front())));
    if (c >= 'x' && c <= 'z') return {c - 'x', sign};
  }
  throw InputError(where + "each item must be x, y or z with an optional sign, got '" + std::string(item) + "'");
}

}  // namespace

SensorAxes parse_sensor_axes(std::string_view spec) {
  const std::string where = "sensor axes '" + std::string(spec) + "': ";
  std::string_view items[3];
  std::size_t count = 0, start = 0;
  while (true) {
    const std::size_t comma = spec.find(',', start);
    if (count == 3) throw InputError(where + "expected 3 comma-separated items (forward, right, down), got more");
    items[count++] = spec.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (count != 3) throw InputError(where + "expected 3 comma-separated items (forward, right, down)");

  SensorAxes out;
  out.C_b_s = Mat3::Zero();
  out.spec.clear();
  bool used[3] = {false, false, false};
  for (int body = 0; body < 3; ++body) {
    const AxisItem a = parse_item(items[body], where);
    if (used[a.axis]) throw InputError(where + "sensor axis " + std::string(1, char('x' + a.axis)) + " is used twice");
    used[a.axis] = true;
    out.C_b_s(body, a.axis) = a.sign;
    if (body > 0) out.spec += ',';
    if (a.sign < 0) out.spec += '-';
    out.spec += char('x' + a.axis);
  }
  if (out.C_b_s.determinant() < 0.0)
    throw InputError(where + "is a reflection (determinant -1), not a rotation: flip the sign of one axis");
  return out;
}

}  // namespace maghead
