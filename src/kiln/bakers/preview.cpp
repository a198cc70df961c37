#include "kiln/bakers/preview.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kiln/bakers/teapot.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/display.h"
#include "kiln/io/oiio_images.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kCells = 8;       // compute/preview.glsl TEAPOT_CELLS
constexpr int kBandRows = 256;  // sample rows per dispatch: short dispatches for GPUs with watchdogs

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

std::vector<float> teapot_buffer() {
  const auto patches = teapot_patches();
  std::vector<float> buf(
      (kTeapotPatches * 16 + kTeapotPatches * 2 + kTeapotPatches * 4 * 2 + kTeapotPatches * kCells * kCells * 2) * 4,
      0.0f);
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

// ---- compute/preview.glsl's Scene block (std140: every member a vec4 or ivec4).
struct SceneBlock {
  float eye[4], forward[4], right[4], up[4], shape[4], optics[4], tint[4], background[4], uv_repeat[4];
  float turn[3][4];
  float sh[9][4];
  std::int32_t grid[4], env_size[4], env_faces[6][4];
};

void put(float* dst, const Vec3& v, double w = 0) {
  for (int k = 0; k < 3; ++k) dst[k] = float(v[k]);
  dst[3] = float(w);
}

// Where a scene's object is, roughly: the centre and radius of a sphere around it.
std::pair<Vec3, double> bounding_sphere(const PreviewScene& s) {
  switch (s.object) {
    case PreviewObject::Sphere: return {{0, 0, 0}, s.size_a};
    case PreviewObject::Torus: return {{0, 0, 0}, s.size_a + s.size_b};
    case PreviewObject::Plane: return {{0, 0, 0}, 0.5 * std::hypot(s.size_a, s.size_b)};
    default: return {{0.2625, 1.575, 0}, 3.6};  // the published teapot: x -3..3.525, height 3.15
  }
}

SceneBlock scene_block(const PreviewScene& s, int grid_w, int grid_h) {
  SceneBlock b{};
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
  put(b.shape, {s.size_a, s.size_b, 0});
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

// The environment as RGBA texels within one buffer binding: resampled to a lat-long first when it is
// larger (a preview's reflections need no more than 8M texels).
struct EnvTexels {
  std::vector<float> rgba;
  EnvLayout layout;
  int width = 0, height = 0;
};

EnvTexels environment_texels(gpu::Context& ctx, const io::Image& env, const EnvLayout& layout) {
  const std::uint64_t most = ctx.info().limits.max_storage_buffer_range / 16;
  const io::Image* src = &env;
  EnvTexels t;
  t.layout = layout;
  io::Image smaller;
  if (std::uint64_t(env.width) * env.height > most) {
    int h = 1;  // a 2h x h lat-long, as large as fits
    while (std::uint64_t(4 * h) * (2 * h) <= most && 4 * h <= 16384) h *= 2;
    t.layout = latlong_layout(2 * h, h, false);
    smaller = convert_envmap(ctx, env, layout, t.layout, {}).image;
    src = &smaller;
  }
  t.width = src->width;
  t.height = src->height;
  const std::size_t nc = src->channel_count(), texels = std::size_t(t.width) * t.height;
  t.rgba.resize(texels * 4);
  parallel_for(texels, [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k)
      for (std::size_t c = 0; c < 4; ++c)
        t.rgba[k * 4 + c] =
            c == 3 ? 1.0f
                   : src->pixels[k * nc + (nc == 1 ? 0 : std::min(c, nc - 1))] * (c < nc || nc == 1 ? 1.0f : 0.0f);
  });
  return t;
}

}  // namespace

std::array<Vec3, 9> irradiance_coefficients(const io::Image& latlong) {
  const int w = latlong.width, h = latlong.height, nc = static_cast<int>(latlong.channel_count());
  std::array<Vec3, 9> L{};
  for (int j = 0; j < h; ++j) {
    const double theta = kPi * (j + 0.5) / h;
    const double solid = (2 * kPi / w) * (std::cos(kPi * j / h) - std::cos(kPi * (j + 1) / h));
    for (int i = 0; i < w; ++i) {
      const double phi = 2 * kPi * ((i + 0.5) / w - 0.5);
      const double x = std::sin(theta) * std::sin(phi), y = std::cos(theta), z = std::sin(theta) * std::cos(phi);
      const double basis[9] = {0.282095,
                               0.488603 * y,
                               0.488603 * z,
                               0.488603 * x,
                               1.092548 * x * y,
                               1.092548 * y * z,
                               0.315392 * (3 * z * z - 1),
                               1.092548 * x * z,
                               0.546274 * (x * x - y * y)};
      for (int c = 0; c < 3; ++c) {
        const double v = latlong.at(i, j, nc == 1 ? 0 : std::min(c, nc - 1)) * (c < nc || nc == 1 ? 1.0 : 0.0);
        for (int k = 0; k < 9; ++k) L[k][c] += v * basis[k] * solid;
      }
    }
  }
  // E / pi = sum (A_l / pi) L_lm Y_lm with the cosine lobe's A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4.
  const double band[9] = {1, 2.0 / 3, 2.0 / 3, 2.0 / 3, 0.25, 0.25, 0.25, 0.25, 0.25};
  for (int k = 0; k < 9; ++k) L[k] = scaled(L[k], band[k]);
  return L;
}

std::uint64_t preview_sample_limit(const gpu::Context& ctx) { return ctx.info().limits.max_storage_buffer_range / 16; }

PreviewRender render_preview(gpu::Context& ctx, const PreviewScene& scene, const io::Image& environment,
                             const EnvLayout& layout, const BumpTexels* bump, bool keep_gbuffer) {
  const int k = scene.samples_per_axis, gw = scene.width * k, gh = scene.height * k;
  const std::uint64_t samples = std::uint64_t(gw) * gh;
  if (samples > preview_sample_limit(ctx))
    throw Error(ExitCode::Unsupported,
                cat("a ", scene.width, "x", scene.height, " preview at ", k * k, " samples per pixel is ", samples,
                    " samples; this device takes at most ", preview_sample_limit(ctx), " (one ",
                    human_bytes(double(ctx.info().limits.max_storage_buffer_range)),
                    " buffer of 16 bytes each): lower size or samples"));
  if (scene.bump != BumpMethod::None && (!bump || bump->width < 1))
    throw Error(ExitCode::BadUsage, "internal: a bumped preview without its bump map");

  SceneBlock block = scene_block(scene, gw, gh);
  const EnvTexels env = environment_texels(ctx, environment, layout);
  block.env_size[0] = env.width;
  block.env_size[1] = env.height;
  block.env_size[2] = env.layout.face;
  for (int f = 0; f < 6; ++f) {
    const FacePlace& p = env.layout.faces[f];
    const std::int32_t place[4] = {p.x, p.y, p.rotated, p.present};
    std::memcpy(block.env_faces[f], place, sizeof place);
  }
  if (scene.material == PreviewMaterial::Diffuse) {
    const io::Image latlong = convert_envmap(ctx, environment, layout, latlong_layout(256, 128, false), {}).image;
    const auto sh = irradiance_coefficients(latlong);
    for (int i = 0; i < 9; ++i) put(block.sh[i], sh[i]);
  }
  if (bump) {
    block.grid[2] = bump->width;
    block.grid[3] = bump->height;
  } else {
    block.grid[2] = block.grid[3] = 1;
  }

  gpu::Buffer scene_buffer(ctx, sizeof block, "preview scene", false);
  std::memcpy(scene_buffer.data(), &block, sizeof block);
  const std::vector<float> teapot = teapot_buffer();
  gpu::Buffer teapot_buf(ctx, teapot.size() * 4, "teapot patches", false);
  std::memcpy(teapot_buf.data(), teapot.data(), teapot.size() * 4);
  gpu::Buffer env_buf(ctx, env.rgba.size() * 4, "preview environment", false);
  std::memcpy(env_buf.data(), env.rgba.data(), env.rgba.size() * 4);
  // The bump map as vec4 texels (D, D_u, D_v, 0); one flat texel when there is none.
  const std::size_t bump_count = bump ? std::size_t(bump->width) * bump->height : 1;
  std::vector<float> bump_rgba(bump_count * 4, 0.0f);
  if (bump)
    for (std::size_t t = 0; t < bump_count; ++t) std::copy_n(&bump->d_du_dv[t * 3], 3, &bump_rgba[t * 4]);
  gpu::Buffer bump_buf(ctx, bump_rgba.size() * 4, "preview bump map", false);
  std::memcpy(bump_buf.data(), bump_rgba.data(), bump_rgba.size() * 4);
  const std::uint64_t layer = samples * 16;
  gpu::Buffer front(ctx, layer, "preview front crossings"), back(ctx, layer, "preview back crossings"),
      surface(ctx, layer, "preview surface parameters"), colour(ctx, layer, "preview colour"),
      aov(ctx, layer, "preview normals"), aov2(ctx, layer, "preview fresnel");

  using gpu::Binding;
  const auto object = static_cast<std::uint32_t>(scene.object);
  gpu::ComputePipeline geometry(
      ctx, {"preview_geometry",
            {Binding::Uniform, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Storage},
            4,
            {object, scene.material == PreviewMaterial::Glass ? 1u : 0u}});
  gpu::ComputePipeline shade(
      ctx, {"preview_shade",
            {Binding::Uniform, Binding::Storage, Binding::Storage, Binding::Storage, Binding::Storage,
             Binding::Vec4Texels, Binding::Vec4Texels, Binding::Storage, Binding::Storage, Binding::Storage},
            4,
            {object, static_cast<std::uint32_t>(scene.material), static_cast<std::uint32_t>(env.layout.mapping),
             static_cast<std::uint32_t>(scene.bump), static_cast<std::uint32_t>(scene.thickness),
             scene.schlick ? 1u : 0u, static_cast<std::uint32_t>(scene.refine_steps)}});
  const int bands = (gh + kBandRows - 1) / kBandRows;
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(2 * bands));
  const gpu::Buffer* geometry_bind[] = {&scene_buffer, &teapot_buf, &front, &back, &surface};
  const gpu::Buffer* shade_bind[] = {&scene_buffer, &teapot_buf, &front,  &back, &surface,
                                     &env_buf,      &bump_buf,   &colour, &aov,  &aov2};
  const auto groups_x = static_cast<std::uint32_t>((gw + 7) / 8);
  for (int b = 0; b < bands; ++b) {
    const std::int32_t row0 = b * kBandRows;
    rec.dispatch(geometry, geometry_bind, &row0, 4, groups_x,
                 static_cast<std::uint32_t>((std::min(kBandRows, gh - row0) + 7) / 8));
  }
  rec.barrier();  // the refraction reads other samples' way out
  for (int b = 0; b < bands; ++b) {
    const std::int32_t row0 = b * kBandRows;
    rec.dispatch(shade, shade_bind, &row0, 4, groups_x,
                 static_cast<std::uint32_t>((std::min(kBandRows, gh - row0) + 7) / 8));
  }
  PreviewRender out;
  out.gpu_ms = rec.submit_and_wait();

  // Each pixel: the mean of its K x K samples; the AOVs, the mean over the samples that hit.
  const float* c = static_cast<const float*>(colour.data());
  const float* n = static_cast<const float*>(aov.data());
  const float* f2 = static_cast<const float*>(aov2.data());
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
      std::memcpy(v.data(), b.data(), layer);
    };
    out.gbuffer.width = gw;
    out.gbuffer.height = gh;
    copy(front, out.gbuffer.front);
    copy(back, out.gbuffer.back);
    copy(surface, out.gbuffer.surface);
  }
  return out;
}

namespace {

std::string vec_text(const Vec3& v) {
  return cat("(", format_double(v[0]), ", ", format_double(v[1]), ", ", format_double(v[2]), ")");
}

Vec3 vec_key(const job::Entry& e, std::string_view key) {
  const auto& v = e.numbers(key);
  return {v.at(0), v.at(1), v.at(2)};
}

PreviewScene scene_of(const job::Entry& e) {
  PreviewScene s;
  const std::string& object = e.text("object");
  s.object = object == "torus"    ? PreviewObject::Torus
             : object == "plane"  ? PreviewObject::Plane
             : object == "teapot" ? PreviewObject::Teapot
                                  : PreviewObject::Sphere;
  if (s.object == PreviewObject::Plane) {
    s.size_a = e.numbers("tile_size")[0];
    s.size_b = e.numbers("tile_size")[1];
  } else {
    s.size_a = e.number("radius");
    s.size_b = e.number("minor_radius");
  }
  s.width = int(e.numbers("size")[0]);
  s.height = int(e.numbers("size")[1]);
  s.samples_per_axis = int(std::lround(std::sqrt(e.number("samples"))));
  const std::string& material = e.text("material");
  s.material = material == "diffuse" ? PreviewMaterial::Diffuse
               : material == "glass" ? PreviewMaterial::Glass
                                     : PreviewMaterial::Mirror;
  s.tint = vec_key(e, "tint");
  s.ior = e.number("ior");
  s.schlick = e.text("fresnel") == "schlick";
  s.thickness = e.text("thickness") == "thin" ? GlassThickness::Thin : GlassThickness::ViewRay;
  s.refine_steps = int(e.integer("refine"));
  s.bump_scale = e.number("bump_scale");
  s.uv_repeat = {e.numbers("uv_repeat")[0], e.numbers("uv_repeat")[1]};
  s.env_rotate_degrees = e.number("rotate");
  if (e.has("background")) s.background = vec_key(e, "background");

  PreviewCamera& cam = s.camera;
  cam.orthographic = e.text("projection") == "orthographic";
  cam.fov_degrees = e.number("fov");
  cam.up = vec_key(e, "up");
  const auto [centre, radius] = bounding_sphere(s);
  cam.target = e.has("target") ? vec_key(e, "target") : centre;
  const double aspect = double(s.width) / s.height;
  // Framing: the object's sphere fills the shorter side of the view.
  const double fit = std::min(1.0, aspect);
  if (e.has("camera")) {
    cam.eye = vec_key(e, "camera");
  } else {
    Vec3 dir = {0.35, 0.4, 1};
    dir = scaled(dir, 1 / length(dir));
    const double half = std::atan(std::tan(0.5 * cam.fov_degrees * kPi / 180) * fit);
    cam.eye = add_scaled(cam.target, dir, cam.orthographic ? 4 * radius : 1.05 * radius / std::sin(half));
  }
  cam.ortho_height = e.has("ortho_height") ? e.number("ortho_height") : 2.1 * radius / fit;
  return s;
}

// The derivative map (and the map of D itself, for exact normals) packed as D, D_u, D_v per texel.
BumpTexels bump_texels(const job::Entry& e, const BakeInputs& in, bool exact) {
  io::Image storage, height_storage;
  const InputImage map = input_image(e, "bump", in, storage);
  const io::Image& m = *map.image;
  int cu = 0, cv = 1;
  for (std::size_t c = 0; c < m.channel_count(); ++c) {
    if (m.channels[c] == "dDdu" || m.channels[c] == "dYdu") cu = int(c);  // a bump entry's, or a noise entry's
    if (m.channels[c] == "dDdv" || m.channels[c] == "dYdv") cv = int(c);
  }
  if (m.channel_count() < 2)
    throw Error(ExitCode::InvalidInput, cat(map.what,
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
                  cat(hi.what, " is ", h->width, "x", h->height, " but the derivative map ", map.what, " is ", m.width,
                      "x", m.height, ": exact normals need D and its derivatives at the same texels"));
    if (e.integer("channel") >= static_cast<long long>(h->channel_count()))
      throw e.key_error("channel",
                        cat("is ", e.integer("channel"), " but ", hi.what, " has ", h->channel_count(), " channel(s)"));
    require_finite(*h, int(e.integer("channel")), hi.what, "a height map must be finite");
  }
  const double scale = e.number("height_scale"), mid = e.number("mid_level");
  const int hc = int(e.integer("channel"));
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
    case PreviewMaterial::Mirror: return cat("mirror, tint ", vec_text(s.tint));
    case PreviewMaterial::Diffuse:
      return cat("diffuse, albedo ", vec_text(s.tint), ", irradiance by order-2 spherical harmonics");
    default:
      return cat("glass, ior ", format_double(s.ior), ", ", s.schlick ? "Schlick's" : "exact", " Fresnel, ",
                 s.thickness == GlassThickness::Thin ? "thin shell" : "way out marched through the first pass's depths",
                 ", transmittance ", vec_text(s.tint));
  }
}

TaskResult bake_preview(gpu::Context& ctx, const job::Entry& e, const BakeInputs& in, const Log& log) {
  PreviewScene scene = scene_of(e);
  const EnvSource env = read_environment(e, "input", in, log);
  require_finite(env.image(), -1, env.what, "an environment map must be finite");
  const std::string& method = e.text("bump_method");
  std::optional<BumpTexels> bump;
  if (e.has("bump")) bump = bump_texels(e, in, method != "blinn");

  TaskResult result;
  auto render = [&](BumpMethod m) {
    scene.bump = bump ? m : BumpMethod::None;
    PreviewRender r = render_preview(ctx, scene, env.image(), env.layout, bump ? &*bump : nullptr);
    result.gpu_ms += r.gpu_ms;
    if (!e.flag("aovs")) return std::move(r.colour);
    io::Image both = r.colour;
    both.channels.insert(both.channels.end(), r.aovs.channels.begin(), r.aovs.channels.end());
    both.pixels.resize(std::size_t(both.width) * both.height * 11);
    for (std::size_t k = 0; k < std::size_t(both.width) * both.height; ++k) {
      std::copy_n(&r.colour.pixels[k * 4], 4, &both.pixels[k * 11]);
      std::copy_n(&r.aovs.pixels[k * 7], 7, &both.pixels[k * 11 + 4]);
    }
    return both;
  };
  if (method == "both" && bump) {  // Blinn's left, exact right
    const io::Image left = render(BumpMethod::Blinn), right = render(BumpMethod::Exact);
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
    result.image = render(method == "exact" ? BumpMethod::Exact : BumpMethod::Blinn);
  }
  const PreviewCamera& cam = scene.camera;
  result.header = {
      {"kiln:axes", "the camera's view: row 0 at the top; world frame +y up (the GL cube frame)"},
      {"kiln:scene",
       cat(object_text(scene.object), "; ", material_text(scene),
           bump ? cat("; bump ", e.text("bump"), " by ", method, ", scale ", format_double(scene.bump_scale)) : "")},
      {"kiln:camera",
       cat(cam.orthographic ? cat("orthographic, height ", format_double(cam.ortho_height))
                            : cat("perspective, vertical fov ", format_double(cam.fov_degrees), " degrees"),
           ", eye ", vec_text(cam.eye), ", target ", vec_text(cam.target), ", up ", vec_text(cam.up), ", ",
           scene.samples_per_axis * scene.samples_per_axis, " samples per pixel")},
      {"kiln:environment", cat(env.layout.describe(), " from ", e.text("input"), ", rotated ",
                               format_double(scene.env_rotate_degrees), " degrees")},
      {"kiln:channels", e.flag("aovs") ? "R G B (linear radiance), A (coverage), N.X N.Y N.Z (shading normal, world), "
                                         "Z (distance along the ray, world units), F (Fresnel reflectance), U V"
                                       : "R G B (linear radiance), A (coverage)"}};
  if (method == "both" && bump)
    result.header.push_back({"kiln:layout", "left half Blinn's bump, right half exact normals"});
  if (e.has("export")) {
    io::DisplayOptions shown;
    shown.exposure = e.number("exposure");
    const std::string& op = e.text("tonemap");
    shown.tonemap = op == "aces" ? io::Tonemap::Aces : op == "reinhard" ? io::Tonemap::Reinhard : io::Tonemap::Clamp;
    // The export shows colour (and coverage, if asked), not the AOVs: the first 3 or 4 channels.
    const std::size_t nc = result.image.channel_count(), keep = e.flag("export_alpha") ? 4 : 3;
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

// Device memory: the six 16-byte pass buffers per sample, and the environment as RGBA texels (at
// most one binding: larger ones are resampled first). An entry's environment is sized when baked.
std::uint64_t preview_device_bytes(const job::Entry& e, const job::Job& job) {
  const double samples = e.numbers("size")[0] * e.numbers("size")[1] * e.number("samples");
  std::uint64_t environment = 0;
  if (!job.find(e.text("input"))) {
    try {
      const auto files = job.input_files(e, "input");
      const auto [w, h] = io::image_size(files[0]);
      environment = std::min<std::uint64_t>(std::uint64_t(w) * h * files.size() * 16, std::uint64_t(128) << 20);
    } catch (const Error&) {
      environment = 0;  // a missing or bad file is reported by the bake itself, with its reason
    }
  }
  return static_cast<std::uint64_t>(samples * 96) + environment;
}

}  // namespace

Baker preview_baker() {
  const double inf = std::numeric_limits<double>::infinity();
  job::KindSchema schema;
  schema.kind = "preview";
  schema.summary =
      "preview renders: a sphere, torus, plane or the Utah teapot, mirror, diffuse or glass, in an environment map";
  schema.keys = {
      {"input", ValueType::Input,
       "the environment: an image file (lat-long, any cube layout, sphere map; {face} reads six face files) or an "
       "entry (an envmap entry's output)",
       ""},
      {"convention",
       ValueType::Enum,
       "a lat-long environment's convention: gl (SPEC's) or openexr (OpenEXR's LatLongMap)",
       "gl",
       -inf,
       inf,
       {"gl", "openexr"}},
      {"rotate",
       ValueType::Number,
       "turn the environment about +y (as envmap's rotate)",
       "0",
       -36000,
       36000,
       {},
       1,
       0,
       "degrees"},
      {"object",
       ValueType::Enum,
       "what to render: sphere (about the origin), torus (about the y axis), plane (a tile in y = 0, facing +y) or "
       "teapot "
       "(the Utah teapot's Bezier patches, 3.15 tall, standing on y = 0, spout towards +x)",
       "sphere",
       -inf,
       inf,
       {"sphere", "torus", "plane", "teapot"}},
      {"radius", ValueType::Number, "sphere radius; torus major radius", "1", 1e-6, 1e6, {}, 1, 0, "world units"},
      {"minor_radius", ValueType::Number, "torus tube radius", "0.4", 1e-6, 1e6, {}, 1, 0, "world units"},
      {"tile_size",
       ValueType::Vector,
       "plane: width (x) and depth (z), L or Lx,Lz",
       "2",
       1e-6,
       1e6,
       {},
       2,
       std::numeric_limits<double>::quiet_NaN(),
       "world units"},
      {"material",
       ValueType::Enum,
       "mirror (the environment in b = 2 (c . n) n - c), diffuse (irradiance from order-2 spherical harmonics) or "
       "glass "
       "(reflection and refraction by the Fresnel equations, two passes)",
       "mirror",
       -inf,
       inf,
       {"mirror", "diffuse", "glass"}},
      {"tint",
       ValueType::Vector,
       "mirror tint, diffuse albedo or glass transmittance: R,G,B (or one value for all)",
       "1",
       0,
       1e6,
       {},
       3,
       std::numeric_limits<double>::quiet_NaN()},
      {"ior", ValueType::Number, "glass: index of refraction (outside is 1)", "1.5", 0.01, 100},
      {"fresnel",
       ValueType::Enum,
       "glass: exact (the dielectric Fresnel equations, unpolarised) or schlick (his approximation)",
       "exact",
       -inf,
       inf,
       {"exact", "schlick"}},
      {"thickness",
       ValueType::Enum,
       "glass: ray (the refracted ray is marched through the object as the first pass saw it and leaves through the "
       "surface it crosses) or thin (a thin shell: no bending, reflections between its faces summed)",
       "ray",
       -inf,
       inf,
       {"ray", "thin"}},
      {"refine", ValueType::Int,
       "glass, thickness ray: steps from the marched way out to the far surface's tangent plane, read from the first "
       "pass",
       "2", 0, 8},
      {"size", ValueType::Size, "image size: N or W,H", "512", 1, 16384, {}, 1, 0, "pixels"},
      {"samples", ValueType::Int, "samples per pixel on a regular grid, a square (1, 4, 9, ...)", "4", 1, 64},
      {"camera",
       ValueType::Vector,
       "eye position x,y,z; default: in front of the object, a little above and right, "
       "framing it",
       "",
       -1e9,
       1e9,
       {},
       3,
       std::numeric_limits<double>::infinity(),
       "world units"},
      {"target",
       ValueType::Vector,
       "the point looked at; default the object's centre",
       "",
       -1e9,
       1e9,
       {},
       3,
       std::numeric_limits<double>::infinity(),
       "world units"},
      {"up",
       ValueType::Vector,
       "the view's up direction",
       "0,1,0",
       -1e9,
       1e9,
       {},
       3,
       std::numeric_limits<double>::infinity()},
      {"projection",
       ValueType::Enum,
       "perspective or orthographic",
       "perspective",
       -inf,
       inf,
       {"perspective", "orthographic"}},
      {"fov", ValueType::Number, "perspective: vertical field of view", "35", 0.001, 179, {}, 1, 0, "degrees"},
      {"ortho_height",
       ValueType::Number,
       "orthographic: the view's height; default frames the object",
       "",
       1e-9,
       1e9,
       {},
       1,
       0,
       "world units"},
      {"background",
       ValueType::Vector,
       "R,G,B shown where rays miss the object; default the environment",
       "",
       -1e9,
       1e9,
       {},
       3,
       std::numeric_limits<double>::quiet_NaN()},
      {"bump", ValueType::Input,
       "a derivative map (channels dD/du, dD/dv per unit texture coordinate: a kind = \"bump\" entry or a file) that "
       "bumps "
       "the surface over its (u, v)",
       ""},
      {"bump_method",
       ValueType::Enum,
       "blinn (Blinn's normal through the surface gradient, from the derivative map alone), exact (the displaced "
       "surface's normal, with the D n_u, D n_v terms: needs height) or both (side by side: Blinn left, exact right)",
       "blinn",
       -inf,
       inf,
       {"blinn", "exact", "both"}},
      {"height", ValueType::Input, "exact normals: the map of D itself (the one the derivative map was taken of)", ""},
      {"channel", ValueType::Int, "the height map's channel", "0", 0, 63},
      {"height_scale", ValueType::Number,
       "D = height_scale * (h - mid_level), as the bump entry that made the derivatives", "1", -1e9, 1e9},
      {"mid_level", ValueType::Number, "the height value of zero displacement", "0", -1e9, 1e9},
      {"bump_scale", ValueType::Number, "multiplies D and its derivatives (exaggerates or flattens the bump)", "1",
       -1e6, 1e6},
      {"uv_repeat",
       ValueType::Vector,
       "repeats of the bump map over the surface's u and v",
       "1",
       1e-6,
       1e6,
       {},
       2,
       std::numeric_limits<double>::quiet_NaN()},
      {"aovs", ValueType::Bool, "add channels N.X N.Y N.Z (shading normal), Z (distance), F (Fresnel reflectance), U V",
       "false"},
      {"export", ValueType::String,
       "also write the image tonemapped and sRGB-encoded (.png, .tif), relative to output_dir", ""},
      {"export_bits", ValueType::Int, "bits per channel of the export: 8 or 16", "8", 8, 16},
      {"export_alpha", ValueType::Bool, "keep the coverage as the export's alpha", "false"},
      {"exposure",
       ValueType::Number,
       "export: scale by 2^exposure before tonemapping",
       "0",
       -64,
       64,
       {},
       1,
       0,
       "stops"},
      {"tonemap",
       ValueType::Enum,
       "export: aces (Narkowicz's filmic fit), reinhard (v / (1 + v)) or clamp (values above 1 shown as 1)",
       "aces",
       -inf,
       inf,
       {"aces", "reinhard", "clamp"}},
  };
  schema.validate = [](const job::Entry& e) {
    if (!e.has("input")) {
      if (e.pos.file.empty()) throw Error(ExitCode::BadUsage, "kiln preview needs an INPUT: an environment map image");
      throw job_error(e.pos,
                      cat("bake.", e.name, " needs input = \"...\": an environment map (an image file or an entry)"));
    }
    require_export_bits(e);
    const long long n = e.integer("samples"), k = std::lround(std::sqrt(double(n)));
    if (k * k != n) throw e.key_error("samples", cat("must be a square, K x K samples per pixel (got ", n, ")"));
    if (e.text("bump_method") != "blinn" && !e.has("bump"))
      throw e.key_error("bump_method",
                        cat("is \"", e.text("bump_method"), "\", but there is no bump = \"...\" (a derivative map)"));
    if (e.text("bump_method") != "blinn" && !e.has("height"))
      throw e.key_error("bump_method", cat("\"", e.text("bump_method"),
                                           "\" needs height = \"...\": exact normals need D "
                                           "itself (its D n_u, D n_v terms), not only its derivatives"));
    for (const char* key : {"camera", "target", "up"})
      if (e.has(key) && e.numbers(key).size() != 3)
        throw e.key_error(key, cat("is a point or direction: three numbers x,y,z (got ", e.numbers(key).size(), ")"));
    if (e.has("height") && !e.has("bump"))
      throw e.key_error("height", "needs bump = \"...\" too: the derivative map of the same D");
  };
  Baker b;
  b.schema = schema;
  b.bake = bake_preview;
  b.device_bytes = preview_device_bytes;
  return b;
}

}  // namespace kiln::bakers
