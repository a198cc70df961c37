// The preview baker's run: the environment's texels, the bump map and the IBL set uploaded, the
// two passes (compute/preview_geometry.comp, then preview_shade.comp) over bands of samples, each
// pixel the mean of its samples; a side-by-side render, the header and the tonemapped export.
#include <algorithm>
#include <cstring>
#include <optional>

#include "kiln/bakers/preview/math.h"
#include "kiln/bakers/preview/plan.h"
#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/display.h"
#include "kiln/io/images.h"

namespace kiln::bakers {

namespace {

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

}  // namespace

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

}  // namespace kiln::bakers
