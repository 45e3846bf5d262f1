#pragma once
// A choice-type value (a scenario key such as tracking.mode): one of a fixed list of
// names, the type's template arguments. The scenario schema takes its list of allowed
// values from the type (io/scenario.cpp), so the names live once. A comparison with a
// string literal is checked when it compiles: `s.tracking.mode == "map"` compiles only if
// "map" is one of the choices, so a typo is a compile error, never a silently false test.
#include <algorithm>
#include <array>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

#include "sextant/core/error.hpp"

namespace sextant {

/// A string literal as a template argument.
template <std::size_t N>
struct ChoiceName {
  char s[N];
  constexpr ChoiceName(const char (&a)[N]) { std::copy_n(a, N, s); }
  constexpr std::string_view view() const { return {s, N - 1}; }
};

/// What every Choice has: its names and the current one. (Standard layout, no virtuals:
/// the address of a Choice is that of its ChoiceBase.)
class ChoiceBase {
 public:
  const std::string& str() const { return value_; }
  operator const std::string&() const { return value_; }
  std::size_t index() const { return index_; }
  std::span<const std::string_view> names() const { return names_; }
  /// Sets the value by name; InputError when it is not one of the names (the schema
  /// validates a scenario's text before it gets here; this catches code).
  void set(std::string_view name) {
    const auto it = std::find(names_.begin(), names_.end(), name);
    if (it == names_.end()) {
      std::string why = "'";
      why += name;
      why += "' is not one of the choices (";
      for (std::size_t k = 0; k < names_.size(); ++k) {
        if (k) why += ' ';
        why += names_[k];
      }
      why += ')';
      throw InputError(why);
    }
    index_ = static_cast<std::size_t>(it - names_.begin());
    value_ = std::string(name);
  }

 protected:
  explicit ChoiceBase(std::span<const std::string_view> names) : names_(names), value_(names.front()) {}
  ChoiceBase(const ChoiceBase&) = default;
  ChoiceBase& operator=(const ChoiceBase&) = default;

 private:
  std::span<const std::string_view> names_;
  std::size_t index_ = 0;
  std::string value_;
};

template <ChoiceName... Names>
class Choice : public ChoiceBase {
 public:
  static constexpr std::array<std::string_view, sizeof...(Names)> kNames{Names.view()...};
  /// A literal that names one of the choices: checked at compile time.
  struct Literal {
    std::size_t index;
    template <std::size_t N>
    consteval Literal(const char (&s)[N]) : index(find(std::string_view(s, N - 1))) {}
    static consteval std::size_t find(std::string_view s) {
      for (std::size_t i = 0; i < kNames.size(); ++i)
        if (kNames[i] == s) return i;
      throw "this name is not one of the choices of the key compared with it";
    }
  };
  Choice() : ChoiceBase(std::span<const std::string_view>(kNames)) {}
  Choice(const Choice&) = default;
  Choice& operator=(const Choice&) = default;
  /// Assignment of a literal, checked at compile time (a name known only at run time:
  /// set()).
  Choice& operator=(Literal l) {
    set(kNames[l.index]);
    return *this;
  }
  friend bool operator==(const Choice& c, Literal l) { return c.index() == l.index; }
};
}  // namespace sextant
