#include "options.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "kiln/cache/http.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"

namespace kiln::cli {

void DeviceOptions::add_to(CLI::App& app, bool with_budget) {
  app.add_option("--device", device,
                 "Vulkan device: an index or a name substring from `kiln devices` (env KILN_DEVICE; default: the "
                 "best usable device, discrete > integrated > virtual > CPU)");
  app.add_flag(
      "--validation", validation,
      "enable VK_LAYER_KHRONOS_validation and fail (exit 4) on any message it reports (env KILN_VALIDATION=1)");
  if (!with_budget) return;
  app.add_option(
      "--memory-budget", memory_budget,
      "device memory kiln may use, e.g. 512MiB or 8GiB (env KILN_MEMORY_BUDGET; default 4 GiB or half the "
      "device-local heap, whichever is smaller; half the host's memory on CPU devices); a bake that needs more "
      "is refused with exit 5");
}

gpu::ContextOptions DeviceOptions::resolve() const {
  return device_options({.device = device,
                         .device_spelled = concat("--device ", device),
                         .validation = validation,
                         .memory_budget = memory_budget,
                         .memory_budget_spelled = "--memory-budget"});
}

void ReportOptions::add_to(CLI::App& app, For command) {
  if (command == For::Bake)
    app.add_flag("--json", json,
                 "print a JSON report on stdout (on failure too): per task its action and reason, its outputs and "
                 "bytes, wall, device and encode time; a failed task's error and exit code");
  if (command == For::Plan)
    app.add_flag("--json", json,
                 "print the tasks as JSON: name, kind, action, reason, recipe hash, shard, inputs, files, outputs");
  app.add_flag("-q,--quiet", quiet, "print errors only");
  if (command == For::Plan) return;
  app.add_flag("-v,--verbose", verbose, "print the device and per-task timings");
  app.add_option("--progress", progress,
                 "progress on stderr: auto (a line that redraws itself, on a terminal only), tty (that line "
                 "always), json (a JSON object per line as each task starts and ends, for CI log parsers), none")
      ->check(CLI::IsMember({"auto", "tty", "json", "none"}))
      ->capture_default_str();
  app.add_option("-j,--threads", threads, "threads for EXR encoding (default: all cores)")->check(CLI::Range(0, 1024));
}

std::FILE* message_stream() {
  // A duplicate of stderr, unbuffered: while an image library's chatter is silenced on fd 2 (see
  // io/oiio_module.cpp), a "wrote" line from the encoder's thread still gets through.
  static std::FILE* const stream = [] {
    const int fd = ::dup(STDERR_FILENO);
    std::FILE* f = fd >= 0 ? ::fdopen(fd, "w") : nullptr;
    if (!f) return stderr;
    std::setvbuf(f, nullptr, _IONBF, 0);
    return f;
  }();
  return stream;
}

Log ReportOptions::log() const {
  Log l;
  l.stream = message_stream();
  l.level = quiet ? Verbosity::Quiet : verbose ? Verbosity::Verbose : Verbosity::Normal;
  l.progress = progress == "tty" || (progress == "auto" && !json && ::isatty(STDERR_FILENO));
  l.events = progress == "json";
  l.writes = true;  // on stderr, with --json too (its report lists them as well)
  return l;
}

void JobOptions::add_to(CLI::App& app, bool with_output_dir) {
  app.add_option("job", job, "the job file (TOML)")->required();
  app.add_option("targets", targets,
                 "entries to bake; their inputs are baked too (default: every entry with an output)");
  if (with_output_dir)
    output_dir_option = app.add_option("-o,--output-dir", output_dir,
                                       app.get_name() == "bake"
                                           ? "write outputs here instead of the job's output_dir"
                                           : "the outputs are there instead of the job's output_dir (as a bake's -o)");
  app.add_option("--set", sets, "override a key: NAME.KEY=VALUE, one per --set (repeat it; lists comma-separated)")
      ->allow_extra_args(false);
  app.add_flag("--allow-outside", allow_outside, "allow output paths that leave the output folder (.., absolute)");
}

void require_path_given(const CLI::App& cmd, const std::string& option, const std::string& value) {
  const CLI::Option* o = cmd.get_option_no_throw(option);
  if (o && o->count() > 0 && value.empty())
    throw Error(ExitCode::BadUsage,
                concat(option, " '': an empty path (an unset variable?); give the path, or leave ", option, " out"));
}

job::Job JobOptions::load(bool keep_going) const {
  if (output_dir_option && output_dir_option->count() > 0 && output_dir.empty())
    throw Error(ExitCode::BadUsage,
                "--output-dir '': an empty path (an unset variable?); give the folder, or leave "
                "--output-dir out");
  job::ParseOptions parse;
  parse.keep_going = keep_going;
  if (!output_dir.empty()) parse.output_dir = output_dir;
  for (const auto& s : sets) parse.overrides.push_back(job::parse_override(s));
  parse.allow_outside = allow_outside;
  return load_job(job, parse);
}

void add_cache_locations(CLI::App& app, std::vector<std::string>& locations, const std::string& help) {
  app.add_option("--cache", locations, help)
      ->expected(1)
      ->allow_extra_args(false)  // one value each time: `--cache DIR TARGET` leaves TARGET a target
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

void CacheOptions::add_to(CLI::App& app) {
  add_cache_locations(
      app, locations,
      "a shared bake cache: a folder (NFS too), or http[s]://[USER:PASSWORD@]HOST[:PORT]/PREFIX, a server "
      "that speaks Bazel's HTTP cache protocol (bazel-remote, nginx WebDAV), whose first level is the "
      "folder given too, else $XDG_CACHE_HOME/kiln or ~/.cache/kiln. Env KILN_CACHE (a folder or a URL) "
      "gives what these do not. Outputs whose recipe some kiln baked before on this device and driver, "
      "under any name and in any folder, are taken from it instead of baked; what is baked is stored "
      "(--json: \"cache\": \"hit\" or \"miss\" per task, \"cache_warnings\" for the bake)");
  app.add_option("--cache-max-size", max_size,
                 "the cache folder's bound, e.g. 2GiB or 1.5GiB (env KILN_CACHE_MAX_SIZE; default 10GiB; units B, "
                 "K/KiB, M/MiB, G/GiB, T/TiB, KB, MB, GB, TB): least recently used entries are removed past it (a "
                 "server bounds its own)");
  app.add_option("--cache-timeout", timeout,
                 "the longest wait for a remote cache, to connect and between any two pieces of a reply, in seconds "
                 "or with a unit (500ms, 2.5s; env KILN_CACHE_TIMEOUT; default 10s): a server that accepts but never "
                 "answers costs a bake this much, once (it is not asked again)");
  app.add_option("--cache-ca", ca,
                 "the certificates (a PEM file) an https:// cache's server is checked against (env SSL_CERT_FILE; "
                 "default: the system's)");
  app.add_flag("--no-cache", disabled,
               "use no cache, whatever KILN_CACHE says (not with --cache; -f with a cache rebakes, and stores)");
}

CacheRequest CacheOptions::request() const {
  std::vector<std::string> spelled;
  for (const auto& l : locations) spelled.push_back(concat("--cache ", cache::redact_url(l)));
  return {.locations = locations,
          .locations_spelled = spelled,
          .max_size = max_size,
          .max_size_spelled = "--cache-max-size",
          .disabled = disabled,
          .timeout = timeout,
          .ca = ca};
}

void CacheOptions::apply(BakeOptions& options) const { apply_cache(request(), options); }

void PreviewOptions::add_to(CLI::App& app) {
  app.add_flag("--preview", preview,
               "also write a PNG thumbnail beside each EXR (NAME.thumb.png: HDR tonemapped, signed data such as "
               "derivatives in false colour) and, for a job, OUTPUT_DIR/JOBNAME.contact.png with all of them");
  size_option = app.add_option("--preview-size", size, "the thumbnails' longest side (implies --preview)")
                    ->check(CLI::Range(16, 4096))
                    ->capture_default_str();
}

std::string plan_line(const std::string& name, plan::Action action, const std::string& reason) {
  const bool said = action == plan::Action::UpToDate || reason.empty();
  return concat(name, ": ", plan::actions().word(action), said ? "" : concat(" (", reason, ")"));
}

void bake_and_report(Session& session, const job::Job& job, const std::vector<std::string>& targets,
                     const BakeOptions& options, bool json) {
  BakeReport report;
  try {
    report = session.bake(job, targets, options);
  } catch (const BakeFailed& failure) {
    print_report(session, failure.report(), json);  // what finished, then the error
    throw;
  }
  if (options.dry_run && !json) {
    for (const auto& t : report.tasks) {
      std::printf("%s\n", plan_line(t.name, t.action, t.reason).c_str());
      for (const auto& r : t.removed) std::printf("  would remove %s (no longer made)\n", r.c_str());
    }
    return;
  }
  print_report(session, report, json);
}

void print_report(const Session& session, const BakeReport& report, bool json) {
  if (json) {
    std::fputs(report.to_json().c_str(), stdout);
    return;
  }
  for (const auto& t : report.tasks) {
    if (t.action == plan::Action::UpToDate) {
      session.log().info(concat(t.name, ": up to date, not rebaked (-f rebakes it)"));
      continue;
    }
    if (t.status == TaskStatus::NotReached)
      session.log().info(concat(t.name, ": not baked: the bake stopped before it"));
    if (t.status == TaskStatus::InMemory && t.reason == plan::kTargetWithoutOutputs)
      session.log().info(concat(t.name, ": baked; ", plan::kTargetWithoutOutputs));
    for (const auto& r : t.removed)
      session.log().info(concat("removed ", r, " (bake.", t.name, " no longer makes it)"));
  }
  for (const auto& o : report.previews)
    session.log().info(concat("wrote ", o.path, " (", human_bytes(double(o.bytes)), ")"));
}

SessionOptions session_options(const DeviceOptions& device, const ReportOptions& report) {
  SessionOptions s;
  s.device = device.resolve();
  s.device.stop = stop_cooperatively_on_signals();  // Ctrl-C: the bake winds down and reports
  s.log = report.log();
  s.threads = report.threads;
  return s;
}

}  // namespace kiln::cli
