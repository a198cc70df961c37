// kiln check JOB.toml: validate a job file without baking.
#include <cstdio>
#include <memory>

#include "options.h"

namespace kiln::cli {

void add_check_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd =
      app.add_subcommand("check", "validate a job file (keys, types, ranges, paths, dependencies) without baking");
  args->job.add_to(*cmd, false);
  cmd->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  cmd->callback([args, &action] {
    action = [args] {
      job::Job job = args->job.load();
      auto planned = check_job(job, args->job.targets);
      if (!args->quiet) {
        std::printf("%s: ok, %zu entries; would bake:", args->job.job.c_str(), job.entries.size());
        for (const auto& n : planned) std::printf(" %s", n.c_str());
        std::printf("\n");
      }
      return 0;
    };
  });
}

}  // namespace kiln::cli
