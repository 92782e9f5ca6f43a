// Internal-invariant failures: print where and what, then abort (a bug, not a user error).
#include "core/error.h"

#include <cstdio>
#include <cstdlib>

namespace nebel {

void checkFailed(const char* file, int line, const char* expr, const std::string& detail) {
  std::fprintf(stderr, "nebel: internal error at %s:%d: check '%s' failed%s%s\n", file, line, expr,
               detail.empty() ? "" : ": ", detail.c_str());
  std::abort();
}

}  // namespace nebel
