#include "formats/pose_range_io.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/error.h"
#include "common/files.h"
#include "test_util.h"

namespace protofind {
namespace {

const char* kYaml = R"(# a table seen from a robot's head camera
longitude_min_deg: -180
longitude_max_deg: 180
latitude_min_deg: 10
latitude_max_deg: 60
roll_min_deg: -10
roll_max_deg: 10
distance_min_m: 0.5
distance_max_m: 1.2
camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5, width: 640, height: 480}
)";

TEST(PoseRangeIo, YamlAndJsonReadTheSame) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "range.yaml", kYaml);
  const PoseRange a = ReadPoseRange(dir / "range.yaml");
  EXPECT_NEAR(a.latitude_max_rad, 60 * M_PI / 180, 1e-12);
  EXPECT_DOUBLE_EQ(a.distance_max_m, 1.2);
  EXPECT_EQ(a.camera.width, 640);
  WritePoseRange(dir / "range.json", a);
  const PoseRange b = ReadPoseRange(dir / "range.json");
  EXPECT_NEAR(b.longitude_min_rad, a.longitude_min_rad, 1e-12);
  EXPECT_NEAR(b.roll_max_rad, a.roll_max_rad, 1e-12);
  EXPECT_DOUBLE_EQ(b.camera.cx, 319.5);
}

void ExpectError(const std::string& text, const std::string& needle) {
  testing::TempDir dir;
  WriteFileAtomic(dir / "r.yaml", text);
  try {
    ReadPoseRange(dir / "r.yaml");
    FAIL() << "accepted: " << text;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kBadInput);
    const std::string msg = e.what();
    EXPECT_NE(msg.find("r.yaml"), std::string::npos) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  }
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  s.replace(s.find(from), from.size(), to);
  return s;
}

TEST(PoseRangeIo, ErrorsNameTheField) {
  ExpectError(Replace(kYaml, "latitude_max_deg: 60", "latitude_max_deg: 120"), "latitude_max_deg");
  ExpectError(Replace(kYaml, "distance_min_m: 0.5", "distance_min_m: 2"), "larger than distance_max_m");
  ExpectError(Replace(kYaml, "roll_min_deg: -10\n", ""), "'roll_min_deg' is missing");
  ExpectError(Replace(kYaml, "latitude_min_deg", "lattitude_min_deg"), "unknown field 'lattitude_min_deg'");
  ExpectError(Replace(kYaml, "fx: 525", "fx: -1"), "camera.fx");
  ExpectError(Replace(kYaml, "width: 640", "width: 640.5"), "camera.width");
  ExpectError(Replace(kYaml, "fy: 525", "fy: many"), "camera.fy");
  ExpectError(Replace(kYaml, ", height: 480", ", height: 480, skew: 0"), "camera.skew");
  ExpectError("camera: [1, 2", "not valid YAML");
  ExpectError("- 1\n- 2\n", "expected a pose range");
}

const char* kWorld = R"(camera: {fx: 500, fy: 500, cx: 319.5, cy: 239.5, width: 640, height: 480}
camera_position_m: [0, 0, 0.6]
camera_look_at_m: [0.8, 0, 0]
places:
  - {name: table, min_m: [0.8, 0, 0], max_m: [0.8, 0, 0]}
)";

TEST(PoseRangeIo, WorldFormDerivesTheRangeThePlacesAllow) {
  testing::TempDir dir;
  // One point straight ahead: latitude atan(0.6 / 0.8), distance 1 m widened by 20%, no roll.
  WriteFileAtomic(dir / "point.yaml", kWorld);
  const PoseRange p = ReadPoseRange(dir / "point.yaml");
  EXPECT_NEAR(p.latitude_min_rad, std::atan2(0.6, 0.8), 1e-9);
  EXPECT_NEAR(p.latitude_max_rad, std::atan2(0.6, 0.8), 1e-9);
  EXPECT_NEAR(p.distance_min_m, 1.0 / 1.2, 1e-9);
  EXPECT_NEAR(p.distance_max_m, 1.2, 1e-9);
  EXPECT_NEAR(p.roll_min_rad, 0.0, 1e-9);
  EXPECT_NEAR(p.roll_max_rad, 0.0, 1e-9);
  EXPECT_NEAR(p.longitude_max_rad - p.longitude_min_rad, 2 * M_PI, 1e-12);
  EXPECT_EQ(p.camera.width, 640);
  // A table top seen from above: nearer and farther places, roll off the image's middle line,
  // tilt uncertainty on top; a shelf far out of the picture adds nothing.
  WriteFileAtomic(dir / "table.yaml", Replace(kWorld, "max_m: [0.8, 0, 0]}", "max_m: [1.0, 0.3, 0]}") +
                                          "  - {name: shelf, min_m: [-3, 0, 1], max_m: [-2, 1, 1]}\ntilt_uncertainty_deg: 2\n");
  EXPECT_THROW(ReadPoseRange(dir / "table.yaml"), Error) << "the shelf is behind the camera";
  WriteFileAtomic(dir / "table.yaml", Replace(kWorld, "max_m: [0.8, 0, 0]}", "max_m: [1.0, 0.3, 0]}") + "tilt_uncertainty_deg: 2\n");
  const PoseRange t = ReadPoseRange(dir / "table.yaml");
  const double tilt = 2 * M_PI / 180;
  EXPECT_NEAR(t.latitude_max_rad, std::atan2(0.6, 0.8) + tilt, 1e-9);
  EXPECT_NEAR(t.latitude_min_rad, std::atan2(0.6, std::hypot(1.0, 0.3)) - tilt, 1e-9);
  EXPECT_NEAR(t.distance_max_m, std::sqrt(1.0 + 0.09 + 0.36) * 1.2, 1e-9);
  EXPECT_NEAR(t.roll_max_rad, tilt, 1e-9) << "points on the middle line have no roll";
  // Points to the left (+y) are seen with their top leaning left: negative roll.
  EXPECT_LT(t.roll_min_rad, -tilt - 0.1) << "points off to the side are seen rolled";
  // Errors name the field.
  ExpectError(Replace(kWorld, "camera_look_at_m: [0.8, 0, 0]", "camera_look_at_m: [0.8, 0]"), "camera_look_at_m");
  ExpectError(Replace(kWorld, "name: table,", "name: table, colour: red,"), "places[0].colour");
  ExpectError(std::string(kWorld) + "tilt_uncertainty_deg: 90\n", "tilt_uncertainty_deg");
  ExpectError(Replace(kWorld, "[0.8, 0, 0], max_m: [0.8, 0, 0]", "[-0.8, 0, 0], max_m: [-0.8, 0, 0]"), "place 'table'");
}

}  // namespace
}  // namespace protofind
