// libFuzzer target: {frame} pattern expansion (formatFrame, as for `file` with `series`, `-o` and
// `--stats`) and a series volume's reading. The input's first 4 bytes pick the frame, the rest is the
// pattern. Contract: a UserError, or a name of at most 4096 characters; never a string of the width a
// field asks for (`{frame:>1000000000}` was 5.9 GB), never another exception.
#include "core/error.h"
#include "core/scene.h"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  int32_t frame = 0;
  if (size >= 4) {
    std::memcpy(&frame, data, 4);
    data += 4;
    size -= 4;
  }
  const std::string pattern(reinterpret_cast<const char*>(data), size);
  try {
    const std::string name = nebel::formatFrame(pattern, frame, "-o");
    if (name.size() > 4096) std::abort();
  } catch (const nebel::UserError& e) {
    if (std::strlen(e.what()) > 1000) std::abort();  // messages stay readable
  }
  // The same pattern as a series volume's file (JSON-escaped, so any bytes reach the reader).
  try {
    const std::string file = nlohmann::json(pattern).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    const std::string scene = R"({"volumes": [{"file": )" + file + R"(, "series": {"first": )" +
                              std::to_string((frame < 0 ? -int64_t(frame) : int64_t(frame)) / 2) + "}}]}";
    (void)nebel::parseScene(scene, "fuzz.json", "/nonexistent/nebel-fuzz");
  } catch (const nebel::UserError& e) {
    if (std::strlen(e.what()) > 1000) std::abort();
  }
  return 0;
}
