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

// The three items of a spec: for each target axis, the source axis and sign. Throws InputError prefixed by where.
Mat3 parse_mapping(std::string_view spec, const std::string& where, const char* order, const char* source) {
  std::string_view items[3];
  std::size_t count = 0, start = 0;
  while (true) {
    const std::size_t comma = spec.find(',', start);
    if (count == 3) throw InputError(where + "expected 3 comma-separated items (" + order + "), got more");
    items[count++] = spec.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (count != 3) throw InputError(where + "expected 3 comma-separated items (" + order + ")");
  Mat3 C = Mat3::Zero();
  bool used[3] = {false, false, false};
  for (int target = 0; target < 3; ++target) {
    const AxisItem a = parse_item(items[target], where);
    if (used[a.axis])
      throw InputError(where + source + " axis " + std::string(1, char('x' + a.axis)) + " is used twice");
    used[a.axis] = true;
    C(target, a.axis) = a.sign;
  }
  return C;
}

}  // namespace

std::string axis_mapping_spec(const Mat3& C) {
  std::string spec;
  for (int target = 0; target < 3; ++target) {
    if (target > 0) spec += ',';
    for (int axis = 0; axis < 3; ++axis)
      if (C(target, axis) != 0.0) {
        if (C(target, axis) < 0.0) spec += '-';
        spec += char('x' + axis);
      }
  }
  return spec;
}

SensorAxes parse_sensor_axes(std::string_view spec) {
  const std::string where = "sensor axes '" + std::string(spec) + "': ";
  SensorAxes out;
  out.C_b_s = parse_mapping(spec, where, "forward, right, down", "sensor");
  out.spec = axis_mapping_spec(out.C_b_s);
  if (out.C_b_s.determinant() < 0.0)
    throw InputError(where + "is a reflection (determinant -1), not a rotation: flip the sign of one axis");
  return out;
}

const std::array<Mat3, 24>& axis_rotations() noexcept {
  static const std::array<Mat3, 24> rotations = [] {
    constexpr int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    std::array<Mat3, 24> out;
    std::size_t n = 0;
    for (const auto& perm : kPerm)
      for (int signs = 0; signs < 8; ++signs) {
        Mat3 A = Mat3::Zero();
        for (int i = 0; i < 3; ++i) A(i, perm[i]) = (signs >> i) & 1 ? -1.0 : 1.0;
        if (A.determinant() > 0.0) out[n++] = A;
      }
    return out;
  }();
  return rotations;
}

bool is_axis_mapping(const Mat3& C) noexcept {
  for (int i = 0; i < 3; ++i) {
    int row = 0, col = 0;
    for (int j = 0; j < 3; ++j) {
      for (const double v : {C(i, j), C(j, i)})
        if (!(v == 0.0 || v == 1.0 || v == -1.0)) return false;
      row += C(i, j) != 0.0;
      col += C(j, i) != 0.0;
    }
    if (row != 1 || col != 1) return false;
  }
  return true;
}

MagAxes parse_mag_axes(std::string_view spec) {
  const std::string where = "magnetometer axes '" + std::string(spec) + "': ";
  MagAxes out;
  out.C_s_m = parse_mapping(spec, where, "the sensor's x, y, z", "magnetometer");
  out.spec = axis_mapping_spec(out.C_s_m);
  return out;
}

}  // namespace maghead
