// kiln bench BAKER: run time against error, beside native implementations. Not a test.
#include <cstdio>
#include <memory>

#include "kiln/bench/bench.h"
#include "kiln/core/temporary.h"
#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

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
  std::vector<std::string> names;
  for (const auto& suite : bench::all_benches()) names.push_back(suite.name);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  cmd->add_option("baker", args->what, "which baker to measure: " + list)->check(CLI::IsMember(names))->required();
  cmd->add_option("--repeats", args->repeats, "timed runs per row; the median is reported")->check(CLI::Range(1, 100));
  cmd->add_flag("--quick", args->quick, "smaller sizes, for a smoke run");
  cmd->add_option("--csv", args->csv, "also write the table as CSV to this file");
  cmd->add_option("--svg", args->svg, "also write a plot of time against error (SVG) to this file");
  args->device.add_to(*cmd);
  args->report.add_to(*cmd, ReportOptions::For::Bench);
  cmd->callback([args, &action] {
    action = [args] {
      Session session(session_options(args->device, args->report));
      bench::BenchOptions options;
      options.repeats = args->repeats;
      options.quick = args->quick;
      const bench::BenchSuite* suite = nullptr;
      for (const auto& s : bench::all_benches())
        if (s.name == args->what) suite = &s;
      const auto rows = suite->run(session, options);
      const std::string& metric = suite->metric;
      const std::string title = "kiln bench " + args->what;
      std::printf("%s on %s (repeats %d, median)\n\n%s", title.c_str(), session.gpu().info().name.c_str(),
                  args->repeats, bench::bench_table(rows, metric).c_str());
      if (!args->csv.empty()) write_text_file(args->csv, bench::bench_csv(rows, metric), "--csv");
      if (!args->svg.empty()) write_text_file(args->svg, bench::bench_svg(rows, title, metric), "--svg");
      session.check_validation();
      return 0;
    };
  });
}

}  // namespace kiln::cli
