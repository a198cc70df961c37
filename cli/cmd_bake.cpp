// kiln bake JOB.toml [TARGET...] [-o OUTPUT_DIR]
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

void add_bake_command(CLI::App& app, Action& action) {
  struct Args {
    std::string job;
    std::vector<std::string> targets, sets;
    std::string output_dir;
    bool allow_outside = false;
    DeviceOptions device;
    ReportOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("bake", "bake a job file: all entries with an output, or what the TARGETs need");
  cmd->add_option("job", args->job, "the job file (TOML)")->required();
  cmd->add_option("targets", args->targets, "entries to bake; their inputs are baked too (default: every entry with an output)");
  cmd->add_option("-o,--output-dir", args->output_dir, "write outputs here instead of the job's output_dir");
  cmd->add_option("--set", args->sets, "override a key: NAME.KEY=VALUE (repeatable; lists comma-separated)");
  cmd->add_flag("--allow-outside", args->allow_outside, "allow output paths that leave the output folder (.., absolute)");
  args->device.add_to(*cmd);
  args->report.add_to(*cmd);
  cmd->callback([args, &action] {
    action = [args] {
      job::ParseOptions parse;
      if (!args->output_dir.empty()) parse.output_dir = args->output_dir;
      for (const auto& s : args->sets) parse.overrides.push_back(job::parse_override(s));
      parse.allow_outside = args->allow_outside;
      job::Job job = load_job(args->job, parse);
      Session session(session_options(args->device, args->report));
      BakeReport report = session.bake(job, args->targets);
      if (args->report.json) {
        std::fputs(report.to_json().c_str(), stdout);
      } else {
        for (const auto& t : report.tasks)
          for (const auto& o : t.outputs)
            session.log().info(cat("wrote ", o.path, " (", human_bytes(double(o.bytes)), ", ",
                                   static_cast<long long>(t.wall_ms + 0.5), " ms)"));
      }
      return 0;
    };
  });
}

}  // namespace kiln::cli
