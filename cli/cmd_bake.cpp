// kiln bake JOB.toml [TARGET...] [-o OUTPUT_DIR]
#include <memory>

#include "options.h"

namespace kiln::cli {

void add_bake_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    DeviceOptions device;
    ReportOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("bake", "bake a job file: all entries with an output, or what the TARGETs need");
  args->job.add_to(*cmd, true);
  args->device.add_to(*cmd);
  args->report.add_to(*cmd);
  cmd->callback([args, &action] {
    action = [args] {
      job::Job job = args->job.load();
      Session session(session_options(args->device, args->report));
      print_report(session, session.bake(job, args->job.targets), args->report.json);
      return 0;
    };
  });
}

}  // namespace kiln::cli
