#pragma once
// Preview renders: an analytic object (sphere, torus, plane, the Utah teapot) in an environment
// map, ray-cast in two compute passes (compute/preview_geometry.comp, then preview_shade.comp;
// contract: compute/preview_shared.h): mirror, diffuse or glass, optionally bump-mapped.
// docs/CONVENTIONS.md has every formula.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "compute/preview_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/environment/environment.h"
#include "kiln/core/enum_table.h"
#include "kiln/io/display.h"
#include "kiln/io/image.h"

namespace kiln::gpu {
class Context;
}

namespace kiln::bakers {

// With the kernels' numbers.
enum class PreviewObject {
  Sphere = shader::OBJECT_SPHERE,
  Torus = shader::OBJECT_TORUS,
  Plane = shader::OBJECT_PLANE,
  Teapot = shader::OBJECT_TEAPOT,
};
enum class PreviewMaterial {
  Mirror = shader::MATERIAL_MIRROR,
  Diffuse = shader::MATERIAL_DIFFUSE,
  Glass = shader::MATERIAL_GLASS,
  Pbr = shader::MATERIAL_PBR,
};
enum class BumpMethod {
  None = shader::PREVIEW_BUMP_NONE,
  Blinn = shader::PREVIEW_BUMP_BLINN,
  Exact = shader::PREVIEW_BUMP_EXACT,
};
enum class GlassThickness { ViewRay = shader::THICKNESS_RAY, Thin = shader::THICKNESS_THIN };

// The words of keys object, material, thickness and fresnel (true: Schlick's).
const EnumTable<PreviewObject>& preview_objects();
const EnumTable<PreviewMaterial>& preview_materials();
const EnumTable<GlassThickness>& glass_thicknesses();
const EnumTable<bool>& fresnels();

using Vec3 = std::array<double, 3>;

struct PreviewCamera {
  Vec3 eye{0, 0, 5}, target{0, 0, 0}, up{0, 1, 0};  // world units, +y up
  bool orthographic = false;
  double fov_degrees = 35;  // perspective: vertical field of view
  double ortho_height = 2;  // orthographic: the view's height, world units
};

struct PreviewScene {
  PreviewObject object = PreviewObject::Sphere;
  double radius = 1;                      // sphere radius, torus major radius (world units)
  double minor_radius = 0.4;              // torus tube radius
  std::array<double, 2> tile_size{2, 2};  // plane: width (x) and depth (z)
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
  // Pbr: tint is the base colour.
  double metallic = 0, roughness = 0.5;
  bool reference = false;        // the brute-force render instead of the split sum
  int reference_samples = 1024;  // its GGX and cosine samples per render sample
};

// A pbr preview's baked IBL set (the ibl baker's results): the specular chain (levels' face stacks
// one under another, as wide as level 0), the irradiance cube (six faces stacked) and the BRDF table.
struct IblSet {
  const io::Image* specular = nullptr;
  const io::Image* irradiance = nullptr;
  const io::Image* brdf = nullptr;
  int mips = 0;
};
struct IblShapes {  // what a plan needs of them
  int chain_width = 0, chain_height = 0, irradiance_face = 0, brdf_size = 0;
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
std::uint64_t preview_sample_limit(const gpu::DeviceProfile& device);

// A render's plan: the environment resampled first where it is larger than one binding, its
// irradiance for diffuse materials, and the buffers of the two passes.
struct RenderPlan {
  PreviewScene scene;
  EnvLayout environment;  // as given
  EnvLayout texels;       // as the shading reads it
  std::optional<ConversionPlan> resample, irradiance;
  int bump_width = 1, bump_height = 1;
  gpu::BufferList buffers;
  gpu::BufferList::Id params = 0, teapot = 0, environment_texels = 0, bump_texels = 0;
  gpu::BufferList::Id front = 0, back = 0, surface = 0, colour = 0, normals = 0, fresnel = 0;
  gpu::BufferList::Id chain = 0, irradiance_cube = 0, brdf = 0;  // pbr's IBL set (one texel each otherwise)
  IblShapes ibl;
  std::vector<gpu::BufferList> phases() const;  // resample, irradiance, render
};
RenderPlan plan_render(const gpu::DeviceProfile& device, const PreviewScene& scene, const EnvLayout& environment,
                       int channels, int bump_width, int bump_height, const IblShapes& ibl = {});
// `bump` is required when scene.bump is not None, of the planned size; `ibl` for material pbr.
PreviewRender run_render(gpu::Context& ctx, const RenderPlan& plan, const io::Image& environment,
                         const BumpTexels* bump, bool keep_gbuffer, const IblSet* ibl = nullptr);

// Renders `scene` in `environment` (laid out as `layout`, 1 to 4 channels).
PreviewRender render_preview(gpu::Context& ctx, const PreviewScene& scene, const io::Image& environment,
                             const EnvLayout& layout, const BumpTexels* bump = nullptr, bool keep_gbuffer = false);

// Irradiance / pi of an environment as 9 spherical-harmonic coefficients per colour channel
// (order 2, Ramamoorthi and Hanrahan 2001; basis order as preview_shade.comp evaluates it), from
// the texels of `latlong`, a lat-long laid out as `layout` (ibl.h's project_sh_latlong): the
// environment itself where it is one, else its resampling.
std::array<Vec3, 9> irradiance_coefficients(const io::Image& latlong, const EnvLayout& layout);

// A preview entry's keys, each bound to its member (preview_keys); scene_of makes the scene of them.
// The environment, the object's sizes and the height map's keys are the groups envmap and bump share.
struct PreviewSettings : EnvironmentSettings, SurfaceSize, HeightSettings {
  PreviewObject object = PreviewObject::Sphere;
  std::array<double, 2> tile_size{2, 2};
  PreviewMaterial material = PreviewMaterial::Mirror;
  std::array<double, 3> tint{1, 1, 1};
  double ior = 1.5;
  bool schlick = false;
  GlassThickness thickness = GlassThickness::ViewRay;
  int refine_steps = 2;
  int width = 512, height = 512;
  int samples = 4;                     // per pixel, a square
  std::vector<double> camera, target;  // points x,y,z (checked to be three); empty: framing the object
  std::vector<double> up{0, 1, 0};
  bool orthographic = false;  // projection
  double fov_degrees = 35;
  std::optional<double> ortho_height;               // default: frames the object
  std::optional<std::array<double, 3>> background;  // default: the environment
  std::string bump_method = "blinn";                // blinn, exact, both
  double bump_scale = 1;
  std::array<double, 2> uv_repeat{1, 1};
  double metallic = 0, roughness = 0.5;
  std::string ibl_specular, ibl_irradiance, ibl_brdf;  // pbr: the IBL set's entries
  bool reference_beside = true;                        // reference = "beside"
  int reference_samples = 1024;
  bool aovs = false;
  bool export_alpha = false;
  double exposure = 0;  // stops
  io::Tonemap tonemap = io::Tonemap::Aces;
};
const job::SettingsKeys<PreviewSettings>& preview_keys();

Baker preview_baker();

}  // namespace kiln::bakers
