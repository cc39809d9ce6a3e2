#include "output.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>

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

namespace {

constexpr char kDigitPairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

// put_fixed for a fixed number of decimals D, so that the divisions by 10^D are by a constant (a multiplication
// and a shift, not a 64-bit divide).
template <int D>
char* put_fixed_digits(char* p, double x) noexcept {
  constexpr auto pow = [] {
    unsigned long long v = 1;
    for (int i = 0; i < D; ++i) v *= 10;
    return v;
  }();
  // Round half away from zero (as llround, without the library call): y + 0.5 is exact below 2^52; from 2^52 on,
  // y is already an integer.
  const double y = std::abs(x) * static_cast<double>(pow);
  const auto u = static_cast<unsigned long long>(y < 4503599627370496.0 ? y + 0.5 : y);
  if (x < 0.0 && u != 0) *p++ = '-';  // no "-0.000000"
  auto ip = static_cast<std::uint32_t>(u / pow);
  auto fp = static_cast<std::uint32_t>(u % pow);  // both < 1e9
  // Integer part (< 1e9: at most 9 digits), two digits per step (32-bit arithmetic), written right-aligned into
  // tmp and copied with a fixed-size copy (two moves, no library call); the caller's buffer has room.
  char tmp[24] = {};  // digits end at tmp + 10; the 10-byte copy from q (>= tmp + 1) ends before tmp + 20
  char* q = tmp + 10;
  while (ip >= 100) {
    const std::uint32_t pair = ip % 100;
    ip /= 100;
    q -= 2;
    std::memcpy(q, kDigitPairs + std::size_t{2} * pair, 2);
  }
  if (ip >= 10) {
    q -= 2;
    std::memcpy(q, kDigitPairs + std::size_t{2} * ip, 2);
  } else {
    *--q = static_cast<char>('0' + ip);
  }
  const auto int_len = static_cast<std::size_t>(tmp + 10 - q);
  std::memcpy(p, q, 10);  // only int_len of the bytes count
  p += int_len;
  if constexpr (D > 0) {
    *p++ = '.';
    char* f = p + D;
    for (int left = D; left >= 2; left -= 2) {
      const std::uint32_t pair = fp % 100;
      fp /= 100;
      f -= 2;
      std::memcpy(f, kDigitPairs + std::size_t{2} * pair, 2);
    }
    if constexpr (D % 2 == 1) *--f = static_cast<char>('0' + fp);
    p += D;
  }
  return p;
}

}  // namespace

char* put_fixed(char* p, double x, int decimals) noexcept {
  if (decimals > 9 || !(std::abs(x) < 1e9)) return std::to_chars(p, p + 400, x, std::chars_format::fixed, decimals).ptr;
  switch (decimals) {
    case 0:
      return put_fixed_digits<0>(p, x);
    case 1:
      return put_fixed_digits<1>(p, x);
    case 2:
      return put_fixed_digits<2>(p, x);
    case 3:
      return put_fixed_digits<3>(p, x);
    case 4:
      return put_fixed_digits<4>(p, x);
    case 5:
      return put_fixed_digits<5>(p, x);
    case 6:
      return put_fixed_digits<6>(p, x);
    case 7:
      return put_fixed_digits<7>(p, x);
    case 8:
      return put_fixed_digits<8>(p, x);
    default:
      return put_fixed_digits<9>(p, x);
  }
}

}  // namespace maghead::cli
