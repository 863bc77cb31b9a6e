#include "online/io/frame_source.h"

#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>

#include "common/error.h"
#include "common/log.h"

namespace fs = std::filesystem;

namespace protofind {

namespace {

// Whether the file's name says it is an image (of the kinds a folder of frames is read for).
bool HasImageName(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff" || ext == ".pgm" || ext == ".ppm";
}

// Opening a video or a sequence tries OpenCV's backends in turn, and each one that fails logs why
// on stderr; the error thrown here names the input, so their logs show only from --log-level debug.
template <typename Source>
bool OpenQuietly(cv::VideoCapture* capture, const Source& source) {
  const auto before = cv::utils::logging::getLogLevel();
  if (!spdlog::should_log(spdlog::level::debug)) cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  bool opened = false;
  try {
    opened = capture->open(source);
  } catch (const cv::Exception&) {
    opened = false;
  }
  cv::utils::logging::setLogLevel(before);
  return opened;
}

}  // namespace

std::vector<fs::path> ImagesInFolder(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && HasImageName(e.path())) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

FrameSource::FrameSource(const std::string& input, bool read_ahead, FrameKind kind) : input_(input), read_ahead_(read_ahead), kind_(kind) {
  std::error_code ec;
  if (fs::is_directory(input, ec)) {
    files_ = ImagesInFolder(input);
    if (files_.empty()) throw InputError(input + ": the folder holds no images");
  } else if (fs::is_regular_file(input, ec) && cv::haveImageReader(input)) {
    files_.push_back(input);
  } else if (fs::is_regular_file(input, ec) && HasImageName(input)) {
    throw InputError(input + ": cannot be read as an image (empty, damaged, or not the format its name says)");
  } else if (kind == FrameKind::kDepth) {
    throw InputError(input + ": depth frames are read from image files only (a folder of 16-bit PNGs or 32-bit float TIFFs, or one such file)");
  } else if (!input.empty() && std::all_of(input.begin(), input.end(), ::isdigit)) {
    if (!OpenQuietly(&capture_, std::stoi(input))) throw InputError("camera device " + input + " cannot be opened");
    device_ = true;
  } else if (input.find('%') != std::string::npos || fs::is_regular_file(input, ec)) {
    if (!OpenQuietly(&capture_, input)) throw InputError(input + ": cannot be read as a video or an image sequence");
  } else {
    throw InputError(input + ": no such image, folder, video or sequence");
  }
}

FrameSource::Frame FrameSource::Read() {
  Frame f;
  if (!files_.empty()) {
    if (next_ >= files_.size()) return f;
    const fs::path& p = files_[next_];
    f.image = cv::imread(p.string(), kind_ == FrameKind::kDepth ? cv::IMREAD_ANYDEPTH : cv::IMREAD_COLOR);
    if (f.image.empty()) throw InputError(p.string() + ": cannot be read as an image");
    if (kind_ == FrameKind::kDepth && f.image.type() != CV_16UC1 && f.image.type() != CV_32FC1) {
      throw InputError(p.string() + ": not a depth image (one channel of 16-bit integers or 32-bit floats)");
    }
    f.name = p.string();
    const std::string stem = p.stem().string();
    f.im_id = !stem.empty() && stem.size() < 9 && std::all_of(stem.begin(), stem.end(), ::isdigit) ? std::stoi(stem) : int(next_);
    next_++;
    f.ok = true;
    return f;
  }
  try {
    f.ok = capture_.read(f.image) && !f.image.empty();
  } catch (const cv::Exception&) {
    f.ok = false;
  }
  if (!f.ok) {
    stopped_ = device_;
    return f;
  }
  f.name = input_ + "#" + std::to_string(next_);
  f.im_id = int(next_++);
  return f;
}

bool FrameSource::Next(cv::Mat* frame, std::string* name, int* im_id) {
  // One read at a time, in order: the one in flight is taken (its error, if any, is thrown
  // now, at its frame) before the next one starts.
  Frame f = ahead_.valid() ? ahead_.get() : Read();
  if (f.ok && read_ahead_ && !device_) ahead_ = std::async(std::launch::async, [this] { return Read(); });
  if (!f.ok) return false;
  *frame = std::move(f.image);
  *name = std::move(f.name);
  *im_id = f.im_id;
  return true;
}

}  // namespace protofind
