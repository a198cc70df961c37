#pragma once
// What the preview baker's CPU math (math.cpp) gives its keys, plan and run: vectors of the world
// (world units, +y up), the teapot's buffer for compute/preview.glsl, and the scene's parameters
// for the kernels.
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "kiln/bakers/preview/preview.h"

namespace kiln::bakers {

inline constexpr double kPi = 3.14159265358979323846;

// Vector arithmetic, in double.
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 add_scaled(const Vec3& a, const Vec3& b, double s) {
  return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]};
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double length(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
inline Vec3 scaled(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

// Floats of compute/preview.glsl's Teapot buffer.
std::uint64_t teapot_floats();
// The teapot's buffer: control points, then boxes that hold each patch and each of its cells
// (the convex hulls of their control points, so they hold the surface).
std::vector<float> teapot_buffer();

// A vector (and w) as a kernel's vec4.
inline void put(shader::vec4& dst, const Vec3& v, double w = 0) {
  for (int k = 0; k < 3; ++k) dst[k] = float(v[k]);
  dst[3] = float(w);
}

// Where a scene's object is, roughly: the centre and radius of a sphere around it.
std::pair<Vec3, double> bounding_sphere(const PreviewScene& s);

// The kernels' scene for a grid of grid_w x grid_h samples: the camera's frame, the object, its
// optics and the environment's turn. Throws (exit 3) where the view has no direction or orientation.
shader::PreviewParams scene_params(const PreviewScene& s, int grid_w, int grid_h);

// "(x, y, z)", for headers and messages.
std::string vec_text(const Vec3& v);

}  // namespace kiln::bakers
