// Strict JSON reading for scene files: syntax errors as file:line:column, duplicate keys and nesting
// deeper than kMaxJsonDepth rejected, and the position of every object key kept for later messages.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <unordered_map>

namespace nebel {

inline constexpr int kMaxJsonDepth = 64;

struct TextPosition {
  int line = 0;    // 1-based; 0 = unknown
  int column = 0;  // 1-based
};

struct JsonDocument {
  std::string name;  // file name for messages
  nlohmann::json root;
  std::unordered_map<std::string, TextPosition> keyPositions;  // JSON pointer ("/camera/fov_y_deg") -> key position
  std::unordered_map<std::string, std::string> overrideLabels; // JSON pointer -> "--set k=v" that wrote it

  // "name:line:col" of the key at `pointer`, or just "name" when unknown (e.g. set on the command line).
  std::string where(const std::string& pointer) const;
};

// Parses `text`; throws UserError "name:line:col: message".
JsonDocument parseJson(const std::string& text, const std::string& name);

TextPosition positionOfOffset(const std::string& text, size_t byteOffset);

}  // namespace nebel
