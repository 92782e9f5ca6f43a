// The enum name tables (core/enum_names.h): every enumerator has exactly one name, the scene reader
// accepts every name at its key and lists them all when a value is wrong.
#include "core/enum_names.h"
#include "core/error.h"
#include "core/scene.h"

#include <gtest/gtest.h>

#include <functional>
#include <set>

using namespace nebel;

namespace {

// Each table (beside its enum in core/scene.h) names every value 0..size-1 (the enums' default
// numbering, contiguous from 0) exactly once, with distinct names that parse back.
template <NamedEnum E>
void expectOneNameEach() {
  std::span<const EnumName<E>> table = enumTable(E{});
  EXPECT_FALSE(table.empty());
  std::set<std::string_view> names;
  std::set<int> values;
  for (const EnumName<E>& row : table) {
    EXPECT_FALSE(row.name.empty());
    EXPECT_TRUE(names.insert(row.name).second) << "duplicate name " << row.name;
    EXPECT_TRUE(values.insert(int(row.value)).second) << "duplicate value " << int(row.value);
    EXPECT_EQ(parseEnum<E>(row.name), row.value) << row.name;
  }
  for (int i = 0; i < int(table.size()); ++i) EXPECT_NE(enumName(E(i)), "?") << "enumerator " << i << " has no name";
}

SceneDesc parse(const std::string& text) { return parseScene(text, "s.json", "/base"); }

std::string errorOf(const std::string& text) {
  try {
    parse(text);
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

// Every name of E in `scene` (where NAME stands for the quoted name) reads back as its value, and a
// wrong name is refused with a message naming `key` and listing every name.
template <NamedEnum E>
void expectReaderTakesEveryName(const std::string& scene, const std::string& key, std::function<E(const SceneDesc&)> get) {
  auto with = [&](const std::string& value) {
    std::string s = scene;
    s.replace(s.find("NAME"), 4, "\"" + value + "\"");
    return s;
  };
  for (const EnumName<E>& row : enumTable(E{})) EXPECT_EQ(get(parse(with(std::string(row.name)))), row.value) << row.name;
  const std::string e = errorOf(with("bogus"));
  EXPECT_NE(e.find(key + ": must be " + enumNameList<E>() + ", got \"bogus\""), std::string::npos) << e;
}

}  // namespace

TEST(EnumNames, EveryEnumeratorHasOneName) {
  expectOneNameEach<Tonemap>();
  expectOneNameEach<VolumeMethod>();
  expectOneNameEach<VolumeOptics>();
  expectOneNameEach<CloudType>();
  expectOneNameEach<FogMethod>();
  expectOneNameEach<VolumePrimitive>();
  expectOneNameEach<PreintPrecision>();
  expectOneNameEach<PreintLAxis>();
  expectOneNameEach<SortKey>();
}

TEST(EnumNames, ParseIsExactAndListsReadAsEnglish) {
  EXPECT_EQ(parseEnum<FogMethod>("pcp_prisms"), FogMethod::PcpPrisms);
  EXPECT_EQ(parseEnum<Tonemap>("ACES"), std::nullopt);  // case-sensitive, like every scene key
  EXPECT_EQ(parseEnum<Tonemap>(""), std::nullopt);
  EXPECT_EQ(parseEnum<VolumeMethod>("exact "), std::nullopt);
  EXPECT_EQ(enumName(VolumeMethod::Preintegrated), "preintegrated");
  EXPECT_EQ(enumNameList<Tonemap>(), "\"aces\", \"reinhard\" or \"none\"");
  EXPECT_EQ(enumNameList<SortKey>(), "\"exact\" or \"centroid\"");
  EXPECT_EQ(enumNames<CloudType>(), (std::vector<std::string>{"cumulus", "stratus", "cirrus", "cumulonimbus"}));
}

TEST(EnumNames, SceneReaderTakesEveryNameAtItsKey) {
  const std::string terrain = R"("terrain": {"procedural": {}})";
  expectReaderTakesEveryName<Tonemap>(R"({"image": {"tonemap": NAME}})", "image.tonemap",
                                      [](const SceneDesc& s) { return s.image.tonemap; });
  expectReaderTakesEveryName<VolumeMethod>(R"({"volumes": [{"file": "a.vdb", "method": NAME}]})", "volumes.0.method",
                                           [](const SceneDesc& s) { return s.volumes[0].method; });
  expectReaderTakesEveryName<VolumeOptics>(R"({"volumes": [{"file": "a.vdb", "optics": NAME}]})", "volumes.0.optics",
                                           [](const SceneDesc& s) { return s.volumes[0].optics; });
  expectReaderTakesEveryName<CloudType>(R"({"volumes": [{"procedural": {"type": NAME}}]})", "volumes.0.procedural.type",
                                        [](const SceneDesc& s) { return s.volumes[0].procedural.type; });
  expectReaderTakesEveryName<FogMethod>("{" + terrain + R"(, "fog": {"procedural": {}, "method": NAME}})", "fog.method",
                                        [](const SceneDesc& s) { return s.fog.method; });
  expectReaderTakesEveryName<FogMethod>("{" + terrain + R"(, "fog": {"layers": [{"procedural": {}, "method": NAME}]}})",
                                        "fog.layers.0.method", [](const SceneDesc& s) { return s.fog.layers[0].method; });
  expectReaderTakesEveryName<VolumePrimitive>(R"({"quality": {"primitive": NAME}})", "quality.primitive",
                                              [](const SceneDesc& s) { return s.quality.primitive; });
  expectReaderTakesEveryName<PreintPrecision>(R"({"quality": {"preint_precision": NAME}})", "quality.preint_precision",
                                              [](const SceneDesc& s) { return s.quality.preintPrecision; });
  expectReaderTakesEveryName<PreintLAxis>(R"({"quality": {"preint_l_axis": NAME}})", "quality.preint_l_axis",
                                          [](const SceneDesc& s) { return s.quality.preintLAxis; });
  expectReaderTakesEveryName<SortKey>(R"({"quality": {"sort_key": NAME}})", "quality.sort_key",
                                      [](const SceneDesc& s) { return s.quality.sortKey; });
}

TEST(EnumNames, AWrongTypeIsAStringError) {
  EXPECT_NE(errorOf(R"({"image": {"tonemap": 3}})").find("image.tonemap: must be a string, got 3"), std::string::npos);
}
