// The viewer's input-script parser: every verb into its fields, key names as GLFW key codes, numbers,
// and every kind of bad entry as an error naming the script and the entry.
#include "viewer/script.h"

#include "core/error.h"

#include <gtest/gtest.h>

using namespace nebel;

namespace {

// The UserError's message for a script that must not parse ("" if it parsed).
std::string errorOf(const std::string& source) {
  try {
    parseScript(source, "test.script");
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

const ScriptAction& only(const Script& s, int frame) {
  EXPECT_EQ(s.count(frame), 1u);
  EXPECT_EQ(s.at(frame).size(), 1u);
  return s.at(frame).front();
}

}  // namespace

TEST(Script, EveryVerbParsesIntoItsFields) {
  Script s = parseScript(
      "0:drag shift-left 1 2.5 -3 4e1; 1:wheel -2.5\n"
      "2:key esc; 3:hold w 3\n"
      "  4:resize 80 60  ;5:minimise 3 close\n"
      "6:copy a.json b.json; 7:close; 8:minimise 2",
      "test.script");
  ASSERT_EQ(s.size(), 9u);
  const ScriptAction& drag = only(s, 0);
  EXPECT_EQ(drag.verb, ScriptVerb::Drag);
  EXPECT_EQ(drag.button, DragButton::ShiftLeft);
  EXPECT_EQ(drag.x0, 1.0);
  EXPECT_EQ(drag.y0, 2.5);
  EXPECT_EQ(drag.x1, -3.0);
  EXPECT_EQ(drag.y1, 40.0);
  EXPECT_EQ(drag.origin, "test.script: '0:drag shift-left 1 2.5 -3 4e1'");
  EXPECT_EQ(only(s, 1).verb, ScriptVerb::Wheel);
  EXPECT_EQ(only(s, 1).steps, -2.5);
  EXPECT_EQ(only(s, 2).verb, ScriptVerb::Key);
  EXPECT_EQ(only(s, 2).key, kKeyEscape);
  EXPECT_EQ(only(s, 3).verb, ScriptVerb::Hold);
  EXPECT_EQ(only(s, 3).key, 'W');
  EXPECT_EQ(only(s, 3).frames, 3);
  EXPECT_EQ(only(s, 4).verb, ScriptVerb::Resize);
  EXPECT_EQ(only(s, 4).width, 80);
  EXPECT_EQ(only(s, 4).height, 60);
  EXPECT_EQ(only(s, 4).origin, "test.script: '4:resize 80 60'");  // trimmed
  EXPECT_EQ(only(s, 5).verb, ScriptVerb::Minimise);
  EXPECT_EQ(only(s, 5).frames, 3);
  EXPECT_TRUE(only(s, 5).close);
  EXPECT_EQ(only(s, 6).verb, ScriptVerb::Copy);
  EXPECT_EQ(only(s, 6).from, "a.json");
  EXPECT_EQ(only(s, 6).to, "b.json");
  EXPECT_EQ(only(s, 7).verb, ScriptVerb::Close);
  EXPECT_FALSE(only(s, 8).close);
}

TEST(Script, ActionsOfOneFrameKeepTheirOrderAndCommentsAndBlanksAreSkipped) {
  Script s = parseScript("# a comment\n\n3:key A; 1:key B;;3:wheel 1; 3:drag middle 0 0 1 1\n  # another", "x");
  ASSERT_EQ(s.size(), 2u);
  ASSERT_EQ(s.at(3).size(), 3u);
  EXPECT_EQ(s.at(3)[0].verb, ScriptVerb::Key);
  EXPECT_EQ(s.at(3)[1].verb, ScriptVerb::Wheel);
  EXPECT_EQ(s.at(3)[2].button, DragButton::Middle);
  EXPECT_EQ(only(s, 1).key, 'B');
  EXPECT_TRUE(parseScript("", "x").empty());
  EXPECT_TRUE(parseScript(" ; \n # only this\n", "x").empty());
}

TEST(Script, KeyNamesAreGlfwKeyCodes) {
  EXPECT_EQ(keyFromName("a"), 'A');
  EXPECT_EQ(keyFromName("Z"), 'Z');
  EXPECT_EQ(keyFromName("0"), '0');
  EXPECT_EQ(keyFromName("9"), '9');
  EXPECT_EQ(keyFromName("esc"), kKeyEscape);
  EXPECT_EQ(keyFromName("Escape"), kKeyEscape);
  EXPECT_EQ(keyFromName("SHIFT"), kKeyLeftShift);
  EXPECT_EQ(keyFromName("space"), kKeySpace);
  EXPECT_EQ(kKeyEscape, 256);  // GLFW's numbers (viewer_input.cpp checks them against glfw3.h)
  EXPECT_EQ(keyFromName("F1"), -1);
  EXPECT_EQ(keyFromName(""), -1);
  EXPECT_EQ(keyFromName("ab"), -1);
  EXPECT_EQ(keyFromName("!"), -1);
}

TEST(Script, CountsAreTruncatedAndAtLeastOne) {
  Script s = parseScript("0:hold W 0; 1:hold W 2.7; 2:hold W -5; 3:minimise 0; 4:hold W 1e30", "x");
  EXPECT_EQ(only(s, 0).frames, 1);
  EXPECT_EQ(only(s, 1).frames, 2);
  EXPECT_EQ(only(s, 2).frames, 1);
  EXPECT_EQ(only(s, 3).frames, 1);
  EXPECT_EQ(only(s, 4).frames, 1000000000);  // clamped before the conversion, no overflow
}

TEST(Script, BadEntriesNameTheScriptAndTheEntry) {
  struct Case {
    const char* source;
    const char* message;  // after "test.script: '<entry>': "
  };
  const Case cases[] = {
      {"close", "expected FRAME:ACTION"},
      {"x:close", "FRAME must be a number >= 0"},
      {"-1:close", "FRAME must be a number >= 0"},
      {"1 :close", "FRAME must be a number >= 0"},
      {"99999999999:close", "FRAME must be a number >= 0"},
      {"1:jump 3", "unknown action 'jump'"},
      {"1:", "unknown action ''"},
      {"1:drag left 1 2 3", "'drag' takes 5 argument(s)"},
      {"1:close now", "'close' takes 0 argument(s)"},
      {"1:minimise", "'minimise' takes 1 or 2 argument(s)"},
      {"1:drag up 0 0 1 1", "the button must be left, middle, right or shift-left"},
      {"1:wheel abc", "'abc' is not a number"},
      {"1:wheel 2x", "'2x' is not a number"},
      {"1:drag left 0 0 nan 1", "'nan' is not a number"},
      {"1:wheel inf", "'inf' is not a number"},
      {"1:key F1", "unknown key 'F1' (A-Z, 0-9, esc, shift, space)"},
      {"1:hold ctrl 2", "unknown key 'ctrl' (A-Z, 0-9, esc, shift, space)"},
      {"1:hold W two", "'two' is not a number"},
      {"1:resize 0 60", "the size must be at least 1x1"},
      {"1:resize 80 0.5", "the size must be at least 1x1"},
      {"1:minimise 2 open", "expected 'close' after the count"},
  };
  for (const Case& c : cases) {
    std::string entry = c.source;
    std::string expected = "test.script: '" + entry + "': " + c.message;
    EXPECT_EQ(errorOf("0:wheel 1; " + entry + "\n2:close"), expected) << c.source;
  }
  // minimise ends its frame's input (the loop idles right after it); named by the minimise entry.
  EXPECT_EQ(errorOf("4:minimise 2; 4:key A"), "test.script: '4:minimise 2': minimise must be the last action of its frame");
  EXPECT_EQ(errorOf("4:key A; 4:minimise 2"), "");
}
