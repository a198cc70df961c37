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
#include "kiln/io/exr_writer.h"
#include "kiln/io/oiio_images.h"

namespace kiln::bakers {

using job::KeyDef;
using job::ValueType;

namespace {

constexpr int kInputBindings = 4;  // compute/envmap.comp src0..src3
constexpr int kMaxTapsPerAxis = 16;

const char* layout_name(CubeLayout l) {
  switch (l) {
    case CubeLayout::Faces: return "faces";
    case CubeLayout::HCross: return "hcross";
    case CubeLayout::VCross: return "vcross";
    case CubeLayout::Strip: return "strip";
    default: return "openexr";
  }
}

CubeLayout layout_of(const std::string& name) {
  return name == "faces"     ? CubeLayout::Faces
         : name == "vcross"  ? CubeLayout::VCross
         : name == "strip"   ? CubeLayout::Strip
         : name == "openexr" ? CubeLayout::OpenExr
                             : CubeLayout::HCross;
}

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
    case EnvMapping::LatLong: return cat("lat-long ", width, "x", height, " (convention gl)");
    case EnvMapping::LatLongOpenExr: return cat("lat-long ", width, "x", height, " (convention openexr)");
    case EnvMapping::Sphere: return cat("sphere map ", width, "x", height);
    default: return cat("cube (", layout_name(cube), ", ", width, "x", height, ", faces ", face, "x", face, ")");
  }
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

int auto_taps_per_axis(const EnvLayout& from, const EnvLayout& to) {
  const double ratio = std::sqrt(texels_on_sphere(from) / texels_on_sphere(to));
  return std::clamp(static_cast<int>(std::lround(ratio)), 1, kMaxTapsPerAxis);
}

EnvmapResult convert_envmap(gpu::Context& ctx, const io::Image& input, const EnvLayout& from, const EnvLayout& to,
                            const EnvmapOptions& options) {
  const int nc = static_cast<int>(input.channel_count());
  if (nc < 1 || nc > 4)
    throw Error(ExitCode::InvalidInput, cat("an environment map has 1 to 4 channels; this one has ", nc));
  if (input.width != from.width || input.height != from.height)
    throw Error(ExitCode::InvalidInput,
                cat("internal: a ", input.width, "x", input.height, " image read as ", from.describe()));
  // The input in up to four texel buffers of 2^shift elements: vec4 texels for four channels
  // (one fetch each), else single floats. Imported in place, one buffer may span the input up to
  // the texel-buffer limit (lavapipe: 2^27 texels); buffers of kiln's own stay within one
  // storage-buffer range. One binding is much faster: lavapipe runs every branch of the choice.
  const auto& limits = ctx.info().limits;
  const std::uint64_t element_words = nc == 4 ? 4 : 1, element_bytes = 4 * element_words;
  const std::uint64_t elements = std::uint64_t(input.width) * input.height * nc / element_words;
  const std::uint64_t input_bytes = elements * element_bytes;
  void* src = const_cast<float*>(input.pixels.data());
  std::unique_ptr<gpu::HostImport> import;
  if (gpu::HostImport::possible(ctx, src, input_bytes))
    import = std::make_unique<gpu::HostImport>(ctx, src, input_bytes);
  const std::uint64_t most = import ? limits.max_texel_buffer_elements
                                    : std::min<std::uint64_t>(limits.max_texel_buffer_elements,
                                                              limits.max_storage_buffer_range / element_bytes);
  int shift = 0;
  while ((std::uint64_t(2) << shift) <= most) ++shift;
  const std::uint64_t per_binding = std::uint64_t(1) << shift;
  const int bindings = static_cast<int>((elements + per_binding - 1) / per_binding);
  if (bindings > kInputBindings || elements >= (std::uint64_t(1) << 31))
    throw Error(ExitCode::Unsupported,
                cat("a ", input.width, "x", input.height, "x", nc, " input (", human_bytes(double(input_bytes)),
                    ") exceeds what this device reads in one pass: ", kInputBindings, " texel buffers of ",
                    human_bytes(double(per_binding * element_bytes)), "; split or downsample it first"));
  std::vector<gpu::Buffer> sources;
  for (int b = 0; b < bindings; ++b) {
    const std::uint64_t first = b * per_binding, count = std::min(per_binding, elements - first);
    if (import) {
      sources.emplace_back(ctx, *import, first * element_bytes, count * element_bytes);
    } else {
      sources.emplace_back(ctx, count * element_bytes, "environment input", false);
      std::memcpy(sources.back().data(), input.pixels.data() + first * element_words, count * element_bytes);
    }
  }

  struct Params {
    std::int32_t src_faces[6][4], dst_faces[6][4];
    std::int32_t src_size[4], dst_size[4];
    float turn[3][4];
  };
  gpu::Buffer uniforms(ctx, sizeof(Params), "envmap parameters", false);
  Params p{};
  for (int f = 0; f < 6; ++f) {
    const FacePlace& s = from.faces[f];
    const FacePlace& d = to.faces[f];
    std::int32_t sp[4] = {s.x, s.y, s.rotated, s.present}, dp[4] = {d.x, d.y, d.rotated, d.present};
    std::memcpy(p.src_faces[f], sp, sizeof sp);
    std::memcpy(p.dst_faces[f], dp, sizeof dp);
  }
  EnvmapResult result;
  result.taps_per_axis = options.taps_per_axis > 0 ? options.taps_per_axis : auto_taps_per_axis(from, to);
  const std::int32_t src_size[4] = {from.width, from.height, from.face, shift};
  const std::int32_t dst_size[4] = {to.width, to.height, to.face, 0};
  std::memcpy(p.src_size, src_size, sizeof src_size);
  std::memcpy(p.dst_size, dst_size, sizeof dst_size);
  // Output direction d shows the input at M R(-rotate) d: R turns longitude about +y, M mirrors x.
  const double a = -options.rotate_degrees * 3.14159265358979323846 / 180.0, m = options.mirror ? -1.0 : 1.0;
  const double turn[3][3] = {{m * std::cos(a), 0, m * std::sin(a)}, {0, 1, 0}, {-std::sin(a), 0, std::cos(a)}};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) p.turn[r][c] = float(turn[r][c]);
  std::memcpy(uniforms.data(), &p, sizeof p);

  io::Image& out = result.image;
  out.width = to.width;
  out.height = to.height;
  out.channels = input.channels;
  out.pixels.resize(std::size_t(to.width) * to.height * nc);
  const std::uint64_t row_bytes = std::uint64_t(to.width) * nc * 4;
  gpu::ResultBands bands(ctx, out.pixels.data(), row_bytes, to.height, "environment band");

  using gpu::Binding;
  const Binding texels = nc == 4 ? Binding::Vec4Texels : Binding::FloatTexels;
  gpu::ComputePipeline pipeline(ctx, {"envmap",
                                      {Binding::Uniform, texels, texels, texels, texels, Binding::Storage},
                                      8,
                                      {static_cast<std::uint32_t>(from.mapping), static_cast<std::uint32_t>(to.mapping),
                                       static_cast<std::uint32_t>(nc), static_cast<std::uint32_t>(bindings),
                                       static_cast<std::uint32_t>(result.taps_per_axis)}});
  gpu::CommandRecorder rec(ctx, static_cast<std::uint32_t>(bands.count()));
  for (int b = 0; b < bands.count(); ++b) {
    const std::int32_t push[2] = {b * bands.rows_per_band(),
                                  std::min(bands.rows_per_band(), to.height - b * bands.rows_per_band())};
    const gpu::Buffer* bind[] = {&uniforms,
                                 &sources[0],
                                 &sources[std::min(1, bindings - 1)],
                                 &sources[std::min(2, bindings - 1)],
                                 &sources[std::min(3, bindings - 1)],
                                 &bands.band(b)};
    rec.dispatch(pipeline, bind, push, sizeof push, static_cast<std::uint32_t>((to.width + 63) / 64),
                 static_cast<std::uint32_t>(push[1]));
  }
  result.gpu_ms = rec.submit_and_wait();
  bands.finish();
  return result;
}

namespace {

// ---- Reading the input: what it is, from the keys, the file's header and its size.

[[noreturn]] void bad_input(const std::string& what, const std::string& why) {
  throw Error(ExitCode::InvalidInput, cat(what, ": ", why));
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
    bad_input(what, cat("is ", w, "x", h, ", which is no ", layout_name(layout), " cube of square faces (a ",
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

// Keys a kind that reads environments may leave out (a preview has no `from`): their defaults.
const std::string& word_or(const job::Entry& e, std::string_view key, const std::string& fallback) {
  return e.has(key) ? e.text(key) : fallback;
}
bool allow_aspect(const job::Entry& e) { return e.has("allow_aspect") && e.flag("allow_aspect"); }

EnvLayout latlong_checked(const job::Entry& e, int w, int h, bool openexr, const std::string& what) {
  if (w != 2 * h && !allow_aspect(e))
    bad_input(what, cat("is ", w, "x", h,
                        ", not 2:1 as a lat-long map is; set allow_aspect = true to read it anyway "
                        "(its rows still span pole to pole and its columns a full turn)"));
  if (w < 2 || h < 2) bad_input(what, cat("is ", w, "x", h, ": a lat-long map needs at least 2x2 texels"));
  return latlong_layout(w, h, openexr);
}

// What the input is. `envmap` is the file's OpenEXR envmap attribute; `stacked` marks six faces.
EnvLayout input_layout(const job::Entry& e, int w, int h, const std::string& envmap, bool stacked,
                       const std::string& what, const Log& log) {
  static const std::string automatic = "auto", gl = "gl";
  const bool openexr = word_or(e, "convention", gl) == "openexr";
  std::string from = word_or(e, "from", automatic);
  const std::string& given_layout = word_or(e, "input_layout", automatic);
  if (stacked) {
    if (from != "auto" && from != "cube")
      throw e.key_error("from", cat("is \"", from, "\", but ", what, " is six cube faces"));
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
      bad_input(what, cat("is ", w, "x", h,
                          ", which is no environment map shape: lat-long 2:1, hcross 4:3, vcross "
                          "3:4, strip 6:1, openexr cube 1:6, sphere map 1:1; set from (and allow_aspect = true for a "
                          "lat-long of another aspect)"));
  }
  if (from == "latlong") {
    if (envmap == "latlong" && !openexr)
      log.warn(cat(what,
                   " says it is an OpenEXR lat-long map (envmap = latlong) but is read with convention = \"gl\"; "
                   "set convention = \"openexr\" to read it as OpenEXR does"));
    return latlong_checked(e, w, h, openexr, what);
  }
  if (from == "sphere") {
    if (w != h) bad_input(what, cat("is ", w, "x", h, ": a sphere map is square"));
    return sphere_layout(w);
  }
  if (given_layout != "auto") return cube_of_size(layout_of(given_layout), w, h, what);
  if (envmap == "cube") return cube_of_size(CubeLayout::OpenExr, w, h, what);
  if (auto l = cube_by_aspect(w, h)) return cube_of_size(*l, w, h, what);
  bad_input(what, cat("is ", w, "x", h,
                      ", which is no cube layout: hcross 4:3, vcross 3:4, strip 6:1, openexr 1:6 "
                      "(or six files through {face} in the path)"));
}

// ---- The output: what `to`, `layout` and `size` ask for.

CubeLayout output_cube_layout(const job::Entry& e) {
  if (e.has("layout")) return layout_of(e.text("layout"));
  if (e.has("output") && e.text("output").find(job::kFacePlaceholder) != std::string::npos) return CubeLayout::Faces;
  return e.text("convention") == "openexr" ? CubeLayout::OpenExr : CubeLayout::HCross;
}

EnvLayout output_layout(const job::Entry& e, const EnvLayout& from) {
  const std::string& to = e.text("to");
  const bool sized = e.has("size");
  const int sw = sized ? int(e.numbers("size")[0]) : 0, sh = sized ? int(e.numbers("size")[1]) : 0;
  const bool from_cube = from.mapping == EnvMapping::Cube || from.mapping == EnvMapping::CubeOpenExr;
  const bool from_sphere = from.mapping == EnvMapping::Sphere;
  if (to == "cube") {
    const int n = sized ? sw : from_cube ? from.face : std::max(1, from.width / (from_sphere ? 2 : 4));
    return cube_layout(output_cube_layout(e), n);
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
  return latlong_layout(std::max(w, 2), std::max(h, 2), e.text("convention") == "openexr");
}

// The layout an envmap entry writes, for an image of that size (its result).
EnvLayout produced_layout(const job::Entry& e, int w, int h) {
  const std::string& to = e.text("to");
  if (to == "sphere") return sphere_layout(w);
  if (to == "latlong") return latlong_layout(w, h, e.text("convention") == "openexr");
  return cube_of_size(output_cube_layout(e), w, h, cat("bake.", e.name));
}

// Six square face files stacked into one image, +X at the top.
io::Image read_faces(const std::vector<std::filesystem::path>& files) {
  io::Image stack;
  for (std::size_t f = 0; f < files.size(); ++f) {
    io::Image face = io::read_image(files[f]);
    if (face.width != face.height)
      bad_input(files[f].string(), cat("is ", face.width, "x", face.height, ": cube faces are square"));
    if (f == 0) {
      stack.width = face.width;
      stack.height = 6 * face.height;
      stack.channels = face.channels;
      stack.stored_as = face.stored_as;
      stack.pixels.resize(face.pixels.size() * 6);
    } else if (face.width != stack.width || face.channels.size() != stack.channels.size()) {
      bad_input(files[f].string(),
                cat("is ", face.width, "x", face.height, " with ", face.channels.size(), " channel(s); ",
                    files[0].string(), " is ", stack.width, "x", stack.width, " with ", stack.channels.size()));
    }
    std::memcpy(stack.pixels.data() + f * face.pixels.size(), face.pixels.data(), face.pixels.size() * sizeof(float));
  }
  return stack;
}

}  // namespace

EnvSource read_environment(const job::Entry& e, std::string_view key, const BakeInputs& in, const Log& log) {
  EnvSource src;
  const std::string& source = e.text(key);
  if (auto r = in.entries.find(source); r != in.entries.end()) {
    src.entry_image = &r->second->image;
    src.what = cat("bake.", source);
    const job::Entry* producer = in.job->find(source);
    const int w = src.image().width, h = src.image().height;
    if (producer->kind == "envmap")
      src.layout = produced_layout(*producer, w, h);
    else
      src.layout = input_layout(e, w, h, "", false, src.what, log);
    return src;
  }
  const auto files = in.job->input_files(e, key);
  std::string envmap;
  if (files.size() == 6) {
    src.owned = read_faces(files);
    src.what = in.job->input_path(e, key).string();
  } else {
    src.owned = io::read_image(files[0]);
    src.what = files[0].string();
    envmap = io::read_exr_envmap(files[0]);
  }
  src.layout = input_layout(e, src.owned.width, src.owned.height, envmap, files.size() == 6, src.what, log);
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
      return "lat-long (SPEC section 3, GL frame, +y up): column centre u = (i + 0.5) / W = atan2(x, z) / 2pi + 1/2, "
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
    default: return "cube, GL faces (SPEC section 3): s rightwards, t down the rows, texel centres at (2i + 1) / N - 1";
  }
}

TaskResult bake_envmap(gpu::Context& ctx, const job::Entry& e, const BakeInputs& in, const Log& log) {
  const EnvSource src = read_environment(e, "input", in, log);
  require_finite(src.image(), -1, src.what,
                 "an environment map must be finite (kiln never clamps, and cannot filter "
                 "NaN or infinity)");
  const EnvLayout to = output_layout(e, src.layout);
  EnvmapOptions options;
  if (e.setting("samples").value.text.empty())
    options.taps_per_axis = static_cast<int>(std::lround(std::sqrt(e.number("samples"))));
  options.rotate_degrees = e.number("rotate");
  options.mirror = e.flag("mirror");
  EnvmapResult r = convert_envmap(ctx, src.image(), src.layout, to, options);

  TaskResult result;
  result.gpu_ms = r.gpu_ms;
  result.header = {
      {"kiln:axes", axes_of(to.mapping)},
      {"kiln:envmap", to.describe()},
      {"kiln:channels",
       cat(joined(src.image().channels), ": the input's channels resampled, values as given (never clamped)")},
      {"kiln:source", cat(src.layout.describe(), " from ", e.text("input"), "; ", r.taps_per_axis, "x", r.taps_per_axis,
                          " taps per texel, solid-angle weighted; rotate ", format_double(options.rotate_degrees),
                          " degrees", options.mirror ? ", mirrored" : "")}};
  if (to.mapping == EnvMapping::CubeOpenExr) result.envmap = "cube";
  if (to.mapping == EnvMapping::LatLongOpenExr) result.envmap = "latlong";
  if (to.mapping == EnvMapping::Cube && to.cube == CubeLayout::Faces) {
    result.placeholder = std::string(job::kFacePlaceholder);
    for (int f = 0; f < 6; ++f) result.parts.push_back({job::kFaceNames[f], f * to.face, to.face});
  }
  if (e.has("export")) result.export_image = io::display_image(r.image, {});  // clamped, sRGB
  result.image = std::move(r.image);
  return result;
}

// Device memory: the input (when it cannot be imported in place) and the output.
std::uint64_t envmap_device_bytes(const job::Entry& e, const job::Job& job) {
  if (job.find(e.text("input"))) return 0;  // sized when baked; buffers check the budget then
  const auto files = job.input_files(e, "input");
  auto [w, h] = io::image_size(files[0]);
  if (files.size() == 6) h *= 6;
  const std::uint64_t in_bytes = std::uint64_t(w) * h * 16;
  try {
    Log quiet;
    quiet.level = Verbosity::Quiet;
    EnvLayout from = input_layout(e, w, h, files.size() == 6 ? "" : io::read_exr_envmap(files[0]), files.size() == 6,
                                  files[0].string(), quiet);
    EnvLayout to = output_layout(e, from);
    return in_bytes + std::uint64_t(to.width) * to.height * 16;
  } catch (const Error&) {
    return in_bytes;  // a bad input is reported by the bake itself, with its reason
  }
}

}  // namespace

Baker envmap_baker() {
  const double inf = std::numeric_limits<double>::infinity();
  job::KindSchema schema;
  schema.kind = "envmap";
  schema.summary = "environment maps: lat-long to cube (faces, crosses, strip, OpenEXR) or sphere map, and back";
  schema.keys = {
      {"input", ValueType::Input,
       "the map to convert: an image file (a path with {face} reads six face files px nx py ny pz nz), or an entry",
       ""},
      {"from",
       ValueType::Enum,
       "what the input is: auto (its OpenEXR envmap attribute, {face} in its path, else its shape: lat-long 2:1, "
       "hcross 4:3, vcross 3:4, strip 6:1, openexr cube 1:6, sphere map 1:1), latlong, cube or sphere",
       "auto",
       -inf,
       inf,
       {"auto", "latlong", "cube", "sphere"}},
      {"input_layout",
       ValueType::Enum,
       "the input cube's layout: auto (by its shape), hcross, vcross, strip, openexr",
       "auto",
       -inf,
       inf,
       {"auto", "hcross", "vcross", "strip", "openexr"}},
      {"to",
       ValueType::Enum,
       "what to write: cube, sphere (OpenGL sphere map seen from +z) or latlong",
       "cube",
       -inf,
       inf,
       {"cube", "sphere", "latlong"}},
      {"layout",
       ValueType::Enum,
       "the output cube's layout: faces (six files: {face} in the output path becomes px nx py ny pz nz), hcross, "
       "vcross (-Z turned half a turn), strip (6x1, +X to -Z), openexr (N x 6N, envmap = cube, OpenEXR's "
       "orientation); default: faces if the output holds {face}, openexr under convention = openexr, else hcross",
       "",
       -inf,
       inf,
       {"faces", "hcross", "vcross", "strip", "openexr"}},
      {"convention",
       ValueType::Enum,
       "lat-long maps read and written: gl (SPEC's formula in the GL cube frame: the faces cmft, filament and "
       "py360convert make) or openexr (OpenEXR's LatLongMap, as exrenvmap and Blender read it)",
       "gl",
       -inf,
       inf,
       {"gl", "openexr"}},
      {"size",
       ValueType::Size,
       "output size: the cube's face N; the lat-long's width N (height N/2) or W,H; the sphere map's N. Default: the "
       "input's resolution (a W-wide lat-long, W/4 faces and a W/2 sphere map match)",
       "",
       1,
       32768,
       {},
       1,
       0,
       "texels"},
      {"samples",
       ValueType::WordOrInt,
       "taps per output texel, a square (1, 4, 9, ..., 256), averaged over its footprint with solid-angle weights; "
       "auto: 1 when the output is about as fine as the input, more when it is coarser",
       "auto",
       1,
       256,
       {"auto"}},
      {"rotate",
       ValueType::Number,
       "turn the environment about the up axis (+y); content moves towards +longitude, rightwards in a gl lat-long",
       "0",
       -36000,
       36000,
       {},
       1,
       0,
       "degrees"},
      {"mirror", ValueType::Bool, "mirror the environment left-right (x -> -x in the GL frame), after the rotation",
       "false"},
      {"allow_aspect", ValueType::Bool,
       "accept a lat-long input or size that is not 2:1 (rows still span pole to pole, columns a full turn)", "false"},
      {"export", ValueType::String,
       "also write a preview (.png, .tif) of the output, relative to output_dir: clamped to [0, 1] and sRGB-encoded "
       "(the EXR keeps every value)",
       ""},
      {"export_bits", ValueType::Int, "bits per channel of the export: 8 or 16", "8", 8, 16},
  };
  schema.validate = [](const job::Entry& e) {
    if (!e.has("input")) {
      if (e.pos.file.empty()) throw Error(ExitCode::BadUsage, "kiln envmap needs an INPUT: an environment map image");
      throw job_error(e.pos, cat("bake.", e.name, " needs input = \"...\": an environment map image or an entry"));
    }
    require_export_bits(e);
    if (e.has("export") && e.text("export").find(job::kFacePlaceholder) != std::string::npos)
      throw e.key_error("export", "is one preview of the whole output (faces stacked, +X first); it takes no {face}");
    if (e.setting("samples").value.text.empty()) {
      const long long n = e.integer("samples");
      const long long k = std::lround(std::sqrt(double(n)));
      if (k * k != n)
        throw e.key_error("samples", cat("must be a square, K x K taps per texel (got ", n, "; ",
                                         (k - 1) * (k - 1) > 0 ? cat((k - 1) * (k - 1), ", ") : "", k * k, " and ",
                                         (k + 1) * (k + 1), " are near)"));
    }
    const std::string& to = e.text("to");
    if (e.has("layout") && to != "cube") throw e.key_error("layout", cat("lays out cube faces, but to = \"", to, "\""));
    const bool face_files = e.has("output") && e.text("output").find(job::kFacePlaceholder) != std::string::npos;
    if (face_files && (to != "cube" || output_cube_layout(e) != CubeLayout::Faces))
      throw e.key_error("output",
                        cat("holds {face}, which only layout = \"faces\" fills (to = \"", to, "\"",
                            to == "cube" ? cat(", layout = \"", layout_name(output_cube_layout(e)), "\"") : "", ")"));
    if (e.has("output") && to == "cube" && output_cube_layout(e) == CubeLayout::Faces && !face_files)
      throw e.key_error("output",
                        "needs {face} in its path for layout = \"faces\": one file per face (px nx py ny pz nz)");
    if (e.has("size")) {
      const auto& s = e.numbers("size");
      if ((to == "cube" || to == "sphere") && s[0] != s[1])
        throw e.key_error("size", cat("must be square for to = \"", to, "\" (got ", s[0], "x", s[1],
                                      "): ", to == "cube" ? "cube faces are square" : "a sphere map is square"));
      if (to == "latlong" && s[0] != s[1] && s[0] != 2 * s[1] && !e.flag("allow_aspect"))
        throw e.key_error("size", cat("is ", s[0], "x", s[1],
                                      ", not 2:1 as a lat-long map is; give its width alone, or "
                                      "set allow_aspect = true"));
      if (to == "latlong" && (s[0] < 2 || (s[0] != s[1] && s[1] < 2)))
        throw e.key_error("size", "must be at least 2x2 for a lat-long map");
    }
  };
  Baker b;
  b.schema = schema;
  b.bake = bake_envmap;
  b.device_bytes = envmap_device_bytes;
  b.parts = [](const job::Entry& e) {
    std::vector<std::string> faces;
    if (e.has("output") && e.text("output").find(job::kFacePlaceholder) != std::string::npos)
      faces.assign(std::begin(job::kFaceNames), std::end(job::kFaceNames));
    return faces;
  };
  return b;
}

}  // namespace kiln::bakers
