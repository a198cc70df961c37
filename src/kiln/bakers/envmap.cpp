#include "kiln/bakers/envmap.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/pipeline.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/display.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

const EnumTable<CubeLayout>& cube_layouts() {
  static const EnumTable<CubeLayout> table = {{"faces", CubeLayout::Faces},
                                              {"hcross", CubeLayout::HCross},
                                              {"vcross", CubeLayout::VCross},
                                              {"strip", CubeLayout::Strip},
                                              {"openexr", CubeLayout::OpenExr}};
  return table;
}

namespace {

std::string layout_name(CubeLayout l) { return std::string(cube_layouts().word(l)); }
CubeLayout layout_of(const std::string& name) { return cube_layouts().value(name); }

// Texels that cover the sphere once, for comparing resolutions (a sphere map uses its disc).
double texels_on_sphere(const EnvLayout& l) {
  switch (l.mapping) {
    case EnvMapping::Cube:
    case EnvMapping::CubeOpenExr: return 6.0 * l.face * l.face;
    case EnvMapping::Sphere: return 0.7853981633974483 * l.width * l.height;
    default: return double(l.width) * l.height;
  }
}

}  // namespace

std::string EnvLayout::describe() const {
  switch (mapping) {
    case EnvMapping::LatLong: return concat("lat-long ", width, "x", height, " (convention gl)");
    case EnvMapping::LatLongOpenExr: return concat("lat-long ", width, "x", height, " (convention openexr)");
    case EnvMapping::Sphere: return concat("sphere map ", width, "x", height);
    default: return concat("cube (", layout_name(cube), ", ", width, "x", height, ", faces ", face, "x", face, ")");
  }
}

std::array<double, 3> cube_face_direction(int face, double sc, double tc) {
  const auto vec3 = [](double x, double y, double z) { return std::array<double, 3>{x, y, z}; };
  switch (face) { KILN_CUBE_FACE_DIRECTIONS(vec3, sc, tc); }
}

EnvLayout cube_layout(CubeLayout layout, int n) {
  EnvLayout l;
  l.mapping = layout == CubeLayout::OpenExr ? EnvMapping::CubeOpenExr : EnvMapping::Cube;
  l.cube = layout;
  l.face = n;
  // Face squares in units of n: +X -X +Y -Y +Z -Z.
  static const int cross_h[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {3, 1}};
  static const int cross_v[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {1, 3}};
  for (int f = 0; f < 6; ++f) {
    FacePlace& p = l.faces[f];
    p.present = true;
    switch (layout) {
      case CubeLayout::HCross: p.x = cross_h[f][0] * n, p.y = cross_h[f][1] * n; break;
      case CubeLayout::VCross:
        p.x = cross_v[f][0] * n, p.y = cross_v[f][1] * n;
        p.rotated = f == 5;  // so that -Z continues -Y below it
        break;
      case CubeLayout::Strip: p.x = f * n; break;
      default: p.y = f * n; break;  // faces (stacked) and openexr (its own orientation, in the kernel)
    }
  }
  switch (layout) {
    case CubeLayout::HCross: l.width = 4 * n, l.height = 3 * n; break;
    case CubeLayout::VCross: l.width = 3 * n, l.height = 4 * n; break;
    case CubeLayout::Strip: l.width = 6 * n, l.height = n; break;
    default: l.width = n, l.height = 6 * n; break;
  }
  return l;
}

EnvLayout latlong_layout(int width, int height, bool openexr) {
  EnvLayout l;
  l.mapping = openexr ? EnvMapping::LatLongOpenExr : EnvMapping::LatLong;
  l.width = width;
  l.height = height;
  return l;
}

EnvLayout sphere_layout(int size) {
  EnvLayout l;
  l.mapping = EnvMapping::Sphere;
  l.width = l.height = size;
  return l;
}

Turn envmap_turn(const EnvmapOptions& options) {
  const double a = -options.rotate_degrees * 3.14159265358979323846 / 180.0, m = options.mirror ? -1.0 : 1.0;
  return {{{m * std::cos(a), 0, m * std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}}};
}

int auto_taps_per_axis(const EnvLayout& from, const EnvLayout& to) {
  const double ratio = std::sqrt(texels_on_sphere(from) / texels_on_sphere(to));
  return std::clamp(static_cast<int>(std::lround(ratio)), 1, shader::ENVMAP_MAX_TAPS);
}

ConversionPlan plan_conversion(const gpu::DeviceProfile& device, const EnvLayout& from, const EnvLayout& to,
                               int channels, const EnvmapOptions& options) {
  if (channels < 1 || channels > 4)
    throw Error(ExitCode::InvalidInput, concat("an environment map has 1 to 4 channels; this one has ", channels));
  ConversionPlan p;
  p.from = from;
  p.to = to;
  p.channels = channels;
  p.options = options;
  p.taps_per_axis = options.taps_per_axis > 0 ? options.taps_per_axis : auto_taps_per_axis(from, to);
  // The input in up to four texel buffers of 2^shift elements: vec4 texels for four channels
  // (one fetch each), else single floats. Imported in place, one buffer may span the input up to
  // the texel-buffer limit (lavapipe: 2^27 texels); buffers of kiln's own stay within one
  // storage-buffer range. One binding is much faster: lavapipe runs every branch of the choice.
  const auto& limits = device.limits;
  const std::uint64_t element_bytes = 4 * p.element_words();
  const std::uint64_t elements = p.elements();
  const std::uint64_t input_bytes = elements * element_bytes;
  p.import = gpu::HostImport::possible(device, input_bytes);
  const std::uint64_t most = p.import ? limits.max_texel_buffer_elements
                                      : std::min<std::uint64_t>(limits.max_texel_buffer_elements,
                                                                limits.max_storage_buffer_range / element_bytes);
  while ((std::uint64_t(2) << p.shift) <= most) ++p.shift;
  const std::uint64_t per_binding = std::uint64_t(1) << p.shift;
  p.bindings = static_cast<int>((elements + per_binding - 1) / per_binding);
  if (p.bindings > shader::ENVMAP_INPUT_BINDINGS || elements >= (std::uint64_t(1) << 31))
    throw Error(
        ExitCode::Unsupported,
        concat("a ", from.width, "x", from.height, "x", channels, " input (", human_bytes(double(input_bytes)),
               ") exceeds what this device reads in one pass: ", shader::ENVMAP_INPUT_BINDINGS, " texel buffers of ",
               human_bytes(double(per_binding * element_bytes)), "; split or downsample it first"));
  p.params = p.buffers.add("envmap parameters", sizeof(shader::EnvmapParams), gpu::Memory::Upload);
  if (p.import) {
    const std::uint64_t a = device.host_import_alignment;
    p.buffers.reserve((input_bytes + a - 1) / a * a);
  } else {
    for (int b = 0; b < p.bindings; ++b) {
      const std::uint64_t first = b * per_binding, count = std::min(per_binding, elements - first);
      p.sources.push_back(p.buffers.add("environment input", count * element_bytes, gpu::Memory::Upload));
    }
  }
  p.buffers.set_result(
      gpu::plan_bands(device.limits, device.band_bytes, std::uint64_t(to.width) * channels * 4, to.height),
      "environment band");
  return p;
}

EnvmapResult run_conversion(gpu::Context& ctx, const ConversionPlan& p, const io::Image& input) {
  const int nc = p.channels;
  const EnvLayout &from = p.from, &to = p.to;
  if (input.width != from.width || input.height != from.height || int(input.channel_count()) != nc)
    throw Error(ExitCode::InvalidInput,
                concat("internal: a ", input.width, "x", input.height, " image read as ", from.describe()));
  EnvmapResult result;
  result.taps_per_axis = p.taps_per_axis;
  io::Image& out = result.image;
  out.width = to.width;
  out.height = to.height;
  out.channels = input.channels;
  out.pixels.resize(std::size_t(to.width) * to.height * nc);
  gpu::Workspace ws(ctx, p.buffers, out.pixels.data());

  const std::uint64_t element_words = p.element_words(), element_bytes = 4 * element_words;
  const std::uint64_t elements = p.elements(), per_binding = std::uint64_t(1) << p.shift;
  void* src = const_cast<float*>(input.pixels.data());
  std::unique_ptr<gpu::HostImport> import;
  std::vector<gpu::Buffer> imported;
  if (p.import) {
    if (!gpu::HostImport::possible(ctx, src, elements * element_bytes))
      throw Error(ExitCode::DeviceFailure, "internal: an environment planned to be imported is not aligned for it");
    import = std::make_unique<gpu::HostImport>(ctx, src, elements * element_bytes);
  }
  std::vector<const gpu::Buffer*> sources;
  for (int b = 0; b < p.bindings; ++b) {
    const std::uint64_t first = b * per_binding, count = std::min(per_binding, elements - first);
    if (import) {
      imported.emplace_back(ctx, *import, first * element_bytes, count * element_bytes);
    } else {
      ws.upload(p.sources[b], input.pixels.data() + first * element_words, count * element_bytes);
    }
  }
  for (int b = 0; b < p.bindings; ++b) sources.push_back(import ? &imported[b] : &ws[p.sources[b]]);

  shader::EnvmapParams params{};
  for (int f = 0; f < 6; ++f) {
    const FacePlace& s = from.faces[f];
    const FacePlace& d = to.faces[f];
    params.src_faces[f] = {s.x, s.y, s.rotated, s.present};
    params.dst_faces[f] = {d.x, d.y, d.rotated, d.present};
  }
  params.src_size = {from.width, from.height, from.face, p.shift};
  params.dst_size = {to.width, to.height, to.face, 0};
  const Turn turn = envmap_turn(p.options);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) params.turn[r][c] = float(turn[r][c]);
  ws.upload(p.params, &params, sizeof params);

  using gpu::Binding;
  const Binding texels = nc == 4 ? Binding::Vec4Texels : Binding::FloatTexels;
  const gpu::KernelDesc<shader::EnvmapPush> desc = {
      "envmap", {Binding::Uniform, texels, texels, texels, texels, Binding::Storage}, shader::ENVMAP_GROUP_SIZE};
  const gpu::Kernel<shader::EnvmapPush> kernel(ctx, desc,
                                               gpu::Specialization()
                                                   .set(shader::ENVMAP_SPEC_SRC_MAP, int(from.mapping))
                                                   .set(shader::ENVMAP_SPEC_DST_MAP, int(to.mapping))
                                                   .set(shader::ENVMAP_SPEC_CHANNELS, nc)
                                                   .set(shader::ENVMAP_SPEC_SRC_BINDINGS, p.bindings)
                                                   .set(shader::ENVMAP_SPEC_TAPS, p.taps_per_axis));
  const gpu::BandLayout& bands = ws.bands();
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const shader::EnvmapPush push = {bands.first_row(b), bands.rows_in(b)};
    // Bindings the input does not fill repeat its last buffer.
    const gpu::Buffer* bind[] = {&ws[p.params],
                                 sources[0],
                                 sources[std::min(1, p.bindings - 1)],
                                 sources[std::min(2, p.bindings - 1)],
                                 sources[std::min(3, p.bindings - 1)],
                                 &ws.result_band(b)};
    rec.dispatch(kernel, bind, push, static_cast<std::uint32_t>(to.width), static_cast<std::uint32_t>(push.rows));
  }
  result.gpu_ms = rec.submit_and_wait();
  ws.finish();
  return result;
}

EnvmapResult convert_envmap(gpu::Context& ctx, const io::Image& input, const EnvLayout& from, const EnvLayout& to,
                            const EnvmapOptions& options) {
  return run_conversion(ctx, plan_conversion(ctx.profile(), from, to, int(input.channel_count()), options), input);
}

namespace {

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

// ---- The output: what `to`, `layout` and `size` ask for.

EnvLayout output_layout(const job::Entry& e, const EnvLayout& from) {
  const EnvmapSettings s = envmap_settings(e);
  const std::string& to = s.to;
  const bool sized = s.size.has_value();
  const int sw = sized ? (*s.size)[0] : 0, sh = sized ? (*s.size)[1] : 0;
  const bool from_cube = from.mapping == EnvMapping::Cube || from.mapping == EnvMapping::CubeOpenExr;
  const bool from_sphere = from.mapping == EnvMapping::Sphere;
  if (to == "cube") {
    const int n = sized ? sw : from_cube ? from.face : std::max(1, from.width / (from_sphere ? 2 : 4));
    return cube_layout(output_cube_layout(e, s.layout, s.openexr), n);
  }
  if (to == "sphere")
    return sphere_layout(sized ? sw : from_cube ? 2 * from.face : std::max(1, from.width / (from_sphere ? 1 : 2)));
  int w = 0, h = 0;
  if (sized)
    w = sw, h = sw == sh ? std::max(1, sw / 2) : sh;
  else if (from_cube)
    w = 4 * from.face, h = 2 * from.face;
  else if (from_sphere)
    w = 2 * from.width, h = from.width;
  else
    w = from.width, h = from.height;
  return latlong_layout(std::max(w, 2), std::max(h, 2), s.openexr);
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

namespace {

std::string joined(const std::vector<std::string>& words) {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : ", ") + w;
  return s;
}

const char* axes_of(EnvMapping m) {
  switch (m) {
    case EnvMapping::LatLong:
      return "lat-long, convention gl (GL frame, +y up): column centre u = (i + 0.5) / W = atan2(x, z) / 2pi + 1/2, "
             "row centre (j + 0.5) / H = acos(y) / pi (row 0 at the zenith)";
    case EnvMapping::LatLongOpenExr:
      return "lat-long, OpenEXR LatLongMap: pixel i at longitude -2pi (i / (W-1) - 1/2), row j at latitude "
             "-pi (j / (H-1) - 1/2), direction (sin lon cos lat, sin lat, cos lon cos lat)";
    case EnvMapping::CubeOpenExr:
      return "cube, OpenEXR CubeMap: faces +X -X +Y -Y +Z -Z stacked top to bottom, each oriented and edge-aligned "
             "as ImfEnvmap.cpp defines";
    case EnvMapping::Sphere:
      return "sphere map (GL_SPHERE_MAP) seen from +z: s = (i + 0.5) / N rightwards, t = 1 - (j + 0.5) / N upwards "
             "(row 0 at the top); outside the unit disc 0";
    default:
      return "cube, GL faces (docs/CONVENTIONS.md's face table): s rightwards, t down the rows, texel centres at "
             "(2i + 1) / N - 1";
  }
}

EnvmapOptions envmap_options(const job::Entry& e) {
  const EnvmapSettings s = envmap_settings(e);
  EnvmapOptions options;
  if (s.samples > 0) options.taps_per_axis = static_cast<int>(std::lround(std::sqrt(double(s.samples))));
  options.rotate_degrees = s.rotate_degrees;
  options.mirror = s.mirror;
  return options;
}

struct EnvmapPlan {
  ConversionPlan conversion;
};

TaskResult run_envmap(gpu::Context& ctx, const job::Entry& e, const EnvmapPlan& plan, const BakeInputs& in,
                      const Log& log);

BakePlan prepare_envmap(const job::Entry& e, const PlanInputs& in) {
  const InputInfo input = in.input(e, "input");
  const EnvLayout from = environment_layout(e, input, in.log);
  const EnvLayout to = output_layout(e, from);
  EnvmapPlan plan{plan_conversion(in.device, from, to, int(input.shape.channels.size()), envmap_options(e))};
  BakePlan out;
  out.result = {to.width, to.height, input.shape.channels};
  out.phases = {plan.conversion.buffers};
  if (to.mapping == EnvMapping::Cube && to.cube == CubeLayout::Faces)
    for (int f = 0; f < 6; ++f) out.parts.push_back({f * to.face, to.face});
  bind_run(out, e, std::move(plan), run_envmap);
  return out;
}

TaskResult run_envmap(gpu::Context& ctx, const job::Entry& e, const EnvmapPlan& whole, const BakeInputs& in,
                      const Log&) {
  const ConversionPlan& plan = whole.conversion;
  const EnvSource src = read_environment(e, "input", in);
  require_finite(src.image(), -1, src.what,
                 "an environment map must be finite (kiln never clamps, and cannot filter "
                 "NaN or infinity)");
  EnvmapResult r = run_conversion(ctx, plan, src.image());
  const EnvLayout &from = plan.from, &to = plan.to;
  TaskResult result;
  result.gpu_ms = r.gpu_ms;
  result.header = {{"kiln:axes", axes_of(to.mapping)},
                   {"kiln:envmap", to.describe()},
                   {"kiln:channels", concat(joined(src.image().channels),
                                            ": the input's channels resampled, values as given (never clamped)")},
                   {"kiln:source",
                    concat(from.describe(), " from ", e.text("input"), "; ", r.taps_per_axis, "x", r.taps_per_axis,
                           " taps per texel, solid-angle weighted; rotate ", format_double(plan.options.rotate_degrees),
                           " degrees", plan.options.mirror ? ", mirrored" : "")}};
  if (to.mapping == EnvMapping::CubeOpenExr) result.envmap = "cube";
  if (to.mapping == EnvMapping::LatLongOpenExr) result.envmap = "latlong";
  if (e.has("export")) result.export_image = io::display_image(r.image, {});  // clamped, sRGB
  result.image = std::move(r.image);
  return result;
}

}  // namespace

namespace {

// Key input_layout's words: auto, then every cube layout.
std::vector<std::string> input_layouts() {
  std::vector<std::string> words = {"auto"};
  for (const auto& w : cube_layouts().words()) words.push_back(w);
  return words;
}

}  // namespace

namespace {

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
