// libFuzzer target: the scene parser (strict JSON reader + validation) on arbitrary bytes, and --set
// assignments (a value alone, a whole assignment, and the input's later lines on its first).
// Any exception other than nebel::UserError, an abort (NEBEL_CHECK) or a sanitizer report is a bug.
#include "core/error.h"
#include "core/scene.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // Relative paths resolve against a folder that does not exist: parseScene must not touch files.
  try {
    (void)nebel::parseScene(text, "fuzz.json", "/nonexistent/nebel-fuzz");
  } catch (const nebel::UserError&) {
  }
  // The same text as a --set override value (JSON or a bare string) on a minimal valid scene.
  try {
    const std::string firstLine = text.substr(0, text.find('\n'));
    (void)nebel::parseScene("{}", "fuzz.json", "/nonexistent/nebel-fuzz", {"camera.fov_y_deg=" + firstLine});
    (void)nebel::parseScene("{}", "fuzz.json", "/nonexistent/nebel-fuzz", {firstLine});
  } catch (const nebel::UserError&) {
  }
  // Every later line as a whole --set assignment on the text itself (paths into arrays, objects made
  // on the way, values replacing whatever was there), as `--set a=1 --set b.c=2 ...` would.
  try {
    std::vector<std::string> sets;
    for (size_t at = text.find('\n'); at != std::string::npos && sets.size() < 8;) {
      const size_t next = text.find('\n', at + 1);
      sets.push_back(text.substr(at + 1, next == std::string::npos ? std::string::npos : next - at - 1));
      at = next;
    }
    if (!sets.empty()) (void)nebel::parseScene(text.substr(0, text.find('\n')), "fuzz.json", "/nonexistent/nebel-fuzz", sets);
  } catch (const nebel::UserError&) {
  }
  return 0;
}
