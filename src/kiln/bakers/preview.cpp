#include "kiln/bakers/preview.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/ibl/ibl.h"
#include "kiln/bakers/teapot.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/display.h"
#include "kiln/io/images.h"

namespace kiln::bakers {

const EnumTable<PreviewObject>& preview_objects() {
  static const EnumTable<PreviewObject> table = {{"sphere", PreviewObject::Sphere},
                                                 {"torus", PreviewObject::Torus},
                                                 {"plane", PreviewObject::Plane},
                                                 {"teapot", PreviewObject::Teapot}};
  return table;
}

const EnumTable<PreviewMaterial>& preview_materials() {
  static const EnumTable<PreviewMaterial> table = {{"mirror", PreviewMaterial::Mirror},
                                                   {"diffuse", PreviewMaterial::Diffuse},
                                                   {"glass", PreviewMaterial::Glass},
                                                   {"pbr", PreviewMaterial::Pbr}};
  return table;
}

const EnumTable<GlassThickness>& glass_thicknesses() {
  static const EnumTable<GlassThickness> table = {{"ray", GlassThickness::ViewRay}, {"thin", GlassThickness::Thin}};
  return table;
}

const EnumTable<bool>& fresnels() {
  static const EnumTable<bool> table = {{"exact", false}, {"schlick", true}};
  return table;
}

using job::KeyDef;
using job::ValueType;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kCells = shader::TEAPOT_CELLS;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 add_scaled(const Vec3& a, const Vec3& b, double s) { return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double length(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
Vec3 scaled(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

// ---- The teapot's buffer: control points, then boxes that hold each patch and each of its cells
// (the convex hulls of their control points, so they hold the surface).

using Cubic = std::array<Vec3, 4>;

// The control points of a cubic restricted to [a, b] (de Casteljau, twice).
Cubic sub_cubic(const Cubic& c, double a, double b) {
  auto split = [](const Cubic& p, double t, bool keep_left) {
    Vec3 p01 = add_scaled(scaled(p[0], 1 - t), p[1], t), p12 = add_scaled(scaled(p[1], 1 - t), p[2], t),
         p23 = add_scaled(scaled(p[2], 1 - t), p[3], t);
    Vec3 p012 = add_scaled(scaled(p01, 1 - t), p12, t), p123 = add_scaled(scaled(p12, 1 - t), p23, t);
    Vec3 mid = add_scaled(scaled(p012, 1 - t), p123, t);
    return keep_left ? Cubic{p[0], p01, p012, mid} : Cubic{mid, p123, p23, p[3]};
  };
  const Cubic left = b < 1 ? split(c, b, true) : c;
  return a > 0 ? split(left, a / b, false) : left;
}

void box_of(const std::vector<Vec3>& points, float* out) {
  Vec3 lo = points[0], hi = points[0];
  for (const auto& p : points)
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], p[k]), hi[k] = std::max(hi[k], p[k]);
  for (int k = 0; k < 3; ++k) {
    const double pad = 1e-4 * (1 + std::abs(lo[k]) + std::abs(hi[k]));  // float rounding of the hull
    out[k] = float(lo[k] - pad);
    out[4 + k] = float(hi[k] + pad);
  }
  out[3] = out[7] = 0;
}

// Floats of compute/preview.glsl's Teapot buffer.
std::uint64_t teapot_floats() {
  return (kTeapotPatches * 16 + kTeapotPatches * 2 + kTeapotPatches * 4 * 2 + kTeapotPatches * kCells * kCells * 2) * 4;
}

std::vector<float> teapot_buffer() {
  const auto patches = teapot_patches();
  std::vector<float> buf(teapot_floats(), 0.0f);
  float* control = buf.data();
  float* patch_box = control + kTeapotPatches * 16 * 4;
  float* quarter_box = patch_box + kTeapotPatches * 2 * 4;
  float* cell_box = quarter_box + kTeapotPatches * 4 * 2 * 4;
  for (int p = 0; p < kTeapotPatches; ++p) {
    std::vector<Vec3> all(patches[p].begin(), patches[p].end());
    for (int k = 0; k < 16; ++k)
      for (int c = 0; c < 3; ++c) control[(p * 16 + k) * 4 + c] = float(patches[p][k][c]);
    box_of(all, patch_box + p * 8);
    std::array<std::vector<Vec3>, 4> quarter_hulls;
    for (int cv = 0; cv < kCells; ++cv)
      for (int cu = 0; cu < kCells; ++cu) {
        const double u0 = double(cu) / kCells, u1 = double(cu + 1) / kCells;
        const double v0 = double(cv) / kCells, v1 = double(cv + 1) / kCells;
        std::array<Cubic, 4> rows;  // each row cut to [u0, u1]
        for (int i = 0; i < 4; ++i)
          rows[i] = sub_cubic({patches[p][4 * i], patches[p][4 * i + 1], patches[p][4 * i + 2], patches[p][4 * i + 3]},
                              u0, u1);
        std::vector<Vec3> hull;
        for (int j = 0; j < 4; ++j) {
          const Cubic column = sub_cubic({rows[0][j], rows[1][j], rows[2][j], rows[3][j]}, v0, v1);
          hull.insert(hull.end(), column.begin(), column.end());
        }
        // Cells quarter by quarter (compute/preview.glsl walks them so), 4 x 4 to a quarter.
        const int quarter = (cv / 4) * 2 + cu / 4, within = (cv % 4) * 4 + cu % 4;
        box_of(hull, cell_box + (p * kCells * kCells + quarter * 16 + within) * 8);
        quarter_hulls[quarter].insert(quarter_hulls[quarter].end(), hull.begin(), hull.end());
      }
    for (int q = 0; q < 4; ++q) box_of(quarter_hulls[q], quarter_box + (p * 4 + q) * 8);
  }
  return buf;
}

void put(shader::vec4& dst, const Vec3& v, double w = 0) {
  for (int k = 0; k < 3; ++k) dst[k] = float(v[k]);
  dst[3] = float(w);
}

// Where a scene's object is, roughly: the centre and radius of a sphere around it.
std::pair<Vec3, double> bounding_sphere(const PreviewScene& s) {
  switch (s.object) {
    case PreviewObject::Sphere: return {{0, 0, 0}, s.radius};
    case PreviewObject::Torus: return {{0, 0, 0}, s.radius + s.minor_radius};
    case PreviewObject::Plane: return {{0, 0, 0}, 0.5 * std::hypot(s.tile_size[0], s.tile_size[1])};
    default: return {{0.2625, 1.575, 0}, 3.6};  // the published teapot: x -3..3.525, height 3.15
  }
}

shader::PreviewParams scene_params(const PreviewScene& s, int grid_w, int grid_h) {
  shader::PreviewParams b{};
  const PreviewCamera& cam = s.camera;
  Vec3 f = sub(cam.target, cam.eye);
  const double distance = length(f);
  if (!(distance > 0)) throw Error(ExitCode::InvalidInput, "the camera stands on its target: no view direction");
  f = scaled(f, 1 / distance);
  Vec3 r = cross(f, cam.up);
  if (length(r) < 1e-9)
    throw Error(ExitCode::InvalidInput, "the camera looks along its up vector: no image orientation; set up");
  r = scaled(r, 1 / length(r));
  const Vec3 u = cross(r, f);
  const double aspect = double(grid_w) / grid_h;
  const double half = cam.orthographic ? 0.5 * cam.ortho_height : std::tan(0.5 * cam.fov_degrees * kPi / 180);
  put(b.eye, cam.eye, cam.orthographic ? 1 : 0);
  put(b.forward, f);
  put(b.right, scaled(r, half * aspect));
  put(b.up, scaled(u, half));
  put(b.shape,
      s.object == PreviewObject::Plane ? Vec3{s.tile_size[0], s.tile_size[1], 0} : Vec3{s.radius, s.minor_radius, 0});
  put(b.optics, {s.ior, s.bump_scale, 2 * bounding_sphere(s).second / 40});  // the march crosses the object in 40 steps
  put(b.tint, s.tint);
  put(b.background, s.background.value_or(Vec3{0, 0, 0}), s.background ? 1 : 0);
  put(b.uv_repeat, {s.uv_repeat[0], s.uv_repeat[1], 0});
  const double a = -s.env_rotate_degrees * kPi / 180;  // as envmap's rotate: content moves to +longitude
  const double turn[3][3] = {{std::cos(a), 0, std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}};
  for (int i = 0; i < 3; ++i) put(b.turn[i], {turn[i][0], turn[i][1], turn[i][2]});
  b.grid[0] = grid_w;
  b.grid[1] = grid_h;
  return b;
}

// The environment as RGBA texels within one buffer binding: resampled to a lat-long first when it
// is larger (a preview's reflections need no more than 8M texels).
std::optional<EnvLayout> resampled_layout(const gpu::DeviceProfile& device, const EnvLayout& layout) {
  const std::uint64_t most = device.limits.max_storage_buffer_range / 16;
  if (std::uint64_t(layout.width) * layout.height <= most) return std::nullopt;
  int h = 1;  // a 2h x h lat-long, as large as fits
  while (std::uint64_t(4 * h) * (2 * h) <= most && 4 * h <= 16384) h *= 2;
  return latlong_layout(2 * h, h, false);
}

// The environment's texels as RGBA.
std::vector<float> rgba_texels(const io::Image& src) {
  const std::size_t nc = src.channel_count(), texels = std::size_t(src.width) * src.height;
  std::vector<float> rgba(texels * 4);
  parallel_for(texels, [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k)
      for (std::size_t c = 0; c < 4; ++c)
        rgba[k * 4 + c] =
            c == 3 ? 1.0f
                   : src.pixels[k * nc + (nc == 1 ? 0 : std::min(c, nc - 1))] * (c < nc || nc == 1 ? 1.0f : 0.0f);
  });
  return rgba;
}

}  // namespace

std::array<Vec3, 9> irradiance_coefficients(const io::Image& latlong, const EnvLayout& layout) {
  // R, G, B as the preview reads an environment's texels (rgba_texels): one channel grey, else
  // the first three, a missing one zero.
  const int nc = static_cast<int>(latlong.channel_count());
  const std::array<int, 3> rgb = {0, nc == 1 ? 0 : 1, nc == 1 ? 0 : nc >= 3 ? 2 : -1};
  const ShCoefficients c = project_sh_latlong(latlong, layout, rgb, {});
  // E / pi = sum (A_l / pi) L_lm Y_lm with the cosine lobe's A_l (ibl.h).
  std::array<Vec3, 9> L{};
  for (int k = 0; k < 9; ++k) L[k] = scaled(c[k], sh_cosine_lobe(sh_band(k)) / kPi);
  return L;
}

std::uint64_t preview_sample_limit(const gpu::DeviceProfile& device) {
  return device.limits.max_storage_buffer_range / 16;
}

RenderPlan plan_render(const gpu::DeviceProfile& device, const PreviewScene& scene, const EnvLayout& environment,
                       int channels, int bump_width, int bump_height, const IblShapes& ibl) {
  const int k = scene.samples_per_axis, gw = scene.width * k, gh = scene.height * k;
  const std::uint64_t samples = std::uint64_t(gw) * gh;
  if (samples > preview_sample_limit(device))
    throw Error(ExitCode::Unsupported,
                concat("a ", scene.width, "x", scene.height, " preview at ", k * k, " samples per pixel is ", samples,
                       " samples; this device takes at most ", preview_sample_limit(device), " (one ",
                       human_bytes(double(device.limits.max_storage_buffer_range)),
                       " buffer of 16 bytes each): lower size or samples"));
  RenderPlan p;
  p.scene = scene;
  p.environment = environment;
  p.texels = environment;
  if (auto smaller = resampled_layout(device, environment)) {
    p.texels = *smaller;
    p.resample = plan_conversion(device, environment, *smaller, channels, {});
  }
  // Diffuse: the SH of a lat-long are its own texels'; any other map is resampled to one first.
  const bool latlong = environment.mapping == EnvMapping::LatLong || environment.mapping == EnvMapping::LatLongOpenExr;
  if (scene.material == PreviewMaterial::Diffuse && !latlong)
    p.irradiance = plan_conversion(device, environment, latlong_layout(256, 128, false), channels, {});
  p.bump_width = std::max(bump_width, 1);
  p.bump_height = std::max(bump_height, 1);
  const std::uint64_t layer = samples * 16;
  using gpu::Memory;
  p.params = p.buffers.add("preview scene", sizeof(shader::PreviewParams), Memory::Upload);
  p.teapot = p.buffers.add("teapot patches", teapot_floats() * 4, Memory::Upload);
  p.environment_texels =
      p.buffers.add("preview environment", std::uint64_t(p.texels.width) * p.texels.height * 16, Memory::Upload);
  p.bump_texels = p.buffers.add("preview bump map", std::uint64_t(p.bump_width) * p.bump_height * 16, Memory::Upload);
  p.front = p.buffers.add("preview front crossings", layer);
  p.back = p.buffers.add("preview back crossings", layer);
  p.surface = p.buffers.add("preview surface parameters", layer);
  p.colour = p.buffers.add("preview colour", layer);
  p.normals = p.buffers.add("preview normals", layer);
  p.fresnel = p.buffers.add("preview fresnel", layer);
  const bool pbr = scene.material == PreviewMaterial::Pbr;
  p.ibl = pbr ? ibl : IblShapes{};
  const std::uint64_t irr = std::uint64_t(p.ibl.irradiance_face) * 6 * p.ibl.irradiance_face;
  p.chain = p.buffers.add("preview specular chain",
                          std::max<std::uint64_t>(1, std::uint64_t(p.ibl.chain_width) * p.ibl.chain_height) * 16,
                          Memory::Upload);
  p.irradiance_cube = p.buffers.add("preview irradiance cube", std::max<std::uint64_t>(1, irr) * 16, Memory::Upload);
  p.brdf =
      p.buffers.add("preview BRDF table",
                    std::max<std::uint64_t>(1, std::uint64_t(p.ibl.brdf_size) * p.ibl.brdf_size) * 16, Memory::Upload);
  return p;
}

std::vector<gpu::BufferList> RenderPlan::phases() const {
  std::vector<gpu::BufferList> out;
  if (resample) out.push_back(resample->buffers);
  if (irradiance) out.push_back(irradiance->buffers);
  out.push_back(buffers);
  return out;
}

PreviewRender run_render(gpu::Context& ctx, const RenderPlan& plan, const io::Image& environment,
                         const BumpTexels* bump, bool keep_gbuffer, const IblSet* ibl) {
  const PreviewScene& scene = plan.scene;
  const int k = scene.samples_per_axis, gw = scene.width * k, gh = scene.height * k;
  const std::uint64_t samples = std::uint64_t(gw) * gh;
  if (scene.bump != BumpMethod::None && (!bump || bump->width < 1))
    throw Error(ExitCode::BadUsage, "internal: a bumped preview without its bump map");

  shader::PreviewParams params = scene_params(scene, gw, gh);
  io::Image smaller;
  if (plan.resample) smaller = run_conversion(ctx, *plan.resample, environment).image;
  const std::vector<float> env = rgba_texels(plan.resample ? smaller : environment);
  params.env_size = {plan.texels.width, plan.texels.height, plan.texels.face, 0};
  for (int f = 0; f < 6; ++f) {
    const FacePlace& p = plan.texels.faces[f];
    params.env_faces[f] = {p.x, p.y, p.rotated, p.present};
  }
  if (scene.material == PreviewMaterial::Diffuse) {
    const auto sh = plan.irradiance ? irradiance_coefficients(run_conversion(ctx, *plan.irradiance, environment).image,
                                                              plan.irradiance->to)
                                    : irradiance_coefficients(environment, plan.environment);
    for (int i = 0; i < 9; ++i) put(params.sh[i], sh[i]);
  }
  params.grid = {gw, gh, bump ? bump->width : 1, bump ? bump->height : 1};
  const bool pbr = scene.material == PreviewMaterial::Pbr;
  if (pbr && (!ibl || !ibl->specular || !ibl->irradiance || !ibl->brdf))
    throw Error(ExitCode::BadUsage, "internal: a pbr preview without its IBL set");
  params.pbr = {float(scene.metallic), float(scene.roughness), float(scene.reference_samples), 0};
  params.ibl = {plan.ibl.chain_width, pbr ? ibl->mips : 1, plan.ibl.irradiance_face, plan.ibl.brdf_size};

  gpu::Workspace ws(ctx, plan.buffers);
  ws.upload(plan.params, &params, sizeof params);
  const std::vector<float> teapot = teapot_buffer();
  ws.upload(plan.teapot, teapot.data(), teapot.size() * 4);
  ws.upload(plan.environment_texels, env.data(), env.size() * 4);
  // The bump map as vec4 texels (D, D_u, D_v, 0); one flat texel when there is none.
  const std::size_t bump_count = bump ? std::size_t(bump->width) * bump->height : 1;
  if (bump_count != std::size_t(plan.bump_width) * plan.bump_height)
    throw Error(ExitCode::DeviceFailure, "internal: a bump map of another size than planned");
  auto* bump_rgba = static_cast<float*>(ws[plan.bump_texels].data());
  std::fill(bump_rgba, bump_rgba + bump_count * 4, 0.0f);
  if (bump)
    for (std::size_t t = 0; t < bump_count; ++t) std::copy_n(&bump->d_du_dv[t * 3], 3, &bump_rgba[t * 4]);
  // The IBL set as vec4 texels (one zero texel each when there is none).
  auto upload_texels = [&](gpu::BufferList::Id id, const io::Image* image, std::uint64_t planned) {
    auto* dst = static_cast<float*>(ws[id].data());
    std::fill(dst, dst + 4, 0.0f);
    if (!image) return;
    const std::size_t nc = image->channel_count(), texels = std::size_t(image->width) * image->height;
    if (texels != planned) throw Error(ExitCode::DeviceFailure, "internal: an IBL map of another size than planned");
    for (std::size_t t = 0; t < texels; ++t)
      for (std::size_t c = 0; c < 4; ++c) dst[t * 4 + c] = c < nc ? image->pixels[t * nc + c] : 0.0f;
  };
  upload_texels(plan.chain, pbr ? ibl->specular : nullptr, std::uint64_t(plan.ibl.chain_width) * plan.ibl.chain_height);
  upload_texels(plan.irradiance_cube, pbr ? ibl->irradiance : nullptr,
                std::uint64_t(plan.ibl.irradiance_face) * 6 * plan.ibl.irradiance_face);
  upload_texels(plan.brdf, pbr ? ibl->brdf : nullptr, std::uint64_t(plan.ibl.brdf_size) * plan.ibl.brdf_size);

  using gpu::Binding;
  const auto object = static_cast<int>(scene.object);
  static const gpu::KernelDesc<shader::PreviewPush> geometry_desc = {
      "preview_geometry",
      {Binding::Uniform, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Storage},
      shader::PREVIEW_GROUP_SIZE,
      shader::PREVIEW_GROUP_SIZE};
  static const gpu::KernelDesc<shader::PreviewPush> shade_desc = {
      "preview_shade",
      {Binding::Uniform, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Vec4Texels,
       Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Vec4Texels,
       Binding::Vec4Texels, Binding::Vec4Texels},
      shader::PREVIEW_GROUP_SIZE,
      shader::PREVIEW_GROUP_SIZE};
  const gpu::Kernel<shader::PreviewPush> geometry(
      ctx, geometry_desc,
      gpu::Specialization()
          .set(shader::GEOMETRY_SPEC_OBJECT, object)
          .set(shader::GEOMETRY_SPEC_NEED_BACK, scene.material == PreviewMaterial::Glass));
  const gpu::Kernel<shader::PreviewPush> shade(ctx, shade_desc,
                                               gpu::Specialization()
                                                   .set(shader::SHADE_SPEC_OBJECT, object)
                                                   .set(shader::SHADE_SPEC_MATERIAL, int(scene.material))
                                                   .set(shader::SHADE_SPEC_ENV_MAP, int(plan.texels.mapping))
                                                   .set(shader::SHADE_SPEC_BUMP, int(scene.bump))
                                                   .set(shader::SHADE_SPEC_THICKNESS, int(scene.thickness))
                                                   .set(shader::SHADE_SPEC_FRESNEL, scene.schlick)
                                                   .set(shader::SHADE_SPEC_REFINE, scene.refine_steps)
                                                   .set(shader::SHADE_SPEC_REFERENCE, scene.reference));
  const gpu::BandLayout bands = gpu::split_rows(gh, shader::PREVIEW_BAND_ROWS);
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(2 * bands.count()));
  const gpu::Buffer* geometry_bind[] = {&ws[plan.params], &ws[plan.teapot], &ws[plan.front], &ws[plan.back],
                                        &ws[plan.surface]};
  const gpu::Buffer* shade_bind[] = {&ws[plan.params],      &ws[plan.teapot],  &ws[plan.front],
                                     &ws[plan.back],        &ws[plan.surface], &ws[plan.environment_texels],
                                     &ws[plan.bump_texels], &ws[plan.colour],  &ws[plan.normals],
                                     &ws[plan.fresnel],     &ws[plan.chain],   &ws[plan.irradiance_cube],
                                     &ws[plan.brdf]};
  for (int b = 0; b < bands.count(); ++b)
    rec.dispatch(geometry, geometry_bind, shader::PreviewPush{bands.first_row(b)}, std::uint32_t(gw),
                 std::uint32_t(bands.rows_in(b)));
  rec.barrier();  // the refraction reads other samples' way out
  for (int b = 0; b < bands.count(); ++b)
    rec.dispatch(shade, shade_bind, shader::PreviewPush{bands.first_row(b)}, std::uint32_t(gw),
                 std::uint32_t(bands.rows_in(b)));
  PreviewRender out;
  out.gpu_ms = rec.submit_and_wait();

  // Each pixel: the mean of its K x K samples; the AOVs, the mean over the samples that hit.
  const float* c = static_cast<const float*>(ws[plan.colour].data());
  const float* n = static_cast<const float*>(ws[plan.normals].data());
  const float* f2 = static_cast<const float*>(ws[plan.fresnel].data());
  out.colour.width = out.aovs.width = scene.width;
  out.colour.height = out.aovs.height = scene.height;
  out.colour.channels = {"R", "G", "B", "A"};
  out.aovs.channels = {"N.X", "N.Y", "N.Z", "Z", "F", "U", "V"};
  out.colour.pixels.resize(std::size_t(scene.width) * scene.height * 4);
  out.aovs.pixels.resize(std::size_t(scene.width) * scene.height * 7);
  parallel_for(std::size_t(scene.height), [&](std::size_t y0, std::size_t y1) {
    for (std::size_t y = y0; y < y1; ++y)
      for (int x = 0; x < scene.width; ++x) {
        double sum[4] = {0, 0, 0, 0}, extra[7] = {0, 0, 0, 0, 0, 0, 0};
        for (int sy = 0; sy < k; ++sy)
          for (int sx = 0; sx < k; ++sx) {
            const std::size_t s = (std::size_t(y) * k + sy) * gw + std::size_t(x) * k + sx;
            for (int ch = 0; ch < 4; ++ch) sum[ch] += c[s * 4 + ch];
            if (c[s * 4 + 3] == 0) continue;
            for (int ch = 0; ch < 4; ++ch) extra[ch] += n[s * 4 + ch];
            for (int ch = 0; ch < 3; ++ch) extra[4 + ch] += f2[s * 4 + ch];
          }
        const double hits = sum[3];
        float* px = &out.colour.pixels[(y * scene.width + x) * 4];
        for (int ch = 0; ch < 4; ++ch) px[ch] = float(sum[ch] / (k * k));
        float* ax = &out.aovs.pixels[(y * scene.width + x) * 7];
        for (int ch = 0; ch < 7; ++ch) ax[ch] = hits > 0 ? float(extra[ch] / hits) : 0.0f;
      }
  });
  if (keep_gbuffer) {
    auto copy = [&](const gpu::Buffer& b, std::vector<float>& v) {
      v.resize(samples * 4);
      std::memcpy(v.data(), b.data(), samples * 16);
    };
    out.gbuffer.width = gw;
    out.gbuffer.height = gh;
    copy(ws[plan.front], out.gbuffer.front);
    copy(ws[plan.back], out.gbuffer.back);
    copy(ws[plan.surface], out.gbuffer.surface);
  }
  return out;
}

PreviewRender render_preview(gpu::Context& ctx, const PreviewScene& scene, const io::Image& environment,
                             const EnvLayout& layout, const BumpTexels* bump, bool keep_gbuffer) {
  const RenderPlan plan = plan_render(ctx.profile(), scene, layout, int(environment.channel_count()),
                                      bump ? bump->width : 1, bump ? bump->height : 1);
  return run_render(ctx, plan, environment, bump, keep_gbuffer);
}

namespace {

std::string vec_text(const Vec3& v) {
  return concat("(", format_double(v[0]), ", ", format_double(v[1]), ", ", format_double(v[2]), ")");
}

Vec3 vec_of(const std::vector<double>& v) { return {v.at(0), v.at(1), v.at(2)}; }

const EnumTable<bool>& projections() {  // orthographic?
  static const EnumTable<bool> table = {{"perspective", false}, {"orthographic", true}};
  return table;
}
const EnumTable<bool>& reference_choices() {  // beside?
  static const EnumTable<bool> table = {{"beside", true}, {"none", false}};
  return table;
}

PreviewScene scene_of(const PreviewSettings& k) {
  PreviewScene s;
  s.object = k.object;
  s.radius = k.radius;
  s.minor_radius = k.minor_radius;
  s.tile_size = k.tile_size;
  s.width = k.width;
  s.height = k.height;
  s.samples_per_axis = int(std::lround(std::sqrt(double(k.samples))));
  s.material = k.material;
  s.tint = k.tint;
  s.ior = k.ior;
  s.schlick = k.schlick;
  s.thickness = k.thickness;
  s.refine_steps = k.refine_steps;
  s.bump_scale = k.bump_scale;
  s.uv_repeat = k.uv_repeat;
  s.env_rotate_degrees = k.rotate_degrees;
  s.background = k.background;
  s.metallic = k.metallic;
  s.roughness = k.roughness;
  s.reference_samples = k.reference_samples;

  PreviewCamera& cam = s.camera;
  cam.orthographic = k.orthographic;
  cam.fov_degrees = k.fov_degrees;
  cam.up = vec_of(k.up);
  const auto [centre, radius] = bounding_sphere(s);
  cam.target = k.target.empty() ? centre : vec_of(k.target);
  const double aspect = double(s.width) / s.height;
  // Framing: the object's sphere fills the shorter side of the view.
  const double fit = std::min(1.0, aspect);
  if (!k.camera.empty()) {
    cam.eye = vec_of(k.camera);
  } else {
    Vec3 dir = {0.35, 0.4, 1};
    dir = scaled(dir, 1 / length(dir));
    const double half = std::atan(std::tan(0.5 * cam.fov_degrees * kPi / 180) * fit);
    cam.eye = add_scaled(cam.target, dir, cam.orthographic ? 4 * radius : 1.05 * radius / std::sin(half));
  }
  cam.ortho_height = k.ortho_height.value_or(2.1 * radius / fit);
  return s;
}

// The derivative map (and the map of D itself, for exact normals) packed as D, D_u, D_v per texel.
BumpTexels bump_texels(const job::Entry& e, const PreviewSettings& settings, const BakeInputs& in, bool exact) {
  io::Image storage, height_storage;
  const InputImage map = input_image(e, "bump", in, storage);
  const io::Image& m = *map.image;
  int cu = 0, cv = 1;
  for (std::size_t c = 0; c < m.channel_count(); ++c) {  // a bump entry's, or a noise entry's, in any layer
    const std::string name = io::suffix_of(m.channels[c]);
    if (name == "dDdu" || name == "dYdu") cu = int(c);
    if (name == "dDdv" || name == "dYdv") cv = int(c);
  }
  if (m.channel_count() < 2)
    throw Error(ExitCode::InvalidInput, concat(map.what,
                                               ": a derivative map has two channels, dD/du and dD/dv (a kind = "
                                               "\"bump\" entry's output); this one has ",
                                               m.channel_count()));
  require_finite(m, -1, map.what, "a derivative map must be finite");
  BumpTexels t;
  t.width = m.width;
  t.height = m.height;
  t.d_du_dv.assign(std::size_t(m.width) * m.height * 3, 0.0f);
  const io::Image* h = nullptr;
  std::string height_what;
  if (exact) {
    const InputImage hi = input_image(e, "height", in, height_storage);
    h = hi.image;
    height_what = hi.what;
    if (h->width != m.width || h->height != m.height)
      throw Error(ExitCode::InvalidInput,
                  concat(hi.what, " is ", h->width, "x", h->height, " but the derivative map ", map.what, " is ",
                         m.width, "x", m.height, ": exact normals need D and its derivatives at the same texels"));
    if (settings.channel >= int(h->channel_count()))
      throw e.key_error("channel",
                        concat("is ", settings.channel, " but ", hi.what, " has ", h->channel_count(), " channel(s)"));
    require_finite(*h, settings.channel, hi.what, "a height map must be finite");
  }
  const double scale = settings.height_scale, mid = settings.mid_level;
  const int hc = settings.channel;
  for (int y = 0; y < m.height; ++y)
    for (int x = 0; x < m.width; ++x) {
      float* d = &t.d_du_dv[(std::size_t(y) * m.width + x) * 3];
      d[0] = h ? float(scale * (h->at(x, y, hc) - mid)) : 0.0f;
      d[1] = m.at(x, y, cu);
      d[2] = m.at(x, y, cv);
    }
  return t;
}

const char* object_text(PreviewObject o) {
  switch (o) {
    case PreviewObject::Sphere: return "sphere";
    case PreviewObject::Torus: return "torus";
    case PreviewObject::Plane: return "plane";
    default: return "teapot (Newell's 32 Bezier patches)";
  }
}

std::string material_text(const PreviewScene& s) {
  switch (s.material) {
    case PreviewMaterial::Mirror: return concat("mirror, tint ", vec_text(s.tint));
    case PreviewMaterial::Diffuse:
      return concat("diffuse, albedo ", vec_text(s.tint), ", irradiance by order-2 spherical harmonics");
    case PreviewMaterial::Pbr:
      return concat("pbr (metallic-roughness: f = c_diff / pi + D V F), base colour ", vec_text(s.tint), ", metallic ",
                    format_double(s.metallic), ", roughness ", format_double(s.roughness),
                    s.reference ? concat(", brute force: ", s.reference_samples, " GGX and cosine samples per sample")
                                : ", split sum from the baked IBL set");
    default:
      return concat(
          "glass, ior ", format_double(s.ior), ", ", s.schlick ? "Schlick's" : "exact", " Fresnel, ",
          s.thickness == GlassThickness::Thin ? "thin shell" : "way out marched through the first pass's depths",
          ", transmittance ", vec_text(s.tint));
  }
}

// A preview's plan: its render (once, or twice side by side for bump_method = both).
struct PreviewPlan {
  RenderPlan render;
  bool side_by_side = false;      // bump_method = both: Blinn left, exact right
  bool reference_beside = false;  // pbr: the split sum left, the brute force right
  int mips = 0;                   // pbr: the specular chain's levels
  PreviewSettings settings;
};

// The levels of a chain whose face stacks, max(1, w >> m) wide, fill h rows; 0 if none fits.
int chain_levels(int w, int h) {
  int rows = 0;
  for (int m = 0; m < 16; ++m) {
    rows += 6 * std::max(1, w >> m);
    if (rows == h) return m + 1;
  }
  return 0;
}

// A pbr preview's IBL entry `key`: an ibl entry of this job with map = `map`, baked from the
// preview's own environment unturned (the preview turns it by its rotate, as its environment).
InputInfo ibl_input(const job::Entry& e, const PlanInputs& in, std::string_view key, const char* map) {
  const InputInfo info = in.input(e, key);
  const job::Entry* p = info.producer;
  if (!p || p->kind != "ibl" || p->text("map") != map)  // ibl's settings are its own
    throw e.key_error(key, concat("must name an entry of this job with kind = \"ibl\" and map = \"", map,
                                  "\" (the split sum's ", map, " map)"));
  if (std::string_view(map) != "brdf") {
    if (p->text("input") != e.text("input"))
      throw e.key_error(key, concat("names bake.", p->name, ", baked from ", p->text("input"),
                                    ", but this preview's "
                                    "environment is ",
                                    e.text("input"), ": the split sum needs the same one"));
    const EnvironmentSettings baked = environment_settings(*p), shown = environment_settings(e);
    if (baked.input_layout != shown.input_layout)
      throw e.key_error(key, concat("names bake.", p->name, ", which reads its input as input_layout = \"",
                                    baked.input_layout, "\", but this preview reads it as \"", shown.input_layout,
                                    "\": the split sum needs the same environment"));
    if (baked.rotate_degrees != 0)
      throw e.key_error(key, concat("names bake.", p->name,
                                    ", which is rotated; leave it unturned and set rotate on "
                                    "the preview, which turns both"));
  }
  return info;
}

TaskResult run_preview(gpu::Context& ctx, const job::Entry& e, const PreviewPlan& plan, const BakeInputs& in,
                       const Log& log);

BakePlan prepare_preview(const job::Entry& e, const PlanInputs& in) {
  const PreviewSettings settings = preview_keys().read(e);
  const PreviewScene scene = scene_of(settings);
  const InputInfo env = in.input(e, "input");
  const EnvLayout layout = environment_layout(e, env, in.log);
  int bump_width = 1, bump_height = 1;
  if (e.has("bump")) {
    const InputInfo bump = in.input(e, "bump");
    bump_width = bump.shape.width;
    bump_height = bump.shape.height;
    // What the run would refuse of the maps' shapes, refused now.
    require_input_channels(e, "bump", bump, 2,
                           "a derivative map has two channels, dD/du and dD/dv (a kind = \"bump\" entry's output)");
    if (settings.bump_method != "blinn" && e.has("height")) {
      const InputInfo height = in.input(e, "height");
      require_input_size(e, "height", height, bump_width, bump_height,
                         concat("the derivative map ", bump.what, " is ", bump_width, "x", bump_height,
                                ": exact normals need D and its derivatives at the same texels"));
      if (height.shape.width > 0 && settings.channel >= int(height.shape.channels.size()))
        throw e
            .key_error("channel", concat("is ", settings.channel, ", but ", height.what, " has ",
                                         height.shape.channels.size(), " channel(s), counted from 0"))
            .with_code(ExitCode::InvalidInput);
    }
  }
  IblShapes ibl;
  int mips = 0;
  if (scene.material == PreviewMaterial::Pbr) {
    const InputInfo spec = ibl_input(e, in, "ibl_specular", "specular");
    const InputInfo irr = ibl_input(e, in, "ibl_irradiance", "irradiance");
    const InputInfo brdf = ibl_input(e, in, "ibl_brdf", "brdf");
    ibl = {spec.shape.width, spec.shape.height, irr.shape.width, brdf.shape.width};
    mips = chain_levels(spec.shape.width, spec.shape.height);
    if (mips < 2)
      throw e.key_error("ibl_specular",
                        concat("names bake.", settings.ibl_specular,
                               ", a chain of one level: pbr "
                               "reads roughness r at level r (mips - 1), so it needs the chain's levels "
                               "(leave mips at its default)"));
  }
  PreviewPlan plan{plan_render(in.device, scene, layout, int(env.shape.channels.size()), bump_width, bump_height, ibl),
                   settings.bump_method == "both" && e.has("bump"),
                   scene.material == PreviewMaterial::Pbr && settings.reference_beside, mips, settings};
  BakePlan out;
  out.result = {(plan.side_by_side || plan.reference_beside ? 2 : 1) * scene.width, scene.height, {"R", "G", "B", "A"}};
  if (settings.aovs)
    for (const char* c : {"N.X", "N.Y", "N.Z", "Z", "F", "U", "V"}) out.result.channels.push_back(c);
  out.phases = plan.render.phases();
  bind_run(out, e, std::move(plan), run_preview);
  return out;
}

TaskResult run_preview(gpu::Context& ctx, const job::Entry& e, const PreviewPlan& plan, const BakeInputs& in,
                       const Log&) {
  RenderPlan render_plan = plan.render;
  PreviewScene& scene = render_plan.scene;
  const EnvSource env = read_environment(e, "input", in);
  require_finite(env.image(), -1, env.what, "an environment map must be finite");
  const PreviewSettings& settings = plan.settings;
  const std::string& method = settings.bump_method;
  std::optional<BumpTexels> bump;
  if (e.has("bump")) bump = bump_texels(e, settings, in, method != "blinn");

  IblSet ibl;
  if (scene.material == PreviewMaterial::Pbr)
    ibl = {&in.entries.at(settings.ibl_specular)->image, &in.entries.at(settings.ibl_irradiance)->image,
           &in.entries.at(settings.ibl_brdf)->image, plan.mips};
  TaskResult result;
  auto render = [&](BumpMethod m) {
    scene.bump = bump ? m : BumpMethod::None;
    PreviewRender r = run_render(ctx, render_plan, env.image(), bump ? &*bump : nullptr, false, &ibl);
    result.gpu_ms += r.gpu_ms;
    if (!settings.aovs) return std::move(r.colour);
    io::Image both = r.colour;
    both.channels.insert(both.channels.end(), r.aovs.channels.begin(), r.aovs.channels.end());
    both.pixels.resize(std::size_t(both.width) * both.height * 11);
    for (std::size_t k = 0; k < std::size_t(both.width) * both.height; ++k) {
      std::copy_n(&r.colour.pixels[k * 4], 4, &both.pixels[k * 11]);
      std::copy_n(&r.aovs.pixels[k * 7], 7, &both.pixels[k * 11 + 4]);
    }
    return both;
  };
  const BumpMethod one = method == "exact" ? BumpMethod::Exact : BumpMethod::Blinn;
  if (plan.side_by_side || plan.reference_beside) {  // Blinn's left, exact right; or split sum left, brute force right
    const io::Image left = render(plan.side_by_side ? BumpMethod::Blinn : one);
    scene.reference = plan.reference_beside;
    const io::Image right = render(plan.side_by_side ? BumpMethod::Exact : one);
    scene.reference = false;
    io::Image& out = result.image;
    out.width = 2 * left.width;
    out.height = left.height;
    out.channels = left.channels;
    const std::size_t nc = out.channels.size(), row = std::size_t(left.width) * nc;
    out.pixels.resize(std::size_t(out.width) * out.height * nc);
    for (int y = 0; y < out.height; ++y) {
      std::copy_n(&left.pixels[y * row], row, &out.pixels[y * 2 * row]);
      std::copy_n(&right.pixels[y * row], row, &out.pixels[y * 2 * row + row]);
    }
  } else {
    result.image = render(one);
  }
  const PreviewCamera& cam = scene.camera;
  result.header = {
      {"kiln:axes", "the camera's view: row 0 at the top; world frame +y up (the GL cube frame)"},
      {"kiln:scene",
       concat(
           object_text(scene.object), "; ", material_text(scene),
           bump ? concat("; bump ", e.text("bump"), " by ", method, ", scale ", format_double(scene.bump_scale)) : "")},
      {"kiln:camera",
       concat(cam.orthographic ? concat("orthographic, height ", format_double(cam.ortho_height))
                               : concat("perspective, vertical fov ", format_double(cam.fov_degrees), " degrees"),
              ", eye ", vec_text(cam.eye), ", target ", vec_text(cam.target), ", up ", vec_text(cam.up), ", ",
              scene.samples_per_axis * scene.samples_per_axis, " samples per pixel")},
      {"kiln:environment", concat(render_plan.environment.describe(), " from ", e.text("input"), ", rotated ",
                                  format_double(scene.env_rotate_degrees), " degrees")},
      {"kiln:channels", settings.aovs ? "R G B (linear radiance), A (coverage), N.X N.Y N.Z (shading normal, world), "
                                        "Z (distance along the ray, world units), F (Fresnel reflectance), U V"
                                      : "R G B (linear radiance), A (coverage)"}};
  if (plan.side_by_side) result.header.push_back({"kiln:layout", "left half Blinn's bump, right half exact normals"});
  if (plan.reference_beside)
    result.header.push_back({"kiln:layout", concat("left half the split sum (IBL set ", settings.ibl_specular, ", ",
                                                   settings.ibl_irradiance, ", ", settings.ibl_brdf,
                                                   "), right half the brute force (", scene.reference_samples,
                                                   " GGX and cosine samples per sample, the environment itself)")});
  if (e.has("export")) {
    io::DisplayOptions shown;
    shown.exposure = settings.exposure;
    shown.tonemap = settings.tonemap;
    // The export shows colour (and coverage, if asked), not the AOVs: the first 3 or 4 channels.
    const std::size_t nc = result.image.channel_count(), keep = settings.export_alpha ? 4 : 3;
    const std::size_t texels = std::size_t(result.image.width) * result.image.height;
    io::Image rgba;
    rgba.width = result.image.width;
    rgba.height = result.image.height;
    rgba.channels.assign(result.image.channels.begin(), result.image.channels.begin() + keep);
    rgba.pixels.resize(texels * keep);
    for (std::size_t k = 0; k < texels; ++k) std::copy_n(&result.image.pixels[k * nc], keep, &rgba.pixels[k * keep]);
    result.export_image = io::display_image(rgba, shown);
  }
  return result;
}

}  // namespace

const job::SettingsKeys<PreviewSettings>& preview_keys() {
  static const job::SettingsKeys<PreviewSettings> keys = [] {
    using S = PreviewSettings;
    job::SettingsKeys<S> k;
    k.include(environment_keys());
    k.bind(&S::object, preview_objects(),
           {.name = "object",
            .type = ValueType::Enum,
            .help = "what to render: sphere (about the origin), torus (about the y axis), plane (a tile in y = 0, "
                    "facing +y) or "
                    "teapot "
                    "(the Utah teapot's Bezier patches, 3.15 tall, standing on y = 0, spout towards +x)",
            .default_text = "sphere"});
    k.include(surface_keys("sphere radius; torus major radius"));  // shared with bump
    k.bind(&S::tile_size, {.name = "tile_size",
                           .type = ValueType::Vector,
                           .help = "plane: width (x) and depth (z), L or Lx,Lz",
                           .default_text = "2",
                           .min = 1e-6,
                           .max = 1e6,
                           .max_len = 2,
                           .pad = job::kRepeatLast,
                           .units = "world units"});
    k.bind(
        &S::material, preview_materials(),
        {.name = "material",
         .type = ValueType::Enum,
         .help =
             "mirror (the environment in b = 2 (c . n) n - c), diffuse (irradiance from order-2 spherical harmonics), "
             "glass (reflection and refraction by the Fresnel equations, two passes) or pbr (metallic-roughness, lit "
             "by "
             "a baked IBL set by the split sum)",
         .default_text = "mirror"});
    k.bind(&S::tint,
           {.name = "tint",
            .type = ValueType::Vector,
            .help = "mirror tint, diffuse albedo, glass transmittance or pbr base colour: R,G,B (or one value for all)",
            .default_text = "1",
            .min = 0,
            .max = 1e6,
            .max_len = 3,
            .pad = job::kRepeatLast});
    k.bind(&S::ior, {.name = "ior",
                     .type = ValueType::Number,
                     .help = "glass: index of refraction (outside is 1)",
                     .default_text = "1.5",
                     .min = 0.01,
                     .max = 100});
    k.bind(&S::schlick, fresnels(),
           {.name = "fresnel",
            .type = ValueType::Enum,
            .help = "glass: exact (the dielectric Fresnel equations, unpolarised) or schlick (his approximation)",
            .default_text = "exact"});
    k.bind(&S::thickness, glass_thicknesses(),
           {.name = "thickness",
            .type = ValueType::Enum,
            .help = "glass: ray (the refracted ray is marched through the object as the first pass saw it and leaves "
                    "through the "
                    "surface it crosses) or thin (a thin shell: no bending, reflections between its faces summed)",
            .default_text = "ray"});
    k.bind(
        &S::refine_steps,
        {.name = "refine",
         .type = ValueType::Int,
         .help =
             "glass, thickness ray: steps from the marched way out to the far surface's tangent plane, read from the "
             "first "
             "pass",
         .default_text = "2",
         .min = 0,
         .max = 8});
    k.bind(&S::width, &S::height,
           {.name = "size",
            .type = ValueType::Size,
            .help = "image size: N or W,H",
            .default_text = "512",
            .min = 1,
            .max = 16384,
            .units = "pixels"});
    k.bind(&S::samples, {.name = "samples",
                         .type = ValueType::Int,
                         .help = "samples per pixel on a regular grid, a square (1, 4, 9, ...)",
                         .default_text = "4",
                         .min = 1,
                         .max = 64});
    k.bind(&S::camera, {.name = "camera",
                        .type = ValueType::Vector,
                        .help = "eye position x,y,z; default: in front of the object, a little above and right, "
                                "framing it",
                        .min = -1e9,
                        .max = 1e9,
                        .max_len = 3,
                        .pad = job::kUnpadded,
                        .units = "world units"});
    k.bind(&S::target, {.name = "target",
                        .type = ValueType::Vector,
                        .help = "the point looked at; default the object's centre",
                        .min = -1e9,
                        .max = 1e9,
                        .max_len = 3,
                        .pad = job::kUnpadded,
                        .units = "world units"});
    k.bind(&S::up, {.name = "up",
                    .type = ValueType::Vector,
                    .help = "the view's up direction",
                    .default_text = "0,1,0",
                    .min = -1e9,
                    .max = 1e9,
                    .max_len = 3,
                    .pad = job::kUnpadded});
    k.bind(&S::orthographic, projections(),
           {.name = "projection",
            .type = ValueType::Enum,
            .help = "perspective or orthographic",
            .default_text = "perspective",
            .choices = {"perspective", "orthographic"}});
    k.bind(&S::fov_degrees, {.name = "fov",
                             .type = ValueType::Number,
                             .help = "perspective: vertical field of view",
                             .default_text = "35",
                             .min = 0.001,
                             .max = 179,
                             .units = "degrees"});
    k.bind(&S::ortho_height, {.name = "ortho_height",
                              .type = ValueType::Number,
                              .help = "orthographic: the view's height; default frames the object",
                              .min = 1e-9,
                              .max = 1e9,
                              .units = "world units"});
    k.bind(&S::background, {.name = "background",
                            .type = ValueType::Vector,
                            .help = "R,G,B shown where rays miss the object; default the environment",
                            .min = -1e9,
                            .max = 1e9,
                            .max_len = 3,
                            .pad = job::kRepeatLast});
    k.add(image_input_keys(
        {.name = "bump",
         .type = ValueType::Input,
         .help = "a derivative map (channels dD/du, dD/dv per unit texture coordinate: a kind = \"bump\" entry or a "
                 "file) that "
                 "bumps "
                 "the surface over its (u, v)"}));
    k.bind(
        &S::bump_method,
        {.name = "bump_method",
         .type = ValueType::Enum,
         .help =
             "blinn (Blinn's normal through the surface gradient, from the derivative map alone), exact (the displaced "
             "surface's normal, with the D n_u, D n_v terms: needs height) or both (side by side: Blinn left, exact "
             "right)",
         .default_text = "blinn",
         .choices = {"blinn", "exact", "both"}});
    k.add(image_input_keys({.name = "height",
                            .type = ValueType::Input,
                            .help = "exact normals: the map of D itself (the one the derivative map was taken of)"}));
    k.bind(&S::bump_scale, {.name = "bump_scale",
                            .type = ValueType::Number,
                            .help = "multiplies D and its derivatives (exaggerates or flattens the bump)",
                            .default_text = "1",
                            .min = -1e6,
                            .max = 1e6});
    k.bind(&S::uv_repeat, {.name = "uv_repeat",
                           .type = ValueType::Vector,
                           .help = "repeats of the bump map over the surface's u and v",
                           .default_text = "1",
                           .min = 1e-6,
                           .max = 1e6,
                           .max_len = 2,
                           .pad = job::kRepeatLast});
    k.bind(&S::metallic,
           {.name = "metallic",
            .type = ValueType::Number,
            .help = "pbr: 0 a dielectric (F0 = 0.04, diffuse colour tint), 1 a metal (F0 = tint, no diffuse)",
            .default_text = "0",
            .min = 0,
            .max = 1});
    k.bind(&S::roughness,
           {.name = "roughness",
            .type = ValueType::Number,
            .help = "pbr: perceptual roughness r (alpha = r^2), read from the specular chain at level r (mips - 1)",
            .default_text = "0.5",
            .min = 0,
            .max = 1});
    k.bind(&S::ibl_specular,
           {.name = "ibl_specular",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"specular\" (its "
                    "full chain), baked from this preview's input path, unturned"});
    k.bind(&S::ibl_irradiance,
           {.name = "ibl_irradiance",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"irradiance\", "
                    "baked from this preview's input path, unturned"});
    k.bind(&S::ibl_brdf,
           {.name = "ibl_brdf",
            .type = ValueType::Input,
            .help = "pbr: the name of an entry of this job (not a file) with kind = \"ibl\", map = \"brdf\""});
    k.bind(
        &S::reference_beside, reference_choices(),
        {.name = "reference",
         .type = ValueType::Enum,
         .help = "pbr: beside (also render, to the right, the brute force: the environment itself integrated against "
                 "the same BRDF per sample) or none",
         .default_text = "beside",
         .choices = {"beside", "none"}});
    k.bind(&S::reference_samples,
           {.name = "reference_samples",
            .type = ValueType::Int,
            .help = "pbr, reference beside: GGX and cosine samples per render sample (a fixed Hammersley set)",
            .default_text = "1024",
            .min = 16,
            .max = 65536});
    k.bind(&S::aovs, {.name = "aovs",
                      .type = ValueType::Bool,
                      .help = "add channels N.X N.Y N.Z (shading normal), Z (distance), F (Fresnel reflectance), U V",
                      .default_text = "false"});
    k.include(height_keys());
    k.add(job::export_keys("the image tonemapped and sRGB-encoded", 8));
    k.bind(&S::export_alpha, {.name = "export_alpha",
                              .type = ValueType::Bool,
                              .help = "keep the coverage as the export's alpha",
                              .default_text = "false"});
    k.bind(&S::exposure, {.name = "exposure",
                          .type = ValueType::Number,
                          .help = "export: scale by 2^exposure before tonemapping",
                          .default_text = "0",
                          .min = -64,
                          .max = 64,
                          .units = "stops"});
    k.bind(&S::tonemap, io::tonemaps(),
           {
               .name = "tonemap",
               .type = ValueType::Enum,
               .help =
                   "export: aces (Narkowicz's filmic fit), reinhard (v / (1 + v)) or clamp (values above 1 shown as 1)",
               .default_text = "aces",
           });
    return k;
  }();
  return keys;
}

Baker preview_baker() {
  job::KindSchema schema;
  schema.kind = "preview";
  schema.summary =
      "preview renders: a sphere, torus, plane or the Utah teapot, mirror, diffuse, glass or pbr, in an environment "
      "map";
  schema.keys = preview_keys().defs();

  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    const PreviewSettings s = preview_keys().read(e);
    const long long n = s.samples, k = std::lround(std::sqrt(double(n)));
    if (k * k != n) throw e.key_error("samples", concat("must be a square, K x K samples per pixel (got ", n, ")"));
    if (s.bump_method != "blinn" && !e.has("bump"))
      throw e.key_error("bump_method",
                        concat("is \"", s.bump_method, "\", but there is no bump = \"...\" (a derivative map)"));
    if (s.bump_method != "blinn" && !e.has("height"))
      throw e.key_error("bump_method", concat("\"", s.bump_method,
                                              "\" needs height = \"...\": exact normals need D "
                                              "itself (its D n_u, D n_v terms), not only its derivatives"));
    for (const auto& [key, v] : {std::pair{"camera", &s.camera}, {"target", &s.target}, {"up", &s.up}})
      if (e.has(key) && v->size() != 3)
        throw e.key_error(key, concat("is a point or direction: three numbers x,y,z (got ", v->size(), ")"));
    if (e.has("height") && !e.has("bump"))
      throw e.key_error("height", "needs bump = \"...\" too: the derivative map of the same D");
    const bool pbr = s.material == PreviewMaterial::Pbr;
    std::string missing;
    for (const char* key : {"ibl_specular", "ibl_irradiance", "ibl_brdf"}) {
      if (pbr && !e.has(key)) missing += concat(missing.empty() ? "" : ", ", key);
      if (!pbr && e.has(key)) throw e.key_error(key, concat("applies to material = \"pbr\" only"));
    }
    if (!missing.empty())
      throw e.key_error("material", concat("pbr is lit by a baked IBL set: give ", missing,
                                           ", each naming an entry of kind = \"ibl\" in the same job file (map = "
                                           "specular, irradiance, brdf; samples/showcase.toml has one); a one-shot "
                                           "command has no entries"));
    if (pbr && !s.reference_beside && e.given("reference_samples"))
      throw e.key_error("reference_samples", "applies to reference = \"beside\" only");
    for (const char* key : {"metallic", "roughness", "reference", "reference_samples"})
      if (!pbr && e.given(key)) throw e.key_error(key, "applies to material = \"pbr\" only");
    if (pbr && s.reference_beside && s.bump_method == "both")
      throw e.key_error("bump_method", "= \"both\" and reference = \"beside\" both ask for the right half: choose one");
    // The view, from the keys alone (the object's centre is the default target): the key that
    // leaves it without a direction or an orientation, before any bake.
    const PreviewCamera cam = scene_of(s).camera;
    const Vec3 f = sub(cam.target, cam.eye);
    if (!(length(f) > 0))
      throw e.key_error(e.given("camera") ? "camera" : "target", "puts the camera on its target: no view direction");
    if (length(cross(scaled(f, 1 / length(f)), cam.up)) < 1e-9)
      throw e.key_error(e.given("up") || !e.given("camera") ? "up" : "camera",
                        concat("looks along the up vector ", vec_text(cam.up), ": no image orientation; set up to ",
                               "another direction (up = [0, 0, 1] looks down the y axis)"));
  };
  Baker b;
  b.schema = schema;
  b.prepare = prepare_preview;
  return b;
}

}  // namespace kiln::bakers
