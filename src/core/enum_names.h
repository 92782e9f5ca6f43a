// The one spelling of every scene enum: what scene files and --set accept, what messages, the bench's
// rows and the viewer print. Each enum's table of {value, "name"} (in the order messages list them)
// sits beside the enum in core/scene.h with its enumTable overload; enumName / parseEnum / enumNameList
// work on any enum that has one.
#pragma once

#include "core/scene.h"

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace nebel {

template <typename E>
concept NamedEnum = requires(E e) { enumTable(e); };

// The name of `value` ("preintegrated"); "?" for a value outside the table (tests/core/test_enum_names.cpp
// checks every enumerator has a row).
template <NamedEnum E>
constexpr std::string_view enumName(E value) {
  for (const EnumName<E>& row : enumTable(value))
    if (row.value == value) return row.name;
  return "?";
}

// The value named `text` (exact, case-sensitive), or nullopt.
template <NamedEnum E>
constexpr std::optional<E> parseEnum(std::string_view text) {
  for (const EnumName<E>& row : enumTable(E{}))
    if (row.name == text) return row.value;
  return std::nullopt;
}

// Every name, in table order (for option checkers such as CLI11's IsMember).
template <NamedEnum E>
std::vector<std::string> enumNames() {
  std::vector<std::string> out;
  for (const EnumName<E>& row : enumTable(E{})) out.emplace_back(row.name);
  return out;
}

// The names for a message: "\"aces\", \"reinhard\" or \"none\"".
template <NamedEnum E>
std::string enumNameList() {
  std::string out;
  std::span<const EnumName<E>> table = enumTable(E{});
  for (size_t i = 0; i < table.size(); ++i) {
    if (i > 0) out += i + 1 == table.size() ? " or " : ", ";
    out += '"';
    out += table[i].name;
    out += '"';
  }
  return out;
}

}  // namespace nebel
