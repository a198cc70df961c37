// The keys of a kind that reads an environment (envmap, ibl, preview), each bound to its member of
// EnvironmentSettings: input and its selection, input_layout, convention, rotate. An envmap
// entry's settings are its own keys' (envmap/envmap.h), from and allow_aspect among them.
#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/envmap/envmap.h"

namespace kiln::bakers {

using job::ValueType;

namespace {

// Key input_layout's words: auto, then every cube layout.
std::vector<std::string> input_layouts() {
  std::vector<std::string> words = {"auto"};
  for (const auto& w : cube_layouts().words()) words.push_back(w);
  return words;
}

const EnumTable<bool>& conventions() {  // OpenEXR's?
  static const EnumTable<bool> table = {{"gl", false}, {"openexr", true}};
  return table;
}

}  // namespace

job::SettingsKeys<EnvironmentSettings> environment_keys() {
  using S = EnvironmentSettings;
  job::SettingsKeys<S> k;
  k.add(image_input_keys(
      {.name = "input",
       .type = ValueType::Input,
       .help = "an environment map: an image file (lat-long, any cube layout, sphere map; a path with {face} reads "
               "six face files px nx py ny pz nz) or an entry",
       .required = true}));
  k.bind(&S::input_layout,
         {.name = "input_layout",
          .type = ValueType::Enum,
          .help = "the input cube's layout: auto (six {face} files; OpenEXR's envmap attribute; an entry's or a kiln "
                  "array's own; else by its shape: hcross 4:3, vcross 3:4, strip 6:1, and a 1:6 file OpenEXR's cube, "
                  "with a warning, while a 1:6 array must say), faces (N x 6N: six faces stacked +X -X +Y -Y +Z -Z, "
                  "each in kiln's GL orientation, as layout = \"faces\" holds them in memory), hcross, vcross, strip, "
                  "openexr (OpenEXR's N x 6N cube)",
          .default_text = "auto",
          .choices = input_layouts()});
  k.bind(&S::openexr, conventions(),
         {.name = "convention",
          .type = ValueType::Enum,
          .help = "lat-long maps read and written: gl (the GL cube frame: the faces cmft, filament and py360convert "
                  "make) or openexr (OpenEXR's LatLongMap, as exrenvmap and Blender read it)",
          .default_text = "gl",
          .choices = {"gl", "openexr"}});
  k.bind(&S::rotate_degrees,
         {.name = "rotate",
          .type = ValueType::Number,
          .help = "turn the environment about the up axis (+y); content moves towards +longitude, rightwards in a gl "
                  "lat-long",
          .default_text = "0",
          .min = -36000,
          .max = 36000,
          .units = "degrees"});
  return k;
}

EnvironmentSettings environment_settings(const job::Entry& e) {
  if (e.kind == "envmap") return envmap_settings(e);
  return environment_keys().read(e);
}

}  // namespace kiln::bakers
