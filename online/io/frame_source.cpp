#include "online/io/frame_source.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>

#include "common/error.h"

namespace fs = std::filesystem;

namespace protofind {

std::vector<fs::path> ImagesInFolder(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff" || ext == ".pgm" || ext == ".ppm")) {
      files.push_back(e.path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

FrameSource::FrameSource(const std::string& input) : input_(input) {
  std::error_code ec;
  if (fs::is_directory(input, ec)) {
    files_ = ImagesInFolder(input);
    if (files_.empty()) throw InputError(input + ": the folder holds no images");
  } else if (fs::is_regular_file(input, ec) && cv::haveImageReader(input)) {
    files_.push_back(input);
  } else if (!input.empty() && std::all_of(input.begin(), input.end(), ::isdigit)) {
    if (!capture_.open(std::stoi(input))) throw InputError("camera device " + input + " cannot be opened");
    device_ = true;
  } else if (input.find('%') != std::string::npos || fs::is_regular_file(input, ec)) {
    if (!capture_.open(input)) throw InputError(input + ": cannot be read as a video or an image sequence");
  } else {
    throw InputError(input + ": no such image, folder, video or sequence");
  }
}

bool FrameSource::Next(cv::Mat* frame, std::string* name, int* im_id) {
  if (!files_.empty()) {
    if (next_ >= files_.size()) return false;
    const fs::path& p = files_[next_];
    *frame = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (frame->empty()) throw InputError(p.string() + ": cannot be read as an image");
    *name = p.string();
    const std::string stem = p.stem().string();
    *im_id = !stem.empty() && stem.size() < 9 && std::all_of(stem.begin(), stem.end(), ::isdigit) ? std::stoi(stem) : int(next_);
    next_++;
    return true;
  }
  bool ok = false;
  try {
    ok = capture_.read(*frame) && !frame->empty();
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    stopped_ = device_;
    return false;
  }
  *name = input_ + "#" + std::to_string(next_);
  *im_id = int(next_++);
  return true;
}

}  // namespace protofind
