#include "online/io/frame_source.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "common/error.h"
#include "common/files.h"
#include "test_util.h"

namespace protofind {
namespace {

namespace fs = std::filesystem;

struct Got {
  std::string name;
  int im_id = 0;
  int value = 0;  // the frame's first pixel, blue channel
};

// Every frame of `input` (read ahead or not), and the message of the error that ended them, if any.
std::vector<Got> ReadAll(const std::string& input, bool read_ahead, std::string* error) {
  FrameSource source(input, read_ahead);
  std::vector<Got> out;
  cv::Mat frame;
  std::string name;
  int im_id = 0;
  try {
    while (source.Next(&frame, &name, &im_id)) out.push_back({name, im_id, frame.at<cv::Vec3b>(0, 0)[0]});
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    *error = e.what();
  }
  return out;
}

TEST(FrameSource, ReadingAheadGivesTheSameFramesAndErrorsInTheSameOrder) {
  testing::TempDir dir;
  fs::create_directories(dir / "good");
  fs::create_directories(dir / "bad");
  for (int i = 0; i < 6; ++i) {
    char file[32];
    std::snprintf(file, sizeof file, "%06d.png", 10 + i);
    const cv::Mat image(24, 32, CV_8UC3, cv::Scalar(20 * i + 5, 7, 9));
    cv::imwrite((dir / "good" / file).string(), image);
    if (i == 3) {
      WriteFileAtomic(dir / "bad" / file, "not a png");
    } else {
      cv::imwrite((dir / "bad" / file).string(), image);
    }
  }
  for (bool ahead : {false, true}) {
    std::string error;
    const std::vector<Got> got = ReadAll((dir / "good").string(), ahead, &error);
    ASSERT_EQ(got.size(), 6u) << "read ahead: " << ahead;
    EXPECT_TRUE(error.empty()) << error;
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(got[std::size_t(i)].im_id, 10 + i);
      EXPECT_EQ(got[std::size_t(i)].value, 20 * i + 5);
      EXPECT_NE(got[std::size_t(i)].name.find(std::to_string(10 + i) + ".png"), std::string::npos);
    }
    // The damaged fourth file ends the frames after the first three, naming it.
    const std::vector<Got> before = ReadAll((dir / "bad").string(), ahead, &error);
    EXPECT_EQ(before.size(), 3u) << "read ahead: " << ahead;
    EXPECT_NE(error.find("000013.png"), std::string::npos) << error;
  }
  // A video file, where the writer can make one here: the same frames both ways.
  const fs::path video = dir / "clip.avi";
  cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10, {32, 24});
  if (writer.isOpened()) {
    for (int i = 0; i < 8; ++i) writer.write(cv::Mat(24, 32, CV_8UC3, cv::Scalar(25 * i + 10, 25 * i + 10, 25 * i + 10)));
    writer.release();
    std::string e1, e2;
    const std::vector<Got> plain = ReadAll(video.string(), false, &e1), ahead = ReadAll(video.string(), true, &e2);
    ASSERT_EQ(plain.size(), 8u) << e1;
    ASSERT_EQ(ahead.size(), plain.size()) << e2;
    for (std::size_t i = 0; i < plain.size(); ++i) {
      EXPECT_EQ(ahead[i].im_id, int(i));
      EXPECT_EQ(ahead[i].value, plain[i].value);
      EXPECT_NEAR(plain[i].value, 25 * int(i) + 10, 12);  // JPEG-compressed
    }
  } else {
    std::printf("note: this OpenCV cannot write an MJPG video; the video case was not run\n");
  }
}

// Depth frames are read as stored: 16-bit PNGs and 32-bit float TIFFs whole, colour images and
// sources other than files refused, naming them.
TEST(FrameSource, DepthFramesComeAsStoredAndOnlyFromDepthImages) {
  testing::TempDir dir;
  fs::create_directories(dir / "depth");
  ASSERT_TRUE(cv::imwrite((dir / "depth/000000.png").string(), cv::Mat(12, 16, CV_16U, cv::Scalar(54321))));
  ASSERT_TRUE(cv::imwrite((dir / "depth/000001.tiff").string(), cv::Mat(12, 16, CV_32F, cv::Scalar(0.625))));
  FrameSource source((dir / "depth").string(), true, FrameKind::kDepth);
  cv::Mat frame;
  std::string name;
  int im_id = 0;
  ASSERT_TRUE(source.Next(&frame, &name, &im_id));
  EXPECT_EQ(frame.type(), CV_16UC1);
  EXPECT_EQ(frame.at<std::uint16_t>(3, 4), 54321);
  ASSERT_TRUE(source.Next(&frame, &name, &im_id));
  EXPECT_EQ(frame.type(), CV_32FC1);
  EXPECT_EQ(frame.at<float>(3, 4), 0.625f);
  EXPECT_EQ(im_id, 1);
  EXPECT_FALSE(source.Next(&frame, &name, &im_id));
  // A colour image is no depth map; a pattern or a camera gives none.
  ASSERT_TRUE(cv::imwrite((dir / "colour.png").string(), cv::Mat(12, 16, CV_8UC3, cv::Scalar(1, 2, 3))));
  try {
    FrameSource colour((dir / "colour.png").string(), false, FrameKind::kDepth);
    colour.Next(&frame, &name, &im_id);
    ADD_FAILURE() << "a colour image was read as depth";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("colour.png: not a depth image"), std::string::npos) << e.what();
  }
  for (const std::string& input : {(dir / "d_%04d.png").string(), std::string("0")}) {
    try {
      FrameSource none(input, false, FrameKind::kDepth);
      ADD_FAILURE() << input << " was taken for depth frames";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("depth frames are read from image files only"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace protofind
