// kiln check JOB.toml: validate a job file without baking.
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"

#include "options.h"

namespace kiln::cli {

void add_check_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    DeviceOptions device;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd =
      app.add_subcommand("check", "validate a job file (keys, types, ranges, paths, dependencies) without baking");
  args->job.add_to(*cmd, true);
  cmd->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  args->device.add_to(*cmd, false);
  cmd->callback([args, &action] {
    action = [args] {
      job::Job job = args->job.load();
      SessionOptions session;
      session.device = args->device.resolve();
      session.log.level = args->quiet ? Verbosity::Quiet : Verbosity::Normal;  // warnings a bake would give
      session.log.stream = message_stream();
      Session checker(session);
      const auto tasks = checker.check(job, args->job.targets);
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
        const plan::Action action = plan::actions().value(word);
        if (action == plan::Action::Bake) continue;
        int n = 0;
        for (const auto& t : tasks) n += t.action == action;
        if (n) others += concat("; ", word, ": ", n);
      }
      if (stale) others += concat("; would remove ", stale, " file", stale == 1 ? "" : "s", " no longer made");
      std::printf("%s: ok, %zu %s; would bake: %s%s\n", args->job.job.c_str(), job.entries.size(),
                  job.entries.size() == 1 ? "entry" : "entries", bake.empty() ? "nothing" : bake.c_str(),
                  others.c_str());
      return 0;
    };
  });
}

}  // namespace kiln::cli
