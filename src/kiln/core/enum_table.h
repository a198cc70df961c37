#pragma once
// One table per enum: its words (for job files, flags, --help and messages) beside its values.
// The schema's choices, the parser and the recipe all read the same table; where the values are
// shader constants, they come from the kernel family's compute/*_shared.h.
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kiln/core/error.h"

namespace kiln {

template <typename T>
class EnumTable {
 public:
  struct Row {
    std::string_view word;
    T value;
  };
  EnumTable(std::initializer_list<Row> rows) : rows_(rows) {}

  // The words in table order: a key's choices.
  std::vector<std::string> words() const {
    std::vector<std::string> out;
    for (const Row& r : rows_) out.emplace_back(r.word);
    return out;
  }
  // The value of a word the schema has already checked; an unknown word is a bug in kiln.
  T value(std::string_view word) const {
    for (const Row& r : rows_)
      if (r.word == word) return r.value;
    throw Error(ExitCode::DeviceFailure, "internal: '" + std::string(word) + "' is in no enum table");
  }
  std::string_view word(T value) const {
    for (const Row& r : rows_)
      if (r.value == value) return r.word;
    throw Error(ExitCode::DeviceFailure, "internal: a value is in no enum table");
  }

 private:
  std::vector<Row> rows_;
};

}  // namespace kiln
