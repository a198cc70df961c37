// kiln noise ... -o OUTPUT: one entry, with the kind's keys as flags. The flags are generated from
// the same schema as job-file keys, so defaults, ranges and help are defined once.
#include <cstdio>
#include <map>
#include <memory>

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

namespace {

std::string flag_help(const job::KeyDef& k) {
  std::string s = k.help;
  if (!k.units.empty()) s += concat(" [", k.units, "]");
  s += concat("; ", k.allowed());
  if (!k.default_text.empty()) s += concat("; default ", k.default_text);
  return s;
}

std::string type_name(const job::KeyDef& k) {
  switch (k.type) {
    case job::ValueType::Int: return "INT";
    case job::ValueType::Number: return "NUMBER";
    case job::ValueType::Bool: return "";
    case job::ValueType::Enum: return "WORD";
    case job::ValueType::Size: return "N|W,H";
    case job::ValueType::Vector: return "X[,Y...]";
    case job::ValueType::WordOrInt: return k.choices.at(0) + "|INT";
    case job::ValueType::Names: return "NAME[,NAME...]";
    case job::ValueType::NameOrIndex: return "NAME|INDEX";
    default: return "TEXT";
  }
}

}  // namespace

void add_oneshot_commands(CLI::App& app, Action& action) {
  for (const auto& baker : bakers::all_bakers()) {
    struct Args {
      std::string kind, output;
      std::map<std::string, std::string> values;
      std::vector<std::pair<std::string, CLI::Option*>> flags;
      std::string positional_input;
      CLI::Option* positional = nullptr;
      DeviceOptions device;
      ReportOptions report;
      PreviewOptions preview;
      CacheOptions cache;
      bool force = false;
    };
    auto args = std::make_shared<Args>();
    args->kind = baker.schema.kind;
    CLI::App* cmd =
        app.add_subcommand(baker.schema.kind, baker.schema.summary + " (one-shot; same keys as a job entry)");
    cmd->add_option("-o,--output", args->output, "output EXR path")->required();
    cmd->add_flag("-f,--force", args->force, "rebake even when the output is up to date (its recipe hash unchanged)");
    for (const auto& k : job::kind_keys(baker.schema)) {
      if (k.name == "kind" || k.name == "output") continue;
      // A boolean key is a flag: --fold, --no-fold or --fold=false, never a separate value (which
      // would swallow the INPUT after it).
      CLI::Option* opt =
          k.type == job::ValueType::Bool
              ? cmd->add_flag(concat("--", k.name, "{true},!--no-", k.name, "{false}"), args->values[k.name],
                              flag_help(k))
              : cmd->add_option("--" + k.name, args->values[k.name], flag_help(k))->type_name(type_name(k));
      args->flags.emplace_back(k.name, opt);
    }
    if (job::find_key(baker.schema.keys, "input")) {
      args->positional = cmd->add_option("INPUT", args->positional_input, "the input image (same as --input)");
      for (const auto& [name, opt] : args->flags)
        if (name == "input") args->positional->excludes(opt);  // two inputs: refused, not one ignored
    }
    args->preview.add_to(*cmd);
    args->cache.add_to(*cmd);
    args->device.add_to(*cmd);
    args->report.add_to(*cmd);
    cmd->callback([args, cmd, &action] {
      action = [args, cmd] {
        require_path_given(*cmd, "--output", args->output);
        std::vector<std::pair<std::string, std::string>> given;
        if (args->positional && args->positional->count() > 0) given.emplace_back("input", args->positional_input);
        for (const auto& [name, opt] : args->flags)
          if (opt->count() > 0) given.emplace_back(name, args->values[name]);
        job::Job job = oneshot_job(args->kind, given, args->output);
        Session session(session_options(args->device, args->report));
        BakeOptions options;
        options.force = args->force;
        args->preview.apply(options);
        args->cache.apply(options);
        bake_and_report(session, job, {}, options, args->report.json);
        return 0;
      };
    });
  }
}

}  // namespace kiln::cli
