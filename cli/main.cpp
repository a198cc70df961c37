// kiln: a command-line texture baker. This file is the one place errors become exit codes.
#include <CLI/CLI.hpp>

#include <csignal>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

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

}  // namespace

int main(int argc, char** argv) {
  using namespace kiln;
  // A file-size limit (ulimit -f) must fail the write (EFBIG: exit 2, nothing left behind), as a
  // full disk does, not kill the process midway through an output.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{
      "kiln bakes textures with Vulkan compute to OpenEXR: Perlin noise, bump maps, environment maps,\n"
      "reaction-diffusion sequences, and preview renders of them on a sphere, torus, plane or teapot.",
      "kiln"};
  app.set_version_flag("--version", kVersion);
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad command line or job file, 2 I/O error, 3 invalid input data,\n"
      "            4 runtime or device failure, 5 unsupported request (over budget or a device limit).\n"
      "Errors go to stderr as `kiln: error: ...`. Run `kiln COMMAND --help` for a command's options.");
  cli::Action action;
  cli::add_bake_command(app, action);
  cli::add_plan_command(app, action);
  cli::add_check_command(app, action);
  cli::add_devices_command(app, action);
  cli::add_oneshot_commands(app, action);
  cli::add_bench_command(app, action);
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
    std::fprintf(stderr, "kiln: error: %s\n", e.what());
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "kiln: error: out of host memory\n");
    return static_cast<int>(ExitCode::DeviceFailure);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kiln: error: %s\n", e.what());
    return static_cast<int>(ExitCode::DeviceFailure);
  }
}
