// kiln completion bash|zsh|fish and kiln man: a shell completion script and a man page, generated
// from the command line kiln parses (its commands and options, with their help) and the kinds'
// schemas (each key's words), so that neither can drift from what kiln accepts.
#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "options.h"

namespace kiln::cli {

namespace {

// Every subcommand, in the order `kiln --help` lists them.
std::vector<CLI::App*> commands(const CLI::App& app) {
  std::vector<CLI::App*> out;
  for (CLI::App* cmd : const_cast<CLI::App&>(app).get_subcommands([](CLI::App*) { return true; })) out.push_back(cmd);
  return out;
}

const std::vector<std::string> kShells = {"bash", "zsh", "fish"};

std::string joined(const std::vector<std::string>& words, const char* sep = " ") {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : sep) + w;
  return s;
}

// What completion offers for one command, from the command line kiln parses and the kinds' schemas.
struct Completion {
  std::string name, summary;
  std::vector<std::string> options;                                     // every option's names
  std::vector<std::pair<std::vector<std::string>, std::string>> helps;  // each option's names, its help
  std::map<std::string, std::vector<std::string>> words;                // an option's words (enum keys, --progress)
  std::vector<std::string> files, folders;                              // options whose value is a file, a folder
  std::vector<std::string> values;                                      // options whose value is anything else
  std::vector<std::string> arguments;                                   // words of its positional argument
  bool job = false;                                                     // JOB [TARGET...] --set (bake, plan, check)
  bool paths = false;                                                   // its positional argument is a file
  std::vector<Completion> subcommands;                                  // kiln cache's
};

const job::KindSchema* kind_schema(const std::string& name) {
  const bakers::Baker* b = bakers::find_baker(name);
  return b ? &b->schema : nullptr;
}

Completion completion(const CLI::App& cmd) {
  Completion c;
  c.name = cmd.get_name();
  c.summary = cmd.get_description();
  const job::KindSchema* kind = kind_schema(c.name);
  const std::vector<job::KeyDef> keys = kind ? job::kind_keys(*kind) : std::vector<job::KeyDef>{};
  for (const CLI::Option* o : cmd.get_options()) {
    if (o->get_positional()) continue;
    std::vector<std::string> names;
    for (const auto& n : o->get_lnames()) names.push_back("--" + n);
    for (const auto& n : o->get_fnames()) names.push_back("--" + n);  // --no-fold and the like
    for (const auto& n : o->get_snames()) names.push_back("-" + n);
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    c.options.insert(c.options.end(), names.begin(), names.end());
    c.helps.push_back({names, o->get_description()});
    if (o->get_items_expected_max() == 0) continue;  // a flag
    const std::string key = o->get_lnames().empty() ? "" : o->get_lnames().front();
    const job::KeyDef* def = job::find_key(keys, key);
    std::vector<std::string>* where = &c.values;
    if (key == "progress") {
      c.words["--progress"] = {"auto", "tty", "json", "none"};
      continue;
    }
    if (def && def->type == job::ValueType::Enum && !def->choices.empty()) {
      c.words["--" + key] = def->choices;
      continue;
    }
    const bool image = def && (def->type == job::ValueType::Input || key == "export" || key == "output");
    if (image || key == "depfile" || key == "csv" || key == "svg" || key == "cache-ca")
      where = &c.files;
    else if (key == "output-dir" || key == "cache")
      where = &c.folders;
    where->insert(where->end(), names.begin(), names.end());
  }
  std::sort(c.options.begin(), c.options.end());
  c.options.erase(std::unique(c.options.begin(), c.options.end()), c.options.end());
  c.job = c.name == "bake" || c.name == "plan" || c.name == "check" || c.name == "verify";
  c.paths = kind != nullptr;
  if (c.name == "bench") c.arguments = bench_choices();
  if (c.name == "completion") c.arguments = kShells;
  for (const CLI::App* sub : commands(cmd)) {
    c.subcommands.push_back(completion(*sub));
    c.arguments.push_back(sub->get_name());
  }
  return c;
}

std::vector<Completion> completions(const CLI::App& app) {
  std::vector<Completion> out;
  for (const CLI::App* cmd : commands(app)) out.push_back(completion(*cmd));
  return out;
}

// The keys --set NAME.KEY=VALUE may name, by kind ("job": the [job] table's), and their words.
std::vector<std::pair<std::string, std::vector<job::KeyDef>>> settable_keys() {
  std::vector<std::pair<std::string, std::vector<job::KeyDef>>> out;
  for (const auto& b : bakers::all_bakers()) {
    std::vector<job::KeyDef> keys;
    for (const auto& k : job::kind_keys(b.schema))
      if (k.name != "kind" && k.retired.empty()) keys.push_back(k);
    out.push_back({b.schema.kind, keys});
  }
  out.push_back({"job", job::job_table_keys()});
  return out;
}

std::vector<std::string> key_words(const job::KeyDef& k) {
  if (k.type == job::ValueType::Bool) return {"true", "false"};
  return k.type == job::ValueType::Enum ? k.choices : std::vector<std::string>{};
}

// ---- bash (and zsh, through its bashcompinit)

// Helpers every command's completion shares: the job file on the line, its entries, an entry's
// kind, and --set's three steps (NAME., NAME.KEY=, an enum key's words).
const char* kBashHelpers = R"sh(_kiln_job() {
  local w
  for w in "${COMP_WORDS[@]:2}"; do
    case $w in *.toml) [ -r "$w" ] && { printf '%s\n' "$w"; return; } ;; esac
  done
}
_kiln_entries() {
  local f
  f=$(_kiln_job)
  [ -n "$f" ] && sed -n 's/^[[:space:]]*\[bake\.\([^].]*\)\].*/\1/p' "$f"
}
# The kind of entry $1 of the job file on the line ("job" for the [job] table).
_kiln_kind_of() {
  [ "$1" = job ] && { echo job; return; }
  local f
  f=$(_kiln_job)
  [ -n "$f" ] && awk -v name="$1" '
    /^[[:space:]]*\[/ { inside = index($0, "[bake." name "]") > 0; next }
    inside && /^[[:space:]]*kind[[:space:]]*=/ { sub(/^[^=]*=[[:space:]]*/, ""); sub(/[[:space:]]*(#.*)?$/, ""); gsub(/["\047]/, ""); print; exit }
  ' "$f"
}
_kiln_nospace() { compopt -o nospace 2>/dev/null; }  # outside a completion (a test) it does nothing
# --set's value: NAME. (an entry of the job file, or job), then NAME.KEY= (its kind's keys), then
# an enum or boolean key's words.
_kiln_set() {
  local cur=$1 name=${1%%.*}
  if [[ $cur == *.*=* ]]; then  # one word: zsh, or a bash whose COMP_WORDBREAKS lacks =
    local key=${cur#*.}
    key=${key%%=*}
    COMPREPLY=($(compgen -P "$name.$key=" -W "$(_kiln_key_words "$(_kiln_kind_of "$name")" "$key")" -- "${cur#*=}"))
  elif [[ $cur == *.* ]]; then
    COMPREPLY=($(compgen -P "$name." -S = -W "$(_kiln_kind_keys "$(_kiln_kind_of "$name")")" -- "${cur#*.}"))
    _kiln_nospace
  else
    COMPREPLY=($(compgen -S . -W "$(_kiln_entries) job" -- "$cur"))
    _kiln_nospace
  fi
}
# The words of key $1 (NAME.KEY) after bash split --set's NAME.KEY=VALUE at its =.
_kiln_set_value() {
  COMPREPLY=($(compgen -W "$(_kiln_key_words "$(_kiln_kind_of "${1%%.*}")" "${1#*.}")" -- "$2"))
}
)sh";

std::string bash_case(const std::vector<std::string>& names) { return joined(names, "|"); }

// One command's block of _kiln's `case` (a command's, or one of kiln cache's subcommands'),
// indented by `indent`.
std::string bash_command(const Completion& c, const std::string& indent) {
  std::string s = concat(indent, "case $prev in\n");
  for (const auto& [option, words] : c.words)
    s += concat(indent, "  ", option, ") COMPREPLY=($(compgen -W \"", joined(words), "\" -- \"$cur\")); return ;;\n");
  if (!c.files.empty())
    s += concat(indent, "  ", bash_case(c.files), ") COMPREPLY=($(compgen -f -- \"$cur\")); return ;;\n");
  if (!c.folders.empty())
    s += concat(indent, "  ", bash_case(c.folders), ") COMPREPLY=($(compgen -d -- \"$cur\")); return ;;\n");
  if (c.job) s += concat(indent, "  --set) _kiln_set \"$cur\"; return ;;\n");
  std::vector<std::string> values;
  for (const auto& v : c.values)
    if (!(c.job && v == "--set")) values.push_back(v);
  if (!values.empty()) s += concat(indent, "  ", bash_case(values), ") return ;;  # a value of its own\n");
  s += concat(indent, "esac\n", indent, "if [[ $cur == -* ]]; then\n", indent, "  COMPREPLY=($(compgen -W \"",
              joined(c.options), "\" -- \"$cur\"))\n", indent, "else\n");
  if (c.job)
    s += concat(indent,
                "  COMPREPLY=($(compgen -W \"$(_kiln_entries)\" -- \"$cur\") $(compgen -f -X '!*.toml' -- \"$cur\") "
                "$(compgen -d -- \"$cur\"))\n");
  else if (!c.arguments.empty())
    s += concat(indent, "  COMPREPLY=($(compgen -W \"", joined(c.arguments), "\" -- \"$cur\"))\n");
  else if (c.paths)
    s += concat(indent, "  COMPREPLY=($(compgen -f -- \"$cur\"))\n");
  else
    s += concat(indent, "  :\n");
  s += concat(indent, "fi\n");
  return s;
}

std::string bash_script(const CLI::App& app) {
  const std::vector<Completion> all = completions(app);
  std::vector<std::string> names;
  for (const auto& c : all) names.push_back(c.name);
  std::string s =
      "# bash completion for kiln, generated by `kiln completion bash` from kiln's own command line and\n"
      "# schemas: commands, options, each key's words, kiln cache's and kiln bench's words, the entries of\n"
      "# the job file on the line, and --set NAME.KEY=VALUE from that file's entries and their kinds.\n";
  s += kBashHelpers;
  s += "_kiln_kind_keys() {\n  case $1 in\n";
  for (const auto& [kind, keys] : settable_keys()) {
    std::vector<std::string> words;
    for (const auto& k : keys) words.push_back(k.name);
    s += concat("    ", kind, ") echo \"", joined(words), "\" ;;\n");
  }
  s += "  esac\n}\n_kiln_key_words() {\n  case $1.$2 in\n";
  for (const auto& [kind, keys] : settable_keys())
    for (const auto& k : keys)
      if (!key_words(k).empty()) s += concat("    ", kind, ".", k.name, ") echo \"", joined(key_words(k)), "\" ;;\n");
  s += "  esac\n}\n";
  s += concat(
      "_kiln() {\n"
      "  local cur=${COMP_WORDS[COMP_CWORD]} prev=${COMP_WORDS[COMP_CWORD-1]}\n"
      "  if [ \"$COMP_CWORD\" -eq 1 ]; then\n"
      "    COMPREPLY=($(compgen -W \"",
      joined(names),
      " --help --version\" -- \"$cur\"))\n"
      "    return\n"
      "  fi\n"
      "  # --set NAME.KEY=VALUE, which bash splits at its = (COMP_WORDBREAKS): NAME.KEY, =, VALUE.\n"
      "  if [ \"$COMP_CWORD\" -ge 4 ] && [ \"$cur\" = = ] && [ \"${COMP_WORDS[COMP_CWORD-2]}\" = --set ]; then\n"
      "    _kiln_set_value \"$prev\" \"\"\n"
      "    return\n"
      "  fi\n"
      "  if [ \"$COMP_CWORD\" -ge 5 ] && [ \"$prev\" = = ] && [ \"${COMP_WORDS[COMP_CWORD-3]}\" = --set ]; then\n"
      "    _kiln_set_value \"${COMP_WORDS[COMP_CWORD-2]}\" \"$cur\"\n"
      "    return\n"
      "  fi\n"
      "  case ${COMP_WORDS[1]} in\n");
  for (const auto& c : all) {
    s += concat("    ", c.name, ")\n");
    if (c.subcommands.empty()) {
      s += bash_command(c, "      ");
    } else {  // the subcommand given so far (options of the command may come before it)
      s += concat(
          "      local sub= w\n      for w in \"${COMP_WORDS[@]:2:$((COMP_CWORD - 2))}\"; do\n        case $w in ",
          bash_case(c.arguments), ") sub=$w ;; esac\n      done\n      case $sub in\n");
      for (const auto& sub : c.subcommands)
        s += concat("        ", sub.name, ")\n", bash_command(sub, "          "), "          ;;\n");
      s += concat("        *)\n", bash_command(c, "          "), "          ;;\n      esac\n");
    }
    s += "      ;;\n";
  }
  s += "  esac\n}\n";
  return s;
}

// zsh runs the bash script through bashcompinit, which has no compopt: `complete -o nospace`
// there, and a space added after every reply that does not continue (NAME., NAME.KEY=, folders).
std::string zsh_script(const CLI::App& app) {
  return concat("#compdef kiln\nautoload -U +X bashcompinit && bashcompinit\n", bash_script(app),
                "# bashcompinit runs the function under `emulate sh`: arrays count from 0, as in bash.\n"
                "_kiln_zsh() {\n"
                "  _kiln\n"
                "  local i=0\n"
                "  while [ \"$i\" -lt \"${#COMPREPLY[@]}\" ]; do\n"
                "    case ${COMPREPLY[i]} in\n"
                "      *. | *= | */) ;;\n"
                "      *) if [ -d \"${COMPREPLY[i]}\" ]; then COMPREPLY[i]=\"${COMPREPLY[i]}/\"; "
                "else COMPREPLY[i]=\"${COMPREPLY[i]} \"; fi ;;\n"
                "    esac\n"
                "    i=$((i + 1))\n"
                "  done\n"
                "}\n"
                "complete -o nospace -F _kiln_zsh kiln\n");
}

// ---- fish

// A fish single-quoted string: only \ and ' are special.
std::string fish_quote(const std::string& text) {
  std::string q = "'";
  for (char c : text) q += c == '\\' ? std::string("\\\\") : c == '\'' ? std::string("\\'") : std::string(1, c);
  return q + "'";
}

// An option's help, shortened to its first clause (fish shows one line per candidate).
std::string short_help(const std::string& help) {
  std::string s = help.substr(0, help.find(": "));
  s = s.substr(0, s.find("; "));
  if (s.size() > 70) s = s.substr(0, s.rfind(' ', 67)) + "...";
  return s;
}

const char* kFishHelpers = R"fish(# The words on the line so far, and the command (the word after kiln).
function __kiln_command
    set -l words (commandline -opc)
    test (count $words) -ge 2; and echo $words[2]
end
function __kiln_is
    contains -- (__kiln_command) $argv
end
function __kiln_job
    for w in (commandline -opc)[3..-1]
        string match -q -- '*.toml' $w; and test -r $w; and echo $w; and return
    end
end
function __kiln_entries
    set -l f (__kiln_job)
    test -n "$f"; and string replace -rf '^\s*\[bake\.([^].]*)\].*$' '$1' <$f
end
# The kind of entry $argv[1] of the job file on the line ("job" for the [job] table).
function __kiln_kind_of
    if test "$argv[1]" = job
        echo job
        return
    end
    set -l f (__kiln_job)
    test -n "$f"; or return
    set -l inside 0
    for line in (cat $f)
        if string match -qr '^\s*\[' -- $line
            string match -q -- "*[bake.$argv[1]]*" $line; and set inside 1; or set inside 0
        else if test $inside = 1; and string match -qr '^\s*kind\s*=' -- $line
            string replace -r '^[^=]*=\s*' '' -- $line | string replace -r '\s*(#.*)?$' '' | string trim -c '"\''
            return
        end
    end
end
# --set's value: NAME. (an entry of the job file, or job), then NAME.KEY= (its kind's keys), then
# an enum or boolean key's words.
function __kiln_set
    set -l cur (commandline -ct)
    set -l name (string split -m1 . -- $cur)[1]
    if string match -q -- '*.*=*' $cur
        set -l key (string split -m1 . -- $cur)[2]
        set key (string split -m1 = -- $key)[1]
        for w in (__kiln_key_words (__kiln_kind_of $name) $key)
            echo "$name.$key=$w"
        end
    else if string match -q -- '*.*' $cur
        for k in (__kiln_kind_keys (__kiln_kind_of $name))
            echo "$name.$k="
        end
    else
        for n in (__kiln_entries) job
            echo "$n."
        end
    end
end
)fish";

std::string fish_command(const Completion& c, const std::string& when) {
  std::string s;
  const std::string cond = fish_quote(when);
  auto in = [](const std::vector<std::string>& v, const std::string& x) {
    return std::find(v.begin(), v.end(), x) != v.end();
  };
  for (const auto& [names, help] : c.helps) {
    if (in(names, "--help")) continue;
    // Its names together (-o and --output; --no-fold is a name of its own), its help, its value.
    std::string flags;
    for (const auto& n : names)
      flags += n.rfind("--", 0) == 0 ? concat(" -l ", n.substr(2)) : concat(" -s ", n.substr(1));
    const std::string& first = names.front();
    std::string value;
    if (auto w = c.words.find(first); w != c.words.end())
      value = concat(" -x -a ", fish_quote(joined(w->second)));
    else if (in(c.files, first))
      value = " -r -F";
    else if (in(c.folders, first))
      value = " -x -a '(__fish_complete_directories)'";
    else if (c.job && first == "--set")
      value = " -x -a '(__kiln_set)'";
    else if (in(c.values, first))
      value = " -x";
    s += concat("complete -c kiln -n ", cond, flags, " -d ", fish_quote(short_help(help)), value, "\n");
  }
  if (c.job)
    s += concat("complete -c kiln -n ", cond, " -k -a '(__kiln_entries)' -d entry\n", "complete -c kiln -n ", cond,
                " -a '(__fish_complete_suffix .toml)'\n");
  else if (!c.arguments.empty())
    s += concat("complete -c kiln -n ", cond, " -a ", fish_quote(joined(c.arguments)), "\n");
  else if (c.paths)
    s += concat("complete -c kiln -n ", cond, " -F\n");
  return s;
}

std::string fish_script(const CLI::App& app) {
  const std::vector<Completion> all = completions(app);
  std::string s =
      "# fish completion for kiln, generated by `kiln completion fish` from kiln's own command line and\n"
      "# schemas: commands, options, each key's words, kiln cache's and kiln bench's words, the entries of\n"
      "# the job file on the line, and --set NAME.KEY=VALUE from that file's entries and their kinds.\n";
  s += kFishHelpers;
  s += "function __kiln_kind_keys\n    switch $argv[1]\n";
  for (const auto& [kind, keys] : settable_keys()) {
    std::vector<std::string> words;
    for (const auto& k : keys) words.push_back(k.name);
    s += concat("        case ", kind, "\n            printf '%s\\n' ", joined(words), "\n");
  }
  s += "    end\nend\nfunction __kiln_key_words\n    switch $argv[1].$argv[2]\n";
  for (const auto& [kind, keys] : settable_keys())
    for (const auto& k : keys)
      if (!key_words(k).empty())
        s += concat("        case ", kind, ".", k.name, "\n            printf '%s\\n' ", joined(key_words(k)), "\n");
  s += "    end\nend\n\ncomplete -c kiln -f\n";
  for (const auto& c : all)
    s += concat("complete -c kiln -n '__fish_use_subcommand' -a ", c.name, " -d ", fish_quote(short_help(c.summary)),
                "\n");
  for (const auto& c : all) {
    const std::string is = concat("__kiln_is ", c.name);
    if (c.subcommands.empty()) {
      s += fish_command(c, is);
      continue;
    }
    // Which of its subcommands is given so far ("": none yet); options may come before it.
    const std::string sub_is = concat("__kiln_", c.name, "_is");
    s += concat("function ", sub_is,
                "\n    set -l sub ''\n    for w in (commandline -opc)[3..-1]\n        contains -- $w ",
                joined(c.arguments), "; and set sub $w; and break\n    end\n    test \"$sub\" = \"$argv[1]\"\nend\n");
    s += fish_command(c, concat(is, "; and ", sub_is, " ''"));
    for (const auto& sub : c.subcommands) s += fish_command(sub, concat(is, "; and ", sub_is, " ", sub.name));
  }
  return s;
}

// roff: a backslash and a leading dot or quote are special; hyphens are written \- so that
// options can be searched for and copied.
std::string roff(const std::string& text) {
  std::string s;
  for (char c : text) s += c == '\\' ? std::string("\\e") : c == '-' ? std::string("\\-") : std::string(1, c);
  if (!s.empty() && (s[0] == '.' || s[0] == '\'')) s = "\\&" + s;
  return s;
}

std::string env_entry(const char* name, const char* what) { return concat(".TP\n.B ", name, "\n", what, "\n"); }

std::string man_page(CLI::App& app) {
  std::string s =
      concat(".TH KILN 1 \"\" \"kiln ", kVersion, "\" \"User Commands\"\n", ".SH NAME\n",
             "kiln \\- a texture baker: Vulkan compute kernels that write OpenEXR\n", ".SH SYNOPSIS\n",
             ".B kiln\n.I COMMAND\n[\\fIOPTIONS\\fR]\n", ".SH DESCRIPTION\n", roff(app.get_description()),
             "\n.PP\nEvery command's options follow; `kiln COMMAND \\-\\-help` prints the same.\n", ".SH COMMANDS\n");
  // Each command, then its own commands (kiln cache stats, kiln cache prune), with every option.
  std::function<void(CLI::App*, const std::string&)> section = [&](CLI::App* cmd, const std::string& parent) {
    const std::string name = concat(parent, " ", cmd->get_name());
    s += concat(".SS \"", name, "\"\n", roff(cmd->get_description()), "\n");
    for (const CLI::Option* o : cmd->get_options()) {
      if (o->get_name().empty()) continue;
      std::string names = o->get_name(false, true);
      if (!o->get_type_name().empty() && o->get_expected_max() != 0) names += " " + o->get_type_name();
      s += concat(".TP\n.B ", roff(names), "\n", roff(o->get_description()), "\n");
    }
    for (CLI::App* sub : commands(*cmd)) section(sub, name);
  };
  for (CLI::App* cmd : commands(app)) section(cmd, "kiln");
  s += concat(".SH EXIT STATUS\n", roff(app.get_footer()), "\n", ".SH ENVIRONMENT\n",
              env_entry("KILN_DEVICE", "the Vulkan device, as \\-\\-device"),
              env_entry("KILN_VALIDATION", "1: the Vulkan validation layer, as \\-\\-validation"),
              env_entry("KILN_MEMORY_BUDGET", "the device memory kiln may use, as \\-\\-memory\\-budget"),
              env_entry("KILN_CACHE",
                        "a shared cache, a folder or an http[s]:// server, used where \\-\\-cache "
                        "gives none of its kind"),
              env_entry("KILN_CACHE_MAX_SIZE", "the cache folder's size limit, as \\-\\-cache\\-max\\-size"),
              env_entry("KILN_CACHE_TIMEOUT", "the longest wait for a cache server, as \\-\\-cache\\-timeout"),
              env_entry("SSL_CERT_FILE",
                        "the certificate authorities an https:// cache server is checked against, "
                        "as \\-\\-cache\\-ca (used for https:// servers only)"),
              env_entry("XDG_CACHE_HOME", "the default cache folder is $XDG_CACHE_HOME/kiln (else ~/.cache/kiln)"),
              env_entry("KILN_MODULE_DIR",
                        "the one folder to look in for kiln\\-oiio.so, the module that reads and "
                        "writes formats other than EXR through OpenImageIO"),
              ".SH SEE ALSO\nREADME.md and docs/ in kiln's source: the job-file format, every kind's keys and the\n"
              "conventions each map follows.\n");
  return s;
}

}  // namespace

void add_shell_commands(CLI::App& app, Action& action) {
  auto shell = std::make_shared<std::string>();
  CLI::App* completion = app.add_subcommand(
      "completion",
      "print a shell completion script (commands, options, key words, kiln cache's and kiln bench's words, the job "
      "file's entries as targets and in --set NAME.KEY=VALUE): bash: `source <(kiln completion bash)`; zsh: "
      "`source <(kiln completion zsh)`; fish: `kiln completion fish | source`");
  completion->add_option("shell", *shell, joined(kShells, ", "))->required()->check(CLI::IsMember(kShells));
  completion->callback([&app, &action, shell] {
    action = [&app, shell] {
      const std::string script = *shell == "fish"  ? fish_script(app)
                                 : *shell == "zsh" ? zsh_script(app)
                                                   : bash_script(app) + "complete -F _kiln kiln\n";
      std::fputs(script.c_str(), stdout);
      return 0;
    };
  });
  CLI::App* man = app.add_subcommand("man", "print kiln's man page (roff: `kiln man > kiln.1; man ./kiln.1`)");
  man->callback([&app, &action] {
    action = [&app] {
      std::fputs(man_page(app).c_str(), stdout);
      return 0;
    };
  });
}

}  // namespace kiln::cli
