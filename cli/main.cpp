// kiln: a command-line texture baker. This file is the one place errors become exit codes.
#include <CLI/CLI.hpp>

#include <csignal>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "options.h"

namespace {

// CLI11 reports an unknown flag as "arguments were not expected"; name it, and the nearest real one.
std::string unknown_option_message(CLI::App& app, int argc, char** argv) {
  auto selected = app.get_subcommands();
  CLI::App* cmd = selected.empty() ? &app : selected.front();
  std::vector<std::string> names;
  for (const CLI::Option* o : cmd->get_options())
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a.rfind("--", 0) != 0) continue;
    std::string flag = a.substr(0, a.find('='));
    if (std::find(names.begin(), names.end(), flag) != names.end()) continue;
    std::string near = kiln::nearest(flag, names);
    return kiln::concat("unknown option ", flag, " for `kiln ", cmd->get_name(), "`",
                        near.empty() ? "" : kiln::concat(" (did you mean ", near, "?)"));
  }
  return "";
}

// `kiln nosie`: the command a typo meant, rather than CLI11's "a subcommand is required".
std::string unknown_command_message(CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return "";
  std::vector<std::string> names;
  for (const CLI::App* cmd : app.get_subcommands([](CLI::App*) { return true; })) names.push_back(cmd->get_name());
  const std::string word = argv[1];
  if (std::find(names.begin(), names.end(), word) != names.end()) return "";
  std::string near = word == "version" || word == "help" ? "--" + word : kiln::nearest(word, names);
  std::string list;
  for (const auto& n : names) list += kiln::concat(list.empty() ? "" : ", ", n);
  return kiln::concat("unknown command '", word, "'", near.empty() ? "" : kiln::concat(" (did you mean '", near, "'?)"),
                      "; the commands are ", list);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace kiln;
  // A file-size limit (ulimit -f) must fail the write (EFBIG: exit 2, nothing left behind), as a
  // full disk does, not kill the process midway through an output.
  std::signal(SIGXFSZ, SIG_IGN);
  // Ctrl-C or a kill mid-write leaves no temporary behind.
  remove_temporaries_on_signals();
  CLI::App app{
      "kiln bakes textures with Vulkan compute to OpenEXR, from TOML job files (kiln bake) or one\n"
      "entry at a time: a command per kind, with the kind's keys as flags (kiln KIND --help).",
      "kiln"};
  app.set_version_flag("--version", kVersion);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad command line or job file, 2 I/O error, 3 invalid input data,\n"
      "            4 runtime or device failure, 5 unsupported request (over budget or a device limit).\n"
      "Errors go to stderr as `kiln: error: ...`, a job file's as `job.toml:LINE:COLUMN: error: ...`.\n"
      "Run `kiln COMMAND --help` for a command's options.");
  cli::Action action;
  cli::add_bake_command(app, action);
  cli::add_plan_command(app, action);
  cli::add_check_command(app, action);
  cli::add_devices_command(app, action);
  cli::add_oneshot_commands(app, action);
  cli::add_bench_command(app, action);
  if (const std::string unknown = unknown_command_message(app, argc, argv); !unknown.empty()) {
    std::fprintf(stderr, "kiln: error: %s\nRun `kiln --help` for the commands.\n", unknown.c_str());
    return static_cast<int>(ExitCode::BadUsage);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string message = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e))
      if (std::string named = unknown_option_message(app, argc, argv); !named.empty()) message = named;
    std::fprintf(stderr, "kiln: error: %s\n", message.c_str());
    std::fprintf(stderr, "Run with --help for more information.\n");
    return static_cast<int>(ExitCode::BadUsage);
  }
  try {
    return action ? action() : 0;
  } catch (const Error& e) {
    // A job file's error leads with its position, as a compiler's does.
    std::fprintf(stderr, e.located() ? "%s\n" : "kiln: error: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "kiln: error: out of host memory\n");
    return static_cast<int>(ExitCode::DeviceFailure);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kiln: error: %s\n", e.what());
    return static_cast<int>(ExitCode::DeviceFailure);
  }
}
