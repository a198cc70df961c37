#pragma once
// A kind's keys bound to the members of its settings struct, as CLI11 binds an option to a
// variable: each key's name is written once, where it is declared, and read() fills the struct.
// The entry's accessor is chosen by the member's type, so a key's value cannot land in a member of
// another type; a key whose ValueType the member cannot hold is refused when the schema is built,
// at start-up (every test builds every schema).
#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "kiln/core/enum_table.h"
#include "kiln/core/error.h"
#include "kiln/job/job.h"
#include "kiln/job/schema.h"

namespace kiln::job {

namespace detail {

// The value a member holds: T, or T of a std::optional<T>.
template <class T>
struct Held {
  using type = T;
};
template <class T>
struct Held<std::optional<T>> {
  using type = T;
};

template <class T>
struct IsArray : std::false_type {};
template <class T, std::size_t N>
struct IsArray<std::array<T, N>> : std::true_type {};

// Whether a member of type T can hold a key of `type`.
template <class T>
bool holds(ValueType type) {
  using V = ValueType;
  if constexpr (std::is_same_v<T, bool>)
    return type == V::Bool;
  else if constexpr (std::is_same_v<T, double>)
    return type == V::Number;
  else if constexpr (std::is_integral_v<T>)
    return type == V::Int;
  else if constexpr (std::is_same_v<T, std::string>)
    return type == V::Enum || type == V::String || type == V::Input;
  else if constexpr (std::is_same_v<T, std::vector<double>> || IsArray<T>::value)
    return type == V::Vector || type == V::Size;
  else if constexpr (std::is_same_v<T, std::vector<std::string>>)
    return type == V::Words || type == V::Names;
  else
    static_assert(!sizeof(T), "a settings member of a type no key holds");
}

template <class T>
T value_of(const Entry& e, const std::string& key) {
  if constexpr (std::is_same_v<T, bool>)
    return e.flag(key);
  else if constexpr (std::is_same_v<T, double>)
    return e.number(key);
  else if constexpr (std::is_integral_v<T>)
    return static_cast<T>(e.integer(key));
  else if constexpr (std::is_same_v<T, std::string>)
    return e.text(key);
  else if constexpr (std::is_same_v<T, std::vector<double>>)
    return e.numbers(key);
  else if constexpr (std::is_same_v<T, std::vector<std::string>>)
    return e.setting(key).value.words;
  else {  // a fixed number of reals: a Size, or a Vector the parser pads to its max_len
    T out{};
    const std::vector<double>& v = e.numbers(key);
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<typename T::value_type>(v.at(i));
    return out;
  }
}

inline void require_holds(bool ok, const KeyDef& def) {
  if (!ok) throw Error(ExitCode::DeviceFailure, "internal: key " + def.name + " is bound to a member of another type");
}

}  // namespace detail

template <class S>
class SettingsKeys {
 public:
  using Reader = std::function<void(const Entry&, S&)>;

  // A key whose value goes to `member` (std::optional<T>: an optional key, empty where not given).
  // An optional key that is not given leaves a plain member at its default.
  template <class T, class B>
  SettingsKeys& bind(T B::*member, KeyDef def) {
    static_assert(std::is_base_of_v<B, S>, "a member of the settings or of a base");
    using V = typename detail::Held<T>::type;
    detail::require_holds(detail::holds<V>(def.type), def);
    if constexpr (detail::IsArray<V>::value)  // the parser pads a Vector to max_len; a Size is two
      detail::require_holds(def.type == ValueType::Size ? V{}.size() == 2 : V{}.size() == std::size_t(def.max_len),
                            def);
    add(def, [member, key = def.name](const Entry& e, S& s) {
      if (e.has(key)) s.*member = detail::value_of<V>(e, key);
    });
    return *this;
  }

  // An Enum key whose words and values are `table`'s (its choices are the table's words).
  template <class T, class B>
  SettingsKeys& bind(T B::*member, const EnumTable<T>& table, KeyDef def) {
    static_assert(std::is_base_of_v<B, S>, "a member of the settings or of a base");
    detail::require_holds(def.type == ValueType::Enum, def);
    def.choices = table.words();
    add(def, [member, &table, key = def.name](const Entry& e, S& s) {
      if (e.has(key)) s.*member = table.value(e.text(key));
    });
    return *this;
  }

  // An optional Enum key: empty where not given.
  template <class T, class B>
  SettingsKeys& bind(std::optional<T> B::*member, const EnumTable<T>& table, KeyDef def) {
    static_assert(std::is_base_of_v<B, S>, "a member of the settings or of a base");
    detail::require_holds(def.type == ValueType::Enum && def.default_text.empty(), def);
    def.choices = table.words();
    add(def, [member, &table, key = def.name](const Entry& e, S& s) {
      if (e.has(key)) s.*member = table.value(e.text(key));
    });
    return *this;
  }

  // A Words key of one word per component (e.g. a wrap mode per axis), each a word of `table`.
  template <class T, std::size_t N, class B>
  SettingsKeys& bind(std::array<T, N> B::*member, const EnumTable<T>& table, KeyDef def) {
    static_assert(std::is_base_of_v<B, S>, "a member of the settings or of a base");
    detail::require_holds(def.type == ValueType::Words && def.max_len == int(N), def);
    def.choices = table.words();
    add(def, [member, &table, key = def.name](const Entry& e, S& s) {
      if (!e.has(key)) return;
      const std::vector<std::string>& words = e.setting(key).value.words;  // padded to N by the parser
      for (std::size_t i = 0; i < N; ++i) (s.*member)[i] = table.value(words.at(i));
    });
    return *this;
  }

  // A Size, or a Vector of two, into two members (width and height; x and y).
  template <class T, class B>
  SettingsKeys& bind(T B::*first, T B::*second, KeyDef def) {
    static_assert(std::is_base_of_v<B, S>, "members of the settings or of a base");
    detail::require_holds(
        detail::holds<std::array<T, 2>>(def.type) && (def.type == ValueType::Size || def.max_len == 2), def);
    add(def, [first, second, key = def.name](const Entry& e, S& s) {
      if (!e.has(key)) return;
      const auto v = detail::value_of<std::array<T, 2>>(e, key);
      s.*first = v[0];
      s.*second = v[1];
    });
    return *this;
  }

  // A key whose value the member holds as `convert` makes it (a seed, as the permutation it seeds).
  template <class T, class B>
  SettingsKeys& bind(T B::*member, KeyDef def, T (*convert)(const Value&)) {
    static_assert(std::is_base_of_v<B, S>, "a member of the settings or of a base");
    add(def, [member, convert, key = def.name](const Entry& e, S& s) {
      if (e.has(key)) s.*member = convert(e.setting(key).value);
    });
    return *this;
  }

  // Keys the settings do not hold (an image input and its selection, read through input_selection;
  // `output` and `export`, read by the session).
  SettingsKeys& add(const std::vector<KeyDef>& defs) {
    for (const KeyDef& d : defs) defs_.push_back(d);
    return *this;
  }
  SettingsKeys& add(const KeyDef& def) { return add(std::vector<KeyDef>{def}); }

  // A group of keys shared by kinds, bound to a base of the settings (SurfaceSize, HeightSettings).
  template <class G>
  SettingsKeys& include(const SettingsKeys<G>& group) {
    static_assert(std::is_base_of_v<G, S>, "a group binds to a base of the settings");
    defs_.insert(defs_.end(), group.defs().begin(), group.defs().end());
    for (const auto& r : group.readers()) readers_.push_back([r](const Entry& e, S& s) { r(e, static_cast<G&>(s)); });
    return *this;
  }

  // The settings of an entry whose keys the schema has checked: every key with a default sets its
  // member, so S's own member defaults show only where a key without one is left out (and where
  // code makes an S itself: tests, benchmarks); they are written to agree with the keys' defaults.
  S read(const Entry& e) const {
    S s{};
    for (const Reader& r : readers_) r(e, s);
    return s;
  }

  const std::vector<KeyDef>& defs() const { return defs_; }
  // A key's definition, to adjust for one kind (an input that kind may leave out).
  KeyDef& def(std::string_view name) {
    for (KeyDef& d : defs_)
      if (d.name == name) return d;
    throw Error(ExitCode::DeviceFailure, "internal: no key " + std::string(name) + " to adjust");
  }
  const std::vector<Reader>& readers() const { return readers_; }

 private:
  void add(const KeyDef& def, Reader r) {
    defs_.push_back(def);
    readers_.push_back(std::move(r));
  }

  std::vector<KeyDef> defs_;
  std::vector<Reader> readers_;
};

}  // namespace kiln::job
