// Running the nebel binary from a test as a user would: through the shell, stdout and stderr together,
// the exit code (128 + signal when it died of one), with the validation layer on (synchronization
// validation too under `tools/test --sync`).
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace nebel::test {

struct Result {
  int exitCode = -1;
  std::string output;  // stdout and stderr
};

inline Result runShell(const std::string& command) {
  Result r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  int status = pclose(p);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

// "XDG_RUNTIME_DIR=/tmp NEBEL_VALIDATION=1|sync ": the environment every nebel run of the tests gets.
inline std::string nebelEnvironment() {
  const char* env = std::getenv("NEBEL_VALIDATION");
  return std::string("XDG_RUNTIME_DIR=/tmp NEBEL_VALIDATION=") + (env && std::string(env) == "sync" ? "sync" : "1") + " ";
}

// `nebel ARGS` with the test environment (and `env`, "NAME=value ..."), from the current folder.
inline Result runNebel(const std::string& args, const std::string& env = "") {
  return runShell(nebelEnvironment() + env + " " + NEBEL_BINARY + " " + args);
}

// A file's bytes ("" when it cannot be read).
inline std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A fixture with a fresh folder for each test (removed after it): <tmp>/<prefix>-<pid>-<test name>.
class TempFolderTest : public ::testing::Test {
 protected:
  explicit TempFolderTest(const std::string& prefix) : prefix_(prefix) {}
  void SetUp() override {
    dir = std::filesystem::temp_directory_path() /
          (prefix_ + "-" + std::to_string(::getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir);
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  std::filesystem::path dir;

 private:
  std::string prefix_;
};

}  // namespace nebel::test
