// The three kinds of error (docs/architecture.md): UserError for bad scenes, files and command lines
// (caught in main: message, exit code 1, nothing written); NEBEL_CHECK for internal invariants (never
// compiled out, prints the values); Vulkan results are checked by VK_CHECK in vk/vk.h.
#pragma once

#include <fmt/format.h>

#include <stdexcept>
#include <string>

namespace nebel {

// An error the user can fix: the message names the file (or key, or option) and the problem.
class UserError : public std::runtime_error {
 public:
  explicit UserError(const std::string& message) : std::runtime_error(message) {}
};

template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw UserError(fmt::format(format, std::forward<Args>(args)...));
}

[[noreturn]] void checkFailed(const char* file, int line, const char* expr, const std::string& detail);

}  // namespace nebel

// Internal invariant; stays in release builds. The optional message should print the values.
#define NEBEL_CHECK(cond, ...)                                                        \
  do {                                                                                \
    if (!(cond)) ::nebel::checkFailed(__FILE__, __LINE__, #cond, fmt::format("" __VA_ARGS__)); \
  } while (0)
