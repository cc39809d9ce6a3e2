#include "cli.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <ostream>

#include "commands.hpp"
#include "io.hpp"
#include "maghead/error.hpp"
#include "maghead/geomag.hpp"

namespace maghead::cli {

namespace {

// The exit code once standard output is flushed: a failed write of any byte is exit 2 with the OS reason, whatever
// the command returned (it never exits 0 unless all its output was written).
int flushed(std::ostream& out, std::ostream& err, int code) {
  try {
    check_written(out, kStdoutName);
  } catch (const InputError& e) {
    err << "maghead: error: " << e.what() << '\n';
    return kExitBadInput;
  }
  return code;
}

int run_unflushed(const std::vector<std::string>& args, Context& ctx);

}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  Context ctx{out, err};
  const int code = run_unflushed(args, ctx);
  if (ctx.write_error_reported) return code;
  return flushed(out, err, code);
}

namespace {

int run_unflushed(const std::vector<std::string>& args, Context& ctx) {
  std::ostream& out = ctx.out;
  std::ostream& err = ctx.err;
  try {
    CLI::App app{"maghead: magnetometer and accelerometer readings to true heading, with the error to expect",
                 "maghead"};
    app.set_version_flag("--version", std::string("maghead ") + MAGHEAD_VERSION);
    app.require_subcommand(1);
    app.fallthrough(false);
    register_scenario_commands(app, ctx);
    register_field_commands(app, ctx);
    register_heading_command(app, ctx);
    register_budget_command(app, ctx);
    register_calibrate_command(app, ctx);
    register_ahrs_command(app, ctx);

    std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes the arguments in reverse order
    try {
      app.parse(reversed);
    } catch (const CLI::CallForHelp&) {
      out << app.help();
      return kExitOk;
    } catch (const CLI::CallForAllHelp&) {
      out << app.help("", CLI::AppFormatMode::All);
      return kExitOk;
    } catch (const CLI::CallForVersion&) {
      out << app.version() << '\n';
      return kExitOk;
    } catch (const CLI::ParseError& e) {
      // A subcommand's own help prints the subcommand's usage.
      std::string msg = e.what();
      std::replace(msg.begin(), msg.end(), '\n', ' ');
      err << "maghead: usage error: " << msg << " (see 'maghead --help')\n";
      return kExitBadInput;
    }
    return ctx.exit_code;
  } catch (const WriteError& e) {
    err << "maghead: error: " << e.what() << '\n';
    ctx.write_error_reported = true;
    return kExitBadInput;
  } catch (const geomag::OutsideValidity& e) {
    err << "maghead: error: " << e.what() << " (--extrapolate evaluates it anyway)\n";
    return kExitBadInput;
  } catch (const InputError& e) {
    err << "maghead: error: " << e.what() << '\n';
    return kExitBadInput;
  } catch (const std::exception& e) {
    err << "maghead: internal error: " << e.what() << '\n';
    return kExitInternal;
  }
}

}  // namespace

}  // namespace maghead::cli
