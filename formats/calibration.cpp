#include "formats/calibration.h"

#include <Eigen/LU>
#include <opencv2/core.hpp>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "common/error.h"
#include "common/files.h"

namespace fs = std::filesystem;

namespace protofind {

cv::Mat CameraMatrix(const CameraIntrinsics& c) { return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1); }

cv::FileStorage OpenFileStorage(const fs::path& path, const std::string& kind) {
  const std::string where = path.string();
  cv::FileStorage fs;
  try {
    if (!fs.open(where, cv::FileStorage::READ)) throw InputError(where + ": cannot be read as an " + kind);
  } catch (const cv::Exception& e) {
    throw InputError(where + ": not a valid OpenCV FileStorage file (" + e.msg + ")");
  }
  if (!fs.root().isMap()) throw InputError(where + ": holds no named fields (not an " + kind + ")");
  return fs;
}

bool CameraCalibration::has_distortion() const {
  for (double d : distortion) {
    if (d != 0) return true;
  }
  return false;
}

namespace {

// fs[name] >> *out, with OpenCV's complaint about a malformed field (a matrix whose data does
// not match its rows and cols, a sequence where a number belongs) an InputError naming the file
// and the field instead of OpenCV's assertion.
template <class T>
void ReadField(const cv::FileStorage& fs, const char* name, const std::string& where, T* out) {
  try {
    fs[name] >> *out;
  } catch (const cv::Exception& e) {
    throw InputError(where + ": field '" + name + "' cannot be read (" + e.err + ")");
  }
}

// A matrix field read as one channel of doubles (a matrix of several channels is no calibration's).
cv::Mat ReadMatrix(const cv::FileStorage& fs, const char* name, const std::string& where) {
  cv::Mat m;
  ReadField(fs, name, where, &m);
  if (m.empty()) return m;
  if (m.channels() != 1 || m.dims != 2) throw InputError(where + ": field '" + std::string(name) + "' is not a plain matrix");
  m.convertTo(m, CV_64F);
  return m;
}

// InputError naming `where` for a number of coefficients the calibration's model does not have.
void CheckDistortion(const CameraCalibration& c, const std::string& where) {
  const std::size_t n = c.distortion.size();
  if (c.fisheye ? n != 4 && n != 0 : n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    throw InputError(where + ": " + std::to_string(n) + " distortion coefficients; the " +
                     (c.fisheye ? "equidistant model has 4" : "OpenCV model has 4, 5, 8, 12 or 14"));
  }
}

// The camera's numbers and distortion coefficients checked: InputError naming `where`.
void CheckCalibration(const CameraCalibration& c, const std::string& where) {
  c.camera.Check(where);
  for (double d : c.distortion) {
    if (!std::isfinite(d)) throw InputError(where + ": distortion coefficients must be finite");
  }
  CheckDistortion(c, where);
}

// The focal lengths and principal point of a 3x3 camera matrix (CV_64F) into `c`.
void SetFromCameraMatrix(const cv::Mat& k, CameraIntrinsics* c) {
  c->fx = k.at<double>(0, 0);
  c->fy = k.at<double>(1, 1);
  c->cx = k.at<double>(0, 2);
  c->cy = k.at<double>(1, 2);
}

CameraCalibration FromOpenCv(const fs::path& path, std::optional<std::pair<int, int>> fallback) {
  const std::string where = path.string();
  const cv::FileStorage fs = OpenFileStorage(path, "OpenCV calibration file");
  cv::Mat k;
  std::string used;
  for (const char* name : {"camera_matrix", "K", "M1", "cameraMatrix"}) {
    if (!fs[name].empty()) {
      k = ReadMatrix(fs, name, where);
      used = name;
      break;
    }
  }
  if (k.empty()) throw InputError(where + ": no camera matrix (camera_matrix, K or M1)");
  if (k.rows != 3 || k.cols != 3) throw InputError(where + ": " + used + " is " + std::to_string(k.rows) + "x" + std::to_string(k.cols) + ", not 3x3");
  CameraCalibration c;
  SetFromCameraMatrix(k, &c.camera);
  for (const char* name : {"distortion_coefficients", "D", "D1", "distCoeffs"}) {
    if (!fs[name].empty()) {
      const cv::Mat d = ReadMatrix(fs, name, where);
      for (int i = 0; i < int(d.total()); ++i) c.distortion.push_back(d.at<double>(i));
      break;
    }
  }
  int w = 0, h = 0;
  for (const char* name : {"image_width", "width"}) {
    if (!fs[name].empty()) {
      ReadField(fs, name, where, &w);
      break;
    }
  }
  for (const char* name : {"image_height", "height"}) {
    if (!fs[name].empty()) {
      ReadField(fs, name, where, &h);
      break;
    }
  }
  if ((w <= 0 || h <= 0) && fallback) {
    // The file does not say its image size: the frames' is taken, if the principal point is
    // plausible for it (a calibration of another resolution puts it far off the middle).
    std::tie(w, h) = *fallback;
    if (std::abs(c.camera.cx - 0.5 * w) > 0.25 * w || std::abs(c.camera.cy - 0.5 * h) > 0.25 * h) {
      throw InputError(where + ": has no image size, and its principal point (" + std::to_string(c.camera.cx) + ", " + std::to_string(c.camera.cy) +
                       ") does not fit " + std::to_string(w) + "x" + std::to_string(h) + " frames: a calibration for another resolution?");
    }
  }
  if (w <= 0 || h <= 0) throw InputError(where + ": image_width / image_height are missing");
  c.camera.width = w;
  c.camera.height = h;
  return c;
}

std::vector<double> Data(const YAML::Node& node, const std::string& where, const std::string& field, std::size_t n) {
  if (!node || !node.IsMap() || !node["data"] || !node["data"].IsSequence()) throw InputError(where + ": field '" + field + ".data' is missing");
  std::vector<double> v;
  try {
    for (const auto& x : node["data"]) v.push_back(x.as<double>());
  } catch (const YAML::Exception&) {
    throw InputError(where + ": field '" + field + ".data' holds a non-number");
  }
  if (n && v.size() != n) throw InputError(where + ": field '" + field + ".data' has " + std::to_string(v.size()) + " numbers, expected " + std::to_string(n));
  return v;
}

CameraCalibration FromRos(const fs::path& path, const YAML::Node& doc) {
  const std::string where = path.string();
  CameraCalibration c;
  try {
    if (!doc["image_width"] || !doc["image_height"]) throw InputError(where + ": field 'image_width' or 'image_height' is missing");
    c.camera.width = doc["image_width"].as<int>();
    c.camera.height = doc["image_height"].as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(where + ": image_width / image_height must be whole numbers");
  }
  const auto k = Data(doc["camera_matrix"], where, "camera_matrix", 9);
  c.camera.fx = k[0];
  c.camera.cx = k[2];
  c.camera.fy = k[4];
  c.camera.cy = k[5];
  if (doc["distortion_coefficients"]) c.distortion = Data(doc["distortion_coefficients"], where, "distortion_coefficients", 0);
  if (doc["distortion_model"]) {
    std::string model;
    try {
      model = doc["distortion_model"].as<std::string>();
    } catch (const YAML::Exception&) {
      throw InputError(where + ": field 'distortion_model' is not a name");
    }
    if (model == "equidistant" || model == "fisheye") {
      c.fisheye = true;
    } else if (model != "plumb_bob" && model != "rational_polynomial" && !(model.empty() && c.distortion.empty())) {
      throw InputError(where + ": distortion_model '" + model + "' is not one match-online undoes (plumb_bob, rational_polynomial, equidistant)");
    }
  }
  return c;
}

}  // namespace

CameraCalibration ReadCameraCalibration(const fs::path& path, std::optional<std::pair<int, int>> fallback) {
  const std::string where = path.string();
  const std::string text = ReadFileBytes(path);
  CameraCalibration c;
  if (text.rfind("%YAML", 0) == 0 || text.find("<opencv_storage>") != std::string::npos) {
    c = FromOpenCv(path, fallback);
  } else {
    YAML::Node doc;
    try {
      doc = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      throw InputError(where + ": not an OpenCV or ROS calibration file (line " + std::to_string(e.mark.line + 1) + ": " + e.msg + ")");
    }
    if (!doc.IsMap() || !doc["camera_matrix"]) throw InputError(where + ": no camera_matrix (neither an OpenCV nor a ROS camera_info file)");
    c = FromRos(path, doc);
  }
  CheckCalibration(c, where);
  return c;
}

CameraIntrinsics StereoCalibration::rectified_camera() const {
  CameraIntrinsics c = left.camera;
  c.fx = P1(0, 0);
  c.fy = P1(1, 1);
  c.cx = P1(0, 2);
  c.cy = P1(1, 2);
  return c;
}

namespace {

bool IsRosCameraInfo(const fs::path& path) {
  const std::string text = ReadFileBytes(path);
  if (text.rfind("%YAML", 0) == 0 || text.find("<opencv_storage>") != std::string::npos) return false;
  try {
    const YAML::Node doc = YAML::Load(text);
    return doc.IsMap() && doc["camera_matrix"] && doc["projection_matrix"];
  } catch (const YAML::Exception&) {
    return false;
  }
}

// A ROS stereo pair: left and right camera_info, each with rectification_matrix (R1 / R2) and
// projection_matrix (P1 / P2; the right one's P[0][3] = -f b).
StereoCalibration FromRosPair(const fs::path& left, const fs::path& right, double units_per_metre) {
  StereoCalibration s;
  s.left = ReadCameraCalibration(left);
  s.right = ReadCameraCalibration(right);
  auto matrices = [](const fs::path& p, Eigen::Matrix3d* r, Eigen::Matrix<double, 3, 4>* pm) {
    const YAML::Node doc = YAML::Load(ReadFileBytes(p));
    const auto rv = Data(doc["rectification_matrix"], p.string(), "rectification_matrix", 9);
    const auto pv = Data(doc["projection_matrix"], p.string(), "projection_matrix", 12);
    for (int i = 0; i < 9; ++i) (*r)(i / 3, i % 3) = rv[std::size_t(i)];
    for (int i = 0; i < 12; ++i) (*pm)(i / 4, i % 4) = pv[std::size_t(i)];
  };
  matrices(left, &s.R1, &s.P1);
  matrices(right, &s.R2, &s.P2);
  s.P1.col(3) /= units_per_metre;
  s.P2.col(3) /= units_per_metre;
  if (s.left.camera.width != s.right.camera.width || s.left.camera.height != s.right.camera.height) {
    throw InputError(left.string() + " and " + right.string() + ": the two cameras' image sizes differ");
  }
  if (!(s.P2(0, 0) > 0)) throw InputError(right.string() + ": projection_matrix has no focal length");
  s.baseline_m = -s.P2(0, 3) / s.P2(0, 0);
  if (!(s.baseline_m >= 0.01 && s.baseline_m <= 5)) {
    throw InputError(right.string() + ": the baseline (-P[0][3] / P[0][0]) comes out as " + std::to_string(s.baseline_m) +
                     " m; is this the right camera's file, and T in the unit of --calib-units?");
  }
  // x_rect_right = x_rect_left - (b, 0, 0): the pair's R and T in the unrectified frames.
  s.R = s.R2.transpose() * s.R1;
  s.T = -s.baseline_m * s.R2.transpose().col(0);
  return s;
}

}  // namespace

StereoCalibration ReadStereoCalibration(const fs::path& intrinsics, const fs::path& extrinsics, double units_per_metre, std::pair<int, int> size) {
  if (!(units_per_metre > 0)) throw UsageError("--calib-units: must be a unit of length");
  if (IsRosCameraInfo(extrinsics)) {
    StereoCalibration s = FromRosPair(intrinsics, extrinsics, units_per_metre);
    if (s.left.fisheye || s.right.fisheye) throw InputError(intrinsics.string() + ": a stereo pair of equidistant (fisheye) cameras is not supported yet");
    s.rectified = s.R1.isIdentity(1e-9) && s.R2.isIdentity(1e-9) && !s.left.has_distortion() && !s.right.has_distortion();
    return s;
  }
  StereoCalibration s;
  s.left = ReadCameraCalibration(intrinsics, size);
  // The right camera: M2 / D2 of the same file.
  {
    const cv::FileStorage fs = OpenFileStorage(intrinsics, "OpenCV calibration file");
    const cv::Mat m2 = ReadMatrix(fs, "M2", intrinsics.string()), d2 = ReadMatrix(fs, "D2", intrinsics.string());
    if (m2.empty()) throw InputError(intrinsics.string() + ": M2 (the right camera matrix) is missing");
    if (m2.rows != 3 || m2.cols != 3) throw InputError(intrinsics.string() + ": M2 is " + std::to_string(m2.rows) + "x" + std::to_string(m2.cols) + ", not 3x3");
    s.right = s.left;
    SetFromCameraMatrix(m2, &s.right.camera);
    s.right.distortion.clear();
    for (int i = 0; i < int(d2.total()); ++i) s.right.distortion.push_back(d2.at<double>(i));
    CheckCalibration(s.right, intrinsics.string() + " (M2, D2)");
  }
  const std::string where = extrinsics.string();
  const cv::FileStorage fs = OpenFileStorage(extrinsics, "OpenCV extrinsics file");
  auto read = [&](const char* name, int rows, int cols) {
    const cv::Mat m = ReadMatrix(fs, name, where);
    if (m.empty()) throw InputError(where + ": field '" + std::string(name) + "' is missing");
    if (m.rows * m.cols != rows * cols) throw InputError(where + ": field '" + std::string(name) + "' is not " + std::to_string(rows) + "x" + std::to_string(cols));
    return m.reshape(1, rows);
  };
  auto to3 = [](const cv::Mat& m) {
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r(i, j) = m.at<double>(i, j);
    return r;
  };
  s.R = to3(read("R", 3, 3));
  const cv::Mat t = read("T", 3, 1);
  s.T = Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2)) / units_per_metre;
  s.R1 = to3(read("R1", 3, 3));
  s.R2 = to3(read("R2", 3, 3));
  const cv::Mat p1 = read("P1", 3, 4), p2 = read("P2", 3, 4);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      s.P1(i, j) = p1.at<double>(i, j);
      s.P2(i, j) = p2.at<double>(i, j);
    }
  s.P1.col(3) /= units_per_metre;
  s.P2.col(3) /= units_per_metre;
  for (const auto& [name, r] : {std::pair{"R", &s.R}, std::pair{"R1", &s.R1}, std::pair{"R2", &s.R2}}) {
    if (!r->allFinite() || !(*r * r->transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || !(r->determinant() > 0)) {
      throw InputError(where + ": field '" + std::string(name) + "' is not a rotation");
    }
  }
  for (const auto& [name, pm] : {std::pair{"P1", &s.P1}, std::pair{"P2", &s.P2}}) {
    if (!pm->allFinite() || !((*pm)(0, 0) > 0) || !((*pm)(1, 1) > 0)) throw InputError(where + ": field '" + std::string(name) + "' is not a projection (finite, focal lengths > 0)");
  }
  s.baseline_m = s.T.norm();
  if (!(s.baseline_m >= 0.01 && s.baseline_m <= 5)) {
    throw InputError(where + ": the baseline comes out as " + std::to_string(s.baseline_m) +
                     " m; give the unit of T with --calib-units (m, cm, mm)");
  }
  s.rectified = s.R1.isIdentity(1e-9) && s.R2.isIdentity(1e-9) && !s.left.has_distortion() && !s.right.has_distortion();
  return s;
}

}  // namespace protofind
