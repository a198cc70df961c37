// kiln bench BAKER: run time against error, beside native implementations. Not a test.
#include <cstdio>
#include <memory>

#include "kiln/bench/bench.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

std::vector<std::string> bench_choices() {
  std::vector<std::string> names;
  for (const auto& suite : bench::all_benches()) names.push_back(suite.name);
  names.push_back("all");
  return names;
}

void add_bench_command(CLI::App& app, Action& action) {
  struct Args {
    std::string what = "noise", csv, svg;
    int repeats = 3;
    bool quick = false;
    DeviceOptions device;
    ReportOptions report;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("bench", "measure a baker's run time and error side by side (not a test)");
  const std::vector<std::string> names = bench_choices();
  std::string list;
  for (std::size_t i = 0; i + 1 < names.size(); ++i) list += (list.empty() ? "" : ", ") + names[i];
  cmd->add_option("baker", args->what,
                  concat("which baker to measure: ", list, ", or all of them (one table per baker, and one CSV)"))
      ->check(CLI::IsMember(names))
      ->required();
  cmd->add_option("--repeats", args->repeats, "timed runs per row; the median is reported")->check(CLI::Range(1, 100));
  cmd->add_flag("--quick", args->quick, "smaller sizes, for a smoke run");
  cmd->add_option("--csv", args->csv,
                  "also write the table as CSV to this file (with `all`: every baker's rows in one file, with columns "
                  "baker and metric)");
  cmd->add_option("--svg", args->svg, "also write a plot of time against error (SVG) to this file (one baker only)");
  args->device.add_to(*cmd);
  args->report.add_to(*cmd, ReportOptions::For::Bench);
  cmd->callback([args, &action] {
    if (args->what == "all" && !args->svg.empty())
      throw CLI::ValidationError("--svg", "plots one baker's rows; name the baker instead of all");
    action = [args] {
      Session session(session_options(args->device, args->report));
      bench::BenchOptions options;
      options.repeats = args->repeats;
      options.quick = args->quick;
      // With `all`, one CSV of every baker's rows, each prefixed by the baker and what its error
      // column measures; with one baker, that baker's table as it always was.
      std::string csv =
          args->what == "all" ? "baker,metric,workload,implementation,gpu_ms,wall_ms,msamples_per_s,error\n" : "";
      bool first = true;
      for (const auto& suite : bench::all_benches()) {
        if (args->what != "all" && suite.name != args->what) continue;
        const auto rows = suite.run(session, options);
        const std::string title = "kiln bench " + suite.name;
        std::printf("%s%s on %s (repeats %d, median)\n\n%s", first ? "" : "\n", title.c_str(),
                    session.gpu().info().name.c_str(), args->repeats, bench::bench_table(rows, suite.metric).c_str());
        std::fflush(stdout);
        first = false;
        const std::string part = bench::bench_csv(rows, suite.metric);
        if (args->what != "all") {
          csv = part;
          if (!args->svg.empty()) write_text_file(args->svg, bench::bench_svg(rows, title, suite.metric), "--svg");
          continue;
        }
        for (const auto& line : split(part.substr(part.find('\n') + 1), '\n'))
          if (!line.empty()) csv += concat(suite.name, ",", bench::csv_field(suite.metric), ",", line, "\n");
      }
      if (!args->csv.empty()) write_text_file(args->csv, csv, "--csv");
      session.check_validation();
      return 0;
    };
  });
}

}  // namespace kiln::cli
