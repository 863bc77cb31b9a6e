#pragma once
// Procedural building blocks for the generated kitchen database: surfaces of revolution, swept
// tubes, boxes and extruded outlines, all in metres with Z up.
#include <Eigen/Core>
#include <vector>

#include "common/mesh.h"

namespace protofind::shapes {

// Revolves the (r, z) polyline about the z axis with `segments` steps. Profile points with
// r == 0 become single pole vertices, so that closed solids have no slivers.
Mesh Lathe(const std::vector<Eigen::Vector2d>& profile, int segments);
// A tube of the given radius (one per path point) swept along a 3D polyline.
Mesh Tube(const std::vector<Eigen::Vector3d>& path, const std::vector<double>& radius, int sides,
          bool caps = true);
Mesh Tube(const std::vector<Eigen::Vector3d>& path, double radius, int sides, bool caps = true);
// An axis-aligned box with the given centre and full size.
Mesh Box(const Eigen::Vector3d& center, const Eigen::Vector3d& size);
// A convex outline in the xy-plane (counter-clockwise) extruded from z0 to z1.
Mesh Extrude(const std::vector<Eigen::Vector2d>& outline, double z0, double z1);
// An ellipsoid with semi-axes a, b, c centred at `center`.
Mesh Ellipsoid(const Eigen::Vector3d& center, double a, double b, double c, int segments, int rings);
// Points of an arc in the xz-plane: centre (cx, cz), radii (ax, az), angles in radians.
std::vector<Eigen::Vector3d> ArcXZ(double cx, double cz, double ax, double az, double from, double to, int steps);

Mesh Moved(Mesh mesh, const Eigen::Vector3d& offset);
Mesh Rotated(Mesh mesh, double angle_z_rad);
Mesh Scaled(Mesh mesh, const Eigen::Vector3d& factors);
void Add(Mesh* into, const Mesh& part);
// Lowest point on z = 0, centred in x and y.
void StandOnPlane(Mesh* mesh);

}  // namespace protofind::shapes
