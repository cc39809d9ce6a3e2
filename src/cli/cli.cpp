#include "cli.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <ostream>
#include <string>
#include <vector>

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

bool is_command(CLI::App& app, const std::string& word) {
  for (const CLI::App* c : app.get_subcommands({}))
    if (c->check_name(word)) return true;
  return false;
}

// Levenshtein distance (insertions, deletions, substitutions), for suggesting a command.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// "unknown command 'headings' (did you mean 'heading'?)": the nearest command within a third of its length (at
// least 1 edit, at most 3), or one the word starts or is the start of; else the list of commands.
std::string unknown_command_message(CLI::App& app, const std::string& word) {
  std::string best, all;
  std::size_t best_d = std::string::npos;
  for (const CLI::App* c : app.get_subcommands({})) {
    const std::string& name = c->get_name();
    all += (all.empty() ? "" : ", ") + name;
    std::size_t d = edit_distance(word, name);
    if (word.size() >= 3 && (name.rfind(word, 0) == 0 || word.rfind(name, 0) == 0)) d = std::min<std::size_t>(d, 1);
    if (d < best_d) {
      best_d = d;
      best = name;
    }
  }
  constexpr std::size_t kMaxEdits = 3;
  const std::size_t allowed = std::clamp<std::size_t>(best.size() / 3, 1, kMaxEdits);
  if (!best.empty() && best_d <= allowed) return "unknown command '" + word + "' (did you mean '" + best + "'?)";
  return "unknown command '" + word + "' (commands: " + all + ")";
}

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
    CLI::App app{"maghead: magnetometer, accelerometer and gyro readings to true heading, with the error to expect",
                 "maghead"};
    app.set_version_flag("--version", std::string("maghead ") + MAGHEAD_VERSION);
    app.require_subcommand(1);
    app.fallthrough(false);
    register_scenario_commands(app, ctx);
    register_field_command(app, ctx);
    register_grid_command(app, ctx);
    register_heading_command(app, ctx);
    register_budget_command(app, ctx);
    register_calibrate_command(app, ctx);
    register_ahrs_command(app, ctx);
    register_simulate_command(app, ctx);

    if (!args.empty() && !args.front().empty() && args.front()[0] != '-' && !is_command(app, args.front())) {
      err << "maghead: usage error: " << unknown_command_message(app, args.front()) << " (see 'maghead --help')\n";
      return kExitBadInput;
    }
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
