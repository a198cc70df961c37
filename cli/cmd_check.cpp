// kiln check JOB.toml: validate a job file without baking, reporting every error it finds.
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"

#include "options.h"

namespace kiln::cli {

void add_check_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    DeviceOptions device;
    bool quiet = false, json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "check",
      "validate a job file without baking: keys, types, ranges, paths, dependencies, and every check that reads "
      "only headers (input shapes and channels, writable folders, the memory budget); reports every error, not "
      "only the first");
  args->job.add_to(*cmd, true);
  cmd->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  cmd->add_flag("--json", args->json,
                "print one JSON object on stdout: ok, exit_code, every error located (file, line, column, message, "
                "exit_code), the warnings, and what a bake would do (the tasks of kiln plan --json)");
  args->device.add_to(*cmd);  // the budget too: check refuses what a bake under it would
  cmd->callback([args, &action] {
    action = [args] {
      std::vector<std::string> warnings;
      SessionOptions session;
      session.device = args->device.resolve();
      session.log.level = args->quiet ? Verbosity::Quiet : Verbosity::Normal;  // warnings a bake would give
      session.log.stream = message_stream();
      if (args->json)
        session.log.on_warning = [&warnings, log = session.log](const std::string& m) {
          warnings.push_back(m);
          log.warn(m);
        };
      std::vector<PlannedTask> tasks;
      try {
        job::Job job = args->job.load(true);
        Session checker(session);
        tasks = checker.check(job, args->job.targets);
        if (args->json) {
          std::fputs(check_json(args->job.job, tasks, nullptr, warnings).c_str(), stdout);
          return 0;
        }
        if (args->quiet) return 0;
        // What a bake would do, in the words of `bake -n`: the entries it would bake (and why), then
        // how many are up to date, another shard's, fused into their users, or not needed.
        std::string bake, others;
        std::size_t stale = 0;
        for (const auto& t : tasks) {
          if (t.action == plan::Action::Bake) bake += concat(bake.empty() ? "" : ", ", t.name, " (", t.reason, ")");
          stale += t.stale.size();
        }
        for (const auto& word : plan::actions().words()) {
          const plan::Action counted = plan::actions().value(word);
          if (counted == plan::Action::Bake) continue;
          int n = 0;
          for (const auto& t : tasks) n += t.action == counted;
          if (n) others += concat("; ", word, ": ", n);
        }
        if (stale) others += concat("; would remove ", stale, " file", stale == 1 ? "" : "s", " no longer made");
        std::printf("%s: ok, %zu %s; would bake: %s%s\n", args->job.job.c_str(), job.entries.size(),
                    job.entries.size() == 1 ? "entry" : "entries", bake.empty() ? "nothing" : bake.c_str(),
                    others.c_str());
        return 0;
      } catch (const Error& e) {
        if (!args->json) throw;
        std::fputs(check_json(args->job.job, tasks, &e, warnings).c_str(), stdout);
        throw Reported(e, true);
      }
    };
  });
}

}  // namespace kiln::cli
