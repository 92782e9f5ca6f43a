// Video output (-o fly.mp4, fly.webm): the frames, tone-mapped to 8-bit sRGB as for PNG, piped as raw
// RGB into the `ffmpeg` program (Debian's ffmpeg package: H.264 in MP4, VP9 in WebM). nebel links no
// codec of its own; without ffmpeg a video output is an error before the first frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace nebel {

// .mp4 or .webm (any case).
bool isVideoName(const std::filesystem::path& path);

// The ffmpeg to run: $NEBEL_FFMPEG when set, else `ffmpeg` found on PATH. UserError naming `what` (the
// option, "-o fly.mp4") and how to install it when there is none.
std::string findFfmpeg(const std::string& what);

class VideoEncoder {
 public:
  // Starts ffmpeg writing `path` (a staged file; its container from `format`, "mp4" or "webm").
  VideoEncoder(const std::string& ffmpeg, const std::filesystem::path& path, const std::string& format,
               const std::string& what, int width, int height, double fps);
  ~VideoEncoder();  // an encoder not finished is killed
  VideoEncoder(const VideoEncoder&) = delete;
  VideoEncoder& operator=(const VideoEncoder&) = delete;

  // One frame: width x height x 3 bytes, row 0 at the top.
  void addFrame(const std::vector<uint8_t>& rgb);
  // Ends the stream and waits for ffmpeg; UserError with its last message when it failed.
  void finish();

 private:
  int closeAndWait();  // ffmpeg's wait status
  [[noreturn]] void failed(const std::string& why, int status);
  std::string what_;
  int width_, height_;
  int pipe_ = -1;   // ffmpeg's stdin
  int pid_ = -1;
  std::filesystem::path log_;  // ffmpeg's stderr
};

}  // namespace nebel
