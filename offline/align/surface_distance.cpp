#include "offline/align/surface_distance.h"

#include "offline/render/embree_scene.h"

#include <cmath>
#include <limits>

#include "common/error.h"

namespace protofind {

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  // Voronoi regions of the vertices, then of the edges, else the face (barycentric tests).
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return a;  // degenerate triangle
  return a + ab * (vb / denom) + ac * (vc / denom);
}

struct SurfaceDistance::Impl {
  Mesh mesh;
  EmbreeScene embree;
};

namespace {

struct Query {
  const Mesh* mesh;
  Eigen::Vector3d point;
  double best_squared;
};

bool Visit(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<Query*>(args->userPtr);
  const auto& f = q->mesh->faces[args->primID];
  const Eigen::Vector3d c = ClosestPointOnTriangle(q->point, q->mesh->vertices[f[0]], q->mesh->vertices[f[1]], q->mesh->vertices[f[2]]);
  const double d2 = (c - q->point).squaredNorm();
  if (d2 < q->best_squared) {
    q->best_squared = d2;
    args->query->radius = float(std::sqrt(d2)) * 1.0001f + 1e-9f;  // shrink the search
    return true;
  }
  return false;
}

}  // namespace

SurfaceDistance::SurfaceDistance(const Mesh& mesh) : impl_(std::make_unique<Impl>()) {
  ValidateMesh(mesh, "surface distance");
  impl_->mesh = mesh;
  impl_->embree.Add(mesh, 0);
  impl_->embree.Commit();
}

SurfaceDistance::~SurfaceDistance() = default;

double SurfaceDistance::operator()(const Eigen::Vector3d& point) const {
  Query q{&impl_->mesh, point, std::numeric_limits<double>::infinity()};
  RTCPointQuery query;
  query.x = float(point.x());
  query.y = float(point.y());
  query.z = float(point.z());
  query.time = 0.f;
  query.radius = std::numeric_limits<float>::infinity();
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(impl_->embree.scene(), &query, &context, Visit, &q);
  return std::sqrt(q.best_squared);
}

}  // namespace protofind
