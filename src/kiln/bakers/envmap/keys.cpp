// The envmap kind's own keys (from, to, layout, size, samples, mirror, allow_aspect, export) over
// the environment's, each bound to its member of the settings; the checks across keys, and the
// kind's registration (its parts, the cube layout of its result).
#include <cmath>

#include "kiln/bakers/envmap/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

using job::ValueType;

namespace {

// Key `samples`: "auto" (0), or K x K taps.
int samples_of(const job::Value& v) { return v.text.empty() ? int(v.numbers.at(0)) : 0; }

}  // namespace

const job::SettingsKeys<EnvmapSettings>& envmap_keys() {
  static const job::SettingsKeys<EnvmapSettings> keys = [] {
    using S = EnvmapSettings;
    job::SettingsKeys<S> k;
    k.include(environment_keys());
    k.bind(
        &S::from,
        {.name = "from",
         .type = ValueType::Enum,
         .help = "what the input is: auto (its OpenEXR envmap attribute, {face} in its path, else its shape: lat-long "
                 "2:1, a cube 4:3, 3:4, 6:1 or 1:6 (input_layout says which layout), sphere map 1:1), latlong, cube or "
                 "sphere",
         .default_text = "auto",
         .choices = {"auto", "latlong", "cube", "sphere"}});
    k.bind(&S::to, {.name = "to",
                    .type = ValueType::Enum,
                    .help = "what to write: cube, sphere (OpenGL sphere map seen from +z) or latlong",
                    .default_text = "cube",
                    .choices = {"cube", "sphere", "latlong"}});
    k.bind(&S::layout, cube_layouts(),
           {.name = "layout",
            .type = ValueType::Enum,
            .help = "the output cube's layout: faces (six files: {face} in the output path becomes px nx py ny pz nz), "
                    "hcross, vcross (-Z turned half a turn), strip (6x1, +X to -Z), openexr (N x 6N, envmap = cube, "
                    "OpenEXR's orientation); default: faces if the output holds {face}, openexr under convention = "
                    "openexr, else hcross"});
    k.bind(&S::size,
           {.name = "size",
            .type = ValueType::Size,
            .help = "output size: the cube's face N; the lat-long's width N (height N/2) or W,H; the sphere map's N. "
                    "Default: the input's resolution (a W-wide lat-long, W/4 faces and a W/2 sphere map match)",
            .min = 1,
            .max = 32768,
            .units = "texels"});
    k.bind(&S::samples,
           {.name = "samples",
            .type = ValueType::WordOrInt,
            .help = "taps per output texel, a square (1, 4, 9, ..., 256), averaged over its footprint with solid-angle "
                    "weights; auto: 1 when the output is about as fine as the input, more when it is coarser",
            .default_text = "auto",
            .min = 1,
            .max = shader::ENVMAP_MAX_TAPS * shader::ENVMAP_MAX_TAPS,
            .choices = {"auto"}},
           samples_of);
    k.bind(&S::mirror, {.name = "mirror",
                        .type = ValueType::Bool,
                        .help = "mirror the environment left-right (x -> -x in the GL frame), after the rotation",
                        .default_text = "false"});
    k.bind(
        &S::allow_aspect,
        {.name = "allow_aspect",
         .type = ValueType::Bool,
         .help = "accept a lat-long input or size that is not 2:1 (rows still span pole to pole, columns a full turn)",
         .default_text = "false"});
    k.add(
        job::export_keys("a preview of the output, clamped to [0, 1] and sRGB-encoded (the EXR keeps every "
                         "value)",
                         8));
    return k;
  }();
  return keys;
}

EnvmapSettings envmap_settings(const job::Entry& e) { return envmap_keys().read(e); }

Baker envmap_baker() {
  job::KindSchema schema;
  schema.kind = "envmap";
  schema.summary = "environment maps: lat-long to cube (faces, crosses, strip, OpenEXR) or sphere map, and back";
  schema.keys = envmap_keys().defs();
  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    if (e.has("export") && job::holds(e.text("export"), job::kFacePlaceholder))
      throw e.key_error("export", "is one preview of the whole output (faces stacked, +X first); it takes no {face}");
    const EnvmapSettings s = envmap_settings(e);
    if (s.samples > 0) {
      const long long n = s.samples;
      const long long k = std::lround(std::sqrt(double(n)));
      if (k * k != n)
        throw e.key_error("samples", concat("must be a square, K x K taps per texel (got ", n, "; ",
                                            (k - 1) * (k - 1) > 0 ? concat((k - 1) * (k - 1), ", ") : "", k * k,
                                            " and ", (k + 1) * (k + 1), " are near)"));
    }
    const std::string& to = s.to;
    if (s.layout && to != "cube") throw e.key_error("layout", concat("lays out cube faces, but to = \"", to, "\""));
    const bool face_files = e.has("output") && job::holds(e.text("output"), job::kFacePlaceholder);
    if (face_files && (to != "cube" || output_cube_layout(e, s.layout, s.openexr) != CubeLayout::Faces))
      throw e.key_error(
          "output",
          concat("holds {face}, which only layout = \"faces\" fills (to = \"", to, "\"",
                 to == "cube" ? concat(", layout = \"", layout_name(output_cube_layout(e, s.layout, s.openexr)), "\"")
                              : "",
                 ")"));
    if (e.has("output") && to == "cube" && output_cube_layout(e, s.layout, s.openexr) == CubeLayout::Faces &&
        !face_files)
      throw e.key_error("output",
                        "needs {face} in its path for layout = \"faces\": one file per face (px nx py ny pz nz)");
    if (s.size) {
      const auto [w, h] = *s.size;
      if ((to == "cube" || to == "sphere") && w != h)
        throw e.key_error("size", concat("must be square for to = \"", to, "\" (got ", w, "x", h,
                                         "): ", to == "cube" ? "cube faces are square" : "a sphere map is square"));
      if (to == "latlong" && w != h && w != 2 * h && !s.allow_aspect)
        throw e.key_error("size", concat("is ", w, "x", h,
                                         ", not 2:1 as a lat-long map is; give its width alone, or "
                                         "set allow_aspect = true"));
      if (to == "latlong" && (w < 2 || (w != h && h < 2)))
        throw e.key_error("size", "must be at least 2x2 for a lat-long map");
    }
  };
  Baker b;
  b.schema = schema;
  b.schema.outputs = [](const job::Entry& e) {
    if (!e.has("output") || !job::holds(e.text("output"), job::kFacePlaceholder)) return job::OutputSet{{}};
    job::OutputSet faces;
    for (const char* face : job::kFaceNames) faces.push_back({{{job::kFacePlaceholder, face}}});
    return faces;
  };
  b.result_cube_layout = [](const job::Entry& e) {
    const EnvmapSettings s = envmap_settings(e);
    return s.to == "cube" ? layout_name(output_cube_layout(e, s.layout, s.openexr)) : std::string();
  };
  b.prepare = prepare_envmap;
  return b;
}

}  // namespace kiln::bakers
