#include "online/search/gradient_pyramid.h"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "common/error.h"

namespace protofind {

void GradientPyramidOptions::Check() const {
  if (levels < 1 || levels > 10) throw UsageError("levels: " + std::to_string(levels) + " is outside [1, 10]");
  if (!(min_contrast >= 0.f)) throw UsageError("min_contrast: must be >= 0");
}

int OrientationBin(double angle_rad) {
  double a = std::fmod(angle_rad, M_PI);
  if (a < 0) a += M_PI;
  return int(std::floor(a / (M_PI / kOrientationBins) + 0.5)) % kOrientationBins;
}

namespace {

// atan2 to about 1e-5 rad (a minimax polynomial of atan on [0, 1] and the octant symmetries):
// several times faster than std::atan2, and far finer than any use of the angle needs.
double FastAtan2(float y, float x) {
  const double ax = std::abs(double(x)), ay = std::abs(double(y));
  if (ax == 0 && ay == 0) return 0;
  const bool swap = ay > ax;
  const double z = swap ? ax / ay : ay / ax, z2 = z * z;
  double a = z * (0.99997726 + z2 * (-0.33262347 + z2 * (0.19354346 + z2 * (-0.11643287 + z2 * (0.05265332 + z2 * -0.01172120)))));
  if (swap) a = M_PI_2 - a;
  if (x < 0) a = M_PI - a;
  return y < 0 ? -a : a;
}

GradientLevel Gradients(const cv::Mat& image, float min_contrast) {
  GradientLevel level;
  std::vector<cv::Mat> channels;
  cv::split(image, channels);
  cv::Mat best_dx, best_dy, best_mag;
  for (const cv::Mat& c : channels) {
    cv::Mat dx, dy;
    // Divided by 8 so that a step of h grey levels gives a magnitude of about h / 2 per pixel
    // over the 3-pixel Sobel support, independent of the kernel's weights.
    cv::Sobel(c, dx, CV_32F, 1, 0, 3, 1.0 / 8.0);
    cv::Sobel(c, dy, CV_32F, 0, 1, 3, 1.0 / 8.0);
    cv::Mat mag;
    cv::magnitude(dx, dy, mag);
    if (best_mag.empty()) {
      best_dx = dx;
      best_dy = dy;
      best_mag = mag;
    } else {
      const cv::Mat stronger = mag > best_mag;
      dx.copyTo(best_dx, stronger);
      dy.copyTo(best_dy, stronger);
      mag.copyTo(best_mag, stronger);
    }
  }
  level.magnitude = best_mag;
  level.angle.create(image.size(), CV_32F);
  level.bins.create(image.size(), CV_8U);
  level.direction.create(image.size(), CV_32FC2);
  for (int y = 0; y < image.rows; ++y) {
    float* d = level.direction.ptr<float>(y);
    const float* gx = best_dx.ptr<float>(y);
    const float* gy = best_dy.ptr<float>(y);
    const float* m = best_mag.ptr<float>(y);
    float* a = level.angle.ptr<float>(y);
    uchar* b = level.bins.ptr<uchar>(y);
    for (int x = 0; x < image.cols; ++x) {
      double t = FastAtan2(gy[x], gx[x]);
      if (t < 0) t += M_PI;
      if (t >= M_PI) t -= M_PI;
      a[x] = float(t);
      const bool strong = m[x] >= min_contrast && m[x] > 0.f;
      b[x] = strong ? uchar(1u << OrientationBin(t)) : uchar(0);
      d[2 * x] = strong ? gx[x] / m[x] : 0.f;
      d[2 * x + 1] = strong ? gy[x] / m[x] : 0.f;
    }
  }
  return level;
}

}  // namespace

std::vector<GradientLevel> BuildGradientPyramid(const cv::Mat& image, const GradientPyramidOptions& options) {
  options.Check();
  if (image.empty()) throw InputError("gradient pyramid: the image is empty");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw InputError("gradient pyramid: expected an 8-bit grey or BGR image, got type " + std::to_string(image.type()));
  }
  std::vector<GradientLevel> out;
  cv::Mat current = image;
  for (int l = 0; l < options.levels; ++l) {
    out.push_back(Gradients(current, options.min_contrast));
    if (current.cols / 2 < 8 || current.rows / 2 < 8) break;
    cv::Mat next;
    cv::pyrDown(current, next);
    current = next;
  }
  return out;
}

}  // namespace protofind
