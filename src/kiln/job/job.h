#pragma once
// A job: entries to bake, each with every key of its kind resolved (defaults, [job] table, the
// entry's own keys, then --set overrides), remembering where each value came from.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/io/image.h"
#include "kiln/job/outputs.h"
#include "kiln/job/schema.h"

namespace kiln::job {

struct Setting {
  Value value;
  SourcePos pos;            // where it was written (line 0 for defaults)
  std::string origin;       // "default", "[job]", "entry", or the override, flag or keyword that set it
  bool overridden = false;  // set by an override (--set, Python's set=) over the job file
};

// How messages spell a one-shot's keys: as the CLI's flags (--octaves 3) or Python's keyword
// arguments (octaves=3).
enum class Spelling { Flags, Keywords };

class Entry {
 public:
  std::string name;
  std::string kind;
  Spelling spelling = Spelling::Flags;                    // a one-shot's: how its keys are named
  SourcePos pos;                                          // the [bake.NAME] header
  std::vector<std::pair<std::string, Setting>> settings;  // in schema order; absent optional keys omitted
  std::vector<std::string> inputs;                        // names of entries this one uses
  std::vector<std::string> warnings;                      // for the log: retired keys it set, with where

  bool has(std::string_view key) const;
  // Whether someone set the key (the file, [job], a flag or --set), not its default.
  bool given(std::string_view key) const { return has(key) && setting(key).origin != "default"; }
  // Whether a bake writes files for it: an output EXR, or an export alone (a PNG preview).
  bool writes_files() const { return has("output") || has("export"); }
  const Setting& setting(std::string_view key) const;
  SourcePos where(std::string_view key) const;  // the key's position, else the entry's
  double number(std::string_view key) const { return setting(key).value.numbers.at(0); }
  long long integer(std::string_view key) const { return static_cast<long long>(number(key)); }
  bool flag(std::string_view key) const { return number(key) != 0.0; }
  const std::string& text(std::string_view key) const { return setting(key).value.text; }
  const std::vector<double>& numbers(std::string_view key) const { return setting(key).value.numbers; }

  // Every key after defaults and overrides as canonical TOML, and its hash (the recipe an output
  // carries is plan::entry_recipe: these keys as it writes them, and what the entry reads).
  std::string keys_text() const;
  std::string keys_hash() const;

  // The key as its user wrote it: "--channel 3" from a flag or --set, else "bake.NAME.channel = 3".
  std::string spelled(std::string_view key) const;
  // A one-shot's key by name alone, as its caller spells it: "--channel" (a flag) or "channel="
  // (a Python keyword).
  std::string key_name(std::string_view key) const;

  // A job error about `key` of this entry: "file:line:col: error: bake.NAME.KEY <what>".
  Error key_error(std::string_view key, const std::string& what) const;
};

// Images handed over in memory by name (Job::held_images).
using HeldImages = std::map<std::string, std::shared_ptr<const io::Image>, std::less<>>;

struct Job {
  std::filesystem::path file;           // the job file; empty for one-shot commands
  std::filesystem::path output_dir;     // absolute
  std::filesystem::path input_dir;      // file inputs are relative to it: the job file's folder, or the cwd
  bool allow_outside = false;           // outputs may leave output_dir (one-shot commands, --allow-outside)
  Spelling spelling = Spelling::Flags;  // how messages name the caller's options: flags or Python keywords
  std::vector<Entry> entries;           // in file order
  // Images handed over in memory (the Python module's arrays), by the name an Input key gives
  // them: read instead of a file, and hashed by their pixels in recipes.
  HeldImages held_images;
  // ParseOptions::keep_going: the entries' errors, in file order; the entries they are in, and
  // the entries that use those, are left out of `entries`.
  std::vector<Error> errors;

  const Entry* find(std::string_view name) const;
  // Where `key` (output, or export) of an entry writes; "" when it has none.
  std::filesystem::path output_path(const Entry& e, std::string_view key = "output") const;
  // The file an Input key names (when it does not name an entry).
  std::filesystem::path input_path(const Entry& e, std::string_view key) const;
  // The files it names: one, or six where the path holds {face} (px nx py ny pz nz, a cube's faces).
  std::vector<std::filesystem::path> input_files(const Entry& e, std::string_view key) const;
  // The held image an Input key names, or null.
  const io::Image* held_image(const Entry& e, std::string_view key) const;
  // Every Input key of an entry that names files (not an entry, a held image or a reserved word), with them.
  std::vector<std::pair<std::string, std::vector<std::filesystem::path>>> file_inputs(const Entry& e) const;
};

struct Override {
  std::string entry, key, value;
  std::string spelled;  // as the user wrote it, for messages: "--set a.size=3"
};

struct ParseOptions {
  std::optional<std::filesystem::path> output_dir;  // -o: replaces [job].output_dir (relative to cwd)
  std::vector<Override> overrides;
  bool allow_outside = false;
  Spelling spelling = Spelling::Flags;  // the caller's: kiln bake's flags or kiln.bake()'s keywords
  // Where entries have errors, keep them in Job::errors and return the job of the other entries
  // (kiln check, which goes on to check those); else throw them (Errors where there are several).
  bool keep_going = false;
};

// "NAME.KEY=VALUE" -> Override; exit 1 on a malformed one. Spelled in messages as --set's
// ("--set NAME.KEY=VALUE") or Python's set= ("set["NAME.KEY"]=VALUE").
Override parse_override(const std::string& spelled, Spelling style = Spelling::Flags);

Job parse_job_file(const std::filesystem::path& file, const std::vector<KindSchema>& kinds,
                   const ParseOptions& options);
// The same for job text held in memory; `file` names it in messages and anchors relative paths.
Job parse_job_text(std::string_view text, const std::filesystem::path& file, const std::vector<KindSchema>& kinds,
                   const ParseOptions& options);

// A one-shot command's job: one entry named after its kind, from flag values (flag name -> text);
// without an output (empty) it is baked for the caller, in memory. `held` are the images its Input
// keys may name instead of files (Job::held_images). Its input files are checked here (exit 2,
// naming the key as `style` spells it).
Job make_oneshot_job(const KindSchema& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output, Spelling style = Spelling::Flags,
                     const HeldImages& held = {});

}  // namespace kiln::job
