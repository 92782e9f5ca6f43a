// Frames into ffmpeg over a pipe (video.h).
#include "app/video.h"

#include "core/error.h"

#include <fmt/format.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <spawn.h>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace nebel {
namespace fs = std::filesystem;

bool isVideoName(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  return ext == ".mp4" || ext == ".webm";
}

std::string findFfmpeg(const std::string& what) {
  if (const char* env = std::getenv("NEBEL_FFMPEG"); env && *env) {
    if (::access(env, X_OK) != 0) fail("{}: NEBEL_FFMPEG={} is not an executable program", what, env);
    return env;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    if (dir.empty()) continue;
    fs::path candidate = fs::path(dir) / "ffmpeg";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  fail("{}: writing a video needs the ffmpeg program, which is not on PATH (Debian: apt-get install ffmpeg); "
       "or write frames with a pattern, e.g. -o fly_####.png",
       what);
}

VideoEncoder::VideoEncoder(const std::string& ffmpeg, const fs::path& path, const std::string& format,
                           const std::string& what, int width, int height, double fps)
    : what_(what), width_(width), height_(height) {
  std::vector<std::string> args = {ffmpeg, "-y", "-hide_banner", "-loglevel", "error", "-nostats",
                                   "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", fmt::format("{}x{}", width, height),
                                   "-framerate", fmt::format("{:.17g}", fps), "-i", "pipe:0",
                                   // 4:2:0 chroma needs even sizes: one black row or column at most.
                                   "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"};
  if (format == "webm")
    args.insert(args.end(), {"-c:v", "libvpx-vp9", "-crf", "30", "-b:v", "0", "-row-mt", "1"});
  else
    args.insert(args.end(), {"-c:v", "libx264", "-crf", "18", "-movflags", "+faststart"});
  args.insert(args.end(), {"-f", format, path.string()});

  char logName[] = "/tmp/nebel-ffmpeg-XXXXXX";
  int logFd = ::mkstemp(logName);
  if (logFd < 0) fail("{}: cannot create a temporary file for ffmpeg's messages ({})", what, std::strerror(errno));
  log_ = logName;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    ::close(logFd);
    fail("{}: cannot create a pipe to ffmpeg ({})", what, std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, logFd, 2);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  int rc = ::posix_spawn(&pid, ffmpeg.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[0]);
  ::close(logFd);
  if (rc != 0) {
    ::close(fds[1]);
    fail("{}: cannot run {} ({})", what, ffmpeg, std::strerror(rc));
  }
  pid_ = pid;
  pipe_ = fds[1];
  // A dead ffmpeg must give an error from write(), not kill nebel with SIGPIPE.
  std::signal(SIGPIPE, SIG_IGN);
}

VideoEncoder::~VideoEncoder() {
  if (pipe_ >= 0) ::close(pipe_);
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
  }
  std::error_code ec;
  if (!log_.empty()) fs::remove(log_, ec);
}

int VideoEncoder::closeAndWait() {
  if (pipe_ >= 0) ::close(pipe_);
  pipe_ = -1;
  int status = 0;
  while (pid_ > 0 && ::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  return status;
}

void VideoEncoder::failed(const std::string& why, int status) {
  std::ifstream in(log_);
  std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  while (!log.empty() && (log.back() == '\n' || log.back() == '\r')) log.pop_back();
  if (log.size() > 2000) log = "..." + log.substr(log.size() - 2000);
  std::string exit = WIFEXITED(status)     ? fmt::format("exit status {}", WEXITSTATUS(status))
                     : WIFSIGNALED(status) ? fmt::format("signal {}", WTERMSIG(status))
                                           : std::string("an unknown status");
  fail("{}: ffmpeg {} ({}){}{}", what_, why, exit, log.empty() ? "" : ": ", log);
}

void VideoEncoder::addFrame(const std::vector<uint8_t>& rgb) {
  NEBEL_CHECK(rgb.size() == size_t(width_) * size_t(height_) * 3, "{} bytes for {}x{}", rgb.size(), width_, height_);
  size_t done = 0;
  while (done < rgb.size()) {
    ssize_t n = ::write(pipe_, rgb.data() + done, rgb.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) failed("stopped reading frames", closeAndWait());
    done += size_t(n);
  }
}

void VideoEncoder::finish() {
  int status = closeAndWait();
  if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) failed("failed", status);
}

}  // namespace nebel
