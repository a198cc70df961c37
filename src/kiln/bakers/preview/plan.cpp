// The preview baker's prepare(): the environment's layout (resampled first where it is larger than
// one binding, and to a lat-long for a diffuse material's SH), the bump and height maps' shapes,
// a pbr preview's IBL entries, and the buffers of the two passes.
#include <algorithm>

#include "kiln/bakers/preview/math.h"
#include "kiln/bakers/preview/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

// The environment as RGBA texels within one buffer binding: resampled to a lat-long first when it
// is larger (a preview's reflections need no more than 8M texels).
std::optional<EnvLayout> resampled_layout(const gpu::DeviceProfile& device, const EnvLayout& layout) {
  const std::uint64_t most = device.limits.max_storage_buffer_range / 16;
  if (std::uint64_t(layout.width) * layout.height <= most) return std::nullopt;
  int h = 1;  // a 2h x h lat-long, as large as fits
  while (std::uint64_t(4 * h) * (2 * h) <= most && 4 * h <= 16384) h *= 2;
  return latlong_layout(2 * h, h, false);
}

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

}  // namespace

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

}  // namespace kiln::bakers
