// The bump kind's keys, each bound to its member of the settings, with their help and the words of
// its enum keys; the settings an entry's keys come to; the checks across keys, and the kind's
// registration (what it fuses, which of its maps are signed).
#include "kiln/bakers/bump/plan.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

using job::ValueType;

const EnumTable<int>& bump_filters() {
  static const EnumTable<int> table = {{"central", shader::FILTER_CENTRAL},
                                       {"central4", shader::FILTER_CENTRAL4},
                                       {"sobel", shader::FILTER_SOBEL},
                                       {"scharr", shader::FILTER_SCHARR},
                                       {"spectral", shader::FILTER_SPECTRAL}};
  return table;
}

const EnumTable<Wrap>& wraps() {
  static const EnumTable<Wrap> table = {{"repeat", Wrap::Repeat}, {"clamp", Wrap::Clamp}, {"mirror", Wrap::Mirror}};
  return table;
}

const EnumTable<int>& bump_maps() {
  static const EnumTable<int> table = {{"derivatives", shader::BUMP_MAP_DERIVATIVES},
                                       {"normal", shader::BUMP_MAP_TANGENT_NORMAL},
                                       {"object_normal", shader::BUMP_MAP_OBJECT_NORMAL},
                                       {"position", shader::BUMP_MAP_POSITION}};
  return table;
}

const EnumTable<int>& surfaces() {
  static const EnumTable<int> table = {{"plane", shader::SURFACE_PLANE},
                                       {"sphere", shader::SURFACE_SPHERE},
                                       {"cylinder", shader::SURFACE_CYLINDER},
                                       {"torus", shader::SURFACE_TORUS}};
  return table;
}

BumpSettings bump_settings(const job::Entry& e) {
  BumpSettings s = bump_keys().read(e);
  if (s.surface == shader::SURFACE_SPHERE) s.wrap[0] = Wrap::Repeat;  // longitude wraps; v crosses the poles
  // A cylinder's ends are open: unless told otherwise, its v is clamped rather than tiled.
  if (s.surface == shader::SURFACE_CYLINDER && !e.given("wrap")) s.wrap[1] = Wrap::Clamp;
  return s;
}

job::SettingsKeys<HeightSettings> height_keys() {
  job::SettingsKeys<HeightSettings> keys;
  keys.bind(&HeightSettings::channel,
            {.name = "channel",
             .type = ValueType::Int,
             .help = "the height map's channel holding heights, counted from 0 among the channels its input reads "
                     "(the input's _channels and _layer keys choose them)",
             .default_text = "0",
             .min = 0,
             .max = 63})
      .bind(&HeightSettings::height_scale,
            {.name = "height_scale",
             .type = ValueType::Number,
             .help = "displacement per unit of height value: D = height_scale * (h - mid_level)",
             .default_text = "1",
             .min = -1e9,
             .max = 1e9,
             .units = "world units"})
      .bind(&HeightSettings::mid_level, {.name = "mid_level",
                                         .type = ValueType::Number,
                                         .help = "the height value of zero displacement (does not change derivatives)",
                                         .default_text = "0",
                                         .min = -1e9,
                                         .max = 1e9});
  return keys;
}

namespace {

const EnumTable<bool>& normal_kinds() {  // exact?
  static const EnumTable<bool> table = {{"exact", true}, {"blinn", false}};
  return table;
}
const EnumTable<bool>& green_directions() {  // green up?
  static const EnumTable<bool> table = {{"gl", true}, {"dx", false}};
  return table;
}
const EnumTable<bool>& normal_encodings() {  // unorm?
  static const EnumTable<bool> table = {{"signed", false}, {"unorm", true}};
  return table;
}

}  // namespace

const job::SettingsKeys<BumpSettings>& bump_keys() {
  static const job::SettingsKeys<BumpSettings> keys = [] {
    using S = BumpSettings;
    job::SettingsKeys<S> k;
    k.add(image_input_keys(
        {.name = "input",
         .type = ValueType::Input,
         .help = "a height map: an image file, or the name of an entry (a noise entry is differentiated exactly)",
         .required = true}));
    k.include(height_keys());
    k.bind(&S::filter, bump_filters(),
           {.name = "filter",
            .type = ValueType::Enum,
            .help = "derivative filter: central (2nd order), central4 (4th order), sobel, scharr (2nd order + cross "
                    "blur), spectral (FFT, exact below Nyquist; periodic maps, power-of-two sizes up to 4096)",
            .default_text = "central4"});
    k.bind(&S::wrap, wraps(),
           {.name = "wrap",
            .type = ValueType::Words,
            .help = "edges, for u then v: repeat (tiles), clamp (one-sided stencils), mirror; a cylinder's v defaults "
                    "to clamp, a sphere's u repeats and its v crosses the poles",
            .default_text = "repeat",
            .max_len = 2});
    k.bind(&S::map, bump_maps(),
           {.name = "map",
            .type = ValueType::Enum,
            .help = "what to write: derivatives (dDdu, dDdv), normal (tangent space, R G B), object_normal, position "
                    "(X Y Z of p + D n)",
            .default_text = "derivatives"});
    k.bind(&S::surface, surfaces(),
           {.name = "surface",
            .type = ValueType::Enum,
            .help = "the surface the map displaces (docs/CONVENTIONS.md gives each parametrisation)",
            .default_text = "plane"});
    k.bind(&S::exact, normal_kinds(),
           {.name = "normals",
            .type = ValueType::Enum,
            .help = "exact (keeps the D n_u, D n_v terms) or Blinn's approximation (exact on a plane)",
            .default_text = "exact"});
    k.bind(&S::tile_size, {.name = "tile_size",
                           .type = ValueType::Vector,
                           .help = "plane: world size of the tile, L or Lu,Lv",
                           .default_text = "1",
                           .min = 1e-12,
                           .max = 1e12,
                           .max_len = 2,
                           .pad = job::kRepeatLast,
                           .units = "world units"});
    k.include(surface_keys("sphere and cylinder radius; torus major radius"));  // shared with preview
    k.bind(&S::length, {.name = "length",
                        .type = ValueType::Number,
                        .help = "cylinder length (v runs from +length/2 at the top row down)",
                        .default_text = "1",
                        .min = 1e-9,
                        .max = 1e12,
                        .units = "world units"});
    k.bind(&S::fold, {.name = "fold",
                      .type = ValueType::Bool,
                      .help = "add channel fold: 1 where 1 + D k <= 0, the displaced surface folding over itself",
                      .default_text = "false"});
    k.bind(&S::angle, {.name = "angle",
                       .type = ValueType::Bool,
                       .help = "add channel angle: degrees between Blinn's and the exact normal",
                       .default_text = "false"});
    k.bind(&S::green_up, green_directions(),
           {.name = "green",
            .type = ValueType::Enum,
            .help = "normal map green: gl (+Y towards the top row) or dx (+Y towards the bottom row)",
            .default_text = "gl"});
    k.bind(&S::unorm, normal_encodings(),
           {.name = "encoding",
            .type = ValueType::Enum,
            .help = "normal map values: signed (n) or unorm (n * 0.5 + 0.5)",
            .default_text = "signed"});
    k.add(job::export_keys("the normal map as 8- or 16-bit integers (signed normals as n * 0.5 + 0.5)", 16));
    return k;
  }();
  return keys;
}

Baker bump_baker() {
  job::KindSchema schema;
  schema.kind = "bump";
  schema.summary =
      "derivative maps (dD/du, dD/dv), normal maps and displaced surfaces from a height map or a noise entry";
  schema.keys = bump_keys().defs();
  schema.validate = [](const job::Entry& e) {
    require_export_bits(e);
    const BumpSettings s = bump_keys().read(e);  // as given: a sphere's wrap is not yet implied
    if (s.filter == shader::FILTER_SPECTRAL &&   // seen from the keys alone, so `kiln check` says it too
        (s.wrap[0] != Wrap::Repeat || s.wrap[1] != Wrap::Repeat || s.surface == shader::SURFACE_SPHERE))
      throw e.key_error("filter",
                        "spectral differentiates periodic maps only: it needs wrap = \"repeat\" on both axes, and "
                        "no sphere (whose v runs over the poles)");
    if (e.has("export") && s.map != shader::BUMP_MAP_TANGENT_NORMAL && s.map != shader::BUMP_MAP_OBJECT_NORMAL)
      throw e.key_error("export", concat("exports normal maps only; map = \"", bump_maps().word(s.map),
                                         "\" holds values outside [0, 1] (keep them in the EXR)"));
  };
  Baker b;
  b.schema = schema;
  b.prepare = prepare_bump;
  // A noise entry's own pass gives its exact gradient of Y (not of cell values, nor of a curl, nor
  // of another channel: those are read as heights like any image).
  b.fuses = [](const job::Entry& bump, const job::Entry& input) {
    const io::ImageSelection chosen = input_selection(bump, "input");
    const bool height = chosen.layer.empty() && (chosen.channels.empty() || chosen.channels[0] == "Y");
    return input.kind == "noise" && noise_settings(input).smooth_height() && height && bump_settings(bump).channel == 0;
  };
  b.signed_data = [](const job::Entry& e) {
    const BumpSettings s = bump_settings(e);
    return s.map == shader::BUMP_MAP_DERIVATIVES || s.map == shader::BUMP_MAP_POSITION || !s.unorm;
  };
  return b;
}

}  // namespace kiln::bakers
