// The message of the UserError `f` throws, for tests that check what a user is told; "<no UserError>"
// when it throws none.
#pragma once

#include "core/error.h"

#include <functional>
#include <string>

namespace nebel::test {

inline std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "<no UserError>";
}

}  // namespace nebel::test
