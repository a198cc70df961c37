// kiln verify [JOB [TARGET...] | PATH...]: re-hashes outputs against the records their folders'
// logs keep, and names every one that is not as kiln wrote it (exit 3).
#include <cstdio>
#include <memory>

#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

void add_verify_command(CLI::App& app, Action& action) {
  struct Args {
    std::vector<std::string> paths, sets;
    bool json = false, quiet = false, allow_outside = false;
    std::string output_dir;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "verify",
      "re-hash outputs and say which are damaged: truncated, edited or replaced since kiln wrote them (each "
      "output folder's .kiln_log records what kiln wrote). Exit 3 names every output that is damaged, missing "
      "or unrecorded");
  cmd->add_option("paths", args->paths,
                  "a job file (every output of its entries, or of the TARGETs after it), or output files and "
                  "folders (every output the logs in a folder and the folders below it record); default: the "
                  "current folder");
  cmd->add_option("-o,--output-dir", args->output_dir, "with a job: its outputs are here instead of its output_dir");
  cmd->add_option("--set", args->sets, "with a job: override a key, NAME.KEY=VALUE, as the bake did")
      ->allow_extra_args(false);
  cmd->add_flag("--allow-outside", args->allow_outside, "with a job: as the bake was given it");
  cmd->add_flag("--json", args->json,
                "print a JSON report on stdout: each output's path, entry, status (intact, damaged, missing, "
                "unrecorded) and reason, then the counts and the exit code");
  cmd->add_flag("-q,--quiet", args->quiet, "print errors only");
  cmd->callback([args, cmd, &action] {
    action = [args, cmd] {
      require_path_given(*cmd, "--output-dir", args->output_dir);
      const bool with_job =
          !args->paths.empty() && ascii_lower(std::filesystem::path(args->paths[0]).extension().string()) == ".toml";
      std::vector<VerifiedOutput> outputs;
      if (with_job) {
        job::ParseOptions parse;
        if (!args->output_dir.empty()) parse.output_dir = args->output_dir;
        for (const auto& s : args->sets) parse.overrides.push_back(job::parse_override(s));
        parse.allow_outside = args->allow_outside;
        const job::Job job = load_job(args->paths[0], parse);
        outputs = verify_outputs(job, {args->paths.begin() + 1, args->paths.end()});
      } else {
        if (!args->output_dir.empty() || !args->sets.empty())
          throw Error(ExitCode::BadUsage, concat(args->output_dir.empty() ? "--set" : "--output-dir",
                                                 " needs a job file first (kiln verify JOB.toml ...)"));
        std::vector<std::filesystem::path> paths(args->paths.begin(), args->paths.end());
        if (paths.empty()) paths.push_back(".");
        outputs = verify_files(paths);
      }
      std::size_t bad = 0;
      std::string first;
      for (const auto& o : outputs)
        if (o.state != plan::OutputState::Intact) {
          if (!bad++) first = o.path;
          if (!args->json)
            std::fprintf(
                message_stream(), "%s\n",
                concat(o.path, ": ", plan::output_states().word(o.state), o.reason.empty() ? "" : ": ", o.reason)
                    .c_str());
        }
      if (args->json) std::fputs(verify_json(outputs).c_str(), stdout);
      if (bad)
        throw Reported(
            Error(ExitCode::InvalidInput,
                  with_job ? concat(bad, " of ", outputs.size(), " output", outputs.size() == 1 ? "" : "s",
                                    " not as kiln wrote ", outputs.size() == 1 ? "it" : "them", " (the first: ", first,
                                    "); a bake of the job rebakes ", bad == 1 ? "it" : "them")
                           // paths: a folder without a log, a path that is not there, files of any job
                           : concat(bad, " of ", outputs.size(), " path", outputs.size() == 1 ? "" : "s", " checked ",
                                    bad == 1 ? "is" : "are", " not an output as kiln wrote it (the first: ", first,
                                    "); a bake of the job that writes one rebakes it")),
            args->json);
      if (!args->quiet && !args->json)
        std::printf("verified %zu output%s: all intact\n", outputs.size(), outputs.size() == 1 ? "" : "s");
      return 0;
    };
  });
}

}  // namespace kiln::cli
