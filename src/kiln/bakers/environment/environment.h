#pragma once
// The environment service that envmap, ibl, preview and the benchmarks share: the maps
// (lat-long, cube in five layouts, sphere) and their layouts, what an entry's environment input is
// and its pixels, the keys of a kind that reads one, and the resampling of any map into any other
// by compute/envmap.comp (contract: compute/envmap_shared.h). docs/CONVENTIONS.md draws every
// convention.
#include <array>
#include <optional>
#include <string>

#include "compute/envmap_shared.h"
#include "kiln/bakers/baker.h"
#include "kiln/core/enum_table.h"
#include "kiln/io/image.h"

namespace kiln::gpu {
class Context;
}

namespace kiln::bakers {

// The parametrisations, with the kernel's numbers.
enum class EnvMapping {
  LatLong = shader::MAP_LATLONG,
  LatLongOpenExr = shader::MAP_LATLONG_OPENEXR,
  Cube = shader::MAP_CUBE,
  CubeOpenExr = shader::MAP_CUBE_OPENEXR,
  Sphere = shader::MAP_SPHERE,
};

// How a cube's faces lie in one image. Faces: six files, held in memory as a stack N x 6N,
// +X at the top to -Z at the bottom, each in GL orientation.
enum class CubeLayout { Faces, HCross, VCross, Strip, OpenExr };
// Keys layout and input_layout: "faces", "hcross", "vcross", "strip", "openexr".
const EnumTable<CubeLayout>& cube_layouts();
// The word of a cube layout, as keys, headers and messages spell it.
std::string layout_name(CubeLayout l);

struct FacePlace {  // a face's N x N square in the image, in texels
  int x = 0, y = 0;
  bool rotated = false;  // turned half a turn (the -Z face of a vertical cross)
  bool present = false;
};

// One side of a conversion: which map an image is and how big.
struct EnvLayout {
  EnvMapping mapping = EnvMapping::LatLong;
  CubeLayout cube = CubeLayout::HCross;  // cubes only
  int width = 0, height = 0;             // the whole image, texels
  int face = 0;                          // cubes: face size N
  std::array<FacePlace, 6> faces{};      // GL cube layouts: where each face lies

  std::string describe() const;  // "cube (hcross, 4096x3072, faces 1024)", for headers and errors
};

EnvLayout cube_layout(CubeLayout layout, int face);

// The GL face table (docs/CONVENTIONS.md): face f (+X -X +Y -Y +Z -Z) and face coordinates
// (sc, tc) in [-1, 1]^2 -> a direction (not normalised). compute/envmap_shared.h writes the table
// once (KILN_CUBE_FACE_DIRECTIONS), for this and the kernels' cube_direction.
std::array<double, 3> cube_face_direction(int face, double sc, double tc);
EnvLayout latlong_layout(int width, int height, bool openexr);
EnvLayout sphere_layout(int size);

struct EnvmapOptions {
  int taps_per_axis = 0;      // K: each output texel averages K x K taps over its footprint; 0 = auto
  double rotate_degrees = 0;  // yaw about +y: content moves towards +longitude (right in a GL lat-long)
  bool mirror = false;        // left-right: x -> -x in the GL frame, after the rotation
};

// The matrix (rows) from an output direction to the input direction it shows: M R(-rotate), R
// turning longitude about +y and M mirroring x. It is orthogonal: its transpose takes an input
// direction to where the output shows it.
using Turn = std::array<std::array<double, 3>, 3>;
Turn envmap_turn(const EnvmapOptions& options);

// K chosen from the resolutions: one tap when the output is about as fine as the input, else
// about as many taps per axis as input texels span an output texel (at most 16).
int auto_taps_per_axis(const EnvLayout& from, const EnvLayout& to);

struct EnvmapResult {
  io::Image image;
  double gpu_ms = 0;
  int taps_per_axis = 1;
};

// A conversion's plan: the layouts, the taps, and the buffers (the input imported in place where
// the device can, else copied into up to ENVMAP_INPUT_BINDINGS buffers).
struct ConversionPlan {
  EnvLayout from, to;
  int channels = 4;
  EnvmapOptions options;
  int taps_per_axis = 1;
  gpu::BufferList buffers;
  gpu::BufferList::Id params = 0;
  std::vector<gpu::BufferList::Id> sources;  // copies of the input, when it is not imported
  bool import = false;
  int shift = 0, bindings = 1;  // the input's elements per binding (2^shift), and bindings used
  std::uint64_t element_words() const { return channels == 4 ? 4 : 1; }
  std::uint64_t elements() const { return std::uint64_t(from.width) * from.height * channels / element_words(); }
};
ConversionPlan plan_conversion(const gpu::DeviceProfile& device, const EnvLayout& from, const EnvLayout& to,
                               int channels, const EnvmapOptions& options);
EnvmapResult run_conversion(gpu::Context& ctx, const ConversionPlan& plan, const io::Image& input);

// Resamples `input`, laid out as `from`, into a new image laid out as `to` (same channels, 1 to 4).
EnvmapResult convert_envmap(gpu::Context& ctx, const io::Image& input, const EnvLayout& from, const EnvLayout& to,
                            const EnvmapOptions& options);

// What the environment an Input key names is, from its producer, or the file's OpenEXR envmap
// attribute, {face} and its shape, as the entry's keys from, input_layout, convention and
// allow_aspect refine it. Throws (exit 3) where its shape is no environment map.
EnvLayout environment_layout(const job::Entry& e, const InputInfo& input, const Log& log);

// Its pixels: an entry's result, or a file (six files stacked where its path holds {face}).
struct EnvSource {
  const io::Image* entry_image = nullptr;  // another entry's result, or a held image
  io::Image owned;                         // else the file, read
  std::string what;                        // for messages: the file or "bake.NAME"
  const io::Image& image() const { return entry_image ? *entry_image : owned; }
};
EnvSource read_environment(const job::Entry& e, std::string_view key, const BakeInputs& in);

// The cube layout an entry's output asks for: its `layout` key; else faces where its output path
// holds {face}, openexr under convention = "openexr", else hcross.
CubeLayout output_cube_layout(const job::Entry& e, std::optional<CubeLayout> layout, bool openexr);

// The keys of a kind that reads an environment (envmap, ibl, preview): input (and its selection),
// input_layout, convention, rotate.
struct EnvironmentSettings {
  std::string input_layout = "auto";  // auto, or a cube layout's word
  bool openexr = false;               // convention: OpenEXR's lat-long, else GL's
  double rotate_degrees = 0;          // yaw about +y
  // envmap's own keys, which the environment's reading honours; a kind without them reads what an
  // envmap entry writes: from "auto", no other aspect.
  std::string from = "auto";  // auto, latlong, cube, sphere
  bool allow_aspect = false;  // a lat-long of another aspect than 2:1
};
job::SettingsKeys<EnvironmentSettings> environment_keys();
// An entry's environment settings, of any kind that reads one.
EnvironmentSettings environment_settings(const job::Entry& e);

}  // namespace kiln::bakers
