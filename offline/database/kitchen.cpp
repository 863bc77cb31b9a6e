#include "offline/database/kitchen.h"

#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>

#include "offline/database/shapes.h"

namespace protofind::kitchen {

using Eigen::Vector2d;
using Eigen::Vector3d;
using namespace shapes;

namespace {

int Segments(int detail) {
  static const int kSeg[] = {5, 7, 10, 14, 20, 30, 44, 64};
  return kSeg[std::clamp(detail, 0, 7)];
}
int Steps(int detail) { return 2 + detail + 2 * std::max(0, detail - 4); }  // points along curved profile pieces

// A wall of revolution: outer profile (r, z) from the bottom centre up to the rim, then the same
// offset inwards by `wall` back down to an inner floor at height `floor`.
Mesh Vessel(const std::vector<Vector2d>& outer, double wall, double floor, int segments) {
  std::vector<Vector2d> p = {{0.0, 0.0}};
  for (const auto& q : outer) p.push_back(q);
  const double rim_z = outer.back().y();
  for (auto it = outer.rbegin(); it != outer.rend(); ++it) {
    const double z = std::max(it->y(), floor);
    if (z > rim_z) continue;
    p.emplace_back(std::max(it->x() - wall, 0.2 * it->x()), it == outer.rbegin() ? rim_z : z);
    if (it->y() <= floor) break;
  }
  p.emplace_back(0.0, floor);
  return Lathe(p, segments);
}

// A straight or tapered cup-like profile from bottom radius r0 to rim radius r1 at height h,
// with a slight belly; n points.
std::vector<Vector2d> CupProfile(double r0, double r1, double h, double belly, int n) {
  std::vector<Vector2d> p;
  for (int i = 0; i <= n; ++i) {
    const double t = double(i) / n;
    p.emplace_back(r0 + (r1 - r0) * t + belly * std::sin(M_PI * t), h * t);
  }
  return p;
}

// A C-shaped handle on the +x side of a vessel of radius r, spanning heights z0..z1.
Mesh SideHandle(double r, double z0, double z1, double reach, double thickness, int detail) {
  const double zc = 0.5 * (z0 + z1), az = 0.5 * (z1 - z0);
  auto path = ArcXZ(r - 0.3 * thickness, zc, reach, az, -M_PI / 2, M_PI / 2, 4 + 2 * detail);
  return Tube(path, thickness, std::max(4, Segments(detail) / 3));
}

Mesh Mug(Rng& g, int d) {
  const double r = g.Uniform(0.036, 0.048), h = g.Uniform(0.085, 0.11);
  Mesh m = Vessel(CupProfile(r * g.Uniform(0.92, 1.0), r, h, g.Uniform(0.0, 0.004), Steps(d)),
                  g.Uniform(0.003, 0.006), g.Uniform(0.006, 0.012), Segments(d));
  Add(&m, SideHandle(r, h * 0.2, h * 0.85, g.Uniform(0.022, 0.032), g.Uniform(0.004, 0.0065), d));
  return m;
}

Mesh Cup(Rng& g, int d) {
  const double r1 = g.Uniform(0.042, 0.05), h = g.Uniform(0.05, 0.065);
  Mesh m = Vessel(CupProfile(r1 * g.Uniform(0.5, 0.62), r1, h, g.Uniform(0.002, 0.006), Steps(d)),
                  0.003, 0.006, Segments(d));
  Add(&m, SideHandle(r1 * 0.8, h * 0.35, h * 0.9, g.Uniform(0.014, 0.02), 0.0035, d));
  return m;
}

Mesh Glass(Rng& g, int d) {
  const double r1 = g.Uniform(0.032, 0.042), h = g.Uniform(0.1, 0.15);
  return Vessel(CupProfile(r1 * g.Uniform(0.72, 0.9), r1, h, 0.0, Steps(d) / 2 + 1), 0.0025,
                g.Uniform(0.008, 0.02), Segments(d));
}

Mesh Bowl(Rng& g, int d) {
  const double R = g.Uniform(0.07, 0.11), H = g.Uniform(0.045, 0.07), rf = R * g.Uniform(0.35, 0.5);
  std::vector<Vector2d> outer = {{rf, 0.0}, {rf, 0.008}};
  const int n = Steps(d) + 1;
  for (int i = 1; i <= n; ++i) {
    const double t = double(i) / n;
    outer.emplace_back(rf + (R - rf) * std::sin(t * M_PI / 2), 0.008 + (H - 0.008) * (1 - std::cos(t * M_PI / 2)));
  }
  return Vessel(outer, 0.004, 0.011, Segments(d));
}

Mesh Plate(Rng& g, int d) {
  const double R = g.Uniform(0.1, 0.14), h = g.Uniform(0.016, 0.026), rf = R * g.Uniform(0.55, 0.7);
  std::vector<Vector2d> p = {{0.0, 0.003}, {rf * 0.9, 0.003}, {rf * 0.9, 0.0}, {rf, 0.0}, {rf, 0.004}};
  const int n = Steps(d) / 2 + 1;
  for (int i = 1; i <= n; ++i) {
    const double t = double(i) / n;
    p.emplace_back(rf + (R - rf) * t, 0.004 + (h - 0.004) * t * t);
  }
  p.emplace_back(R - 0.004, h);
  p.emplace_back(rf, 0.007);
  p.emplace_back(0.0, 0.007);
  return Lathe(p, Segments(d) + 4);
}

Mesh CookingPot(Rng& g, int d) {
  const double r = g.Uniform(0.085, 0.12), h = g.Uniform(0.09, 0.15);
  Mesh m = Vessel(CupProfile(r, r, h, 0.0, Steps(d) / 2 + 1), 0.003, 0.005, Segments(d) + 4);
  const double hz = h * g.Uniform(0.75, 0.9);
  for (double side : {1.0, -1.0}) {
    // Loop handles, horizontal, on opposite sides.
    std::vector<Vector3d> path;
    const int n = 4 + d;
    for (int i = 0; i <= n; ++i) {
      const double a = -M_PI / 2 + M_PI * i / n;
      path.emplace_back(side * (r - 0.003 + 0.025 * std::cos(a)), 0.03 * std::sin(a), hz);
    }
    Add(&m, Tube(path, 0.005, std::max(4, Segments(d) / 3)));
  }
  if (g.Uniform() < 0.5) {  // a lid resting on the rim, with a knob
    std::vector<Vector2d> lid = {{0.0, h}, {r + 0.004, h}};
    const int n = Steps(d);
    for (int i = 1; i <= n; ++i) {
      const double t = double(i) / n;
      lid.emplace_back((r + 0.004) * std::cos(t * M_PI / 2), h + 0.025 * std::sin(t * M_PI / 2));
    }
    lid.back().x() = 0.0;
    Add(&m, Lathe(lid, Segments(d) + 4));
    Add(&m, Tube({{0, 0, h + 0.024}, {0, 0, h + 0.045}}, 0.01, std::max(4, Segments(d) / 2)));
  }
  return m;
}

Mesh FryingPan(Rng& g, int d) {
  const double R = g.Uniform(0.1, 0.14), h = g.Uniform(0.035, 0.05), r0 = R * g.Uniform(0.75, 0.85);
  Mesh m = Vessel({{r0, 0.0}, {0.5 * (r0 + R), h * 0.5}, {R, h}}, 0.004, 0.004, Segments(d) + 4);
  const double L = g.Uniform(0.16, 0.24);
  std::vector<Vector3d> path;
  for (int i = 0; i <= 2 + d / 2; ++i) {
    const double t = double(i) / (2 + d / 2);
    path.emplace_back(R - 0.005 + L * t, 0.0, h * 0.8 + 0.025 * t);
  }
  Add(&m, Tube(path, g.Uniform(0.008, 0.012), std::max(4, Segments(d) / 2)));
  return m;
}

Mesh Bottle(Rng& g, int d) {
  const double r = g.Uniform(0.028, 0.042), h = g.Uniform(0.2, 0.3), rn = g.Uniform(0.010, 0.014);
  const double hb = h * g.Uniform(0.55, 0.7), hs = h * g.Uniform(0.1, 0.18);
  std::vector<Vector2d> p = {{0.0, 0.0}, {r * 0.9, 0.0}, {r, 0.01}, {r, hb}};
  const int n = Steps(d);
  for (int i = 1; i <= n; ++i) {
    const double t = double(i) / n;
    p.emplace_back(r + (rn - r) * (0.5 - 0.5 * std::cos(M_PI * t)), hb + hs * t);
  }
  p.emplace_back(rn, h - 0.015);
  p.emplace_back(rn * 1.15, h - 0.015);
  p.emplace_back(rn * 1.15, h);
  p.emplace_back(0.0, h);
  return Lathe(p, Segments(d));
}

Mesh Pitcher(Rng& g, int d) {
  const double r = g.Uniform(0.055, 0.07), h = g.Uniform(0.18, 0.23);
  std::vector<Vector2d> outer = CupProfile(r * 0.9, r * 0.85, h, r * 0.25, Steps(d) + 1);
  Mesh m = Vessel(outer, 0.004, 0.008, Segments(d) + 2);
  // A pouring lip: pull the rim out on +x.
  for (auto& v : m.vertices) {
    if (v.z() > h * 0.85) {
      const double a = std::atan2(v.y(), v.x());
      const double pull = std::max(0.0, std::cos(a)) * (v.z() - h * 0.85) / (h * 0.15);
      v.x() += 0.02 * pull * pull;
    }
  }
  Mesh handle = SideHandle(r * 0.95, h * 0.3, h * 0.9, g.Uniform(0.04, 0.055), 0.007, d);
  Add(&m, Rotated(handle, M_PI));
  return m;
}

Mesh Teapot(Rng& g, int d) {
  const double R = g.Uniform(0.07, 0.09), H = g.Uniform(0.1, 0.13), ro = R * 0.45;
  std::vector<Vector2d> body = {{0.0, 0.0}};
  const int n = Steps(d) + 2;
  for (int i = 1; i <= n; ++i) {
    const double phi = M_PI * 0.85 * i / n;
    body.emplace_back(std::max(ro, R * std::sin(phi + 0.15 * M_PI)), H * 0.5 * (1 - std::cos(phi + 0.15 * M_PI)) - H * 0.5 * (1 - std::cos(0.15 * M_PI)));
  }
  const double top = body.back().y();
  body.emplace_back(0.0, top);
  Mesh m = Lathe(body, Segments(d) + 2);
  Add(&m, Ellipsoid({0, 0, top}, ro * 1.05, ro * 1.05, 0.02, Segments(d), Steps(d)));
  Add(&m, Tube({{0, 0, top + 0.015}, {0, 0, top + 0.03}}, 0.008, std::max(4, Segments(d) / 2)));
  std::vector<Vector3d> spout;
  std::vector<double> radius;
  for (int i = 0; i <= 3 + d; ++i) {
    const double t = double(i) / (3 + d);
    spout.emplace_back(R * 0.8 + R * 0.75 * t, 0.0, top * 0.3 + top * 0.75 * t * t);
    radius.push_back(0.016 - 0.008 * t);
  }
  Add(&m, Tube(spout, radius, std::max(4, Segments(d) / 2)));
  Add(&m, Rotated(SideHandle(R * 0.9, top * 0.25, top * 0.85, 0.045, 0.006, d), M_PI));
  return m;
}

Mesh Knife(Rng& g, int d) {
  const double L = g.Uniform(0.11, 0.19), w = g.Uniform(0.018, 0.032), t = 0.0025, Lh = g.Uniform(0.09, 0.12);
  Mesh m = Extrude({{0, -w / 2}, {L * 0.8, -w / 2}, {L, -w * 0.35}, {L * 0.6, w / 2}, {0, w / 2}}, 0.004, 0.004 + t);
  Add(&m, Box({-Lh / 2, 0, 0.0055}, {Lh, w * 0.7, 0.011}));
  (void)d;
  return m;
}

Mesh Fork(Rng& g, int d) {
  const double Lh = g.Uniform(0.11, 0.14), wh = g.Uniform(0.012, 0.018), Lt = g.Uniform(0.035, 0.05);
  const double wt = g.Uniform(0.022, 0.028);
  Mesh m = Box({-Lh / 2, 0, 0.002}, {Lh, wh, 0.004});
  Add(&m, Extrude({{0, -wh / 2}, {0.025, -wt / 2}, {0.025, wt / 2}, {0, wh / 2}}, 0.0, 0.004));
  const int tines = 4;
  for (int i = 0; i < tines; ++i) {
    const double y = -wt / 2 + wt * (i + 0.5) / tines;
    Add(&m, Box({0.025 + Lt / 2, y, 0.002 + 0.002 * d / 7.0}, {Lt, wt / tines * 0.55, 0.004}));
  }
  return m;
}

Mesh Spoon(Rng& g, int d) {
  const double Lh = g.Uniform(0.11, 0.14), a = g.Uniform(0.028, 0.036), b = g.Uniform(0.018, 0.024);
  Mesh m = Box({-Lh / 2, 0, 0.009}, {Lh, g.Uniform(0.009, 0.014), 0.003});
  // The bowl: the lower half of an ellipsoid, open at the top.
  std::vector<Vector2d> p;
  const int n = Steps(d) + 1;
  for (int i = 0; i <= n; ++i) {
    const double phi = M_PI / 2 * i / n;
    p.emplace_back(std::sin(phi), 1.0 - std::cos(phi));
  }
  Add(&m, Moved(Scaled(Lathe(p, Segments(d)), {a, b, 0.01}), {a, 0, 0}));
  return m;
}

// ---- other meanings of the words -----------------------------------------------------------

Mesh Trophy(Rng& g, int d) {  // "cup", "bowl"
  const double r = g.Uniform(0.05, 0.08), hb = g.Uniform(0.08, 0.12);
  Mesh m = Box({0, 0, 0.02}, {r * 1.6, r * 1.6, 0.04});
  Add(&m, Tube({{0, 0, 0.04}, {0, 0, 0.04 + hb}}, 0.012, std::max(4, Segments(d) / 2)));
  Mesh cup = Vessel(CupProfile(r * 0.3, r, r * 1.3, r * 0.2, Steps(d)), 0.003, 0.01, Segments(d));
  Add(&m, Moved(cup, {0, 0, 0.04 + hb}));
  for (double s : {1.0, -1.0}) {
    Add(&m, Rotated(SideHandle(r, hb + 0.04 + r * 0.3, hb + 0.04 + r * 1.2, r * 0.5, 0.005, d), s > 0 ? 0 : M_PI));
  }
  return m;
}

Mesh Bust(Rng& g, int d) {  // "mug" (a face)
  const double s = g.Uniform(0.1, 0.14);
  Mesh m = Box({0, 0, s * 0.15}, {s * 1.4, s * 1.0, s * 0.3});
  Add(&m, Tube({{0, 0, s * 0.3}, {0, 0, s * 0.55}}, s * 0.22, Segments(d)));
  Add(&m, Ellipsoid({0, 0, s * 0.95}, s * 0.38, s * 0.44, s * 0.5, Segments(d), Steps(d) + 2));
  Add(&m, Ellipsoid({0, s * 0.42, s * 0.9}, s * 0.06, s * 0.1, s * 0.1, Segments(d) / 2 + 3, Steps(d)));
  return m;
}

Mesh GlassPane(Rng& g, int d) {  // "glass"
  const double w = g.Uniform(0.4, 0.8), h = g.Uniform(0.5, 1.0), f = 0.04;
  Mesh m = Box({0, 0, h / 2}, {w, 0.006, h});
  Add(&m, Box({0, 0, f / 2}, {w + 2 * f, 0.05, f}));
  Add(&m, Box({0, 0, h - f / 2}, {w + 2 * f, 0.05, f}));
  Add(&m, Box({-w / 2 - f / 2, 0, h / 2}, {f, 0.05, h}));
  Add(&m, Box({w / 2 + f / 2, 0, h / 2}, {f, 0.05, h}));
  if (d > 3) Add(&m, Box({0, 0, h / 2}, {0.02, 0.04, h}));
  return m;
}

Mesh BottleRocket(Rng& g, int d) {  // "bottle"
  const double r = g.Uniform(0.03, 0.05), h = g.Uniform(0.3, 0.5);
  std::vector<Vector2d> p = {{0, 0.0}, {r, 0.0}, {r, h * 0.75}, {0, h}};
  Mesh m = Lathe(p, Segments(d));
  for (int i = 0; i < 3; ++i) {
    Add(&m, Rotated(Extrude({{r * 0.8, -0.002}, {r * 3.0, -0.002}, {r * 3.0, 0.002}, {r * 0.8, 0.002}}, 0.0, h * 0.25), 2 * M_PI * i / 3));
  }
  return m;
}

Mesh Ballplayer(Rng& g, int d) {  // "pitcher" (baseball)
  const double s = g.Uniform(0.25, 0.4);
  Mesh m = Box({-s * 0.08, 0, s * 0.22}, {s * 0.1, s * 0.12, s * 0.44});
  Add(&m, Box({s * 0.08, 0, s * 0.22}, {s * 0.1, s * 0.12, s * 0.44}));
  Add(&m, Box({0, 0, s * 0.62}, {s * 0.32, s * 0.18, s * 0.36}));
  Add(&m, Ellipsoid({0, 0, s * 0.9}, s * 0.1, s * 0.1, s * 0.12, Segments(d), Steps(d)));
  Add(&m, Tube({{s * 0.16, 0, s * 0.78}, {s * 0.35, 0, s * 0.95}, {s * 0.4, 0, s * 1.1}}, s * 0.04, 6));
  Add(&m, Tube({{-s * 0.16, 0, s * 0.78}, {-s * 0.3, s * 0.1, s * 0.6}}, s * 0.04, 6));
  return m;
}

Mesh FlowerPot(Rng& g, int d) {  // "pot"
  const double r = g.Uniform(0.06, 0.1), h = g.Uniform(0.08, 0.14);
  Mesh m = Vessel(CupProfile(r * 0.7, r, h, 0.0, 2), 0.006, 0.01, Segments(d));
  Add(&m, Tube({{0, 0, h * 0.8}, {0, 0, h * 1.6}}, 0.005, 5));
  Add(&m, Ellipsoid({0, 0, h * 2.0}, r * 1.4, r * 1.3, r * 1.1, Segments(d), Steps(d) + 1));
  return m;
}

Mesh LicencePlate(Rng& g, int d) {  // "plate"
  const double w = g.Uniform(0.3, 0.52), h = g.Uniform(0.11, 0.15);
  Mesh m = Box({0, 0, h / 2}, {w, 0.004, h});
  const int letters = 5 + d / 2;
  for (int i = 0; i < letters; ++i) {
    Add(&m, Box({-w * 0.4 + w * 0.8 * (i + 0.5) / letters, 0.003, h / 2}, {w * 0.6 / letters, 0.004, h * 0.6}));
  }
  return m;
}

Mesh TuningFork(Rng& g, int d) {  // "fork"
  const double L = g.Uniform(0.08, 0.12), gap = g.Uniform(0.01, 0.016);
  Mesh m = Tube({{0, 0, 0}, {0, 0, L * 0.6}}, 0.004, 6);
  auto prong = ArcXZ(0, L * 0.6, gap, gap, M_PI, 0, 6 + d);
  Add(&m, Tube(prong, 0.0035, 6, false));
  Add(&m, Tube({{-gap, 0, L * 0.6}, {-gap, 0, L * 1.6}}, 0.0035, 6));
  Add(&m, Tube({{gap, 0, L * 0.6}, {gap, 0, L * 1.6}}, 0.0035, 6));
  return m;
}

Mesh BikeFork(Rng& g, int d) {  // "fork"
  const double L = g.Uniform(0.35, 0.45), w = g.Uniform(0.1, 0.13);
  Mesh m = Box({0, 0, L}, {w + 0.04, 0.05, 0.03});
  Add(&m, Tube({{0, 0, L}, {0, 0, L + 0.2}}, 0.014, Segments(d)));
  for (double s : {-0.5, 0.5}) Add(&m, Tube({{s * w, 0, L}, {s * w, 0.03, 0.0}}, 0.015, Segments(d)));
  return m;
}

Mesh SpoonLure(Rng& g, int d) {  // "spoon" (fishing)
  const double a = g.Uniform(0.02, 0.035);
  std::vector<Vector2d> p;
  for (int i = 0; i <= 3 + d; ++i) {
    const double phi = M_PI / 2 * i / (3 + d);
    p.emplace_back(std::sin(phi), 0.3 * (1.0 - std::cos(phi)));
  }
  Mesh m = Scaled(Lathe(p, Segments(d)), {a, a * 0.45, a});
  auto ring = ArcXZ(a * 1.15, 0.003, 0.006, 0.006, 0, 2 * M_PI, 8);
  Add(&m, Tube(ring, 0.001, 4, false));
  auto hook = ArcXZ(-a * 1.3, 0.01, 0.01, 0.012, -M_PI / 2, M_PI, 6 + d);
  Add(&m, Tube(hook, 0.0012, 4));
  return m;
}

Mesh SuperBowlTrophy(Rng& g, int d) {  // "bowl"
  const double s = g.Uniform(0.25, 0.35);
  Mesh m = Lathe({{0, 0}, {s * 0.16, 0}, {s * 0.12, s * 0.2}, {s * 0.03, s * 0.6}, {0, s * 0.6}}, Segments(d));
  Mesh ball = Scaled(Ellipsoid({0, 0, 0}, 1, 1, 1, Segments(d), Steps(d)), {s * 0.11, s * 0.07, s * 0.07});
  Add(&m, Moved(Rotated(ball, 0.3), {0, 0, s * 0.66}));
  return m;
}

// ---- scenes that hold the object -----------------------------------------------------------

Mesh Stove(Rng& g, int d, const std::function<Mesh(Rng&, int)>& on_top) {
  const double w = g.Uniform(0.55, 0.75), h = g.Uniform(0.85, 0.92);
  Mesh m = Box({0, 0, h / 2}, {w, w, h});
  Add(&m, Box({0, -w / 2 - 0.01, h * 0.45}, {w * 0.8, 0.02, h * 0.5}));  // oven door
  for (int i = 0; i < 4; ++i) {
    const Vector3d at(((i % 2) - 0.5) * w * 0.5, ((i / 2) - 0.5) * w * 0.5, h);
    Add(&m, Moved(Lathe({{0, 0}, {w * 0.12, 0}, {w * 0.12, 0.01}, {0, 0.01}}, Segments(d)), at));
  }
  Mesh item = on_top(g, d);
  Add(&m, Moved(item, {-w * 0.25, -w * 0.25, h + 0.01}));
  if (g.Uniform() < 0.5) Add(&m, Box({0, w / 2 - 0.05, h + 0.05}, {w, 0.1, 0.1}));  // back panel
  return m;
}

Mesh Shelf(Rng& g, int d, const std::function<Mesh(Rng&, int)>& item, int count) {
  const double w = g.Uniform(0.6, 0.9), depth = 0.3, h = g.Uniform(0.6, 0.9);
  Mesh m = Box({-w / 2, 0, h / 2}, {0.02, depth, h});
  Add(&m, Box({w / 2, 0, h / 2}, {0.02, depth, h}));
  for (int k = 0; k < 3; ++k) Add(&m, Box({0, 0, h * k / 2.0 + 0.01}, {w, depth, 0.02}));
  Add(&m, Box({0, depth / 2, h / 2}, {w, 0.01, h}));
  for (int i = 0; i < count; ++i) {
    Mesh it = item(g, std::max(0, d - 2));
    StandOnPlane(&it);
    Add(&m, Moved(it, {-w * 0.35 + w * 0.7 * i / std::max(1, count - 1), 0, (i % 2) * h / 2.0 + 0.02}));
  }
  return m;
}

Mesh Table(Rng& g, int d, const std::function<Mesh(Rng&, int)>& item, int count) {
  const double w = g.Uniform(0.8, 1.2), depth = g.Uniform(0.6, 0.8), h = g.Uniform(0.7, 0.78);
  Mesh m = Box({0, 0, h - 0.015}, {w, depth, 0.03});
  for (int i = 0; i < 4; ++i) {
    Add(&m, Box({((i % 2) - 0.5) * (w - 0.08), ((i / 2) - 0.5) * (depth - 0.08), (h - 0.03) / 2}, {0.05, 0.05, h - 0.03}));
  }
  for (int i = 0; i < count; ++i) {
    Mesh it = Rotated(item(g, std::max(0, d - 2)), g.Uniform(0, 2 * M_PI));
    StandOnPlane(&it);
    Add(&m, Moved(it, {g.Uniform(-0.35, 0.35) * w, g.Uniform(-0.3, 0.3) * depth, h}));
  }
  return m;
}

using Builder = std::function<Mesh(Rng&, int)>;

const std::map<std::string, Builder>& Builders() {
  static const std::map<std::string, Builder> kBuilders = {
      {"mug", Mug}, {"cup", Cup}, {"glass", Glass}, {"bowl", Bowl}, {"plate", Plate},
      {"cooking pot", CookingPot}, {"frying pan", FryingPan}, {"bottle", Bottle},
      {"pitcher", Pitcher}, {"teapot", Teapot}, {"knife", Knife}, {"fork", Fork}, {"spoon", Spoon},
      {"trophy", Trophy}, {"bust", Bust}, {"glass pane", GlassPane}, {"bottle rocket", BottleRocket},
      {"ballplayer", Ballplayer}, {"flower pot", FlowerPot}, {"licence plate", LicencePlate},
      {"tuning fork", TuningFork}, {"bike fork", BikeFork}, {"spoon lure", SpoonLure},
      {"super bowl trophy", SuperBowlTrophy},
      {"stove with cooking pot", [](Rng& g, int d) { return Stove(g, d, CookingPot); }},
      {"stove with frying pan", [](Rng& g, int d) { return Stove(g, d, FryingPan); }},
      {"stove with teapot", [](Rng& g, int d) { return Stove(g, d, Teapot); }},
      {"shelf with plates", [](Rng& g, int d) { return Shelf(g, d, Plate, 5); }},
      {"shelf with bowls", [](Rng& g, int d) { return Shelf(g, d, Bowl, 4); }},
      {"shelf with bottles", [](Rng& g, int d) { return Shelf(g, d, Bottle, 6); }},
      {"shelf with glasses", [](Rng& g, int d) { return Shelf(g, d, Glass, 6); }},
      {"table with mugs", [](Rng& g, int d) { return Table(g, d, Mug, 3); }},
      {"table with cups", [](Rng& g, int d) { return Table(g, d, Cup, 4); }},
      {"table with pitcher", [](Rng& g, int d) { return Table(g, d, Pitcher, 1); }},
      {"table with cutlery", [](Rng& g, int d) {
         return Table(g, d, [](Rng& h, int e) { Mesh k = Knife(h, e); Add(&k, Moved(Fork(h, e), {0, 0.05, 0})); Add(&k, Moved(Spoon(h, e), {0, -0.05, 0})); return k; }, 2);
       }},
  };
  return kBuilders;
}

}  // namespace

const std::vector<std::string>& ObjectClasses() {
  static const std::vector<std::string> k = {"mug", "cup", "glass", "bowl", "plate", "cooking pot", "frying pan",
                                             "bottle", "pitcher", "teapot", "knife", "fork", "spoon"};
  return k;
}

const std::vector<std::string>& OtherShapes() {
  static const std::vector<std::string> k = [] {
    std::vector<std::string> out;
    const auto& objects = ObjectClasses();
    for (const auto& [name, b] : Builders()) {
      if (std::find(objects.begin(), objects.end(), name) == objects.end()) out.push_back(name);
    }
    return out;
  }();
  return k;
}

Mesh Build(const std::string& kind, Rng& rng, int detail) {
  const auto& b = Builders();
  auto it = b.find(kind);
  if (it == b.end()) throw std::invalid_argument("unknown shape kind '" + kind + "'");
  Mesh m = it->second(rng, std::clamp(detail, 0, 7));
  StandOnPlane(&m);
  return m;
}

}  // namespace protofind::kitchen
