// kiln bake JOB.toml [TARGET...] [-o OUTPUT_DIR]: bakes what is not up to date; and kiln plan.
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

namespace {

struct PlanOptions {
  std::string shard, depfile, depfile_target;
  int shard_count = 0;
  bool force = false, dry_run = false, no_overlap = false;
  void add_to(CLI::App& cmd, bool baking) {
    cmd.add_option("--shard", shard,
                   "bake only shard I of N of the job's outputs (I/N, from 0), plus what they need; auto reads "
                   "JOB_COMPLETION_INDEX (Kubernetes), SLURM_ARRAY_TASK_ID/COUNT (Slurm) or CI_NODE_INDEX/TOTAL "
                   "(GitLab)");
    cmd.add_option("--shard-count", shard_count,
                   "the shard count for --shard auto where the engine does not say it "
                   "(a Kubernetes Indexed Job's completions)")
        ->check(CLI::Range(1, 1 << 20));
    cmd.add_flag("-f,--force", force, "rebake outputs that are up to date");
    if (!baking) return;
    cmd.add_flag("-n,--dry-run", dry_run,
                 "print what would be baked and why (missing, key X changed, input Y "
                 "changed, up to date); bake nothing");
    cmd.add_flag("--no-overlap", no_overlap,
                 "encode each output before the next task starts (for measuring the "
                 "overlap; by default encoding runs beside the next task's compute)");
    cmd.add_option("--depfile", depfile,
                   "also write a Make-format depfile: the outputs, then the job file and every "
                   "file they are made from (for Ninja and Make)");
    cmd.add_option("--depfile-target", depfile_target,
                   "name this target in the depfile instead of the outputs (as gcc's -MT): a stamp file that the "
                   "rule touches, for Make, which has no restat")
        ->needs("--depfile");
  }
  BakeOptions resolve() const {
    BakeOptions o;
    std::tie(o.shard, o.shards) = plan::parse_shard(shard, shard_count);
    o.force = force;
    o.dry_run = dry_run;
    o.depfile = depfile;
    o.depfile_target = depfile_target;
    o.overlap = !no_overlap;
    return o;
  }
};

}  // namespace

void add_bake_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    PlanOptions plan;
    PreviewOptions preview;
    CacheOptions cache;
    DeviceOptions device;
    ReportOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "bake",
      "bake a job file: every entry with an output, or what the TARGETs need; outputs whose recipe hash is "
      "unchanged are up to date and left alone");
  args->job.add_to(*cmd, true);
  args->plan.add_to(*cmd, true);
  args->preview.add_to(*cmd);
  args->cache.add_to(*cmd);
  args->device.add_to(*cmd);
  args->report.add_to(*cmd);
  cmd->callback([args, cmd, &action] {
    action = [args, cmd] {
      require_path_given(*cmd, "--depfile", args->plan.depfile);
      job::Job job = args->job.load();
      BakeOptions options = args->plan.resolve();
      args->preview.apply(options);
      args->cache.apply(options);
      Session session(session_options(args->device, args->report));
      bake_and_report(session, job, args->job.targets, options, args->report.json);
      return 0;
    };
  });
}

void add_plan_command(CLI::App& app, Action& action) {
  struct Args {
    JobOptions job;
    PlanOptions plan;
    DeviceOptions device;
    ReportOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "plan",
      "list a job's tasks with their inputs, outputs, recipe hashes and what a bake would do (for other "
      "schedulers); bakes nothing");
  args->job.add_to(*cmd, true);
  args->plan.add_to(*cmd, false);
  args->device.add_to(*cmd, false);
  args->report.add_to(*cmd, ReportOptions::For::Plan);
  cmd->callback([args, &action] {
    action = [args] {
      job::Job job = args->job.load();
      Session session(session_options(args->device, args->report));
      const auto tasks = session.plan(job, args->job.targets, args->plan.resolve());
      if (args->report.json) {
        std::fputs(plan_json(tasks).c_str(), stdout);
        return 0;
      }
      for (const auto& t : tasks) {
        std::printf("%s\n", plan_line(concat(t.name, " (", t.kind, ")"), t.action, t.reason).c_str());
        for (const auto& o : t.outputs) std::printf("  writes %s\n", o.c_str());
        for (const auto& r : t.stale) std::printf("  would remove %s (no longer made)\n", r.c_str());
      }
      return 0;
    };
  });
}

}  // namespace kiln::cli
