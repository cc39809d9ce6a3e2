#pragma once
// The maghead command-line interface as a library: apps/maghead/main.cpp only forwards to run().
#include <iosfwd>
#include <string>
#include <vector>

namespace maghead::cli {

/// Runs `maghead ARGS...` (args without the program name), writing to out/err. Returns the exit code:
/// 0 ok, 1 internal error, 2 bad usage or input, 3 answer undefined (see docs/cli.md). Never throws.
int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace maghead::cli
