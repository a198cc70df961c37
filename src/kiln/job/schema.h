#pragma once
// The schema of job entries: every key of every kind, with its type, default, range and help.
// Job files, `--set`, and the one-shot commands' flags all parse through these definitions, so a
// key is defined, defaulted and range-checked in exactly one place.
#include <toml++/toml.h>

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/job/outputs.h"

namespace kiln::job {

enum class ValueType {
  Int,     // integer in [min, max]
  Number,  // finite real in [min, max], held in double precision
  Bool,
  Enum,  // one of `choices`
  String,
  Size,         // N or [W, H], integers in [min, max]; always held as two numbers
  Vector,       // 1..max_len reals in [min, max]; shorter lists are padded with `pad`
  WordOrInt,    // the word choices[0] (e.g. "reference", "auto") or an integer in [min, max]
  Input,        // the name of another entry, a file path relative to the job file, or one of `choices`
  Words,        // 1..max_len of `choices` (e.g. one wrap mode per axis); shorter lists repeat the last
  Names,        // 1..max_len free names (an image's channels), in the order given
  NameOrIndex,  // a name (text) or an integer index in [min, max] (numbers): a part of a file
};

struct Value {
  ValueType type = ValueType::String;
  std::vector<double> numbers;     // Int, Number, Bool (0/1), Size, Vector, WordOrInt and NameOrIndex (when numeric)
  std::string text;                // Enum, String, Input, WordOrInt and NameOrIndex (when a word)
  std::vector<std::string> words;  // Words, Names
  bool word = false;               // Input: one of the key's reserved words (choices), not a file or entry

  // The value as TOML, for recipes: integers plainly, reals at round-trip precision.
  std::string canonical() const;
};

// Vector keys: what fills the components a value leaves out.
inline constexpr double kRepeatLast = std::numeric_limits<double>::quiet_NaN();  // the last one given
inline constexpr double kUnpadded = std::numeric_limits<double>::infinity();     // nothing: a list of 1..max_len

struct KeyDef {
  std::string name;
  ValueType type = ValueType::String;
  std::string help;          // one line, for --help, docs and error messages
  std::string default_text;  // parsed like a command-line value; "" = no default (optional key)
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  std::vector<std::string> choices;  // Enum and Words choices, WordOrInt's word, Input's reserved words
  int max_len = 1;                   // Vector, Words, Names: the most components
  double pad = 0.0;                  // Vector: missing trailing components (or kRepeatLast, kUnpadded)
  std::string units;                 // shown in help
  bool required = false;             // an entry must give it ("bake.NAME needs KEY = ...: HELP")
  // Non-empty: the key no longer does anything, and this says why. An entry that sets it still
  // loads, with this as a warning; the key is dropped, so recipes (and up-to-date checks) ignore it.
  std::string retired;

  // "integer 1..32", "one of fbm | turbulence | ridged", ... for help and errors.
  std::string allowed() const;
};

class Entry;

struct KindSchema {
  std::string kind;
  std::string summary;
  std::vector<KeyDef> keys;                               // the kind's own keys; common keys are added by kind_keys()
  std::vector<std::string> output_extensions = {".exr"};  // what `output` may end in
  // Checks that span several keys (e.g. tiling needs integer periods); throws job errors.
  std::function<void(const Entry&)> validate;
  // The parts of an entry's output, from its keys alone (so that a plan knows every file a bake
  // writes without reading an input, and no two entries write one file). Unset: one file.
  std::function<OutputSet(const Entry&)> outputs;
};

// Keys every entry has (kind, output, format, compression), then the kind's own.
std::vector<KeyDef> kind_keys(const KindSchema& schema);
// Keys of the [job] table.
const std::vector<KeyDef>& job_table_keys();

// The export keys of a kind that writes integer images: `export` (of `what`) and `export_bits`.
std::vector<KeyDef> export_keys(const std::string& what, int default_bits);

// A value read from text or TOML, or why it was refused (without its location).
struct Parsed {
  Value value;
  std::string error;  // empty when the value was accepted
  explicit operator bool() const { return error.empty(); }
};
// A command-line, --set or default value.
Parsed parse_text(const KeyDef& key, std::string_view text);
// A job file's value.
Parsed parse_toml(const KeyDef& key, const toml::node& node);

const KeyDef* find_key(const std::vector<KeyDef>& keys, std::string_view name);
// "unknown key 'octave' in bake.n (did you mean 'octaves'?)" style suggestion text, or "".
std::string suggest(std::string_view name, const std::vector<KeyDef>& keys);

}  // namespace kiln::job
