// The ibl kind's keys over the environment's, each bound to its member of the settings, with
// their help and the words of its enum keys; the settings an entry's keys come to; the checks
// across keys (each map's own keys and output paths), and the kind's registration.
#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/ibl/plan.h"
#include "kiln/core/text.h"
#include "kiln/io/coefficients.h"

namespace kiln::bakers {

using job::ValueType;

const EnumTable<IblMap>& ibl_maps() {
  static const EnumTable<IblMap> table = {
      {"specular", IblMap::Specular}, {"irradiance", IblMap::Irradiance}, {"sh", IblMap::Sh}, {"brdf", IblMap::Brdf}};
  return table;
}

namespace {

int floor_log2(long long v) {
  int k = 0;
  while ((2LL << k) <= v) ++k;
  return k;
}

int default_size(IblMap map) { return map == IblMap::Specular ? 256 : map == IblMap::Brdf ? 128 : 32; }

const job::SettingsKeys<IblSettings>& ibl_keys();

}  // namespace

IblSettings ibl_settings(const job::Entry& e) {
  IblSettings s = ibl_keys().read(e);
  s.size = s.size_key.value_or(default_size(s.map));
  s.mips = s.mips_key.value_or(floor_log2(s.size) + 1);
  if (s.map == IblMap::Specular || s.map == IblMap::Irradiance)
    s.layout = output_cube_layout(e, s.layout_key, s.openexr);
  s.one_file = s.map == IblMap::Specular && s.layout == CubeLayout::OpenExr && s.mips > 1 && e.has("output") &&
               !job::holds(e.text("output"), job::kMipPlaceholder);
  return s;
}

namespace {

const EnumTable<bool>& irradiance_methods() {  // by SH?
  static const EnumTable<bool> table = {{"exact", false}, {"sh", true}};
  return table;
}

const job::SettingsKeys<IblSettings>& ibl_keys() {
  static const job::SettingsKeys<IblSettings> keys = [] {
    using S = IblSettings;
    job::SettingsKeys<EnvironmentSettings> environment = environment_keys();
    job::KeyDef& input = environment.def("input");
    input.required = false;
    input.help += "; every map but brdf reads one";
    job::SettingsKeys<S> k;
    k.include(environment);
    k.bind(
        &S::map, ibl_maps(),
        {.name = "map",
         .type = ValueType::Enum,
         .help = "what to bake: specular (a GGX-prefiltered cube mip chain), irradiance (a cube of E/pi), sh (order-2 "
                 "spherical-harmonic coefficients, JSON), brdf (the split-sum table: R scale, G bias; no input)",
         .default_text = "specular"});
    k.bind(
        &S::size_key,
        {.name = "size",
         .type = ValueType::Int,
         .help = "the cube's face size at level 0 (specular, irradiance) or the BRDF table's N; default: specular 256, "
                 "irradiance 32, brdf 128",
         .min = 1,
         .max = 2048,
         .units = "texels"});
    k.bind(
        &S::mips_key,
        {.name = "mips",
         .type = ValueType::Int,
         .help = "specular levels: level m has faces of max(1, size >> m) texels and roughness m / (mips - 1); at most "
                 "log2(size) + 1, its default (down to 1x1 faces)",
         .min = 1,
         .max = 16});
    k.bind(&S::layout_key, cube_layouts(),
           {.name = "layout",
            .type = ValueType::Enum,
            .help =
                "the cubes' layout, as envmap's: faces (six files: {face} in the output path), hcross, vcross, strip, "
                "openexr; default: faces if the output holds {face}, openexr under convention = openexr, else hcross"});
    k.add({.name = "samples",
           .type = ValueType::Int,
           .help = "no longer used: the specular levels are summed over the environment's moment tree, with no "
                   "samples; a job that sets it still bakes, with a warning",
           .retired = "has no effect: the specular levels are summed over the environment's moment tree, not sampled "
                      "(README, IBL keys)"});
    k.bind(&S::sh_irradiance, irradiance_methods(),
           {.name = "method",
            .type = ValueType::Enum,
            .help = "irradiance: exact (the cosine convolution over the environment) or sh (its order-2 approximation)",
            .default_text = "exact",
            .choices = {"exact", "sh"}});
    k.bind(
        &S::convolve,
        {.name = "convolve",
         .type = ValueType::Bool,
         .help = "sh: write the irradiance coefficients A_l c_lm (A = pi, 2pi/3, pi/4) instead of the radiance's c_lm",
         .default_text = "false"});
    return k;
  }();
  return keys;
}

}  // namespace

Baker ibl_baker() {
  job::KindSchema schema;
  schema.kind = "ibl";
  schema.summary =
      "image-based lighting by the split sum: GGX-prefiltered specular mips, irradiance, spherical harmonics, the "
      "BRDF table";
  schema.output_extensions = {".exr", ".json"};
  schema.keys = ibl_keys().defs();
  schema.validate = [](const job::Entry& e) {
    const IblSettings s = ibl_settings(e);
    const IblMap map = s.map;
    const std::string_view word = ibl_maps().word(map);
    auto only = [&](std::string_view key, IblMap m, const char* which) {
      if (e.given(key) && map != m)
        throw e.key_error(key, concat("applies to map = \"", which, "\" only (this entry's map is \"", word, "\")"));
    };
    if (map == IblMap::Brdf && e.has("input"))
      throw e.key_error("input", "is not read by map = \"brdf\": the BRDF table depends on no environment");
    if (map != IblMap::Brdf && !e.has("input"))
      throw e.key_error("map",
                        "needs an environment: give input (an image file or an entry); only map = \"brdf\" "
                        "reads none");
    if (map == IblMap::Brdf)
      for (const char* key : {"convention", "rotate"})
        if (e.given(key)) throw e.key_error(key, "does not apply to map = \"brdf\", which reads no environment");
    only("mips", IblMap::Specular, "specular");
    only("convolve", IblMap::Sh, "sh");
    only("method", IblMap::Irradiance, "irradiance");
    if (map == IblMap::Sh)
      for (const char* key : {"format", "compression"}) {
        const std::string& origin = e.setting(key).origin;
        if (origin != "default" && origin != "[job]")  // a job-wide default applies to the job's EXRs
          throw e.key_error(key, "does not apply to map = \"sh\", which writes JSON");
      }
    if (map == IblMap::Sh || map == IblMap::Brdf) {
      if (s.layout_key) throw e.key_error("layout", concat("lays out cubes, but map = \"", word, "\""));
      if (s.size_key && map == IblMap::Sh)
        throw e.key_error("size", "does not apply to map = \"sh\" (9 coefficients per channel)");
    }
    const int size = s.size;
    if (s.mips_key) {
      const int most = floor_log2(size) + 1;
      if (*s.mips_key > most)
        throw e.key_error("mips",
                          concat("is more than faces of ", size, " texels have levels: at most log2(size) + 1 = ", most,
                                 " (down to 1x1; got ", *s.mips_key, ")"));
    }
    if (!e.has("output")) return;
    const std::string& output = e.text("output");
    const bool json = io::json_path(output);
    if (map == IblMap::Sh && !json)
      throw e.key_error("output", "must end in .json: map = \"sh\" writes its coefficients as JSON");
    if (map != IblMap::Sh && json)
      throw e.key_error(
          "output", concat("ends in .json, which only map = \"sh\" writes; map = \"", word, "\" writes EXR images"));
    const bool cube = map == IblMap::Specular || map == IblMap::Irradiance;
    const bool faces = cube && output_cube_layout(e, s.layout_key, s.openexr) == CubeLayout::Faces;
    if (job::holds(output, job::kFacePlaceholder) && !faces)
      throw e.key_error("output",
                        cube ? concat("holds {face}, which only layout = \"faces\" fills (layout = \"",
                                      cube_layouts().word(output_cube_layout(e, s.layout_key, s.openexr)), "\")")
                             : concat("holds {face}, but map = \"", word, "\" writes one file"));
    if (faces && !job::holds(output, job::kFacePlaceholder))
      throw e.key_error("output", "needs {face} in its path for layout = \"faces\": one file per face");
    const int mips = map == IblMap::Specular ? s.mips : 1;
    const bool openexr = cube && output_cube_layout(e, s.layout_key, s.openexr) == CubeLayout::OpenExr;
    if (mips > 1 && !job::holds(output, job::kMipPlaceholder)) {
      if (!openexr)
        throw e.key_error("output", concat("needs {mip} in its path: the specular chain has ", mips,
                                           " levels, one file each (or set mips = 1, or layout = \"openexr\" for "
                                           "one tiled, mip-mapped file)"));
      if ((size & (size - 1)) != 0 || mips != floor_log2(size) + 1)
        throw e.key_error("output",
                          concat("holds no {mip}, so it is one tiled, mip-mapped OpenEXR cube whose levels are the "
                                 "chain's: that needs a power-of-two size and mips = log2(size) + 1 (size ",
                                 size, ", mips ", mips, ")"));
    }
    if (mips == 1 && job::holds(output, job::kMipPlaceholder) && map != IblMap::Specular)
      throw e.key_error("output", concat("holds {mip}, but map = \"", word, "\" has no levels"));
  };
  Baker b;
  b.schema = schema;
  b.schema.outputs = [](const job::Entry& e) {
    const IblSettings s = ibl_settings(e);
    if (s.map == IblMap::Sh || s.map == IblMap::Brdf || s.one_file) return job::OutputSet{{}};
    const int levels = s.map == IblMap::Specular ? s.mips : 1;
    job::OutputSet parts;
    for (int m = 0; m < levels; ++m)
      for (std::size_t f = 0; f < parts_per_level(s); ++f) {
        job::OutputPart part;
        if (s.map == IblMap::Specular) part.values.push_back({job::kMipPlaceholder, std::to_string(m)});
        if (s.layout == CubeLayout::Faces) part.values.push_back({job::kFacePlaceholder, job::kFaceNames[f]});
        parts.push_back(part);
      }
    return parts;
  };
  b.result_cube_layout = [](const job::Entry& e) {  // one level's faces, stacked (a chain's levels are not one cube)
    const IblSettings s = ibl_settings(e);
    const bool cube = s.map == IblMap::Irradiance || (s.map == IblMap::Specular && s.mips == 1);
    return cube ? std::string(cube_layouts().word(CubeLayout::Faces)) : std::string();
  };
  b.prepare = prepare_ibl;
  b.signed_data = [](const job::Entry&) { return false; };
  return b;
}

}  // namespace kiln::bakers
