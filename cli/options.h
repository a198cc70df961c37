#pragma once
// Option groups shared by the subcommands, each written once and added where it applies.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "kiln/kiln.h"

namespace kiln::cli {

// --device, --validation, --memory-budget (and their environment variables).
struct DeviceOptions {
  std::string device;
  bool validation = false;
  std::string memory_budget;
  // with_budget: the command allocates on the device (bakes do; plan and check only name it).
  void add_to(CLI::App& app, bool with_budget = true);
  gpu::ContextOptions resolve() const;  // flags over KILN_DEVICE / KILN_VALIDATION / KILN_MEMORY_BUDGET
};

// Where the CLI's messages go: a duplicate of stderr that image libraries' silencing leaves alone.
std::FILE* message_stream();

// --json, -q, -v, -j.
struct ReportOptions {
  bool json = false, quiet = false, verbose = false;
  std::string progress = "auto";  // --progress: auto, tty, json, none
  int threads = 0;
  enum class For { Bake, Plan, Bench };  // bake: all four; plan: --json (its tasks) and -q; bench: no --json
  void add_to(CLI::App& app, For command = For::Bake);
  Log log() const;
};

// JOB [TARGET...] --set ... --allow-outside (and -o DIR for bake).
struct JobOptions {
  std::string job;
  std::vector<std::string> targets, sets;
  std::string output_dir;
  bool allow_outside = false;
  CLI::Option* output_dir_option = nullptr;  // -o "" (an unset variable) is refused, not taken as none
  void add_to(CLI::App& app, bool with_output_dir);
  // keep_going: entries with errors are kept in Job::errors, the others loaded (kiln check).
  job::Job load(bool keep_going = false) const;
};

// --preview, --preview-size: thumbnails beside each EXR and a contact sheet of the job.
struct PreviewOptions {
  bool preview = false;
  int size = 256;
  CLI::Option* size_option = nullptr;
  void add_to(CLI::App& app);
  // --preview-size alone asks for previews too: a size of nothing is not what anyone means.
  void apply(BakeOptions& options) const { options.thumbnails = preview || size_option->count() ? size : 0; }
};

// --cache DIR (env KILN_CACHE) and --cache-max-size SIZE (env KILN_CACHE_MAX_SIZE): the shared
// bake cache, for bake and the one-shot commands.
// --cache, given up to twice (a folder and a URL), one value each time.
void add_cache_locations(CLI::App& app, std::vector<std::string>& locations, const std::string& help);

struct CacheOptions {
  std::vector<std::string> locations;  // a folder, a URL, or one of each
  std::string max_size, timeout, ca;
  bool disabled = false;
  void add_to(CLI::App& app);
  CacheRequest request() const;
  void apply(BakeOptions& options) const;
};

// After a bake: the JSON summary on stdout with --json, else a line per written file on stderr.
void print_report(const Session& session, const BakeReport& report, bool json);

// Runs a bake and prints its report, the report of a failed one too (then rethrows its error).
void bake_and_report(Session& session, const job::Job& job, const std::vector<std::string>& targets,
                     const BakeOptions& options, bool json);

// "NAME: ACTION (REASON)", the words `bake -n`, `plan` and `check` share (an up-to-date entry needs
// no reason).
std::string plan_line(const std::string& name, plan::Action action, const std::string& reason);

SessionOptions session_options(const DeviceOptions& device, const ReportOptions& report);

// An error whose --json report the command has printed already (main prints its message only).
class Reported : public Error {
 public:
  Reported(const Error& error, bool json_printed) : Error(error), json_printed_(json_printed) {
    if (const auto* many = dynamic_cast<const Errors*>(&error)) all_ = many->all();
  }
  bool json_printed() const { return json_printed_; }
  const std::vector<Error>& all() const { return all_; }  // where it was several: each of them

 private:
  bool json_printed_;
  std::vector<Error> all_;
};

// Refuses (exit 1) a path option given as "" (an unset variable: -o "$OUT"), which would
// otherwise mean "none" and write nothing without a word.
void require_path_given(const CLI::App& cmd, const std::string& option, const std::string& value);

// What a subcommand does once the command line is parsed; returns the exit code.
using Action = std::function<int()>;

void add_bake_command(CLI::App& app, Action& action);
void add_plan_command(CLI::App& app, Action& action);
void add_check_command(CLI::App& app, Action& action);
void add_devices_command(CLI::App& app, Action& action);
void add_oneshot_commands(CLI::App& app, Action& action);
void add_bench_command(CLI::App& app, Action& action);
// What `kiln bench` measures: each suite's name, then "all" (its argument's words).
std::vector<std::string> bench_choices();
void add_cache_command(CLI::App& app, Action& action);
void add_verify_command(CLI::App& app, Action& action);
void add_shell_commands(CLI::App& app, Action& action);  // completion, man: after every other command

}  // namespace kiln::cli
