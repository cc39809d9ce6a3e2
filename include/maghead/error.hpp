#pragma once
/// @file error.hpp
/// Exceptions thrown where input is read or an object is constructed. Evaluation paths do not throw.
///
/// Exit codes used by the CLI (documented in docs/cli.md):
///   0 success; 1 internal error; 2 bad usage or bad input (InputError); 3 the data or geometry cannot give an
///   answer (heading undefined, calibration refused).
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace maghead {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitUndetermined = 3;

/// Malformed input: a file, a JSON key, a CSV line, a coefficient table or an argument value.
/// what() is a complete one-line message that names the source (file, line or key) and the reason.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Input text quoted in a message, cut to at most `max_chars` bytes (at a UTF-8 character boundary) followed by
/// "... (N bytes)" when longer: a 100 MB header line is not echoed whole.
std::string excerpt(std::string_view text, std::size_t max_chars = 80);

}  // namespace maghead
