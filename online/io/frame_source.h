#pragma once
// Frames for match-online and calibrate-stereo: an image file, a folder of images (sorted by
// name), an image-sequence pattern (img_%04d.png), a video file or a camera device number.
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <future>
#include <string>
#include <vector>

namespace protofind {

// What a source's frames are: colour images (8-bit, three channels; grey ones are made colour),
// or depth maps as an RGB-D camera writes them (one channel, 16-bit or 32-bit float, as stored).
enum class FrameKind { kColour, kDepth };

class FrameSource {
 public:
  // InputError naming `input` when it is none of the kinds above or cannot be opened. With
  // `read_ahead`, files, sequences and videos (not camera devices, whose next frame should be the
  // latest) are read one frame ahead on a thread of their own, so that decoding the next frame
  // overlaps the work on this one; the frames and errors come in the same order either way.
  // Depth frames come only from image files (a folder or one file): InputError for the others.
  explicit FrameSource(const std::string& input, bool read_ahead = true, FrameKind kind = FrameKind::kColour);
  // The next frame (colour, 8-bit; or the depth map as stored: CV_16UC1 or CV_32FC1, InputError
  // naming the file for any other). False at the end of files, a video or a sequence; for a camera
  // device, false once it stops delivering (see stopped()). InputError for an unreadable file.
  bool Next(cv::Mat* frame, std::string* name, int* im_id);
  bool is_device() const { return device_; }
  // A camera that delivered frames and then stopped (as opposed to a file source that ended).
  bool stopped() const { return stopped_; }
  const std::string& input() const { return input_; }

 private:
  struct Frame {
    bool ok = false;
    cv::Mat image;
    std::string name;
    int im_id = 0;
  };
  Frame Read();  // the next frame, here and now
  std::string input_;
  std::vector<std::filesystem::path> files_;
  cv::VideoCapture capture_;
  std::size_t next_ = 0;
  bool device_ = false, stopped_ = false, read_ahead_ = true;
  FrameKind kind_ = FrameKind::kColour;
  std::future<Frame> ahead_;  // last: a read in flight ends before the source it reads goes
};

// The images of a folder, sorted by name.
std::vector<std::filesystem::path> ImagesInFolder(const std::filesystem::path& dir);

}  // namespace protofind
