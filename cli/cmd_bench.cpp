// kiln bench noise: run time against error, beside CPU noise libraries. Not a test.
#include <cstdio>
#include <fstream>
#include <memory>

#include "kiln/bench/bench.h"
#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

namespace {

void write_text(const std::string& option, const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  if (!f) throw Error(ExitCode::IoError, cat(option, " ", path, ": cannot write"));
}

}  // namespace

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
  cmd->add_option("baker", args->what, "which baker to measure: noise, bump, envmap, rd or preview")
      ->check(CLI::IsMember({"noise", "bump", "envmap", "rd", "preview"}))
      ->required();
  cmd->add_option("--repeats", args->repeats, "timed runs per row; the median is reported")->check(CLI::Range(1, 100));
  cmd->add_flag("--quick", args->quick, "smaller sizes, for a smoke run");
  cmd->add_option("--csv", args->csv, "also write the table as CSV to this file");
  cmd->add_option("--svg", args->svg, "also write a plot of time against error (SVG) to this file");
  args->device.add_to(*cmd);
  args->report.add_to(*cmd, false);
  cmd->callback([args, &action] {
    action = [args] {
      Session session(session_options(args->device, args->report));
      bench::BenchOptions options;
      options.repeats = args->repeats;
      options.quick = args->quick;
      auto rows = args->what == "bump"      ? bench::bench_bump(session, options)
                  : args->what == "envmap"  ? bench::bench_envmap(session, options)
                  : args->what == "rd"      ? bench::bench_rd(session, options)
                  : args->what == "preview" ? bench::bench_preview(session, options)
                                            : bench::bench_noise(session, options);
      const std::string metric = args->what == "envmap" || args->what == "preview" ? "rmse"
                                 : args->what == "rd"                              ? "max difference"
                                                                                   : "max error";
      const std::string title = "kiln bench " + args->what;
      std::printf("%s on %s (repeats %d, median)\n\n%s", title.c_str(), session.gpu().info().name.c_str(),
                  args->repeats, bench::bench_table(rows, metric).c_str());
      if (!args->csv.empty()) write_text("--csv", args->csv, bench::bench_csv(rows, metric));
      if (!args->svg.empty()) write_text("--svg", args->svg, bench::bench_svg(rows, title, metric));
      session.check_validation();
      return 0;
    };
  });
}

}  // namespace kiln::cli
