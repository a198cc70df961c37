// kiln check JOB.toml: validate a job file without baking.
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

void add_check_command(CLI::App& app, Action& action) {
  struct Args {
    std::string job;
    std::vector<std::string> targets, sets;
    bool allow_outside = false, quiet = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("check", "validate a job file (keys, types, ranges, paths, dependencies) without baking");
  cmd->add_option("job", args->job, "the job file (TOML)")->required();
  cmd->add_option("targets", args->targets, "check only what these entries need");
  cmd->add_option("--set", args->sets, "override a key: NAME.KEY=VALUE (repeatable)");
  cmd->add_flag("--allow-outside", args->allow_outside, "allow output paths that leave the output folder");
  cmd->add_flag("-q,--quiet", args->quiet, "print nothing on success");
  cmd->callback([args, &action] {
    action = [args] {
      job::ParseOptions parse;
      for (const auto& s : args->sets) parse.overrides.push_back(job::parse_override(s));
      parse.allow_outside = args->allow_outside;
      job::Job job = load_job(args->job, parse);
      auto planned = check_job(job, args->targets);
      if (!args->quiet) {
        std::printf("%s: ok, %zu entries; would bake:", args->job.c_str(), job.entries.size());
        for (const auto& n : planned) std::printf(" %s", n.c_str());
        std::printf("\n");
      }
      return 0;
    };
  });
}

}  // namespace kiln::cli
