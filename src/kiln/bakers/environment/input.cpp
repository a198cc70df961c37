// What an entry's environment input is, from its producer, its file's OpenEXR envmap attribute,
// {face} and its shape, as the entry's keys refine it; and its pixels, an entry's result or files
// read (six {face} files stacked). An envmap entry's own keys (from, allow_aspect, and to and
// layout for what it writes) are read through envmap/envmap.h: the one kind the service knows.
#include <cstring>

#include "kiln/bakers/environment/environment.h"
#include "kiln/bakers/envmap/envmap.h"
#include "kiln/core/text.h"

namespace kiln::bakers {

namespace {

CubeLayout layout_of(const std::string& name) { return cube_layouts().value(name); }

// ---- Reading the input: what it is, from the keys, the file's header and its size.

[[noreturn]] void bad_input(const std::string& what, const std::string& why) {
  throw Error(ExitCode::InvalidInput, concat(what, ": ", why));
}

// The cube layout of a W x H image, checking that its faces are square and whole.
EnvLayout cube_of_size(CubeLayout layout, int w, int h, const std::string& what) {
  int n = 0;
  bool fits = false;
  switch (layout) {
    case CubeLayout::HCross: n = w / 4, fits = w == 4 * n && h == 3 * n; break;
    case CubeLayout::VCross: n = w / 3, fits = w == 3 * n && h == 4 * n; break;
    case CubeLayout::Strip: n = h, fits = w == 6 * n; break;
    default: n = w, fits = h == 6 * n; break;
  }
  if (!fits || n < 1) {
    static const char* shapes[] = {"N x 6N (six faces stacked)", "4N x 3N", "3N x 4N", "6N x N", "N x 6N"};
    bad_input(what, concat("is ", w, "x", h, ", which is no ", layout_name(layout), " cube of square faces (a ",
                           layout_name(layout), " cube is ", shapes[static_cast<int>(layout)], ")"));
  }
  return cube_layout(layout, n);
}

// A cube layout by aspect alone, or none.
std::optional<CubeLayout> cube_by_aspect(int w, int h) {
  if (w % 4 == 0 && w * 3 == h * 4) return CubeLayout::HCross;
  if (w % 3 == 0 && w * 4 == h * 3) return CubeLayout::VCross;
  if (w == 6 * h) return CubeLayout::Strip;
  if (h == 6 * w) return CubeLayout::OpenExr;
  return std::nullopt;
}

// How to say what the input is: with `keys` where this kind has them (envmap), else through an
// envmap entry that converts it (ibl, preview read what envmap writes).
std::string say_what_it_is(const job::Entry& e, const std::string& keys) {
  if (e.kind == "envmap") return concat("set ", keys);
  return concat("kind = \"", e.kind, "\" has no such keys: convert it with a kind = \"envmap\" entry (", keys,
                ", to = \"cube\") and give that entry as input");
}

EnvLayout latlong_checked(const job::Entry& e, int w, int h, bool openexr, const std::string& what) {
  if (w != 2 * h && !environment_settings(e).allow_aspect)
    bad_input(what, concat("is ", w, "x", h, ", not 2:1 as a lat-long map is; ",
                           say_what_it_is(e,
                                          "allow_aspect = true to read it anyway, its rows still spanning pole "
                                          "to pole and its columns a full turn")));
  if (w < 2 || h < 2) bad_input(what, concat("is ", w, "x", h, ": a lat-long map needs at least 2x2 texels"));
  return latlong_layout(w, h, openexr);
}

// Where an input's pixels come from, for what its shape alone may say.
enum class Source {
  File,       // one image file: its OpenEXR envmap attribute says what it is, else its shape
  FaceFiles,  // six {face} files, stacked: GL faces
  Memory,     // an array held in memory, or an entry's result that declares no layout
};

// What the input is. `envmap` is the file's OpenEXR envmap attribute.
EnvLayout input_layout(const job::Entry& e, int w, int h, const std::string& envmap, Source source,
                       const std::string& what, const Log& log) {
  const EnvironmentSettings settings = environment_settings(e);
  const bool openexr = settings.openexr;
  std::string from = settings.from;
  const std::string& given_layout = settings.input_layout;
  if (source == Source::FaceFiles) {
    if (from != "auto" && from != "cube")
      throw e.key_error("from", concat("is \"", from, "\", but ", what, " is six cube faces"));
    if (given_layout != "auto" && given_layout != "faces")
      throw e.key_error("input_layout", concat("is \"", given_layout, "\", but ", what,
                                               " is six face files ({face} in its path), which are faces"));
    return cube_of_size(CubeLayout::Faces, w, h, what);
  }
  if (from == "auto") {
    if (given_layout != "auto" || envmap == "cube")
      from = "cube";
    else if (envmap == "latlong" || w == 2 * h)
      from = "latlong";
    else if (cube_by_aspect(w, h))
      from = "cube";
    else if (w == h)
      from = "sphere";
    else
      bad_input(what, concat("is ", w, "x", h,
                             ", which is no environment map shape: lat-long 2:1, hcross 4:3, vcross "
                             "3:4, strip 6:1, openexr cube 1:6, sphere map 1:1; ",
                             say_what_it_is(e, "from, and allow_aspect = true for a lat-long of another aspect")));
  }
  if (from == "latlong") {
    if (envmap == "latlong" && !openexr)
      log.warn(concat(what,
                      " says it is an OpenEXR lat-long map (envmap = latlong) but is read with convention = \"gl\"; "
                      "set convention = \"openexr\" to read it as OpenEXR does"));
    return latlong_checked(e, w, h, openexr, what);
  }
  if (from == "sphere") {
    if (w != h) bad_input(what, concat("is ", w, "x", h, ": a sphere map is square"));
    return sphere_layout(w);
  }
  if (given_layout != "auto") {
    if (envmap == "cube" && given_layout != "openexr")
      log.warn(concat(what, " says it is an OpenEXR cube (envmap = cube) but is read as input_layout = \"",
                      given_layout, "\", as asked"));
    return cube_of_size(layout_of(given_layout), w, h, what);
  }
  if (envmap == "cube") return cube_of_size(CubeLayout::OpenExr, w, h, what);
  if (auto l = cube_by_aspect(w, h)) {
    // N x 6N is two layouts: six GL faces stacked (kiln's faces) or OpenEXR's cube, each face
    // oriented otherwise. A file without OpenEXR's attribute is read as OpenEXR's, as kiln always
    // read it (exrenvmap's layout), and says so; an image in memory has no history: it must say.
    if (*l == CubeLayout::OpenExr && source == Source::Memory)
      throw e.key_error("input_layout",
                        concat(what, " is ", w, "x", h,
                               ", which is either six faces stacked in kiln's GL orientation (input_layout = "
                               "\"faces\", as kiln returns a cube's faces) or OpenEXR's cube (input_layout = "
                               "\"openexr\"): say which"));
    if (*l == CubeLayout::OpenExr)
      log.warn(concat(what, " is ", w, "x", h,
                      " without OpenEXR's envmap attribute: read as OpenEXR's cube (N x 6N); set input_layout = "
                      "\"openexr\" to say so, or \"faces\" for six faces stacked in kiln's GL orientation"));
    return cube_of_size(*l, w, h, what);
  }
  bad_input(what, concat("is ", w, "x", h,
                         ", which is no cube layout: hcross 4:3, vcross 3:4, strip 6:1, openexr 1:6 "
                         "(or six files through {face} in the path)"));
}

// The layout an envmap entry writes, for an image of that size (its result).
EnvLayout produced_layout(const job::Entry& e, int w, int h) {
  const EnvmapSettings s = envmap_settings(e);
  if (s.to == "sphere") return sphere_layout(w);
  if (s.to == "latlong") return latlong_layout(w, h, s.openexr);
  return cube_of_size(output_cube_layout(e, s.layout, s.openexr), w, h, concat("bake.", e.name));
}

// Six square face files stacked into one image, +X at the top, each read as the entry's `key`
// selects.
io::Image read_faces(const job::Entry& e, std::string_view key, const std::vector<std::filesystem::path>& files) {
  io::Image stack;
  for (std::size_t f = 0; f < files.size(); ++f) {
    io::Image face = read_input_file(e, key, files[f]);
    if (face.width != face.height)
      bad_input(files[f].string(), concat("is ", face.width, "x", face.height, ": cube faces are square"));
    if (f == 0) {
      stack.width = face.width;
      stack.height = 6 * face.height;
      stack.channels = face.channels;
      stack.stored_as = face.stored_as;
      stack.pixels.resize(face.pixels.size() * 6);
    } else if (face.width != stack.width || face.channels.size() != stack.channels.size()) {
      bad_input(files[f].string(),
                concat("is ", face.width, "x", face.height, " with ", face.channels.size(), " channel(s); ",
                       files[0].string(), " is ", stack.width, "x", stack.width, " with ", stack.channels.size()));
    }
    std::memcpy(stack.pixels.data() + f * face.pixels.size(), face.pixels.data(), face.pixels.size() * sizeof(float));
  }
  return stack;
}

}  // namespace

CubeLayout output_cube_layout(const job::Entry& e, std::optional<CubeLayout> layout, bool openexr) {
  if (layout) return *layout;
  if (e.has("output") && job::holds(e.text("output"), job::kFacePlaceholder)) return CubeLayout::Faces;
  return openexr ? CubeLayout::OpenExr : CubeLayout::HCross;
}

EnvLayout environment_layout(const job::Entry& e, const InputInfo& input, const Log& log) {
  const int w = input.shape.width, h = input.shape.height;
  if (input.shape.channels.size() > 4)  // said at the key, with what was read and what chooses fewer
    throw e
        .key_error("input", concat("names ", input.what, ", which is read as ", input.shape.channels.size(),
                                   " channels (", io::listed(input.shape.channels),
                                   "), but an environment map has 1 to 4: choose them with input_channels "
                                   "or input_layer"))
        .with_code(ExitCode::InvalidInput);
  if (const job::Entry* producer = input.producer) {  // read as what that entry made
    if (producer->kind == "envmap") return produced_layout(*producer, w, h);
    const Baker* baker = find_baker(producer->kind);
    const std::string made = baker && baker->result_cube_layout ? baker->result_cube_layout(*producer) : "";
    if (!made.empty()) return cube_of_size(layout_of(made), w, h, input.what);
    return input_layout(e, w, h, "", Source::Memory, input.what, log);
  }
  if (input.files.empty()) return input_layout(e, w, h, "", Source::Memory, input.what, log);  // held
  const bool stacked = input.files.size() == 6;
  if (stacked && w * 6 != h)
    bad_input(input.files[0].string(), concat("is ", w, "x", h / 6, ": cube faces are square"));
  return input_layout(e, w, h, input.envmap, stacked ? Source::FaceFiles : Source::File, input.what, log);
}

EnvSource read_environment(const job::Entry& e, std::string_view key, const BakeInputs& in) {
  EnvSource src;
  if (in.entries.count(e.text(key)) || in.job->held_image(e, key)) {
    const InputImage held = input_image(e, key, in, src.owned);  // src.owned where a selection copies it
    if (held.image != &src.owned) src.entry_image = held.image;
    src.what = held.what;
    return src;
  }
  const auto files = in.job->input_files(e, key);
  if (files.size() == 6) {
    src.owned = read_faces(e, key, files);
    src.what = in.job->input_path(e, key).string();
  } else {
    src.owned = read_input_file(e, key, files[0]);
    src.what = files[0].string();
  }
  return src;
}

}  // namespace kiln::bakers
