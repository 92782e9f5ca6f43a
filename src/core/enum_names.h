// The one spelling of every scene enum: what scene files and --set accept, what messages, the bench's
// rows and the viewer print. A table per enum lists {value, "name"} in the order messages list them;
// enumName / parseEnum / enumNameList work on any enum that has a table.
#pragma once

#include "core/scene.h"

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace nebel {

template <typename E>
struct EnumName {
  E value;
  std::string_view name;
};

inline constexpr EnumName<Tonemap> kTonemapNames[] = {
    {Tonemap::Aces, "aces"}, {Tonemap::Reinhard, "reinhard"}, {Tonemap::None, "none"}};
inline constexpr EnumName<VolumeMethod> kVolumeMethodNames[] = {
    {VolumeMethod::Preintegrated, "preintegrated"}, {VolumeMethod::Exact, "exact"}, {VolumeMethod::Pcp, "pcp"}};
inline constexpr EnumName<VolumeOptics> kVolumeOpticsNames[] = {
    {VolumeOptics::Emissive, "emissive"}, {VolumeOptics::Cloud, "cloud"}};
inline constexpr EnumName<CloudType> kCloudTypeNames[] = {{CloudType::Cumulus, "cumulus"},
                                                           {CloudType::Stratus, "stratus"},
                                                           {CloudType::Cirrus, "cirrus"},
                                                           {CloudType::Cumulonimbus, "cumulonimbus"}};
inline constexpr EnumName<FogMethod> kFogMethodNames[] = {{FogMethod::Pcp, "pcp"},
                                                           {FogMethod::PcpPrisms, "pcp_prisms"},
                                                           {FogMethod::PcpMultipass, "pcp_multipass"},
                                                           {FogMethod::Mip, "mip"},
                                                           {FogMethod::Preintegrated, "preintegrated"}};
inline constexpr EnumName<VolumePrimitive> kVolumePrimitiveNames[] = {
    {VolumePrimitive::Tets, "tets"}, {VolumePrimitive::Cells, "cells"}};
inline constexpr EnumName<PreintPrecision> kPreintPrecisionNames[] = {
    {PreintPrecision::Float, "float"}, {PreintPrecision::Half, "half"}};
inline constexpr EnumName<PreintLAxis> kPreintLAxisNames[] = {
    {PreintLAxis::Log1p, "log1p"}, {PreintLAxis::Linear, "linear"}};
inline constexpr EnumName<SortKey> kSortKeyNames[] = {{SortKey::Exact, "exact"}, {SortKey::Centroid, "centroid"}};

// The table of E, found by overload (the argument only selects it). A new enum: a table and a line here.
constexpr std::span<const EnumName<Tonemap>> enumTable(Tonemap) { return kTonemapNames; }
constexpr std::span<const EnumName<VolumeMethod>> enumTable(VolumeMethod) { return kVolumeMethodNames; }
constexpr std::span<const EnumName<VolumeOptics>> enumTable(VolumeOptics) { return kVolumeOpticsNames; }
constexpr std::span<const EnumName<CloudType>> enumTable(CloudType) { return kCloudTypeNames; }
constexpr std::span<const EnumName<FogMethod>> enumTable(FogMethod) { return kFogMethodNames; }
constexpr std::span<const EnumName<VolumePrimitive>> enumTable(VolumePrimitive) { return kVolumePrimitiveNames; }
constexpr std::span<const EnumName<PreintPrecision>> enumTable(PreintPrecision) { return kPreintPrecisionNames; }
constexpr std::span<const EnumName<PreintLAxis>> enumTable(PreintLAxis) { return kPreintLAxisNames; }
constexpr std::span<const EnumName<SortKey>> enumTable(SortKey) { return kSortKeyNames; }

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
