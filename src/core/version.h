// nebel's version: `nebel --version`, and the EXR header of render layers.
#pragma once

namespace nebel {
inline constexpr const char* kVersion = "0.1";
}
