// A row of an enum's name table: core/scene.h writes one table beside each enum, with an overload
// `constexpr auto enumTable(E) { return std::span(kENames); }` that core/enum_names.h finds.
#pragma once

#include <string_view>

namespace nebel {

template <typename E>
struct EnumName {
  E value;
  std::string_view name;
};

}  // namespace nebel
