// kiln: a command-line texture baker. This file is the one place errors become exit codes.
#include <CLI/CLI.hpp>

#include <csignal>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <string>
#include <vector>

#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "options.h"

namespace {

// The commands given, outermost first: `kiln cache prune` is kiln, cache, prune. CLI11 leaves each
// argument it could not place with the command it was given to (its remaining()).
std::vector<CLI::App*> given_commands(CLI::App& app) {
  std::vector<CLI::App*> given{&app};
  while (!given.back()->get_subcommands().empty()) given.push_back(given.back()->get_subcommands().front());
  return given;
}

std::string spelled(const std::vector<CLI::App*>& given, std::size_t count) {
  std::string name = "kiln";
  for (std::size_t i = 1; i < count; ++i) name += " " + given[i]->get_name();
  return name;
}

// `kiln nosie`, `kiln cache frob`: the command a typo meant, rather than CLI11's "a subcommand is required".
std::string unknown_command_message(const std::vector<CLI::App*>& given) {
  CLI::App* cmd = given.back();
  std::vector<std::string> names;
  for (const CLI::App* sub : cmd->get_subcommands([](CLI::App*) { return true; })) names.push_back(sub->get_name());
  const std::vector<std::string> strays = cmd->remaining();
  const auto word =
      std::find_if(strays.begin(), strays.end(), [](const std::string& s) { return !s.starts_with("-"); });
  if (names.empty() || word == strays.end()) return "";
  std::string list;
  for (const auto& n : names) list += kiln::concat(list.empty() ? "" : ", ", n);
  const bool top = given.size() == 1;
  const std::string near = top && (*word == "version" || *word == "help") ? "--" + *word : kiln::nearest(*word, names);
  return kiln::concat("unknown command '", *word, "'",
                      top ? "" : kiln::concat(" for `", spelled(given, given.size()), "`"),
                      near.empty() ? "" : kiln::concat(" (did you mean '", near, "'?)"),
                      top ? "; the commands are " : "; its commands are ", list);
}

// CLI11 reports an unknown flag as "arguments were not expected"; name it, and the nearest real one.
std::string unknown_option_message(const std::vector<CLI::App*>& given) {
  for (std::size_t n = 0; n < given.size(); ++n) {
    const CLI::App* cmd = given[n];
    for (const std::string& stray : cmd->remaining()) {
      const std::string flag = stray.substr(0, stray.find('='));
      const bool is_short = stray.size() == 2 && stray[0] == '-' && std::isalpha(static_cast<unsigned char>(stray[1]));
      if (!(is_short || flag.starts_with("--")) || cmd->get_option_no_throw(flag)) continue;
      const std::string name = spelled(given, n + 1);
      if (is_short)
        return kiln::concat("unknown option ", stray, " for `", name, "`",
                            stray == "-n" && n == 1 && cmd->get_name() != "bake"
                                ? " (a dry run is `kiln bake JOB -n`: one-shot commands have none)"
                                : "");
      std::vector<std::string> names;
      for (const CLI::Option* o : cmd->get_options())
        for (const auto& l : o->get_lnames()) names.push_back("--" + l);
      const std::string near = kiln::nearest(flag, names);
      return kiln::concat("unknown option ", flag, " for `", name, "`",
                          near.empty() ? "" : kiln::concat(" (did you mean ", near, "?)"));
    }
  }
  return "";
}

// `kiln bump --fold false`: a boolean flag takes no separate value; say how to write one. CLI11
// keeps no order between a flag and the stray word after it, so the pair is read from argv.
std::string separate_bool_message(const CLI::App& cmd, int argc, char** argv) {
  for (int i = 2; i < argc; ++i) {
    const std::string value = argv[i], flag = argv[i - 1];
    if (value != "true" && value != "false" && value != "yes" && value != "no") continue;
    const CLI::Option* o = flag.starts_with("--") ? cmd.get_option_no_throw(flag) : nullptr;
    if (o && o->get_expected_max() == 0)
      return kiln::concat(flag, " ", value, ": ", flag, " takes no separate value; write ", flag, ", --no-",
                          flag.substr(2), " or ", flag, "=", value);
  }
  return "";
}

// `--filter sobel --filter scharr`: CLI11 says "At Most 1 required but received 2"; name the option.
std::string repeated_option_message(const std::vector<CLI::App*>& given) {
  for (const CLI::App* cmd : given)
    for (const CLI::Option* o : cmd->get_options())
      if (o->nonpositional() && o->get_items_expected_max() <= 1 &&  // not --set, nor the targets
          o->get_multi_option_policy() == CLI::MultiOptionPolicy::Throw && o->count() > 1)
        return kiln::concat(o->get_name(), " is given more than once; give it once");
  return "";
}

// Whether the command line asks for a JSON report: then every error is reported on stdout too.
// Read before parsing: a command line CLI11 refuses still gets its JSON answer, and so does a signal.
bool wants_json(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--json") return true;
  return false;
}

}  // namespace

int main(int argc, char** argv) try {
  using namespace kiln;
  // A file-size limit (ulimit -f) must fail the write (EFBIG: exit 2, nothing left behind), as a
  // full disk does, not kill the process midway through an output.
  std::signal(SIGXFSZ, SIG_IGN);
  // Ctrl-C or a kill mid-write leaves no temporary behind.
  remove_temporaries_on_signals();
  const bool json = wants_json(argc, argv);
  if (json) report_signals_as_json();
  CLI::App app{
      "kiln bakes textures with Vulkan compute to OpenEXR, from TOML job files (kiln bake) or one\n"
      "entry at a time: a command per kind, with the kind's keys as flags (kiln KIND --help).",
      "kiln"};
  app.set_version_flag("--version", kVersion);
  app.require_subcommand(1);
  std::string footer = "Exit codes: 0 success";
  for (const auto& c : exit_codes())
    footer += concat(c.code == ExitCode::BadUsage ? ", " : ",\n            ", int(c.code), " ", c.meaning);
  app.footer(footer +
             ",\n            129, 130, 143 stopped by SIGHUP, SIGINT (Ctrl-C) or SIGTERM: what was baked is whole, "
             "nothing partial is left"
             ".\nErrors go to stderr as `kiln: error: ...`, a job file's as `job.toml:LINE:COLUMN: error: ...`.\n"
             "Run `kiln COMMAND --help` for a command's options.");
  cli::Action action;
  cli::add_bake_command(app, action);
  cli::add_plan_command(app, action);
  cli::add_check_command(app, action);
  cli::add_devices_command(app, action);
  cli::add_oneshot_commands(app, action);
  cli::add_bench_command(app, action);
  cli::add_cache_command(app, action);
  cli::add_verify_command(app, action);
  cli::add_shell_commands(app, action);
  auto usage_error = [&](const std::string& message, const char* hint) {
    std::fprintf(stderr, "kiln: error: %s\n%s\n", message.c_str(), hint);
    if (json) std::fputs(error_json(Error(ExitCode::BadUsage, message)).c_str(), stdout);
    return static_cast<int>(ExitCode::BadUsage);
  };
  for (int i = 1; i < argc; ++i)  // CLI11 would take "-o=x.exr" as the file "=x.exr"
    if (argv[i][0] == '-' && std::isalpha(static_cast<unsigned char>(argv[i][1])) && argv[i][2] == '=')
      return usage_error(concat(argv[i], ": a short option takes its value after a space (-", argv[i][1], " VALUE)"),
                         "Run with --help for more information.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const std::vector<CLI::App*> given = given_commands(app);
    if (const std::string unknown = unknown_command_message(given); !unknown.empty())
      return usage_error(unknown, "Run `kiln --help` for the commands.");
    if (dynamic_cast<const CLI::Success*>(&e)) return app.exit(e);  // --help, --help-all, --version
    std::string message = e.what();
    if (dynamic_cast<const CLI::ExtrasError*>(&e)) {
      if (std::string named = unknown_option_message(given); !named.empty()) message = named;
      if (std::string flag = separate_bool_message(*given.back(), argc, argv); !flag.empty()) message = flag;
    }
    if (dynamic_cast<const CLI::ArgumentMismatch*>(&e))
      if (std::string twice = repeated_option_message(given); !twice.empty()) message = twice;
    return usage_error(message, "Run with --help for more information.");
  }
  // Every error said (a job's errors, all of them), each as a compiler says one: a job file's
  // leads with its position. With --json, one JSON answer on stdout, unless the command printed it.
  auto failure = [&](const Error& error, const std::vector<Error>& all, bool reported) {
    if (const int sig = interrupting_signal()) {  // a stop Ctrl-C asked for: ended by that signal
      if (json && !reported)
        std::fputs(error_json(Error(ExitCode(128 + sig), concat("interrupted by ", signal_name(sig)))).c_str(), stdout);
      end_as_interrupted();
    }
    for (const Error& e : all.empty() ? std::vector<Error>{error} : all)
      std::fprintf(stderr, e.located() ? "%s\n" : "kiln: error: %s\n", e.what());
    if (json && !reported) std::fputs(error_json(error).c_str(), stdout);
    return static_cast<int>(error.code());
  };
  try {
    const int code = action ? action() : 0;
    end_as_interrupted();  // a signal that came after the last chance to stop
    return code;
  } catch (const BakeFailed& e) {  // its report is printed already
    return failure(e, {}, true);
  } catch (const cli::Reported& e) {
    return failure(e, e.all(), e.json_printed());
  } catch (const Errors& e) {
    return failure(e, e.all(), false);
  } catch (const Error& e) {
    return failure(e, {}, false);
  } catch (const std::bad_alloc&) {
    return failure(Error(ExitCode::DeviceFailure, "out of host memory"), {}, false);
  } catch (const std::exception& e) {
    return failure(Error(ExitCode::DeviceFailure, e.what()), {}, false);
  }
} catch (const std::exception& e) {  // setting up or reporting failed: an exit code still, not abort()
  std::fprintf(stderr, "kiln: error: %s\n", e.what());
  return static_cast<int>(kiln::ExitCode::DeviceFailure);
} catch (...) {
  return static_cast<int>(kiln::ExitCode::DeviceFailure);
}
