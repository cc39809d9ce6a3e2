#pragma once
// Internal: how subcommands plug into the CLI. Each cmd_*.cpp defines one register_* function.
#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>

namespace maghead::cli {

/// Streams and result shared by the subcommands of one run.
struct Context {
  std::ostream& out;
  std::ostream& err;
  int exit_code = 0;
  bool write_error_reported = false;  ///< a WriteError was reported (cli::run does not report it twice)
};

/// Registers `example` and `scenario`.
void register_scenario_commands(CLI::App& app, Context& ctx);
/// Registers `heading`.
void register_heading_command(CLI::App& app, Context& ctx);
/// Registers `budget`.
void register_budget_command(CLI::App& app, Context& ctx);
/// Registers `calibrate`.
void register_calibrate_command(CLI::App& app, Context& ctx);
/// Registers `field`.
void register_field_command(CLI::App& app, Context& ctx);
/// Registers `grid`.
void register_grid_command(CLI::App& app, Context& ctx);
/// Registers `ahrs`.
void register_ahrs_command(CLI::App& app, Context& ctx);
/// Registers `simulate`.
void register_simulate_command(CLI::App& app, Context& ctx);

}  // namespace maghead::cli
