#include "kiln/job/job.h"

#include <fstream>
#include <iterator>

#include <algorithm>
#include <map>
#include <set>

#include "kiln/core/hash.h"
#include "kiln/core/text.h"

namespace kiln::job {

namespace fs = std::filesystem;

bool Entry::has(std::string_view key) const {
  return std::any_of(settings.begin(), settings.end(), [&](const auto& s) { return s.first == key; });
}

const Setting& Entry::setting(std::string_view key) const {
  for (const auto& [k, s] : settings)
    if (k == key) return s;
  throw Error(ExitCode::BadUsage, concat("internal: bake.", name, " has no key '", key, "'"));
}

SourcePos Entry::where(std::string_view key) const {
  for (const auto& [k, s] : settings)
    if (k == key && s.pos.line) return s.pos;
  return pos;
}

namespace {

// A one-shot's key with its value, as the command line or Python writes it: "--octaves 3", "octaves=3".
std::string spelled_setting(Spelling style, std::string_view key, const std::string& value) {
  return style == Spelling::Keywords ? concat(key, "=", value) : concat("--", key, " ", value);
}

}  // namespace

std::string Entry::key_name(std::string_view key) const {
  return spelling == Spelling::Keywords ? concat(key, "=") : concat("--", key);
}

Error Entry::key_error(std::string_view key, const std::string& what) const {
  for (const auto& [k, s] : settings) {
    if (k != key) continue;
    if (s.pos.line == 0 && s.origin != "default" && s.origin != "entry")  // from a flag or --set
      return Error(ExitCode::BadUsage, pos.file.empty() ? concat(s.origin, ": ", what)
                                                        : concat(s.origin, ": bake.", name, ".", key, " ", what));
    if (s.origin == "default") {  // nobody wrote it: say which value was taken
      const std::string value = s.value.canonical();
      if (pos.file.empty())
        return Error(ExitCode::BadUsage, concat(spelled_setting(spelling, key, value), " (the default): ", what));
      return job_error(where(key), concat("bake.", name, ".", key, " = ", value, " (the default) ", what));
    }
  }
  return job_error(where(key), concat("bake.", name, ".", key, " ", what));
}

std::string Entry::spelled(std::string_view key) const {
  const Setting& s = setting(key);
  if (s.pos.line == 0 && s.origin != "default" && s.origin != "entry") return s.origin;
  return concat("bake.", name, ".", key, " = ", s.value.canonical());
}

std::string Entry::keys_text() const {
  std::string s = concat("[bake.", name, "]\n");
  for (const auto& [k, set] : settings) s += concat(k, " = ", set.value.canonical(), "\n");
  return s;
}

std::string Entry::keys_hash() const { return hash_hex(keys_text()); }

const Entry* Job::find(std::string_view name) const {
  for (const auto& e : entries)
    if (e.name == name) return &e;
  return nullptr;
}

fs::path Job::output_path(const Entry& e, std::string_view key) const {
  if (!e.has(key)) return {};
  fs::path p(e.text(key));
  return p.is_absolute() ? p : (output_dir / p).lexically_normal();
}

fs::path Job::input_path(const Entry& e, std::string_view key) const {
  fs::path p(e.text(key));
  return p.is_absolute() ? p : (input_dir / p).lexically_normal();
}

std::vector<fs::path> Job::input_files(const Entry& e, std::string_view key) const {
  const std::string path = input_path(e, key).string();
  if (!holds(path, kFacePlaceholder)) return {path};
  std::vector<fs::path> files;
  for (const char* face : kFaceNames) files.emplace_back(substitute(path, {{{kFacePlaceholder, face}}}));
  return files;
}

const io::Image* Job::held_image(const Entry& e, std::string_view key) const {
  const auto it = held_images.find(e.text(key));
  return it == held_images.end() ? nullptr : it->second.get();
}

std::vector<std::pair<std::string, std::vector<fs::path>>> Job::file_inputs(const Entry& e) const {
  std::vector<std::pair<std::string, std::vector<fs::path>>> out;
  for (const auto& [key, setting] : e.settings)
    if (setting.value.type == ValueType::Input && !setting.value.word && !find(setting.value.text) &&
        !held_images.count(setting.value.text))
      out.emplace_back(key, input_files(e, key));
  return out;
}

Override parse_override(const std::string& spelled, Spelling style) {
  const bool keywords = style == Spelling::Keywords;
  auto eq = spelled.find('=');
  auto dot = spelled.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 || dot + 1 == eq)
    throw Error(ExitCode::BadUsage,
                concat(keywords ? concat("set=\"", spelled, "\"") : "--set " + spelled, ": expected NAME.KEY=VALUE"));
  const std::string name = spelled.substr(0, eq), value = spelled.substr(eq + 1);
  return {spelled.substr(0, dot), spelled.substr(dot + 1, eq - dot - 1), value,
          keywords ? concat("set[\"", name, "\"]=", value) : "--set " + spelled};
}

namespace {

// A setting from the command line or a default: no position in a file.
Setting unplaced(Value value, std::string origin) {
  Setting s;
  s.value = std::move(value);
  s.origin = std::move(origin);
  return s;
}

SourcePos pos_of(const fs::path& file, const toml::source_region& r) {
  return {file.string(), static_cast<int>(r.begin.line), static_cast<int>(r.begin.column)};
}

bool valid_name(const std::string& n) {
  return !n.empty() && std::all_of(n.begin(), n.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

std::string kind_names(const std::vector<KindSchema>& kinds) {
  std::string s;
  for (const auto& k : kinds) s += (s.empty() ? "" : ", ") + k.kind;
  return s;
}

const KindSchema* find_kind(const std::vector<KindSchema>& kinds, const std::string& name) {
  for (const auto& k : kinds)
    if (k.kind == name) return &k;
  return nullptr;
}

// A table's key-value pairs in the order the file wrote them.
struct Item {
  const toml::key* key;
  const toml::node* node;
};

std::vector<Item> in_file_order(const toml::table& t) {
  std::vector<Item> items;
  for (auto&& [k, v] : t) items.push_back({&k, &v});
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    const auto &pa = a.key->source().begin, &pb = b.key->source().begin;
    return pa.line != pb.line ? pa.line < pb.line : pa.column < pb.column;
  });
  return items;
}

void set(Entry& e, const std::string& key, Setting s) {
  for (auto& [k, old] : e.settings)
    if (k == key) {
      old = std::move(s);
      return;
    }
  e.settings.emplace_back(key, std::move(s));
}

// A placeholder in `output` or `export` that none of the entry's parts fills would be written
// into a file's name as it is (n_{frame}.exr): refused at the key, after the kind's own checks,
// which say more where they know more.
void require_filled_placeholders(const Entry& e, const OutputSet& parts) {
  std::string fills;  // the placeholders the parts do fill, for the message
  for (std::string_view p : kPlaceholders)
    for (const auto& part : parts)
      if (std::any_of(part.values.begin(), part.values.end(), [&](const auto& v) { return v.first == p; })) {
        fills += concat(fills.empty() ? "" : ", ", p);
        break;
      }
  for (const char* key : {"output", "export"}) {
    if (!e.has(key)) continue;
    for (std::string_view p : kPlaceholders)
      if (holds(e.text(key), p) && fills.find(p) == std::string::npos)
        throw e.key_error(
            key, concat("holds ", p, ", which this ", e.kind, " entry does not fill (",
                        fills.empty() ? std::string("it writes one file") : concat("its files are named by ", fills),
                        "): it would be part of the file's name"));
  }
}

// Fills defaults, puts settings into schema order, checks the output path, runs the kind's checks.
void finish_entry(Entry& e, const KindSchema& schema, const std::map<std::string, Setting>& job_defaults,
                  const Job& job) {
  const auto keys = kind_keys(schema);
  std::vector<std::pair<std::string, Setting>> ordered;
  for (const auto& k : keys) {
    auto it = std::find_if(e.settings.begin(), e.settings.end(), [&](const auto& s) { return s.first == k.name; });
    if (it != e.settings.end()) {
      ordered.push_back(std::move(*it));
    } else if (auto jd = job_defaults.find(k.name); jd != job_defaults.end()) {
      ordered.emplace_back(k.name, jd->second);
    } else if (!k.default_text.empty()) {
      Parsed parsed = parse_text(k, k.default_text);
      if (!parsed) throw Error(ExitCode::BadUsage, concat("internal: default of ", k.name, " ", parsed.error));
      ordered.emplace_back(k.name, unplaced(std::move(parsed.value), "default"));
    }
  }
  e.settings = std::move(ordered);
  for (const auto& k : keys) {
    if (k.retired.empty() || !e.has(k.name)) continue;
    const Setting& s = e.setting(k.name);
    e.warnings.push_back(s.pos.line != 0 ? concat(s.pos.file, ":", s.pos.line, ":", s.pos.column, ": bake.", e.name,
                                                  ".", k.name, " ", k.retired)
                                         : concat(s.origin, ": ", k.retired));
    e.settings.erase(
        std::find_if(e.settings.begin(), e.settings.end(), [&](const auto& x) { return x.first == k.name; }));
  }

  // Output paths: the EXR, and an integer export where the kind has one.
  for (const auto& [key, extensions] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"output", schema.output_extensions}, {"export", {".png", ".tif", ".tiff"}}}) {
    if (!e.has(key)) continue;
    fs::path out(e.text(key));
    if (std::find(extensions.begin(), extensions.end(), ascii_lower(out.extension().string())) == extensions.end()) {
      std::string list;
      for (const auto& x : extensions) list += (list.empty() ? "" : " or ") + x;
      throw e.key_error(key, concat("must name a ", list, " file (got '", out.string(), "')"));
    }
    if (!job.allow_outside) {
      fs::path norm = out.lexically_normal();
      bool escapes = out.is_absolute() || (!norm.empty() && *norm.begin() == "..");
      if (escapes)
        throw e.key_error(key, concat("'", out.string(), "' leaves the output folder; pass ",
                                      job.spelling == Spelling::Keywords ? "allow_outside=True" : "--allow-outside",
                                      " to permit it"));
    }
  }
  for (const auto& k : keys) {
    if (k.type != ValueType::Input || !e.has(k.name) || e.setting(k.name).value.word) continue;
    const std::string& name = e.text(k.name);
    if (job.find(name)) {
      e.inputs.push_back(name);
      continue;
    }
    // No entry by that name: a file, then. A name without an extension that is no file either
    // is most likely a misspelt entry: say so at the key (a missing image is exit 2 when read).
    std::error_code ec;
    if (!job.file.empty() && fs::path(name).extension().empty() && !holds(name, kFacePlaceholder) &&
        !fs::exists(job.input_dir / name, ec)) {
      std::vector<std::string> names;
      for (const auto& other : job.entries) names.push_back(other.name);
      const std::string near = nearest(name, names);
      throw e.key_error(k.name, concat("\"", name, "\" names no entry of this job and no file",
                                       near.empty() ? "" : concat(" (did you mean the entry '", near, "'?)")));
    }
  }
  for (const auto& k : keys) {
    if (!k.required || e.has(k.name)) continue;
    if (e.pos.file.empty() && e.spelling == Spelling::Keywords)  // a Python call: input is its first argument
      throw Error(ExitCode::BadUsage,
                  concat(e.kind, "() needs ", k.name == "input" ? "an input (its first argument)" : e.key_name(k.name),
                         ": ", k.help));
    if (e.pos.file.empty())  // a one-shot command: its INPUT is the first argument
      throw Error(ExitCode::BadUsage, concat("kiln ", e.kind, " needs ",
                                             k.name == "input" ? "an INPUT" : e.key_name(k.name), ": ", k.help));
    throw job_error(e.pos, concat("bake.", e.name, " needs ", k.name, " = \"...\": ", k.help));
  }
  if (schema.validate) schema.validate(e);
  require_filled_placeholders(e, schema.outputs ? schema.outputs(e) : OutputSet{OutputPart{}});
}

// No two entries write one file, whatever the spelling: each entry's files with their
// placeholders filled ({face}, {frame}, {mip}), compared as the paths they resolve to.
void check_unique_outputs(const Job& job, const std::vector<const KindSchema*>& schemas, ErrorList& errors) {
  struct Writer {
    const Entry* entry;
    std::string key;
  };
  std::map<fs::path, Writer> seen;
  std::map<fs::path, fs::path> folders;  // each folder as it resolves (through links), found once
  auto resolved = [&](const fs::path& f) {
    auto it = folders.find(f.parent_path());
    if (it == folders.end()) {
      std::error_code ec;
      fs::path dir = fs::weakly_canonical(f.parent_path(), ec);
      it = folders.emplace(f.parent_path(), ec ? f.parent_path().lexically_normal() : dir).first;
    }
    return it->second / f.filename();
  };
  for (std::size_t i = 0; i < job.entries.size(); ++i) {
    if (!schemas[i]) continue;  // its keys are in error: its files are not known
    const Entry& e = job.entries[i];
    const OutputSet parts = schemas[i]->outputs ? schemas[i]->outputs(e) : OutputSet{OutputPart{}};
    bool clashed = false;  // one error per entry (its six faces all clash alike)
    const EntryFiles files = entry_files(job, e, parts);
    for (const char* key : {"output", "export"})
      for (const auto& f : std::string_view(key) == "output" ? files.outputs : files.exports) {
        auto [it, fresh] = seen.emplace(resolved(f), Writer{&e, key});
        if (fresh || it->second.entry == &e || clashed) continue;
        const Writer& first = it->second;
        clashed = true;
        errors.attempt([&] {
          throw e.key_error(
              key, concat("writes ", f.filename().string(), ", which bake.", first.entry->name, " writes too (its ",
                          first.key, " = \"", first.entry->text(first.key), "\"): give one of them another name"));
        });
      }
  }
}

}  // namespace

Job parse_job_file(const fs::path& file, const std::vector<KindSchema>& kinds, const ParseOptions& options) {
  std::error_code ec;
  if (fs::is_directory(file, ec))
    throw Error(ExitCode::IoError, concat("cannot read job file ", file.string(), ": it is a folder, not a TOML file"));
  if (!fs::is_regular_file(file, ec))
    throw Error(ExitCode::IoError, concat("cannot read job file ", file.string(), ": no such file"));
  std::ifstream in(file, std::ios::binary);
  const std::string text{std::istreambuf_iterator<char>(in), {}};
  if (!in && !in.eof()) throw Error(ExitCode::IoError, concat("cannot read job file ", file.string()));
  return parse_job_text(text, file, kinds, options);
}

Job parse_job_text(std::string_view text, const fs::path& file, const std::vector<KindSchema>& kinds,
                   const ParseOptions& options) {
  toml::table root;
  try {
    root = toml::parse(text, file.string());
  } catch (const toml::parse_error& err) {
    // toml++ says "Error while parsing string: ...": the prefix already says error.
    std::string what(err.description());
    if (what.rfind("Error while ", 0) == 0) what = what.substr(6);
    throw job_error(pos_of(file, err.source()), concat("TOML syntax: ", what));
  }
  Job job;
  job.file = file;
  job.allow_outside = options.allow_outside;
  job.spelling = options.spelling;
  const fs::path base = fs::absolute(file).parent_path();

  // Every error of the file, in its order: the parse goes on past each one it can.
  ErrorList errors;
  auto finish = [&errors] {
    errors.sort_by_position();
    errors.throw_if_any();
  };
  static const std::vector<KeyDef> top_keys = {{"job", ValueType::String, ""}, {"bake", ValueType::String, ""}};
  for (auto&& [k, v] : root)
    if (!find_key(top_keys, k.str()))
      errors.attempt([&, &k = k] {
        throw job_error(pos_of(file, k.source()), concat("unknown table '", k.str(), "'", suggest(k.str(), top_keys)));
      });

  // [job] defaults.
  std::map<std::string, Setting> job_defaults;
  fs::path output_dir = ".";
  if (auto* jt = root.get("job")) {
    auto* t = jt->as_table();
    if (!t) throw job_error(pos_of(file, jt->source()), "job must be a table");
    for (const Item& item : in_file_order(*t))
      errors.attempt([&] {
        const toml::key& k = *item.key;
        const toml::node& v = *item.node;
        const KeyDef* def = find_key(job_table_keys(), k.str());
        if (!def)
          throw job_error(pos_of(file, k.source()),
                          concat("unknown key 'job.", k.str(), "'", suggest(k.str(), job_table_keys())));
        Parsed parsed = parse_toml(*def, v);
        const Setting s{std::move(parsed.value), pos_of(file, v.source()), "[job]"};
        if (!parsed) throw job_error(s.pos, concat("job.", k.str(), " ", parsed.error));
        if (def->name == "output_dir")
          output_dir = s.value.text;
        else
          job_defaults[std::string(k.str())] = s;
      });
  }
  job.output_dir = options.output_dir ? fs::absolute(*options.output_dir) : (base / output_dir);
  job.input_dir = base;
  job.output_dir = job.output_dir.lexically_normal();

  auto* bake = root.get("bake");
  if (!bake) errors.attempt([&] { throw job_error({file.string(), 1, 1}, "the job has no [bake.NAME] entries"); });
  auto* bt = bake ? bake->as_table() : nullptr;
  if (bake && !bt)
    errors.attempt([&] { throw job_error(pos_of(file, bake->source()), "bake must be a table of entries"); });
  if (!bt) finish();  // no entries to read

  // Read every entry's own keys first, so that inputs can name entries defined later. toml++
  // keeps keys sorted; kiln works in file order, and goes on past an entry's error to report the
  // errors of every entry (an entry with an error is kept by name, so that others may use it).
  std::vector<const KindSchema*> schemas;  // null for an entry whose keys could not be read
  for (const Item& item : in_file_order(*bt)) {
    const toml::key& name = *item.key;
    const toml::node& node = *item.node;
    Entry e;
    e.name = std::string(name.str());
    e.pos = pos_of(file, node.source());
    const KindSchema* schema = nullptr;
    const bool read = errors.attempt([&] {
      if (!valid_name(e.name))
        throw job_error(pos_of(file, name.source()),
                        concat("entry name '", e.name, "' may use only letters, digits, '_' and '-'"));
      auto* t = node.as_table();
      if (!t) throw job_error(e.pos, concat("bake.", e.name, " must be a table"));
      auto* kind_node = t->get("kind");
      if (!kind_node || !kind_node->is_string())
        throw job_error(e.pos, concat("bake.", e.name, " needs kind = \"...\" (one of ", kind_names(kinds), ")"));
      e.kind = kind_node->as_string()->get();
      schema = find_kind(kinds, e.kind);
      if (!schema) {
        std::vector<std::string> names;
        for (const auto& k : kinds) names.push_back(k.kind);
        std::string near = nearest(e.kind, names);
        throw job_error(pos_of(file, kind_node->source()),
                        concat("bake.", e.name, ".kind '", e.kind, "' is not a kind of kiln (kinds: ",
                               kind_names(kinds), ")", near.empty() ? "" : concat("; did you mean '", near, "'?")));
      }
      const auto keys = kind_keys(*schema);
      for (const Item& key_item : in_file_order(*t)) {
        const toml::key& k = *key_item.key;
        const toml::node& v = *key_item.node;
        const KeyDef* def = find_key(keys, k.str());
        if (!def)
          throw job_error(pos_of(file, k.source()), concat("unknown key '", k.str(), "' in bake.", e.name, " (kind ",
                                                           e.kind, ")", suggest(k.str(), keys)));
        Parsed parsed = parse_toml(*def, v);
        Setting s{std::move(parsed.value), pos_of(file, v.source()), "entry"};
        if (!parsed) throw job_error(s.pos, concat("bake.", e.name, ".", k.str(), " ", parsed.error));
        set(e, def->name, std::move(s));
      }
    });
    job.entries.push_back(std::move(e));
    schemas.push_back(read ? schema : nullptr);
  }

  for (const auto& o : options.overrides) {
    auto it = std::find_if(job.entries.begin(), job.entries.end(), [&](const Entry& e) { return e.name == o.entry; });
    if (it == job.entries.end() && o.entry == "job") {  // the [job] table's defaults (no entry is named job)
      const KeyDef* def = find_key(job_table_keys(), o.key);
      if (!def)
        throw Error(ExitCode::BadUsage,
                    concat(o.spelled, ": the [job] table has no key '", o.key, "'", suggest(o.key, job_table_keys())));
      if (def->name == "output_dir")
        throw Error(ExitCode::BadUsage,
                    concat(o.spelled, ": use ", options.spelling == Spelling::Keywords ? "output_dir=DIR" : "-o DIR",
                           " to bake into another folder"));
      Parsed parsed = parse_text(*def, o.value);
      if (!parsed) throw Error(ExitCode::BadUsage, concat(o.spelled, ": ", parsed.error));
      job_defaults[def->name] = unplaced(std::move(parsed.value), o.spelled);
      job_defaults[def->name].overridden = true;
      continue;
    }
    if (it == job.entries.end()) {
      std::vector<std::string> names;
      for (const auto& e : job.entries) names.push_back(e.name);
      std::string near = nearest(o.entry, names);
      throw Error(ExitCode::BadUsage, concat(o.spelled, ": the job has no entry '", o.entry, "'",
                                             near.empty() ? "" : concat(" (did you mean '", near, "'?)")));
    }
    if (!schemas[it - job.entries.begin()]) continue;  // its entry's error is said already
    const auto keys = kind_keys(*schemas[it - job.entries.begin()]);
    const KeyDef* def = find_key(keys, o.key);
    if (def && def->name == "kind")
      throw Error(ExitCode::BadUsage, concat(o.spelled, ": an entry's kind is fixed by its job file (bake.", o.entry,
                                             " is a ", it->kind, " entry; its keys follow from it)"));
    if (!def)
      throw Error(ExitCode::BadUsage, concat(o.spelled, ": bake.", o.entry, " (kind ", it->kind, ") has no key '",
                                             o.key, "'", suggest(o.key, keys)));
    Parsed parsed = parse_text(*def, o.value);
    if (!parsed) throw Error(ExitCode::BadUsage, concat(o.spelled, ": ", parsed.error));
    Setting setting = unplaced(std::move(parsed.value), o.spelled);
    setting.overridden = true;
    set(*it, def->name, std::move(setting));
  }

  for (std::size_t i = 0; i < job.entries.size(); ++i)
    if (schemas[i] && !errors.attempt([&] { finish_entry(job.entries[i], *schemas[i], job_defaults, job); }))
      schemas[i] = nullptr;
  // Two entries that write one file: every such pair (the entries with errors left aside).
  check_unique_outputs(job, schemas, errors);
  if (!options.keep_going) finish();
  errors.sort_by_position();
  job.errors = errors.all();
  // The entries with errors go, and those that use them (whose errors a fixed input may change).
  for (bool dropped = !job.errors.empty(); dropped;) {
    dropped = false;
    for (std::size_t i = 0; i < job.entries.size(); ++i) {
      const bool broken = !schemas[i] || std::any_of(job.entries[i].inputs.begin(), job.entries[i].inputs.end(),
                                                     [&](const std::string& in) { return !job.find(in); });
      if (!broken) continue;
      job.entries.erase(job.entries.begin() + long(i));
      schemas.erase(schemas.begin() + long(i));
      dropped = true;
      break;
    }
  }
  return job;
}

Job make_oneshot_job(const KindSchema& schema, const std::vector<std::pair<std::string, std::string>>& flags,
                     const fs::path& output, Spelling style, const HeldImages& held) {
  Job job;
  job.allow_outside = true;
  job.output_dir = fs::current_path();
  job.input_dir = fs::current_path();
  job.held_images = held;
  job.spelling = style;
  Entry e;
  e.name = schema.kind;
  e.kind = schema.kind;
  e.spelling = style;
  const auto keys = kind_keys(schema);
  auto add = [&](const std::string& key, const std::string& text, const std::string& spelled) {
    const KeyDef* def = find_key(keys, key);
    if (!def)
      throw Error(ExitCode::BadUsage, concat(spelled, ": unknown ", style == Spelling::Keywords ? "keyword" : "option",
                                             suggest(key, keys)));
    Parsed parsed = parse_text(*def, text);
    if (!parsed) throw Error(ExitCode::BadUsage, concat(spelled, ": ", parsed.error));
    set(e, key, unplaced(std::move(parsed.value), spelled));
  };
  add("kind", schema.kind, "kind");
  for (const auto& [key, text] : flags) add(key, text, spelled_setting(style, key, text));
  if (!output.empty()) add("output", output.string(), concat("-o ", output.string()));
  job.entries.push_back(std::move(e));
  Entry& entry = job.entries.back();
  finish_entry(entry, schema, {}, job);
  // Its input files, named by the key as its caller spelled it (a job file's are checked when it
  // is planned, at their keys in the file).
  for (const auto& [key, files] : job.file_inputs(entry)) {
    std::error_code ec;
    for (const auto& path : files)
      if (!fs::is_regular_file(path, ec))
        throw Error(ExitCode::IoError,
                    concat(entry.key_name(key), ": ",
                           fs::is_directory(path, ec) ? concat(path.string(), " is a folder, not an image file")
                                                      : concat("no such file ", path.string())));
  }
  return job;
}

}  // namespace kiln::job
