#pragma once
// Preview renders: an analytic object (sphere, torus, plane, the Utah teapot) in an environment
// map, ray-cast in two compute passes (compute/preview_geometry.comp, then preview_shade.comp):
// mirror, diffuse or glass, optionally bump-mapped. docs/CONVENTIONS.md has every formula.
#include <array>
#include <optional>
#include <vector>

#include "kiln/bakers/baker.h"
#include "kiln/bakers/envmap.h"
#include "kiln/io/image.h"

namespace kiln::gpu {
class Context;
}

namespace kiln::bakers {

// Numbered as compute/preview.glsl and preview_shade.comp number them.
enum class PreviewObject { Sphere = 0, Torus = 1, Plane = 2, Teapot = 3 };
enum class PreviewMaterial { Mirror = 0, Diffuse = 1, Glass = 2 };
enum class BumpMethod { None = 0, Blinn = 1, Exact = 2 };
enum class GlassThickness { ViewRay = 0, Thin = 1 };

using Vec3 = std::array<double, 3>;

struct PreviewCamera {
  Vec3 eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};  // world units, +y up
  bool orthographic = false;
  double fov_degrees = 35;  // perspective: vertical field of view
  double ortho_height = 2;  // orthographic: the view's height, world units
};

struct PreviewScene {
  PreviewObject object = PreviewObject::Sphere;
  double size_a = 1, size_b = 0.4;  // sphere radius; torus major and tube radii; plane width, depth
  PreviewCamera camera;
  int width = 512, height = 512;  // pixels
  int samples_per_axis = 1;       // K x K samples per pixel, averaged
  PreviewMaterial material = PreviewMaterial::Mirror;
  Vec3 tint{1, 1, 1};
  double ior = 1.5;
  bool schlick = false;
  GlassThickness thickness = GlassThickness::ViewRay;
  int refine_steps = 2;  // ViewRay: steps from the marched way out to the far surface's tangent plane
  BumpMethod bump = BumpMethod::None;
  double bump_scale = 1;
  std::array<double, 2> uv_repeat{1, 1};
  double env_rotate_degrees = 0;   // yaw of the environment about +y, as envmap's rotate
  std::optional<Vec3> background;  // shown where rays miss; default the environment
};

// The surface's bump map: per texel D (world units), dD/du and dD/dv (per unit of the map's own
// texture coordinate), interleaved; repeats over the surface's (u, v) by uv_repeat.
struct BumpTexels {
  int width = 0, height = 0;
  std::vector<float> d_du_dv;
};

// The first pass's offscreen buffer, one entry per sample (4 floats each): the nearest crossing's
// outward normal and distance (distance -1: no hit), the farthest one's, and (u, v, patch, 0).
struct PreviewGBuffer {
  int width = 0, height = 0;
  std::vector<float> front, back, surface;
};

struct PreviewRender {
  io::Image colour;  // R G B A (A: the pixel's coverage by the object)
  io::Image aovs;    // N.X N.Y N.Z (shading normal) Z (distance) F (Fresnel reflectance) U V, per pixel
  double gpu_ms = 0;
  PreviewGBuffer gbuffer;  // when asked for
};

// The most samples (width x height x K^2) one render takes: each pass buffer is one binding.
std::uint64_t preview_sample_limit(const gpu::Context& ctx);

// Renders `scene` in `environment` (laid out as `layout`, 1 to 4 channels). `bump` is required
// when scene.bump is not None.
PreviewRender render_preview(gpu::Context& ctx, const PreviewScene& scene, const io::Image& environment,
                             const EnvLayout& layout, const BumpTexels* bump = nullptr, bool keep_gbuffer = false);

// Irradiance / pi of an environment as 9 spherical-harmonic coefficients per colour channel
// (order 2, Ramamoorthi and Hanrahan 2001; basis order as preview_shade.comp evaluates it), from
// its lat-long resampling `latlong` (SPEC section 3's gl convention).
std::array<Vec3, 9> irradiance_coefficients(const io::Image& latlong);

Baker preview_baker();

}  // namespace kiln::bakers
